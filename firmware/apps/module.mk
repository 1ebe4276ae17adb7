# Firmware images for the HIL target (port layer: firmware/port/hil lockstep + CAN ports).
WBC_FW_SRCS := firmware/apps/wbc_fw_main.c firmware/apps/wbc_fw_port.c firmware/apps/wbc_fw_tlm.c firmware/apps/wbc_fw_rt.c \
  firmware/apps/wbc_fw_pil.c firmware/apps/pil_host.c firmware/apps/robot_key.c
$(call objs,$(WBC_FW_SRCS)): $(LCM_C_HDRS)
$(eval $(call add_prog,cb_joint_fw,firmware/apps/joint_fw_main.c firmware/apps/joint_fw_pil.c firmware/apps/pil_host.c,cbjoint cbcanfault cbfaultplan cbcan cbcanport cbportHil cbmodel cbcommon,-lcjson -pthread -lrt))
$(eval $(call add_prog,cb_wbc_fw,$(WBC_FW_SRCS),cbhiloperator cbwbcboard cbtelemetry cbcommand cbwbc cbmath cblcmtypes cbcanfault cbfaultplan cbcan cbcanport cbportHil cbmodel cbcommon,-lcjson $(LCM_LDLIBS) -pthread -lrt))
