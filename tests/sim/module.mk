# Emulator tests (hil/sim). Each binary stays well under a few seconds.
$(eval $(call add_test,test_sim_model,tests/sim/test_sim_model.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
$(eval $(call add_test,test_sim_physics,tests/sim/test_sim_physics.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
$(eval $(call add_test,test_sim_run,tests/sim/test_sim_run.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
$(eval $(call add_test,test_sim_hyd,tests/sim/test_sim_hyd.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
$(eval $(call add_test,test_sim_live_push,tests/sim/test_sim_live_push.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
$(eval $(call add_test,test_sim_mujoco,tests/sim/test_sim_mujoco.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
