#!/usr/bin/env bash
# Run every benchmark program (build/<variant>/bin/bench_*); each prints its own report.
set -euo pipefail
out=$1
shopt -s nullglob
benches=("$out"/bin/bench_*)
if ((${#benches[@]} == 0)); then echo "bench: no benchmarks built yet"; exit 0; fi
for b in "${benches[@]}"; do echo "=== $b"; "$b"; done
echo "=== whole HIL (tools/hil/bench_hil.py)"
.venv/bin/python tools/hil/bench_hil.py
