#!/usr/bin/env bash
# make test-mcu-hil (docs/mcu.md): golden vectors from one push_back --short HIL run.
#  - Joint: cb_joint_fw records one board's inputs and outputs (--record-board, default
#    r_knee); the joint board image replays the inputs on the host and on the Cortex-M4F in
#    QEMU, and every output field of every tick must equal the HIL's bit for bit.
#  - WBC: cb_wbc_fw records every tick's wbc_step input and output (--record-golden, through
#    run.py --record-wbc); the WBC replay runs the inputs on the host (must equal the HIL bit
#    for bit: same build, same libm), on the Cortex-M7 in QEMU and on AArch64 (qemu-aarch64),
#    both within 1e-9 relative (other libms: see tests/mcu/run.sh).
#   JOINT=l_ankle_flex make test-mcu-hil     (any joint name or index)
set -euo pipefail
cd "$(dirname "$0")/../.."
JOINT=${JOINT:-r_knee}
say() { printf 'test-mcu-hil: %s\n' "$*"; }
make --no-print-directory test-mcu >/dev/null # toolchain, images, and the synthetic vectors pass
log=build/mcu/hil_run.log
.venv/bin/python tools/hil/run.py --scenario push_back --short --no-plots --record-board "$JOINT" \
  --record-wbc | tee $log
dir=$(sed -n 's/.*output \([^ ]*\)$/\1/p' $log | head -1)
name=$(ls "$dir" | sed -n 's/^joint_\(.*\)_in\.bin$/\1/p' | head -1)
[[ -n $name ]] || { say "FAIL: no recorded board in $dir"; exit 1; }
in=$dir/joint_${name}_in.bin
hil=$dir/joint_${name}_hil.bin
build/rel/bin/cb_joint_replay_host "$in" build/mcu/golden/hil_host.bin >/dev/null
build/rel/bin/jgolden_cmp "$hil" build/mcu/golden/hil_host.bin --label "hil-$name-host" | tail -1
timeout 300 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
  -icount shift=0,sleep=off \
  -semihosting-config enable=on,target=native,arg=cb_joint_m4,arg="$in",arg=build/mcu/golden/hil_m4.bin \
  -kernel build/mcu/cb_joint_m4.elf 2>&1 | grep -E "^(cost|replay):"
build/rel/bin/jgolden_cmp "$hil" build/mcu/golden/hil_m4.bin --label "hil-$name-m4"
say "board $name of the push_back HIL run reproduced bit for bit on the host and the M4F"

# ---- WBC ---------------------------------------------------------------------------------------
G=build/mcu/golden
wcmp() { # LABEL FULL(0/1) EXPECT ACTUAL [--rel R]: the whole report on failure or if FULL
  local label=$1 full=$2 rc=0
  shift 2
  build/rel/bin/wgolden_cmp "$@" --label "$label" >$G/$label.log || rc=$?
  if ((rc != 0 || full)); then cat $G/$label.log; else sed -n '1p;$p' $G/$label.log; fi
  ((rc == 0)) || { say "FAIL: $label"; exit 1; }
}
grep -h -- '--record-golden' "$dir/cb_wbc_fw.log" || true
[[ -s $dir/wbc_in.bin && -s $dir/wbc_hil.bin ]] || { say "FAIL: no WBC recording in $dir"; exit 1; }
build/rel/bin/cb_wbc_replay_host "$dir/wbc_in.bin" $G/whil_host.bin >$G/whil_host.log ||
  { cat $G/whil_host.log; exit 1; }
grep '^replay: ticks' $G/whil_host.log
wcmp hil-wbc-host 0 "$dir/wbc_hil.bin" $G/whil_host.bin
timeout 600 qemu-system-arm -M mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial none \
  -icount shift=0,sleep=off \
  -semihosting-config enable=on,target=native,arg=cb_wbc_m7,arg="$dir/wbc_in.bin",arg=$G/whil_m7.bin \
  -kernel build/mcu/cb_wbc_m7.elf >$G/whil_m7.log 2>&1 || { cat $G/whil_m7.log; exit 1; }
grep -E "^cost: wbc_step (max|mean)" $G/whil_m7.log
wcmp hil-wbc-m7 1 "$dir/wbc_hil.bin" $G/whil_m7.bin --rel 1e-9
qemu-aarch64 build/mcu/cb_wbc_a64 "$dir/wbc_in.bin" $G/whil_a64.bin >$G/whil_a64.log 2>&1 ||
  { cat $G/whil_a64.log; exit 1; }
wcmp hil-wbc-a64 0 "$dir/wbc_hil.bin" $G/whil_a64.bin --rel 1e-9
# informational: is the committed input file (make test-mcu) still this controller's run?
python3 tests/mcu/wbc_hil_pack.py unpack tests/mcu/wbc_hil_in.xz $G/wbc_hil_in.bin >/dev/null
n=$(stat -c %s $G/wbc_hil_in.bin)
if cmp -s -n "$n" $G/wbc_hil_in.bin "$dir/wbc_in.bin"; then
  say "tests/mcu/wbc_hil_in.xz: identical with the first ticks of this run"
else
  say "note: tests/mcu/wbc_hil_in.xz differs from this run's inputs (the controller changed since"
  say "      it was recorded; still a valid test vector; refresh: bash tests/mcu/wbc_hil_record.sh)"
fi
say "WBC of the push_back HIL run: bit for bit on the host, within 1e-9 relative on M7 and AArch64"
