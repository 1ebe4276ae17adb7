# CAN frame codec + receive validator (pure C, float, no heap, no I/O). docs/can.md
# Built with the joint image's float flags: the joint boards link it too.
$(OUT)/obj/firmware/can/%.o: CFLAGS += $(JOINT_CFLAGS)
$(eval $(call add_lib,cbcan,firmware/can/cb_can_frames.c firmware/can/cb_can_rx.c firmware/can/cb_can_guard.c))
