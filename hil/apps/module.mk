# HIL processes: the emulator as lockstep time master (cbsim).
$(OUT)/obj/hil/apps/%.o: CFLAGS += -Ihil/sim -Ihil/apps
$(eval $(call add_prog,cbsim,hil/apps/cbsim_main.c hil/apps/scenario_cfg.c,cbsimfault cbfaultplan cbcan cbportHil cbtelemetry cbcommand cbmath cblcmtypes $(CBSIM_LIBS),$(CBSIM_LDLIBS) -lcjson $(LCM_LDLIBS) -pthread -lrt))
# Controller-development loop without transport (NOT the HIL): emulator + wbc by function call.
$(eval $(call add_prog,cb_inproc,hil/apps/inproc_main.c hil/apps/scenario_cfg.c,cbwbc cbmath cbfaultplan cbmodel cbcommon $(CBSIM_LIBS),$(CBSIM_LDLIBS) -lcjson))
$(eval $(call add_bin_link,cbsim))  # the name the issue uses
