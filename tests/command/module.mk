# Command validation + mode state machine tests (firmware/command/).
$(call objs,tests/command/test_cmd_sm.c): $(LCM_C_HDRS)
$(eval $(call add_test,test_cmd_sm,tests/command/test_cmd_sm.c,cbcommand cbwbc cbmath cbmodel cbcommon,))
# Command authentication (issue 11): cmd_auth against NIST / RFC 4231 vectors and lcm-gen's
# encoder, and the WBC's command path (operator side -> cmd_auth -> cmd_sm, operator faults).
$(call objs,tests/command/test_cmd_auth.c tests/command/cmd_auth_ref.c): $(LCM_C_HDRS)
$(eval $(call add_test,test_cmd_auth,tests/command/test_cmd_auth.c hil/operator/operator_faults.c,cbfaultplan cbcommand cbwbc cbmath cblcmtypes cbcan cbmodel cbcommon,-lcjson))
# Driver for tests/command/test_cmd_auth_ref.py (Python hashlib/hmac, python-lcm references).
$(eval $(call add_prog,cmd_auth_ref,tests/command/cmd_auth_ref.c,cbtelemetry cbcommand cbwbc cbmath cblcmtypes cbmodel cbcommon,$(LCM_LDLIBS)))
# The robot key file checks (issue 21 section 4).
$(eval $(call add_test,test_robot_key,tests/command/test_robot_key.c firmware/apps/robot_key.c,cbcommand cbcommon,))
