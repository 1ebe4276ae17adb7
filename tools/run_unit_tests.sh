#!/usr/bin/env bash
# Run cmocka test binaries, keep their own summary lines, and close with one total line.
# A skipped test is a failure, unless the test printed "missing dependency: NAME" just before
# skipping and README.md says how to get NAME (then it is listed, and counted as skipped).
set -uo pipefail
variant=$1; shift
pass=0; fail=0; skipped=0; failed_bins=(); skip_notes=()
for t in "$@"; do
  echo "=== [$variant] $t"
  out=$("$t" 2>&1); rc=$?
  printf '%s\n' "$out"
  p=$(grep -oP '^\[  PASSED  \] \K[0-9]+' <<<"$out" | awk '{s+=$1} END{print s+0}')
  f=$(grep -oP '^\[  FAILED  \] \K[0-9]+' <<<"$out" | awk '{s+=$1} END{print s+0}')
  s=$(grep -oP '^\[  SKIPPED \] \K[0-9]+(?= test)' <<<"$out" | awk '{s+=$1} END{print s+0}')
  pass=$((pass + ${p:-0})); fail=$((fail + ${f:-0}))
  if ((${s:-0} > 0)); then
    deps=$(grep -oP 'missing dependency: \K[A-Za-z0-9_.+-]+' <<<"$out" | sort -u)
    ndeps=$(grep -c 'missing dependency: ' <<<"$out")
    explained=1
    ((ndeps >= s)) || explained=0
    for d in $deps; do grep -qF -- "$d" README.md || explained=0; done
    if ((explained)); then
      skipped=$((skipped + s)); skip_notes+=("$t: $s skipped (missing: $(echo $deps))")
    else
      fail=$((fail + s)); failed_bins+=("$t")
      echo "unit tests: $t skipped $s test(s) without naming a missing dependency that README.md explains" >&2
    fi
  fi
  if ((rc != 0)); then
    failed_bins+=("$t")
    ((${f:-0} == 0)) && fail=$((fail + 1))   # crashed before cmocka could count
  fi
done
for n in "${skip_notes[@]}"; do echo "skipped: $n"; done
echo "unit tests [$variant]: $pass passed, $fail failed, $skipped skipped"
if ((${#failed_bins[@]})); then
  echo "FAILED binaries: ${failed_bins[*]}" >&2
  exit 1
fi
