# CAN port layer (firmware/port/cb_can_port.h): dispatcher + SocketCAN and vbus backends.
$(eval $(call add_lib,cbcanport,firmware/port/can/cb_can_port.c firmware/port/socketcan/cb_can_socketcan.c firmware/port/vbus/cb_can_vbus.c))
# HIL fault shim (cb_can_fault.h): the send-side hook injecting a scenario's CAN faults. Link
# with cbfaultplan cbcan cbmodel cbcommon and -lcjson.
$(eval $(call add_lib,cbcanfault,firmware/port/can/cb_can_fault.c))
