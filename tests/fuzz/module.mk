# libFuzzer harnesses over every decoder of an input that crosses a boundary (issue 11,
# docs/faults.md "Fuzzing"). Debian's clang, -fsanitize=fuzzer,address,undefined; outputs
# under build/fuzz/ (independent of VARIANT: the release libraries of the code the decoders
# call are linked uninstrumented, the decoders themselves are compiled by clang).
#
#   make fuzz [FUZZ_TIME=s] [FUZZ_TARGETS="can_vbus lcm_cmd"]   each target FUZZ_TIME s, in turn
#   make fuzz-smoke                     FUZZ_SMOKE_TIME (30 s) per target, two at a time (-j2):
#                                       part of `make test`; a crash fails it
# Corpora: tests/fuzz/corpus/<target>/ (seeds from a HIL run: tools/fuzz/seed_corpus.py, and
# every crash found, kept as a regression input replayed first by every run).

# The decoder bugs the fuzzers found, as cmocka tests (release and ASan/UBSan builds).
$(OUT)/obj/tests/fuzz/test_fuzz_regress.o: CFLAGS += -Itools/wbc_probe
$(OUT)/obj/tests/fuzz/test_fuzz_regress.o: $(LCM_C_HDRS)
$(eval $(call add_test,test_fuzz_regress,tests/fuzz/test_fuzz_regress.c tools/wbc_probe/jsonl.c \
  hil/operator/operator_script.c,cbfaultplan cbcommand cbwbc cbmath cbcan cbmodel cbcommon,-lcjson))

ifeq ($(VARIANT),rel)
FUZZ_TARGETS_ALL := can_vbus can_socketcan lcm_cmd scenario_cfg operator_script fault_plan \
  wbc_probe_json lockstep_hdr
FUZZ_TARGETS ?= $(FUZZ_TARGETS_ALL)
FUZZ_TIME ?= 60
FUZZ_SMOKE_TIME ?= 30
FUZZ_OUT := build/fuzz
FUZZ_CC := clang
FUZZ_SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_CFLAGS := -std=c11 -g -O1 -Wall -Wextra -D_DEFAULT_SOURCE -I$(GEN) -Ifirmware -Ifirmware/common \
  -Itests -Ihil -Ihil/sim -Ihil/apps -Itools/wbc_probe -Itests/fuzz $(FUZZ_SAN)

# Code under test: coverage-instrumented (fuzzer-no-link). Harnesses: -Werror on top.
$(FUZZ_OUT)/obj/%.o: %.c $(GENERATED_HEADERS) | $(STAMP_SETUP) $(STAMP_FUZZ) gen-headers
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link -MMD -MP -c $< -o $@
$(FUZZ_OUT)/obj/tests/fuzz/%.o: tests/fuzz/%.c $(GENERATED_HEADERS) | $(STAMP_SETUP) $(STAMP_FUZZ) gen-headers
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -Werror -fsanitize=fuzzer-no-link -MMD -MP -c $< -o $@
# lcm-gen's C: as in proto/lcm/module.mk
$(FUZZ_OUT)/obj/$(LCM_GEN)/c/%.o: FUZZ_CFLAGS += -Wno-unused-parameter

FUZZ_CAN_SRCS := firmware/can/cb_can_frames.c firmware/can/cb_can_rx.c build/gen/cb_model.c \
  firmware/common/cb_status.c
# $(call fuzz_target,NAME,SRCS,RELEASE_LIBS,LDLIBS)
define fuzz_target
$(FUZZ_OUT)/bin/fuzz_$(1): $(patsubst %.c,$(FUZZ_OUT)/obj/%.o,tests/fuzz/fuzz_$(1).c $(2)) $(foreach l,$(3),$$(LIB_$(l)))
	@mkdir -p $$(@D)
	$(FUZZ_CC) -fsanitize=fuzzer $(FUZZ_SAN) -o $$@ $$^ $(4) -lm
