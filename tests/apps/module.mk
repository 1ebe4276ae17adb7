# The scripted operator of the WBC image (hil/operator/operator_script.c): issue 22's keys.
$(eval $(call add_test,test_operator_script,tests/apps/test_operator_script.c \
  hil/operator/operator_script.c,cbfaultplan cbcommand cbwbc cbmath cbcan cbmodel cbcommon,-lcjson))
