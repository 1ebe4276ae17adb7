# The scripted operator of the WBC image (firmware/apps/operator_script.c): issue 22's keys.
$(eval $(call add_test,test_operator_script,tests/apps/test_operator_script.c \
  firmware/apps/operator_script.c,cbcommand cbwbc cbcan cbmodel cbcommon,-lcjson))
