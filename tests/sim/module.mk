# Emulator tests (hil/sim). Each binary stays well under a few seconds.
$(eval $(call add_test,test_sim_model,tests/sim/test_sim_model.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
