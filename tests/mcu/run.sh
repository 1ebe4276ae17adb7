#!/usr/bin/env bash
# make test-mcu (docs/mcu.md): the firmware on its processor classes.
#
#  1. Toolchain: tools/setup.sh with CB_SETUP_EXTRA=mcu (gcc-arm-none-eabi, newlib,
#     qemu-system-arm, gcc-aarch64-linux-gnu, qemu-user; Debian packages only).
#  2. Builds the host tools (golden recorder, comparator, host replay) and the bare-metal images.
#  3. Joint board (Cortex-M4F, QEMU mps2-an386): golden vectors recorded on the host
#     (tests/mcu/jgolden_gen.c: 16000 ticks, every mode and fault path), replayed by the same
#     app on the host and in QEMU (SysTick 5 kHz, in-memory CAN peripheral, semihosting),
#     outputs compared bitwise field by field (tests/mcu/jgolden_cmp.c); the comparator is
#     checked to catch a one-bit change.
#  4. Instruction counts per tick (QEMU -icount shift=0 + SysTick, calibrated) against the
#     targets; size, RAM, libraries and worst-case stack against the budgets
#     (tools/mcu/check_image.py).
# Any failed step fails the target. Summary in build/mcu/report.txt.
set -euo pipefail
cd "$(dirname "$0")/../.."
say() { printf 'test-mcu: %s\n' "$*"; }
t0=$(date +%s)
CB_SETUP_EXTRA=mcu bash tools/setup.sh | sed 's/^/test-mcu: /'
mkdir -p build && touch build/.setup-mcu-stamp
BIN=build/rel/bin
make --no-print-directory -j2 VARIANT=rel $BIN/jgolden_gen $BIN/jgolden_cmp $BIN/cb_joint_replay_host mcu \
  | grep -v '^\(gcc\|arm-none-eabi-gcc\|ar\) ' || true
test -x $BIN/jgolden_gen && test -f build/mcu/cb_joint_m4.elf
G=build/mcu/golden
REPORT=build/mcu/report.txt
mkdir -p $G
: >$REPORT
log() { printf '%s\n' "$*" | tee -a $REPORT; }

# ---- joint board: golden vectors ------------------------------------------------------------
log "$($BIN/jgolden_gen $G/joint_in.bin $G/joint_expect.bin)"
$BIN/cb_joint_replay_host $G/joint_in.bin $G/joint_host.bin >$G/joint_host.log
$BIN/jgolden_cmp $G/joint_expect.bin $G/joint_host.bin --label joint-host | tee -a $REPORT | tail -1
say "QEMU mps2-an386 (Cortex-M4F): replaying $(stat -c %s $G/joint_in.bin) bytes of input"
set +e
timeout 300 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
  -icount shift=0,sleep=off \
  -semihosting-config enable=on,target=native,arg=cb_joint_m4,arg=$G/joint_in.bin,arg=$G/joint_m4.bin \
  -kernel build/mcu/cb_joint_m4.elf >$G/joint_m4.log 2>&1
rc=$?
set -e
if ((rc != 0)); then
  cat $G/joint_m4.log
  say "FAIL: the M4F image exited with $rc"
  exit 1
fi
$BIN/jgolden_cmp $G/joint_expect.bin $G/joint_m4.bin --label joint-m4 | tee -a $REPORT
# the comparator must see a one-bit change in one float of one tick
python3 - "$G/joint_m4.bin" "$G/joint_flip.bin" <<'PY'
import sys
d = bytearray(open(sys.argv[1], 'rb').read())
d[16 + 64 * 7000 + 4] ^= 1  # tick 7000, q_rad, lowest mantissa bit
open(sys.argv[2], 'wb').write(d)
PY
if $BIN/jgolden_cmp $G/joint_expect.bin $G/joint_flip.bin --label flip >$G/joint_flip.log; then
  say "FAIL: the comparator accepted a trace with one flipped bit"
  exit 1
fi
grep -q 'q_rad .* 1 ticks differ, max 1 ulp' $G/joint_flip.log || { cat $G/joint_flip.log; exit 1; }
say "comparator self-check: a 1-ulp change in one tick is reported and fails"

# ---- cost per tick (instructions) -------------------------------------------------------------
val() { awk -v k="$1" '$0 ~ "^"k" " {print $NF}' $G/joint_m4.log | tail -1; }
calib=$(val "calib: insn_loop_200000")
jmax=$(val "cost: jctl_step max"); jmean=$(val "cost: jctl_step mean")
tmax=$(val "cost: tick max"); tmean=$(val "cost: tick mean")
rxmax=$(val "cost: can_rx max"); overruns=$(val "replay: overruns")
log "joint-m4 cost (instructions, QEMU -icount shift=0, SysTick resolution 40): jctl_step max $jmax mean $jmean (target <= 3000); whole tick max $tmax mean $tmean (CAN receive max $rxmax); calibration loop 200000 -> $calib; SysTick overruns $overruns"
if ((calib < 198000 || calib > 202000)); then say "FAIL: cost counter calibration off ($calib)"; exit 1; fi
if ((jmax > 3000)); then say "FAIL: jctl_step max $jmax instructions > 3000"; exit 1; fi
if ((overruns != 0)); then say "FAIL: the 5 kHz loop overran $overruns times"; exit 1; fi

# ---- size, RAM, libraries, stack -------------------------------------------------------------
check() { # ELF OBJDIR FLASH_MAX RAM_MAX [extra args]
  local rc=0
  python3 tools/mcu/check_image.py "$@" >build/mcu/check.log || rc=$?
  tee -a $REPORT <build/mcu/check.log
  ((rc == 0)) || { say "FAIL: image budget ($1)"; exit 1; }
}
check build/mcu/cb_joint_m4.elf --objdir build/mcu/m4/obj --flash-max 65536 --ram-max 16384 \
  --isr cm_systick_isr
say "all checks passed in $(($(date +%s) - t0)) s (summary: $REPORT)"
