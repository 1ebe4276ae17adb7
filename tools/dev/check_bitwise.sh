#!/usr/bin/env bash
# Behaviour unchanged, bit for bit (issue 23): reruns push_back (full) and three fault cases of
# hil/campaigns/faults.yaml as isolated lean HIL runs and compares truth.bin, wbc.rec and the
# --record-wbc golden vectors (wbc_in.bin, wbc_hil.bin) and the WBC fault reports
# (faults_wbc.jsonl) with a baseline kept outside the tree.
#
#   tools/dev/check_bitwise.sh record [DIR]   record the baseline into DIR
#   tools/dev/check_bitwise.sh check  [DIR]   rerun and cmp against DIR (exit 1 on a difference)
#
# DIR defaults to $CB_BITWISE_DIR or ../board-baseline. Cases (2 at a time):
#   push_back       the whole 14 s scenario, no fault
#   board_dead_leg  l_knee board dead at 1.5 s: board loss -> DESCENT (faults.yaml)
#   wbc_overrun_5   WBC tick 5 ticks late at 1.5 s: held commands, missed ticks (faults.yaml)
#   can_loss_r_leg  5 % bursty frame loss on r_leg from 1.5 s: silent/recovered boards
#   supply_15MPa    supply drop to 15 MPa over 0.5 s: torque-limit scaling (faults.yaml)
#   posbal_sanity   the position-based baseline (controller "position"), its whole scenario
# CB_BITWISE_CASES="a b" limits the run to those cases (e.g. to record one new baseline).
# Each fault case is push_back's first 6 s with the case's faults (tools/hil/faults.py).
set -euo pipefail
cd "$(dirname "$0")/../.."
mode=${1:-check}
dir=${2:-${CB_BITWISE_DIR:-$(cd .. && pwd)/board-baseline}}
py=.venv/bin/python
case $mode in record|check) ;; *) echo "usage: $0 record|check [DIR]" >&2; exit 2 ;; esac
work=$(mktemp -d /tmp/cb_bitwise.XXXXXX)
keep=0
trap '[ $keep = 1 ] || rm -rf "$work"' EXIT
$py - "$work" <<'PY'
import json, sys
from cbtools.hil import faults, scenario as scen
import yaml
out = sys.argv[1]
c = yaml.safe_load(open("hil/campaigns/faults.yaml"))
want = {"board_dead_leg": "board_dead_leg", "wbc_overrun_5ticks": "wbc_overrun_5",
        "can_loss_r_leg_bursts": "can_loss_r_leg", "supply_15MPa_ramp": "supply_15MPa"}
def base():
    s = scen.load("push_back")
    s["duration_s"] = float(c["duration_s"])
    return s
for cs, s in faults.scenarios(c, base):
    if cs["name"] in want:
        s["name"] = want[cs["name"]]
        json.dump(s, open(f"{out}/{want[cs['name']]}.json", "w"), indent=1)
PY
cases=${CB_BITWISE_CASES:-"push_back board_dead_leg wbc_overrun_5 can_loss_r_leg supply_15MPa posbal_sanity"}
run_one() {
    local name=$1 scen=$1
    [ -f "$work/$name.json" ] && scen="$work/$name.json"
    local rc=0
    $py tools/hil/run.py --scenario "$scen" --lean --record-wbc --quiet \
        --run-dir "$work/$name" > "$work/$name.log" 2>&1 || rc=$?
    # 0 pass, 1 criteria failed (a verdict: the files are complete); anything else: no run
    if [ $rc -gt 1 ] || [ ! -s "$work/$name/truth.bin" ]; then
        echo "FAILED  $name: run.py exit $rc, the comparison below means nothing (a loaded"
        echo "        machine can starve the lockstep: rerun)"; tail -5 "$work/$name.log"
    fi
}
pids=()
n=0
for c in $cases; do
    run_one "$c" & pids+=($!)
    n=$((n + 1))
    if [ $((n % 2)) -eq 0 ]; then wait "${pids[@]}"; pids=(); fi
done
[ ${#pids[@]} -gt 0 ] && wait "${pids[@]}"
files="truth.bin wbc.rec wbc_in.bin wbc_hil.bin faults_wbc.jsonl"
if [ "$mode" = record ]; then
    for c in $cases; do
        mkdir -p "$dir/$c"
        for f in $files; do cp "$work/$c/$f" "$dir/$c/$f" 2>/dev/null || : >"$dir/$c/$f"; done
        cp "$work/$c.log" "$dir/$c/run.log"
    done
    echo "baseline recorded in $dir"
    exit 0
fi
bad=0
for c in $cases; do
    for f in $files; do
        if cmp -s "$dir/$c/$f" "$work/$c/$f"; then echo "same    $c/$f"; else echo "DIFFER  $c/$f"; bad=1; fi
    done
done
if [ $bad = 1 ]; then keep=1; echo "runs kept in $work"; fi
exit $bad
