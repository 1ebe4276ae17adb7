# Command validation + mode state machine tests (firmware/command/).
$(call objs,tests/command/test_cmd_sm.c): $(LCM_C_HDRS)
$(eval $(call add_test,test_cmd_sm,tests/command/test_cmd_sm.c,cbcommand cbwbc cbmodel cbcommon,))
