# CB balance firmware + HIL emulator. Plain GNU Make; outputs under build/ (make -j2 safe).
#
#   make            build everything (release variant)
#   make test       unit + model + integration tests, unit tests again under ASan+UBSan, a 30 s
#                   libFuzzer smoke run per input decoder (make fuzz: long runs), lint,
#                   test-mcu (bare-metal images in QEMU against host golden vectors), then
#                   test-vcan (firmware over real SocketCAN in QEMU; VCAN=0 skips it)
#   make mcu        the bare-metal Cortex-M images (docs/mcu.md); make test-mcu checks them
#   make hil run    run the default experiment in the emulator (SCENARIO=..., REALTIME=1, VIEW=1;
#                   PIL=m7: the bare-metal WBC image in QEMU, PIL=m4f BOARD=r_knee: one joint
#                   board as the M4F image, docs/mcu.md "Processor in the loop")
#   make hil view   live 3-D view of a running run; make push AT=chest DIR=back IMPULSE=20;
#                   make cmd ARGS="mode BALANCE" (docs/viewer.md)
#   make bench      benchmarks (results go in docs/performance.md)
#   make format / make lint
#
# Subsystems add their libraries, programs and tests in their own `module.mk` using the
# helpers defined below (add_lib / add_prog / add_test / add_cxx_test).

SHELL := /bin/bash
.DEFAULT_GOAL := all
.SUFFIXES:

VARIANT ?= rel
OUT := build/$(VARIANT)
GEN := build/gen
STAMP_SETUP := build/.setup-stamp
VENV_PY := .venv/bin/python

# ---- package sets (tools/setup.sh CB_SETUP_EXTRA=...) --------------------------------------
# The rule (issue 16): every target that runs a suite depends on the stamp of each package set
# its tests use, so no test ever "fails: missing dependency" for a package setup can install.
# `make test` installs all of them first, in one apt-get call (setup-test), then runs the
# suites. The sets: mcu (ARM/AArch64 toolchains, QEMU arm), viz (chromium), fuzz (clang,
# libFuzzer), vcan (QEMU x86 + initramfs tools), spy (Xvfb, ImageMagick), fresh (mmdebstrap).
EXTRA_SETS := mcu viz fuzz vcan spy
STAMP_MCU := build/.setup-mcu-stamp
STAMP_VIZ := build/.setup-viz-stamp
STAMP_FUZZ := build/.setup-fuzz-stamp
STAMP_VCAN := build/.setup-vcan-stamp
STAMP_SPY := build/.setup-spy-stamp

CC := gcc
CXX := g++
WARN := -Wall -Wextra -Wpedantic -Wshadow -Wvla -Werror
CFLAGS_BASE := -std=c11 $(WARN) -g -MMD -MP -D_DEFAULT_SOURCE
CXXFLAGS_BASE := -std=c++17 -Wall -Wextra -Wshadow -Werror -g -MMD -MP
# Single-precision joint image: any silent float<->double mixing is an error there.
JOINT_CFLAGS := -Wdouble-promotion -Wfloat-conversion
ifeq ($(VARIANT),san)
  OPT := -O1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
  LDSAN := -fsanitize=address,undefined
else
  OPT := -O2
  LDSAN :=
endif
CFLAGS := $(CFLAGS_BASE) $(OPT) -I$(GEN) -Ifirmware -Ifirmware/common -Ihil -Itests $(EXTRA_CFLAGS)
CXXFLAGS := $(CXXFLAGS_BASE) $(OPT) -I$(GEN) -Ifirmware -Ifirmware/common -Itests -I/usr/include/eigen3
LDFLAGS := $(LDSAN)

ALL_BINS :=
UNIT_TESTS :=
FIRMWARE_OBJS :=

# ---- helpers ---------------------------------------------------------------------------
# $(call objs,SRCS) -> object paths
objs = $(patsubst %.c,$(OUT)/obj/%.o,$(filter %.c,$(1))) $(patsubst %.cpp,$(OUT)/obj/%.o,$(filter %.cpp,$(1)))

# $(call add_lib,NAME,SRCS)  -> $(OUT)/lib/libNAME.a ; LIB_NAME holds its path
define add_lib
LIB_$(1) := $(OUT)/lib/lib$(1).a
$(OUT)/lib/lib$(1).a: $(call objs,$(2))
	@mkdir -p $$(@D)
	$$(AR) rcs $$@ $$^
