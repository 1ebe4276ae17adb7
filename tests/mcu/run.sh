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
#  4. WBC (Cortex-M7 with double FPU on QEMU mps2-an500; AArch64 Linux on qemu-aarch64): the
#     same wbc_step golden run as on the host, compared field by field within a stated bound:
#     the synthetic run (tests/mcu/wbc_replay.c, every mode and failure path) and the inputs
#     of 3000 ticks of a push_back HIL run (tests/mcu/wbc_hil_in.xz, recorded by cb_wbc_fw
#     --record-golden; the expected outputs are the host build's at test time). The comparator
#     is checked to catch a one-ulp change (bitwise) and a change just over the bound.
#  5. Instruction counts per tick (QEMU -icount shift=0 + SysTick, calibrated) against the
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
make --no-print-directory -j2 VARIANT=rel $BIN/jgolden_gen $BIN/jgolden_cmp $BIN/cb_joint_replay_host \
  $BIN/cb_wbc_replay_host $BIN/wgolden_cmp $BIN/cb_wbc_board_host mcu \
  | grep -v '^\(gcc\|arm-none-eabi-gcc\|ar\) ' || true
test -x $BIN/jgolden_gen && test -f build/mcu/cb_joint_m4.elf && test -f build/mcu/cb_wbc_m7.elf &&
  test -f build/mcu/cb_wbc_board_m7.elf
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
d[16 + 68 * 7000 + 4] ^= 1  # tick 7000 (68-byte records), q_rad, lowest mantissa bit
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
calib=$(val "calib: insn_loop_100000")
jmax=$(val "cost: jctl_step max"); jmean=$(val "cost: jctl_step mean")
tmax=$(val "cost: tick max"); tmean=$(val "cost: tick mean")
rxmax=$(val "cost: can_rx max"); overruns=$(val "replay: overruns")
log "joint-m4 cost (instructions, QEMU -icount shift=0, SysTick resolution 40): jctl_step max $jmax mean $jmean (target <= 3000); whole tick max $tmax mean $tmean (CAN receive max $rxmax); calibration loop 100000 -> $calib; SysTick overruns $overruns"
if ((calib < 99000 || calib > 101000)); then say "FAIL: cost counter calibration off ($calib)"; exit 1; fi
if ((jmax > 3000)); then say "FAIL: jctl_step max $jmax instructions > 3000"; exit 1; fi
if ((overruns != 0)); then say "FAIL: the 5 kHz loop overran $overruns times"; exit 1; fi

# ---- WBC: wbc_step golden run on M7 and AArch64 against the host ------------------------------
# Bound: relative 1e-9 of each field's scale. The arithmetic is IEEE binary64 everywhere
# without fused multiply-add (-std=c11: -ffp-contract=off), but the transcendental functions
# (sin, cos, atan2, asin, hypot of the estimator and kinematics) come from different libms
# (newlib's fdlibm on the M7, glibc on x86-64 and AArch64) and may differ by an ulp; the
# estimator and filters carry such differences forward (measured: <= 1.2e-12 relative).
build/rel/bin/cb_wbc_replay_host $G/wbc_host.bin >/dev/null
say "QEMU mps2-an500 (Cortex-M7, double FPU): wbc_step golden run"
set +e
timeout 300 qemu-system-arm -M mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial none \
  -icount shift=0,sleep=off -semihosting-config enable=on,target=native,arg=cb_wbc_m7,arg=$G/wbc_m7.bin \
  -kernel build/mcu/cb_wbc_m7.elf >$G/wbc_m7.log 2>&1
rc=$?
set -e
((rc == 0)) || { cat $G/wbc_m7.log; say "FAIL: the M7 image exited with $rc"; exit 1; }
build/rel/bin/wgolden_cmp $G/wbc_host.bin $G/wbc_m7.bin --rel 1e-9 --label wbc-m7 | tee -a $REPORT
say "qemu-aarch64: wbc_step golden run (static AArch64 Linux build)"
qemu-aarch64 build/mcu/cb_wbc_a64 $G/wbc_a64.bin >$G/wbc_a64.log 2>&1 || { cat $G/wbc_a64.log; exit 1; }
build/rel/bin/wgolden_cmp $G/wbc_host.bin $G/wbc_a64.bin --rel 1e-9 --label wbc-a64 | tee -a $REPORT
wval() { awk -v k="$1" '$0 ~ "^"k" " {print $NF}' $G/wbc_m7.log | tail -1; }
wcal=$(wval "calib: insn_loop_100000")
wmax=$(wval "cost: wbc_step max"); wmean=$(wval "cost: wbc_step mean")
wic=$(wval "cost: wbc_step inertia-corrected max"); wicm=$(wval "cost: wbc_step inertia-corrected mean")
log "wbc-m7 cost (instructions): wbc_step max $wmax mean $wmean (target <= 200000); inertia-corrected (8)-(9) max $wic mean $wicm (target <= 200000); calibration loop 100000 -> $wcal"
if ((wcal < 99000 || wcal > 101000)); then say "FAIL: M7 cost counter calibration off ($wcal)"; exit 1; fi
if ((wmax > 200000)); then say "FAIL: wbc_step max $wmax instructions > 200000"; exit 1; fi
# the golden run has 300 inertia-corrected ticks (wbc_replay.c): a count of 0 would mean none ran
if [[ -z $wic ]] || ((wic <= 0 || wic > 200000)); then say "FAIL: inertia-corrected wbc_step max '$wic' instructions (target <= 200000)"; exit 1; fi

