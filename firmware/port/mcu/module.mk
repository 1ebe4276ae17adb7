# Bare-metal Cortex-M images (docs/mcu.md), cross-built with arm-none-eabi-gcc under build/mcu.
# `make mcu` builds them (installs the toolchain: tools/setup.sh CB_SETUP_EXTRA=mcu); the
# checks and the QEMU golden-vector replays are `make test-mcu` (tests/mcu/module.mk).
MCU_OUT := build/mcu
MCU_CC := arm-none-eabi-gcc
MCU_CFLAGS := -std=c11 $(WARN) -g -O2 -MMD -MP -ffunction-sections -fdata-sections -fno-common -fno-short-enums \
  -fno-math-errno -fstack-usage -fcallgraph-info=su -I$(GEN) -Ifirmware -Ifirmware/common
M4_CPU := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
# Largest stack frame allowed per function in the joint image (the whole-path budget is
# checked by tools/mcu/check_image.py from the -fcallgraph-info graph).
M4_FRAME_MAX := 512
MCU_LDLIBS := -Wl,--no-enum-size-warning -Wl,--start-group -lc -lm -lgcc -Wl,--end-group

# Joint board image: jboard (jctl + linkage polynomials + CAN codec/validation + watchdog) on
# the replay board (QEMU mps2-an386: SysTick tick, in-memory CAN peripheral, semihosting).
JOINT_M4_SRCS := firmware/apps/joint_board_main.c firmware/joint/jboard.c firmware/joint/jctl.c \
  firmware/joint/jctl_linkage.c build/gen/cb_linkage_poly.c firmware/can/cb_can_frames.c \
  firmware/can/cb_can_rx.c firmware/common/cb_status.c build/gen/cb_model.c \
  firmware/replay/board_replay.c firmware/port/mcu/cm_can_mailbox.c firmware/port/mcu/cm_board_util.c \
  firmware/port/mcu/cm_semihost.c firmware/port/mcu/cm_startup.c firmware/port/mcu/cm_systick.c
JOINT_M4_OBJS := $(patsubst %.c,$(MCU_OUT)/m4/obj/%.o,$(JOINT_M4_SRCS))

$(MCU_OUT)/m4/obj/firmware/joint/%.o $(MCU_OUT)/m4/obj/firmware/can/%.o: MCU_EXTRA := $(JOINT_CFLAGS)
$(MCU_OUT)/m4/obj/%.o: %.c $(GENERATED_HEADERS) | $(STAMP_MCU) gen-headers
	@mkdir -p $(@D)
	$(MCU_CC) $(MCU_CFLAGS) $(M4_CPU) -Wstack-usage=$(M4_FRAME_MAX) $(MCU_EXTRA) -c $< -o $@

$(MCU_OUT)/cb_joint_m4.elf: $(JOINT_M4_OBJS) firmware/port/mcu/joint_m4.ld firmware/port/mcu/cm_sections.ld
	$(MCU_CC) $(M4_CPU) -nostdlib -nostartfiles -T firmware/port/mcu/joint_m4.ld -Lfirmware/port/mcu \
	  -Wl,--gc-sections -Wl,-Map=$(@:.elf=.map) -o $@ $(JOINT_M4_OBJS) $(MCU_LDLIBS)

.PHONY: mcu
mcu: $(MCU_OUT)/cb_joint_m4.elf

-include $(shell find $(MCU_OUT) -name '*.d' 2>/dev/null)

# WBC image: wbc_step (double) with the golden-run driver tests/mcu/wbc_replay.c, Cortex-M7
# with the double-precision FPU, QEMU mps2-an500.
M7_CPU := -mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard
M7_FRAME_MAX := 4096
# wbc_step is a sequence of static step functions, one per §II-D step, each called once: inlined
# they would share one 5.8 KB frame; kept apart, the deepest path stays within the 8 KB budget.
WBC_CORE_SRCS := firmware/wbc/wbc.c firmware/wbc/wbc_kin.c firmware/wbc/wbc_dist.c firmware/wbc/wbc_est.c firmware/wbc/wbc_imuchk.c firmware/wbc/wbc_comest.c firmware/math/cb_hull.c
WBC_M7_SRCS := tests/mcu/wbc_replay.c $(WBC_CORE_SRCS) firmware/common/cb_status.c build/gen/cb_model.c \
  firmware/port/mcu/cm_semihost.c firmware/port/mcu/cm_startup.c firmware/port/mcu/cm_systick.c
