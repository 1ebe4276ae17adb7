# Fault injection and response (issue 11, docs/faults.md).
$(eval $(call add_test,test_fault_plan,tests/faults/test_fault_plan.c,cbfaultplan cbcan cbmodel cbcommon,-lcjson -lm))
$(eval $(call add_test,test_guards,tests/faults/test_guards.c,cbcan cbmodel cbcommon,-lm))
