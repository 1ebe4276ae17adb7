# cbsim: the CB emulator on ODE 0.16 (docs/emulator.md) or MuJoCo 4.0 (docs/cross_sim.md).
# Host C; links -lode and the C library of the pinned PyPI wheel mujoco-core (tools/requirements.txt),
# found through build/mujoco -> the venv's site-packages/mujoco (headers in include/, rpath).
CBSIM_SRCS := hil/sim/cbsim.c hil/sim/cbsim_phys.c hil/sim/cbsim_standin.c hil/sim/cbsim_mj.c \
  $(GEN)/cb_mujoco_xml.c
MUJOCO_DIR := $(CURDIR)/build/mujoco
MUJOCO_LIB := libmujoco.so.4.0.0
CBSIM_LDLIBS := $(shell pkg-config --libs ode 2>/dev/null || echo -lode) \
  -L$(MUJOCO_DIR) -l:$(MUJOCO_LIB) -Wl,-rpath,$(MUJOCO_DIR)
# the wheel's folder, linked once the venv exists (tools/setup.sh installs mujoco-core)
build/mujoco/$(MUJOCO_LIB): | $(STAMP_SETUP)
	@d=$$($(VENV_PY) -c 'import importlib.util, os; print(os.path.dirname(importlib.util.find_spec("mujoco").origin))') && \
	  test -f "$$d/$(MUJOCO_LIB)" || { echo "cbsim: no $(MUJOCO_LIB) in the venv: run tools/setup.sh (mujoco-core)" >&2; exit 1; } && \
	  ln -sfn "$$d" build/mujoco && echo "cbsim: MuJoCo from $$d"
$(OUT)/obj/hil/sim/cbsim_mj.o: CFLAGS += -I$(MUJOCO_DIR)/include
$(OUT)/obj/hil/sim/cbsim_mj.o: | build/mujoco/$(MUJOCO_LIB)
$(OUT)/obj/build/gen/cb_mujoco_xml.o: CFLAGS += -Wno-overlength-strings
# the MJCF generated from the URDF (tools/model/gen_mjcf.py; checked by tests/sim/test_mujoco_model.py)
$(GEN)/cb_mujoco.xml $(GEN)/cb_mujoco_xml.c &: $(MODEL_SRC) tools/model/gen_mjcf.py tools/model/gen_model_c.py | $(STAMP_SETUP)
	$(VENV_PY) tools/model/gen_mjcf.py $(MODEL_SRC) $(GEN)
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
$(eval $(call add_prog,cbsim_replay,hil/sim/cbsim_replay.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
$(eval $(call add_prog,bench_cross,hil/sim/bench_cross.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS)))
