#!/usr/bin/env bash
# Regenerates tests/mcu/wbc_hil_in.xz (docs/mcu.md): the WBC inputs of the first 3000 ticks
# (3 s: GCOMP, BALANCE from 0.5 s, the 120 N push at 2.0-2.3 s and its recovery) of a
# push_back --short HIL run, recorded by cb_wbc_fw --record-golden. Only the inputs are
# committed: make test-mcu recomputes the expected outputs with the host build at test time,
# so a change of the WBC's numerics does not make the file stale as a test (a fresh recording
# of the current controller is what make test-mcu-hil replays).
#   TICKS=3000 bash tests/mcu/wbc_hil_record.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
TICKS=${TICKS:-3000}
make --no-print-directory -j2 hil >/dev/null
dir=build/mcu/wbc_hil_record
rm -rf "$dir"
mkdir -p "$(dirname "$dir")"
.venv/bin/python tools/hil/run.py --scenario push_back --short --no-plots --quiet --record-wbc \
  --run-dir "$dir" >"$dir.log" 2>&1 || { tail -20 "$dir.log"; exit 1; }
python3 tests/mcu/wbc_hil_pack.py pack "$dir/wbc_in.bin" tests/mcu/wbc_hil_in.xz --ticks "$TICKS"