WBC_M7_OBJS := $(patsubst %.c,$(MCU_OUT)/m7/obj/%.o,$(WBC_M7_SRCS))
$(MCU_OUT)/m7/obj/%.o: %.c $(GENERATED_HEADERS) | $(STAMP_MCU) gen-headers
	@mkdir -p $(@D)
	$(MCU_CC) $(MCU_CFLAGS) $(M7_CPU) -fconserve-stack -fno-inline-functions-called-once \
	  -Wstack-usage=$(M7_FRAME_MAX) -Itests/mcu -c $< -o $@
$(MCU_OUT)/cb_wbc_m7.elf: $(WBC_M7_OBJS) firmware/port/mcu/wbc_m7.ld firmware/port/mcu/cm_sections.ld
	$(MCU_CC) $(M7_CPU) -nostdlib -nostartfiles -T firmware/port/mcu/wbc_m7.ld -Lfirmware/port/mcu \
	  -Wl,--gc-sections -Wl,-Map=$(@:.elf=.map) -o $@ $(WBC_M7_OBJS) $(MCU_LDLIBS)

# WBC for a Cortex-A central computer: AArch64 Linux, static, run with qemu-aarch64.
A64_CC := aarch64-linux-gnu-gcc
WBC_A64_SRCS := tests/mcu/wbc_replay.c $(WBC_CORE_SRCS) firmware/common/cb_status.c build/gen/cb_model.c \
  tests/mcu/cm_hostio_posix.c
