# CAN port layer (firmware/port/cb_can_port.h): dispatcher + SocketCAN and vbus backends.
$(eval $(call add_lib,cbcanport,firmware/port/can/cb_can_port.c firmware/port/socketcan/cb_can_socketcan.c firmware/port/vbus/cb_can_vbus.c))