# ---- WBC: the inputs of a push_back HIL run (committed), replayed on host, M7 and AArch64 -----
# Only the inputs are committed (tests/mcu/wbc_hil_record.sh regenerates them); the expected
# outputs are the host build's, now. Same bound and reason as the synthetic run.
python3 tests/mcu/wbc_hil_pack.py unpack tests/mcu/wbc_hil_in.xz $G/wbc_hil_in.bin >/dev/null
$BIN/cb_wbc_replay_host $G/wbc_hil_in.bin $G/wbch_host.bin >$G/wbch_host.log
say "QEMU mps2-an500 (Cortex-M7): wbc_step on $(awk '/^replay: ticks [0-9]+$/{print $NF}' $G/wbch_host.log) ticks of push_back HIL inputs"
set +e
timeout 300 qemu-system-arm -M mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial none \
  -icount shift=0,sleep=off \
  -semihosting-config enable=on,target=native,arg=cb_wbc_m7,arg=$G/wbc_hil_in.bin,arg=$G/wbch_m7.bin \
  -kernel build/mcu/cb_wbc_m7.elf >$G/wbch_m7.log 2>&1
rc=$?
set -e
((rc == 0)) || { cat $G/wbch_m7.log; say "FAIL: the M7 image exited with $rc (HIL inputs)"; exit 1; }
cmp -s <(grep '^replay:' $G/wbch_host.log) <(grep '^replay:' $G/wbch_m7.log) ||
  { say "FAIL: the M7 replay read other ticks than the host's"; exit 1; }
log "wbc-hil inputs: $(grep '^replay: ticks' $G/wbch_host.log | sed 's/^replay: ticks //' | paste -sd, - | sed 's/,/, /g')"
build/rel/bin/wgolden_cmp $G/wbch_host.bin $G/wbch_m7.bin --rel 1e-9 --label wbc-hil-m7 | tee -a $REPORT
qemu-aarch64 build/mcu/cb_wbc_a64 $G/wbc_hil_in.bin $G/wbch_a64.bin >$G/wbch_a64.log 2>&1 ||
  { cat $G/wbch_a64.log; exit 1; }
build/rel/bin/wgolden_cmp $G/wbch_host.bin $G/wbch_a64.bin --rel 1e-9 --label wbc-hil-a64 | tee -a $REPORT
hmax=$(awk '/^cost: wbc_step max /{print $NF}' $G/wbch_m7.log)
hmean=$(awk '/^cost: wbc_step mean /{print $NF}' $G/wbch_m7.log)
log "wbc-m7 cost on the push_back HIL inputs (instructions): wbc_step max $hmax mean $hmean (target <= 200000)"
if ((hmax > 200000)); then say "FAIL: wbc_step max $hmax instructions > 200000 (HIL inputs)"; exit 1; fi
# the comparator must see a 1-ulp change bitwise, and a change just over the bound with --rel
build/rel/bin/wgolden_cmp --layout >$G/wgolden_layout.txt
python3 - "$G/wbch_host.bin" "$G/wbch_flip.bin" "$G/wbch_m7.bin" "$G/wbch_m7_bent.bin" \
  $G/wgolden_layout.txt <<'PY'
import struct, sys
lay = {}
for w in (ln.split() for ln in open(sys.argv[5])):
    lay[w[1] if w[0] == 'group' else w[0]] = int(w[2] if w[0] == 'group' else w[1])
hdr, rec, com = lay['header'], lay['record'], lay['com_w_m']
at = hdr + rec * 1500 + 8 * (com + 2)  # tick 1500, com_w_m[2] (about 0.8 m)
d = bytearray(open(sys.argv[1], 'rb').read())
d[at] ^= 1  # lowest mantissa bit
open(sys.argv[2], 'wb').write(d)
m = bytearray(open(sys.argv[3], 'rb').read())
(x,) = struct.unpack_from('<d', m, at)
struct.pack_into('<d', m, at, x * (1 + 1e-8))  # 10 x the bound
open(sys.argv[4], 'wb').write(m)
PY
if build/rel/bin/wgolden_cmp $G/wbch_host.bin $G/wbch_flip.bin --label flip >$G/wbch_flip.log; then
  say "FAIL: the WBC comparator accepted a trace with one flipped bit"; exit 1
