#!/usr/bin/env bash
# Run libFuzzer targets one after the other (docs/faults.md "Fuzzing").
#   tools/fuzz/run.sh SECONDS TARGET...     (make fuzz / make fuzz-smoke)
# Each target: build/fuzz/bin/fuzz_TARGET, nice -n 10, over a working corpus build/fuzz/work/TARGET
# plus the checked-in seeds tests/fuzz/corpus/TARGET (every checked-in input, regression inputs
# included, is run first), dictionary tests/fuzz/dict/TARGET.dict if present. Crashing inputs go
# to build/fuzz/artifacts/TARGET/. One line per target is appended to build/fuzz/results.tsv:
#   target  seconds  executions  exec/s  crashes  corpus_size
# Exit status: non-zero if any target found a crash (or failed to run).
set -uo pipefail
cd "$(dirname "$0")/../.."
secs=$1; shift
# input size caps: 16 CAN records / reads, 8 LCM commands, JSON twice the largest shipped file
declare -A MAXLEN=([can_vbus]=1440 [can_socketcan]=1200 [lcm_cmd]=5500 [scenario_cfg]=3000
                   [operator_script]=3000 [fault_plan]=4096 [wbc_probe_json]=4096
                   [lockstep_hdr]=8192)
status=0
mkdir -p build/fuzz
for t in "$@"; do
  bin=build/fuzz/bin/fuzz_$t
  work=build/fuzz/work/$t; art=build/fuzz/artifacts/$t; log=build/fuzz/logs/$t.log
  mkdir -p "$work" "$art" "$(dirname "$log")" "tests/fuzz/corpus/$t"
  touch "$art/.start"
  args=(-max_total_time="$secs" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048
        -max_len="${MAXLEN[$t]:-4096}" -artifact_prefix="$art/" -close_fd_mask=1)
  [[ -f tests/fuzz/dict/$t.dict ]] && args+=(-dict="tests/fuzz/dict/$t.dict")
  [[ ${FUZZ_QUIET:-} ]] || echo "fuzz: $t for ${secs} s (log $log)"
  nice -n 10 "$bin" "${args[@]}" "$work" "tests/fuzz/corpus/$t" >"$log" 2>&1
  rc=$?
  execs=$(grep -oP 'stat::number_of_executed_units: \K[0-9]+' "$log" | tail -1)
  took=$(grep -oP 'Done [0-9]+ runs in \K[0-9]+' "$log" | tail -1)
  crashes=$(find "$art" -type f -newer "$art/.start" \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \) | wc -l)
  corpus=$(find "$work" -type f | wc -l)
  rate=$(( ${execs:-0} / ( ${took:-$secs} > 0 ? ${took:-$secs} : 1 ) ))
  printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$t" "${took:-$secs}" "${execs:-0}" "$rate" "$crashes" "$corpus" \
    >>build/fuzz/results.tsv
  if ((rc != 0)); then
    status=1
    echo "fuzz: $t: FAILED (exit $rc) after ${execs:-?} executions; log $log, inputs in $art/" >&2
    grep -m1 -A12 -E '^==[0-9]+==ERROR|fuzz property failed|runtime error|deadly signal' "$log" >&2
  else
    echo "fuzz: $t: ${execs:-0} executions in ${took:-$secs} s (${rate}/s), 0 crashes, corpus $corpus"
  fi
done
exit $status