$(MCU_OUT)/cb_wbc_a64: $(WBC_A64_SRCS) $(GENERATED_HEADERS) tests/mcu/wgolden.h \
  firmware/replay/cm_wbc_replay.h $(wildcard firmware/wbc/*.h) | $(STAMP_MCU) gen-headers
	@mkdir -p $(@D)
	$(A64_CC) -std=c11 $(WARN) -O2 -D_DEFAULT_SOURCE -fno-math-errno -I$(GEN) -Ifirmware -Ifirmware/common \
	  -Itests/mcu -Dmain=cb_app_main -static -o $@ $(filter %.c,$^) -lm

mcu: $(MCU_OUT)/cb_wbc_m7.elf $(MCU_OUT)/cb_wbc_a64

# WBC board image (docs/mcu.md): the portable WBC board (firmware/wbc_board: supervisor,
# health, supply, DESCENT, commands, CAN schedule) around wbc_step, on the QEMU WBC board
# (board_wbc_qemu.c: stand-in limb buses with a scripted fault sequence), Cortex-M7.
WBC_BOARD_M7_SRCS := firmware/apps/wbc_board_main.c firmware/wbc_board/wbc_board.c $(WBC_CORE_SRCS) \
  firmware/wbc/posbal.c firmware/command/cmd_sm.c firmware/command/cmd_auth.c \
  firmware/can/cb_can_frames.c firmware/can/cb_can_rx.c firmware/can/cb_can_guard.c \
  firmware/common/cb_status.c firmware/common/cb_assert.c build/gen/cb_model.c \
  firmware/port/mcu/board_wbc_qemu.c firmware/port/mcu/cm_can_mailbox.c firmware/port/mcu/cm_board_util.c \
  firmware/port/mcu/cm_semihost.c firmware/port/mcu/cm_startup.c firmware/port/mcu/cm_systick.c
WBC_BOARD_M7_OBJS := $(patsubst %.c,$(MCU_OUT)/m7b/obj/%.o,$(WBC_BOARD_M7_SRCS))
$(MCU_OUT)/m7b/obj/%.o: %.c $(GENERATED_HEADERS) | $(STAMP_MCU) gen-headers
	@mkdir -p $(@D)
	$(MCU_CC) $(MCU_CFLAGS) $(M7_CPU) -fconserve-stack -fno-inline-functions-called-once \
	  -Wstack-usage=$(M7_FRAME_MAX) -c $< -o $@
$(MCU_OUT)/cb_wbc_board_m7.elf: $(WBC_BOARD_M7_OBJS) firmware/port/mcu/wbc_m7.ld firmware/port/mcu/cm_sections.ld
	$(MCU_CC) $(M7_CPU) -nostdlib -nostartfiles -T firmware/port/mcu/wbc_m7.ld -Lfirmware/port/mcu \
	  -Wl,--gc-sections -Wl,-Map=$(@:.elf=.map) -o $@ $(WBC_BOARD_M7_OBJS) $(MCU_LDLIBS)

mcu: $(MCU_OUT)/cb_wbc_board_m7.elf

# WBC board image in the loop (docs/mcu.md "Processor in the loop"): the same board code on the
# PIL board (wbc_pil_board.c: the HIL bridge cb_wbc_fw --pil at the far end of two FIFOs).
WBC_PIL_M7_SRCS := firmware/apps/wbc_pil_main.c firmware/wbc_board/wbc_board.c $(WBC_CORE_SRCS) \
  firmware/wbc/posbal.c firmware/command/cmd_sm.c firmware/command/cmd_auth.c \
  firmware/can/cb_can_frames.c firmware/can/cb_can_rx.c firmware/can/cb_can_guard.c \
  firmware/common/cb_status.c firmware/common/cb_assert.c build/gen/cb_model.c \
  firmware/apps/wbc_pil_board.c firmware/port/mcu/cm_board_util.c \
  firmware/port/mcu/cm_semihost.c firmware/port/mcu/cm_startup.c firmware/port/mcu/cm_systick.c
WBC_PIL_M7_OBJS := $(patsubst %.c,$(MCU_OUT)/m7b/obj/%.o,$(WBC_PIL_M7_SRCS))
$(MCU_OUT)/cb_wbc_pil_m7.elf: $(WBC_PIL_M7_OBJS) firmware/port/mcu/wbc_m7.ld firmware/port/mcu/cm_sections.ld
	$(MCU_CC) $(M7_CPU) -nostdlib -nostartfiles -T firmware/port/mcu/wbc_m7.ld -Lfirmware/port/mcu \
	  -Wl,--gc-sections -Wl,-Map=$(@:.elf=.map) -o $@ $(WBC_PIL_M7_OBJS) $(MCU_LDLIBS)

mcu: $(MCU_OUT)/cb_wbc_pil_m7.elf

# Joint board image in the loop (make hil run PIL=m4f BOARD=r_knee): joint_board_main.c unchanged
# on the PIL joint board (joint_pil_board.c: the bridge cb_joint_fw --pil at the far end).
JOINT_PIL_M4_SRCS := firmware/apps/joint_board_main.c firmware/joint/jboard.c firmware/joint/jctl.c \
  firmware/joint/jctl_linkage.c build/gen/cb_linkage_poly.c firmware/can/cb_can_frames.c \
  firmware/can/cb_can_rx.c firmware/common/cb_status.c build/gen/cb_model.c \
  firmware/apps/joint_pil_board.c firmware/port/mcu/cm_board_util.c \
  firmware/port/mcu/cm_semihost.c firmware/port/mcu/cm_startup.c firmware/port/mcu/cm_systick.c
JOINT_PIL_M4_OBJS := $(patsubst %.c,$(MCU_OUT)/m4/obj/%.o,$(JOINT_PIL_M4_SRCS))
$(MCU_OUT)/cb_joint_pil_m4f.elf: $(JOINT_PIL_M4_OBJS) firmware/port/mcu/joint_m4.ld firmware/port/mcu/cm_sections.ld
	$(MCU_CC) $(M4_CPU) -nostdlib -nostartfiles -T firmware/port/mcu/joint_m4.ld -Lfirmware/port/mcu \
	  -Wl,--gc-sections -Wl,-Map=$(@:.elf=.map) -o $@ $(JOINT_PIL_M4_OBJS) $(MCU_LDLIBS)

mcu: $(MCU_OUT)/cb_joint_pil_m4f.elf
