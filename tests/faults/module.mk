# Fault injection and response (issue 11, docs/faults.md).
$(eval $(call add_test,test_fault_plan,tests/faults/test_fault_plan.c,cbfaultplan cbcan cbmodel cbcommon,-lcjson -lm))
# CAN fault shim on the vbus (firmware/port/can/cb_can_fault.h).
$(eval $(call add_test,test_can_fault,tests/faults/test_can_fault.c,cbcanfault cbfaultplan cbcan cbcanport cbmodel cbcommon,-lcjson -lm -lrt))
