# LCM binding tests: cb_lcm_echo (C decode -> re-encode fixture for the Python tests).
$(call objs,tests/lcm/lcm_echo.c): $(LCM_C_HDRS)
$(eval $(call add_prog,cb_lcm_echo,tests/lcm/lcm_echo.c,cblcmtypes,))
$(call objs,tests/lcm/test_tlm_queue.c): $(LCM_C_HDRS)
$(eval $(call add_test,test_tlm_queue,tests/lcm/test_tlm_queue.c,cbtelemetry cbcommand cbwbc cbmath cblcmtypes cbmodel cbcommon,$(LCM_LDLIBS)))
