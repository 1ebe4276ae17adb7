# Fault injection and response (issue 11, docs/faults.md).
$(eval $(call add_test,test_fault_plan,tests/faults/test_fault_plan.c,cbfaultplan cbcan cbmodel cbcommon,-lcjson -lm))
# CAN fault shim on the vbus (firmware/port/can/cb_can_fault.h).
$(eval $(call add_test,test_can_fault,tests/faults/test_can_fault.c,cbcanfault cbfaultplan cbcan cbcanport cbmodel cbcommon,-lcjson -lm -lrt))
# The emulator's sensor and hydraulic faults (hil/apps/sim_faults.h, hil/sim/cbsim_hyd.h).
$(OUT)/obj/tests/faults/test_sim_faults.o: CFLAGS += -Ihil/sim $(shell pkg-config --cflags ode 2>/dev/null)
$(eval $(call add_test,test_sim_faults,tests/faults/test_sim_faults.c,cbsimfault cbfaultplan cbcan $(CBSIM_LIBS),$(CBSIM_LDLIBS) -lcjson -lm))
# The compiled fault-kind table as JSON (tests/tools/test_fault_schema.py compares the Python one).
$(eval $(call add_prog,cb_fault_table,tests/faults/fault_table_dump.c,cbfaultplan cbcan cbmodel cbcommon,-lcjson -lm))
