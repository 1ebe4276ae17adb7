#!/usr/bin/env bash
# make test-mcu-hil (docs/mcu.md): golden vectors from a push_back HIL run. cb_joint_fw records
# one board's inputs and outputs (--record-board, default r_knee) during the run; the same
# inputs are replayed by the joint board image on the host and on the Cortex-M4F in QEMU, and
# every output field of every tick must equal the HIL's bit for bit.
#   JOINT=l_ankle_flex make test-mcu-hil     (any joint name or index)
set -euo pipefail
cd "$(dirname "$0")/../.."
JOINT=${JOINT:-r_knee}
say() { printf 'test-mcu-hil: %s\n' "$*"; }
make --no-print-directory test-mcu >/dev/null # toolchain, images, and the synthetic vectors pass
log=build/mcu/hil_run.log
.venv/bin/python tools/hil/run.py --scenario push_back --short --no-plots --record-board "$JOINT" | tee $log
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