FUZZ_BINS += $(FUZZ_OUT)/bin/fuzz_$(1)
endef
FUZZ_BINS :=
$(eval $(call fuzz_target,can_vbus,$(FUZZ_CAN_SRCS) firmware/port/can/cb_can_port.c \
  firmware/port/socketcan/cb_can_socketcan.c,,-lrt))
$(eval $(call fuzz_target,can_socketcan,$(FUZZ_CAN_SRCS) firmware/port/socketcan/cb_can_socketcan.c,,))
$(eval $(call fuzz_target,lcm_cmd,$(LCM_C_SRCS) firmware/telemetry/tlm.c firmware/telemetry/tlm_queue.c \
  firmware/command/cmd_sm.c firmware/math/cb_hull.c firmware/common/cb_status.c,cbmodel,$(LCM_LDLIBS)))
$(eval $(call fuzz_target,scenario_cfg,hil/apps/scenario_cfg.c firmware/port/hil/cb_scenario.c tests/fuzz/fuzz_file.c,$(CBSIM_LIBS),$(CBSIM_LDLIBS) -lcjson))
$(eval $(call fuzz_target,operator_script,hil/operator/operator_script.c firmware/port/hil/cb_scenario.c firmware/command/cmd_sm.c firmware/math/cb_hull.c \
  tests/fuzz/fuzz_file.c,cbwbc cbmath cbmodel cbcommon,-lcjson))
$(eval $(call fuzz_target,fault_plan,firmware/port/hil/cb_fault_plan.c firmware/port/hil/cb_scenario.c $(FUZZ_CAN_SRCS),,-lcjson))
$(eval $(call fuzz_target,wbc_probe_json,tools/wbc_probe/jsonl.c,,))
$(eval $(call fuzz_target,lockstep_hdr,firmware/port/hil/cb_lockstep.c firmware/common/cb_status.c,,-pthread -lrt))

# The lockstep seed is the creator's own segment (cb_ls_create), written by this helper.
$(FUZZ_OUT)/bin/ls_header_seed: tools/fuzz/ls_header_seed.c firmware/port/hil/cb_lockstep.c firmware/port/hil/cb_lockstep.h firmware/common/cb_status.c $(GENERATED_HEADERS) | $(STAMP_SETUP) gen-headers
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -o $@ $(filter %.c,$^) -pthread -lrt

.PHONY: fuzz fuzz-build fuzz-smoke fuzz-seed $(addprefix fuzz-smoke-,$(FUZZ_TARGETS_ALL))
fuzz-build: $(FUZZ_BINS)
# Long runs, one target after the other (the machine is shared: nice), report in build/fuzz/
fuzz: $(STAMP_SETUP) $(STAMP_FUZZ) $(foreach t,$(FUZZ_TARGETS),$(FUZZ_OUT)/bin/fuzz_$(t))
	bash tools/fuzz/run.sh $(FUZZ_TIME) $(FUZZ_TARGETS)
fuzz-smoke: $(addprefix fuzz-smoke-,$(FUZZ_TARGETS_ALL))
	@echo "fuzz-smoke: $(words $(FUZZ_TARGETS_ALL)) targets, $(FUZZ_SMOKE_TIME) s each, no crash"
$(addprefix fuzz-smoke-,$(FUZZ_TARGETS_ALL)): fuzz-smoke-%: $(FUZZ_OUT)/bin/fuzz_%
	@FUZZ_QUIET=1 bash tools/fuzz/run.sh $(FUZZ_SMOKE_TIME) $*
# Re-extract the seeds from a HIL run (RUN=runs/<dir>; default: a fresh short push_back run)
fuzz-seed: $(FUZZ_OUT)/bin/ls_header_seed
	$(VENV_PY) tools/fuzz/seed_corpus.py $(if $(RUN),--run $(RUN))

-include $(shell find $(FUZZ_OUT)/obj -name '*.d' 2>/dev/null)
endif