fi
grep -q 'com_w_m .* 1 ticks differ, max 1 ulp' $G/wbch_flip.log || { cat $G/wbch_flip.log; exit 1; }
if build/rel/bin/wgolden_cmp $G/wbch_host.bin $G/wbch_m7_bent.bin --rel 1e-9 --label bent >$G/wbch_bent.log; then
  say "FAIL: the WBC comparator accepted a 1e-8 relative change with --rel 1e-9"; exit 1
fi
grep -q 'tick 1500 com_w_m\[2\]' $G/wbch_bent.log || { cat $G/wbch_bent.log; exit 1; }
say "WBC comparator self-check: a 1-ulp change fails bitwise, a 1e-8 change fails --rel 1e-9"

# ---- WBC board image: the supervisor (firmware/wbc_board) on the M7 against the host ---------
# The same app and QEMU board (board_wbc_qemu.c: stand-in limb buses, scripted faults) on the
# host and on the M7; every fault report (integers) must be the same, and the expected ones
# must be there: r_elbow silent at 1.002 s (2 ms after its first missing frame) and back at
# 1.5 s, l_knee latched (ENCODER|LATCHED = 2049) at 2.0 s, supply low a few ms after 2.5 s.
$BIN/cb_wbc_board_host cb_wbc_board 3000 >$G/wbcb_host.log
say "QEMU mps2-an500 (Cortex-M7): WBC board image, 3000 ticks"
set +e
timeout 300 qemu-system-arm -M mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial none \
  -icount shift=0,sleep=off -semihosting-config enable=on,target=native,arg=cb_wbc_board_m7,arg=3000 \
  -kernel build/mcu/cb_wbc_board_m7.elf >$G/wbcb_m7.log 2>&1
rc=$?
set -e
((rc == 0)) || { cat $G/wbcb_m7.log; say "FAIL: the M7 WBC board image exited with $rc"; exit 1; }
cmp -s <(grep -E '^(fault|board):' $G/wbcb_host.log) <(grep -E '^(fault|board):' $G/wbcb_m7.log) ||
  { diff <(grep -E '^(fault|board):' $G/wbcb_host.log) <(grep -E '^(fault|board):' $G/wbcb_m7.log);
    say "FAIL: the M7 WBC board reported other faults than the host build"; exit 1; }
python3 - $G/wbcb_m7.log <<'PY'
import sys
rows = [list(map(int, l.split()[1:])) for l in open(sys.argv[1]) if l.startswith("fault:")]
# t_us seq kind target reaction mode latency detail msg
want = [(1002000, 1, 20, 2000), (1500000, 3, 20, -1), (2000000, 2, 10, -1)]
got = [(r[0], r[2], r[3], r[6]) for r in rows[:3]]
assert got == want, f"wbc board faults {got}, expected {want}"
assert rows[2][7] == 2049, rows[2]
assert len(rows) == 4 and rows[3][2] == 6 and 2500000 < rows[3][0] <= 2520000, rows
PY
bmax=$(awk '/^cost: tick max /{print $NF}' $G/wbcb_m7.log)
bmean=$(awk '/^cost: tick mean /{print $NF}' $G/wbcb_m7.log)
smax=$(awk '/^cost: wbc_step max /{print $NF}' $G/wbcb_m7.log)
log "wbc-board-m7: 4 fault reports identical to the host build; whole tick (CAN drain + health + wbc_step + 5 command frames, IDLE) max $bmax mean $bmean instructions (wbc_step max $smax; target <= 400000)"
if ((bmax > 400000)); then say "FAIL: WBC board tick max $bmax instructions > 400000"; exit 1; fi

# ---- size, RAM, libraries, stack -------------------------------------------------------------
check() { # ELF OBJDIR FLASH_MAX RAM_MAX [extra args]
  local rc=0
  python3 tools/mcu/check_image.py "$@" >build/mcu/check.log || rc=$?
  tee -a $REPORT <build/mcu/check.log
  ((rc == 0)) || { say "FAIL: image budget ($1)"; exit 1; }
}
check build/mcu/cb_joint_m4.elf --objdir build/mcu/m4/obj --flash-max 65536 --ram-max 16384 \
  --isr cm_systick_isr
check build/mcu/cb_wbc_m7.elf --objdir build/mcu/m7/obj --flash-max 524288 --ram-max 262144 \
  --stack-max 8192 --isr cm_systick_isr
check build/mcu/cb_wbc_board_m7.elf --objdir build/mcu/m7b/obj --flash-max 524288 --ram-max 262144 \
  --stack-max 8192 --isr cm_systick_isr
check build/mcu/cb_wbc_pil_m7.elf --objdir build/mcu/m7b/obj --flash-max 524288 --ram-max 262144 \
  --stack-max 8192 --isr cm_systick_isr
check build/mcu/cb_joint_pil_m4f.elf --objdir build/mcu/m4/obj --flash-max 65536 --ram-max 16384 \
  --isr cm_systick_isr
say "all checks passed in $(($(date +%s) - t0)) s (summary: $REPORT)"
