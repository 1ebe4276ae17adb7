# cbsim: the CB emulator on ODE 0.16 (docs/emulator.md). Host C; links -lode.
CBSIM_SRCS := hil/sim/cbsim.c hil/sim/cbsim_phys.c hil/sim/cbsim_standin.c
CBSIM_LDLIBS := $(shell pkg-config --libs ode 2>/dev/null || echo -lode)
$(OUT)/obj/hil/sim/%.o: CFLAGS += -Ihil/sim $(shell pkg-config --cflags ode 2>/dev/null)
$(OUT)/obj/tests/sim/%.o: CFLAGS += -Ihil/sim $(shell pkg-config --cflags ode 2>/dev/null)
$(eval $(call add_lib,cbsim,$(CBSIM_SRCS)))
# The emulator's sensor and hydraulic fault injection (sim_faults.h, issue 11).
$(eval $(call add_lib,cbsimfault,hil/sim/sim_faults.c))

# Hydraulic actuators (hil/hydraulics/, library cbhyd) when that module is in the build; the
# adapter is a separate small library so switching never leaves a stale archive member.
ifdef LIB_cbhyd
$(OUT)/obj/hil/sim/cbsim_hyd_cbhyd.o: CFLAGS += -Ihil/hydraulics
$(eval $(call add_lib,cbsimhyd,hil/sim/cbsim_hyd_cbhyd.c))
CBSIM_LIBS := cbsim cbsimhyd cbhyd cbmodel cbcommon
else
$(eval $(call add_lib,cbsimhydstub,hil/sim/cbsim_hyd_stub.c))
CBSIM_LIBS := cbsim cbsimhydstub cbmodel cbcommon
endif

$(eval $(call add_prog,cbsim_demo,hil/sim/cbsim_demo.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
$(eval $(call add_prog,bench_sim,hil/sim/bench_sim.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
$(eval $(call add_prog,bench_sim_stepper,hil/sim/bench_sim_stepper.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
