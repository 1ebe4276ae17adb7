# Firmware images for the HIL target (port layer: firmware/port/hil lockstep + CAN ports).
$(call objs,firmware/apps/wbc_fw_main.c firmware/apps/operator_script.c): $(LCM_C_HDRS)
$(eval $(call add_prog,cb_joint_fw,firmware/apps/joint_fw_main.c,cbjoint cbcanfault cbfaultplan cbcan cbcanport cbportHil cbmodel cbcommon,-lcjson -pthread -lrt))
$(eval $(call add_prog,cb_wbc_fw,firmware/apps/wbc_fw_main.c firmware/apps/operator_script.c,cbtelemetry cbcommand cbwbc cblcmtypes cbcanfault cbfaultplan cbcan cbcanport cbportHil cbmodel cbcommon,-lcjson $(LCM_LDLIBS) -pthread -lrt))