FIRMWARE_OBJS += $(filter $(OUT)/obj/firmware/%,$(call objs,$(2)))
endef

# $(call add_prog,NAME,SRCS,LIBS,LDLIBS) -> $(OUT)/bin/NAME
define add_prog
$(OUT)/bin/$(1): $(call objs,$(2)) $(foreach l,$(3),$$(LIB_$(l)))
	@mkdir -p $$(@D)
	$$(CC) $$(LDFLAGS) -o $$@ $$^ $(4) -lm
ALL_BINS += $(OUT)/bin/$(1)
FIRMWARE_OBJS += $(filter $(OUT)/obj/firmware/%,$(call objs,$(2)))
endef

# $(call add_test,NAME,SRCS,LIBS,LDLIBS) -> $(OUT)/tests/NAME (cmocka), run by make test
define add_test
$(OUT)/tests/$(1): $(call objs,$(2)) $(foreach l,$(3),$$(LIB_$(l)))
	@mkdir -p $$(@D)
	$$(CC) $$(LDFLAGS) -o $$@ $$^ $(4) -lcmocka -lm
UNIT_TESTS += $(OUT)/tests/$(1)
endef

# $(call add_cxx_test,NAME,SRCS,LIBS,LDLIBS) -> C++ (Eigen) reference test, run by make test
define add_cxx_test
$(OUT)/tests/$(1): $(call objs,$(2)) $(foreach l,$(3),$$(LIB_$(l)))
	@mkdir -p $$(@D)
	$$(CXX) $$(LDFLAGS) -o $$@ $$^ $(4) -lcmocka -lm
UNIT_TESTS += $(OUT)/tests/$(1)
endef

# $(call add_bin_link,NAME) -> build/bin/NAME, a link to the release build (names the issues use)
define add_bin_link
ifeq ($$(VARIANT),rel)
build/bin/$(1): $$(OUT)/bin/$(1)
	@mkdir -p $$(@D)
	ln -sf ../rel/bin/$(1) $$@
ALL_BINS += build/bin/$(1)
endif
endef

# ---- generated robot tables ------------------------------------------------------------
MODEL_SRC := proto/model/cb.urdf proto/model/cb_actuators.json
$(GEN)/cb_model.c $(GEN)/cb_model.h &: $(MODEL_SRC) tools/model/gen_model_c.py | $(STAMP_SETUP)
	$(VENV_PY) tools/model/gen_model_c.py $(MODEL_SRC) $(GEN)
GENERATED_HEADERS := $(GEN)/cb_model.h

