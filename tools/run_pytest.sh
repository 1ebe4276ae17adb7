#!/usr/bin/env bash
# Python tests (model checks against Pinocchio, decoders, tools). Exit 5 (no tests) is an error.
set -uo pipefail
.venv/bin/python -m pytest -q -p no:cacheprovider --durations=12 "$@"
rc=$?
if ((rc == 5)); then echo "pytest: no tests collected" >&2; exit 1; fi
exit $rc
