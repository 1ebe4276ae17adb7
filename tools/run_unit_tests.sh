#!/usr/bin/env bash
# Run cmocka test binaries, keep their own summary lines, and close with one total line.
set -uo pipefail
variant=$1; shift
pass=0; fail=0; failed_bins=()
for t in "$@"; do
  echo "=== [$variant] $t"
  out=$("$t" 2>&1); rc=$?
  printf '%s\n' "$out"
  p=$(grep -oP '^\[  PASSED  \] \K[0-9]+' <<<"$out" | awk '{s+=$1} END{print s+0}')
  f=$(grep -oP '^\[  FAILED  \] \K[0-9]+' <<<"$out" | awk '{s+=$1} END{print s+0}')
  pass=$((pass + ${p:-0})); fail=$((fail + ${f:-0}))
  if ((rc != 0)); then
    failed_bins+=("$t")
    ((${f:-0} == 0)) && fail=$((fail + 1))   # crashed before cmocka could count
  fi
done
echo "unit tests [$variant]: $pass passed, $fail failed"
if ((${#failed_bins[@]})); then
  echo "FAILED binaries: ${failed_bins[*]}" >&2
  exit 1
fi
