# Bare-metal Cortex-M images (docs/mcu.md), cross-built with arm-none-eabi-gcc under build/mcu.
# `make mcu` builds them (installs the toolchain: tools/setup.sh CB_SETUP_EXTRA=mcu); the
# checks and the QEMU golden-vector replays are `make test-mcu` (tests/mcu/module.mk).
MCU_OUT := build/mcu
MCU_CC := arm-none-eabi-gcc
STAMP_MCU := build/.setup-mcu-stamp
MCU_CFLAGS := -std=c11 $(WARN) -g -O2 -MMD -MP -ffunction-sections -fdata-sections -fno-common \
  -fno-math-errno -fstack-usage -fcallgraph-info=su -I$(GEN) -Ifirmware -Ifirmware/common
M4_CPU := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
# Largest stack frame allowed per function in the joint image (the whole-path budget is
# checked by tools/mcu/check_image.py from the -fcallgraph-info graph).
M4_FRAME_MAX := 512
MCU_LDLIBS := -Wl,--start-group -lc -lm -lgcc -Wl,--end-group

# Joint board image: jboard (jctl + linkage polynomials + CAN codec/validation + watchdog) on
# the replay board (QEMU mps2-an386: SysTick tick, in-memory CAN peripheral, semihosting).
JOINT_M4_SRCS := firmware/apps/joint_board_main.c firmware/joint/jboard.c firmware/joint/jctl.c \
  firmware/joint/jctl_linkage.c build/gen/cb_linkage_poly.c firmware/can/cb_can_frames.c \
  firmware/can/cb_can_rx.c firmware/common/cb_status.c build/gen/cb_model.c \
  firmware/port/mcu/board_replay.c firmware/port/mcu/cm_can_mailbox.c \
  firmware/port/mcu/cm_semihost.c firmware/port/mcu/cm_startup.c firmware/port/mcu/cm_systick.c
JOINT_M4_OBJS := $(patsubst %.c,$(MCU_OUT)/m4/obj/%.o,$(JOINT_M4_SRCS))

$(STAMP_MCU): tools/setup.sh
	CB_SETUP_EXTRA=mcu bash tools/setup.sh
	@mkdir -p $(@D) && touch $@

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