$(OUT)/obj/build/gen/%.o: $(GEN)/%.c $(GENERATED_HEADERS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -c $< -o $@

# ---- compile rules ---------------------------------------------------------------------
$(OUT)/obj/firmware/joint/%.o: CFLAGS += $(JOINT_CFLAGS)
# Every object waits (order-only) for every generated header: a fresh clone has none, and
# the .d files that record the real dependencies only exist after a first build.
$(OUT)/obj/%.o: %.c $(GENERATED_HEADERS) | $(STAMP_SETUP) gen-headers
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -c $< -o $@
$(OUT)/obj/%.o: %.cpp $(GENERATED_HEADERS) | $(STAMP_SETUP) gen-headers
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -c $< -o $@

# ---- stack bounds (issue 11, docs/performance.md "Stack") --------------------------------
# Firmware objects record their frames (-fstack-usage: .su) and call graph (-fcallgraph-info=su:
# .ci) next to them; a function whose frame exceeds its image's limit fails the build
# (-Wstack-usage + -Werror). `make stack` checks the worst path per image (tools/stack/).
# Release variant only (ASan frames are larger). The MCU images have their own (docs/mcu.md).
STACK_JOINT_FRAME_MAX := 512
STACK_WBC_FRAME_MAX := 6144
STACK_JOINT_PATH_MAX := 1024
STACK_WBC_PATH_MAX := 10240
ifeq ($(VARIANT),rel)
STACK_FLAGS := -fstack-usage -fcallgraph-info=su
$(OUT)/obj/firmware/joint/%.o $(OUT)/obj/firmware/can/%.o $(OUT)/obj/firmware/common/%.o \
  $(OUT)/obj/build/gen/cb_linkage_poly.o: CFLAGS += $(STACK_FLAGS) -Wstack-usage=$(STACK_JOINT_FRAME_MAX)
$(OUT)/obj/firmware/wbc/%.o $(OUT)/obj/firmware/command/%.o: \
  CFLAGS += $(STACK_FLAGS) -Wstack-usage=$(STACK_WBC_FRAME_MAX)
endif
.PHONY: stack
stack: all
	@# cb_assert_failed calls the handler the app registers (cb_assert_set_handler): the HIL
	@# apps' on_assert, outside the image's objects, charged as a library call
	@$(VENV_PY) tools/stack/worst_path.py --image "joint board" --frame-max $(STACK_JOINT_FRAME_MAX) \
	  --indirect cb_assert_failed=on_assert \
	  --path-max $(STACK_JOINT_PATH_MAX) --ci-dir $(OUT)/obj/firmware/joint --ci-dir $(OUT)/obj/firmware/can \
	  --ci-dir $(OUT)/obj/firmware/common --ci-dir $(OUT)/obj/build/gen
	@$(VENV_PY) tools/stack/worst_path.py --image WBC --frame-max $(STACK_WBC_FRAME_MAX) \
	  --indirect cb_assert_failed=on_assert \
	  --path-max $(STACK_WBC_PATH_MAX) --ci-dir $(OUT)/obj/firmware/wbc --ci-dir $(OUT)/obj/firmware/command \
	  --ci-dir $(OUT)/obj/firmware/can --ci-dir $(OUT)/obj/firmware/common

# ---- modules ---------------------------------------------------------------------------
$(eval $(call add_lib,cbmodel,build/gen/cb_model.c))
MODULE_MKS := $(sort $(wildcard firmware/*/module.mk firmware/port/*/module.mk hil/module.mk hil/*/module.mk tools/*/module.mk tests/*/module.mk))
# apps link many libraries: include them after every library is defined
include $(sort $(wildcard proto/*/module.mk)) $(filter-out %/apps/module.mk,$(MODULE_MKS)) $(filter %/apps/module.mk,$(MODULE_MKS))

# All generated headers, known once every module.mk has been read.
.PHONY: gen-headers
gen-headers: $(GENERATED_HEADERS) $(LCM_C_HDRS) $(GEN)/cb_linkage_poly.h

# ---- top-level targets -----------------------------------------------------------------
.PHONY: all setup test unit-tests run-unit-tests check-static pytest bench format lint clean hil run list sweep campaign faults view push cmd compare

all: $(STAMP_SETUP) $(ALL_BINS) $(UNIT_TESTS)

$(STAMP_SETUP): tools/setup.sh tools/requirements.txt
	bash tools/setup.sh
	@mkdir -p $(@D) && touch $@
setup: $(STAMP_SETUP)

unit-tests: $(UNIT_TESTS)
run-unit-tests: $(UNIT_TESTS) $(ALL_BINS)
	@bash tools/run_unit_tests.sh "$(VARIANT)" $(UNIT_TESTS)

# Static allocation is enforced: no firmware object may reference the heap.
check-static: $(FIRMWARE_OBJS)
	@bash tools/check_static_alloc.sh $(FIRMWARE_OBJS)

build/.setup-%-stamp: tools/setup.sh tools/requirements.txt | $(STAMP_SETUP)
	CB_SETUP_EXTRA=$* bash tools/setup.sh
	@mkdir -p $(@D) && touch $@
# the sets make test needs (VCAN=0 leaves the QEMU x86 set out); spy is only for make spy-shot
TEST_SETS := mcu viz fuzz $(if $(filter 0,$(VCAN)),,vcan)
STAMP_TEST := build/.setup-test-$(subst $(eval) ,-,$(TEST_SETS))-stamp
$(STAMP_TEST): tools/setup.sh tools/requirements.txt | $(STAMP_SETUP)
	CB_SETUP_EXTRA="$(TEST_SETS)" bash tools/setup.sh
	@mkdir -p $(@D) && touch $@ $(foreach x,$(TEST_SETS),build/.setup-$(x)-stamp)
.PHONY: setup-test
setup-test: $(STAMP_TEST)

# pytest: tests/viz opens the 3-D replay in headless chromium; tests/command builds for and
# runs on the bare-metal images (arm-none-eabi-gcc, qemu-system-arm)
PYTEST_SETS := viz mcu
# tests/hil/test_pil.py: the WBC board image in the loop (and the QEMU-board image as a silent one)
pytest: all $(foreach x,$(PYTEST_SETS),build/.setup-$(x)-stamp) build/mcu/cb_wbc_pil_m7.elf build/mcu/cb_wbc_board_m7.elf build/mcu/cb_joint_pil_m4f.elf
	@bash tools/run_pytest.sh tests
# The real-time tests alone (live push, live command, stop/heartbeat/flood): quick to rerun
# after a change to the hub, the command path or the telemetry. They are in make test too
# since the hub became cb_lcm_hub (docs/lcm.md "The hub").
PYTEST_LIVE := tests/hil/test_stop_flood_live.py tests/hil/test_live_push.py
.PHONY: test-live test-live-stop
test-live-stop: test-live
test-live: all
	@bash tools/run_pytest.sh $(PYTEST_LIVE)

test: $(STAMP_SETUP) $(STAMP_TEST)
	$(MAKE) --no-print-directory VARIANT=rel all
	$(MAKE) --no-print-directory VARIANT=rel check-static
	$(MAKE) --no-print-directory VARIANT=rel stack
	$(MAKE) --no-print-directory VARIANT=rel run-unit-tests
	$(MAKE) --no-print-directory VARIANT=rel pytest
	$(MAKE) --no-print-directory VARIANT=san run-unit-tests
	$(MAKE) --no-print-directory -j2 VARIANT=rel fuzz-smoke
	$(MAKE) --no-print-directory lint
	$(MAKE) --no-print-directory test-mcu
	$(if $(filter 0,$(VCAN)),@echo "make test: VCAN=0: skipping test-vcan (real SocketCAN in QEMU)",$(MAKE) --no-print-directory test-vcan)
	@echo "make test: all suites passed"

# `make hil run [SCENARIO=name] [REALTIME=1 [RT_CPU=n] [RT_PRIO=p]] [SIM=ode|mujoco]`, `make hil list`
# (docs/scenarios.md; SIM: the emulator's physics engine, docs/cross_sim.md; REALTIME: the WBC on
# its own 1 ms SCHED_FIFO tick, docs/performance.md "Real time")
SCENARIO ?= push_back
# PIL=m7: the WBC board image computes the WBC in QEMU; PIL=m4f BOARD=r_knee: that joint board
# is the M4F image in QEMU (docs/mcu.md "Processor in the loop").
PIL_ELF = $(if $(filter m4f,$(PIL)),build/mcu/cb_joint_pil_m4f.elf,build/mcu/cb_wbc_pil_$(PIL).elf)
hil: $(STAMP_SETUP) all $(if $(PIL),$(STAMP_MCU) $(PIL_ELF))
run: hil
	.venv/bin/python tools/hil/run.py --scenario $(SCENARIO) $(if $(PIL),--pil $(PIL)) $(if $(BOARD),--pil-board $(BOARD)) $(if $(REALTIME),--realtime) $(if $(RT_CPU),--rt-cpu $(RT_CPU)) $(if $(RT_PRIO),--rt-prio $(RT_PRIO)) $(if $(VIEW),--view) $(if $(SHORT),--short) $(if $(SIM),--sim $(SIM))
# live 3-D view / pushes / commands next to a running REALTIME run (docs/viewer.md);
# LCM_URL=... for a run on another hub (default $$LCM_DEFAULT_URL or the 7700 hub)
AT ?= chest
DIR ?= back
IMPULSE ?= 20
view: hil
	.venv/bin/python tools/hil/view.py $(if $(LCM_URL),--url $(LCM_URL))
push: $(STAMP_SETUP) gen-headers
	.venv/bin/python tools/hil/push.py --at $(AT) --dir $(DIR) --impulse $(IMPULSE) $(if $(DURATION),--duration $(DURATION)) $(if $(LCM_URL),--url $(LCM_URL))
cmd: $(STAMP_SETUP) gen-headers
	.venv/bin/python tools/hil/cmd.py $(ARGS) $(if $(LCM_URL),--url $(LCM_URL))
list: hil
	@.venv/bin/python tools/hil/run.py --list

# issue 14: compliant WBC vs the position-based baseline, all five experiments, both
# controllers, docs/comparison.md rewritten (SHORT=1: the short runs; ~9 min on 2 cores)
compare: hil
	.venv/bin/python tools/hil/compare.py --all $(if $(SHORT),--short) $(if $(WORKERS),--workers $(WORKERS))
# Campaigns of isolated HIL runs on Dask (docs/campaigns.md):
#   make campaign CAMPAIGN=hil/campaigns/gain_map.yaml [WORKERS=2] [SCHEDULER=tcp://host:8786] [CAMPAIGN_OUT=dir]
CAMPAIGN ?= hil/campaigns/fragility_quick.yaml
campaign: hil
	.venv/bin/python tools/hil/campaign.py $(CAMPAIGN) $(if $(WORKERS),--workers $(WORKERS)) \
	  $(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(if $(CAMPAIGN_OUT),--out $(CAMPAIGN_OUT))
# largest survivable chest push in 8 directions (the quick fragility campaign, ~7 min)
sweep: hil
	$(MAKE) --no-print-directory campaign CAMPAIGN=hil/campaigns/fragility_quick.yaml

# every fault kind at 2-3 severities against push_back (issue 11, docs/faults.md, ~60 runs)
# -> runs/faults-<ts>/report.md; FAULTS=file for another case list
FAULTS ?= hil/campaigns/faults.yaml
faults: hil
	$(MAKE) --no-print-directory campaign CAMPAIGN=$(FAULTS)

bench: $(STAMP_SETUP) all
	@bash tools/run_bench.sh $(OUT)
# The real-time Linux WBC (REALTIME=1): wake-up latency / compute histograms of its own 1 ms
# loop in a real-time push_back run, idle and with stress-ng on the other core (docs/performance.md
# "Real time"; ~1 min). BENCH_RT_ARGS="--short" for 6 s runs, "--rt-prio 50", "--cases load".
.PHONY: bench-rt
bench-rt: $(STAMP_SETUP) build/.setup-rt-stamp all
	$(VENV_PY) tools/hil/bench_rt.py $(BENCH_RT_ARGS)

C_SOURCES = $(shell find firmware hil tests tools -name '*.[ch]' -o -name '*.cpp' | grep -v '^build/')
format:
	clang-format -i $(C_SOURCES)
lint: $(STAMP_SETUP) $(GENERATED_HEADERS)
	clang-format --dry-run --Werror $(C_SOURCES)
	cppcheck --quiet --error-exitcode=1 --std=c11 --enable=warning,performance,portability \
	  --inline-suppr --suppress=missingIncludeSystem -I$(GEN) -Ifirmware firmware
	bash tools/mcu/check_core_headers.sh
	$(VENV_PY) tools/lint/check_layers.py
	$(VENV_PY) tools/lint/check_func_length.py --max 150 firmware hil/operator
	$(VENV_PY) -m cbtools.params --check
	$(VENV_PY) -m pyflakes tools tests
	@! grep -rn --include='*.py' -E 'sys\.path\.(insert|append)|sys\.path *\+?=' tools tests \
	  || { echo "lint: tools are imported as the cbtools package (docs/dev/tools.md), not via sys.path"; exit 1; }
	@# no build product in git (issue 16: an egg-info was tracked)
	@! git ls-files 2>/dev/null | grep -E '(^|/)(build|runs|__pycache__|\.venv|[^/]*\.egg-info)/|\.(o|a|so|pyc|elf|su|ci)$$' \
	  || { echo "lint: build products are tracked by git (above): git rm --cached them"; exit 1; }

# Behaviour unchanged bit for bit (issue 23): reruns push_back and four fault cases and compares
# truth.bin, wbc.rec, the golden vectors and faults_wbc.jsonl with a recorded baseline
# (tools/dev/check_bitwise.sh record DIR first; about 1 min; not part of make test).
.PHONY: check-bitwise
check-bitwise: $(STAMP_SETUP) all
	bash tools/dev/check_bitwise.sh check $(BITWISE_DIR)

clean:
	rm -rf build

-include $(shell find build/$(VARIANT)/obj -name '*.d' 2>/dev/null)

# The README's two commands on a fresh Debian 12 root (mmdebstrap), timed: docs/dev/fresh.md.
# Not part of make test (about 20 min idle). Run it after any change to setup or the test order.
STAMP_FRESH := build/.setup-fresh-stamp
.PHONY: test-fresh
test-fresh: $(STAMP_FRESH)
	bash tools/dev/test_fresh.sh

# `make test` ROUNDS times in a row (3) while a campaign runs beside it (docs/dev/fresh.md)
.PHONY: test-soak
test-soak:
	bash tools/dev/test_beside_campaign.sh

# `make print-VAR`: a make variable's value (tests/tools/test_setup_sets.py reads the sets)
print-%:
	@echo '$($*)'
