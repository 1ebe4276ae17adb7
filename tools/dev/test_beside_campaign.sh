#!/usr/bin/env bash
# make test-soak (issue 16): `make test` ROUNDS times in a row (default 3) while a campaign runs
# beside it, the load the shared 2-core machines see. A test that flakes under that load is a
# defect; this is how to show it does not.
#
#   ROUNDS=3 bash tools/dev/test_beside_campaign.sh
#
# Two clones of the committed HEAD under $SOAK_DIR (default /var/tmp/cb-soak-<ts>): one runs
# `make campaign CAMPAIGN=$SOAK_CAMPAIGN` (default the quick fragility map, 2 workers) over and
# over, the other `make test` ROUNDS times, stopping at the first failure. Report (rounds, wall
# times, load averages) -> build/soak/<ts>/report.md, logs beside it. Ctrl-C or the end stops the
# campaign's whole process group; the clones are removed unless SOAK_KEEP=1.
# SOAK_CAMPAIGN=none: no campaign of its own (when one already runs on the machine; the report
# then records only the load averages).
set -euo pipefail
cd "$(dirname "$0")/../.."
HERE=$PWD
say() { printf 'test-soak: %s\n' "$*"; }
ROUNDS=${ROUNDS:-3}
CAMP=${SOAK_CAMPAIGN:-hil/campaigns/fragility_quick.yaml}
ts=$(date -u +%Y%m%d-%H%M%S)
W=${SOAK_DIR:-/var/tmp/cb-soak-$ts}
OUT=$HERE/build/soak/$ts
mkdir -p "$OUT" "$W"
commit=$(git rev-parse HEAD)
[[ -z $(git status --porcelain --untracked-files=no) ]] ||
  say "WARNING: uncommitted changes are NOT tested; the clones get the committed HEAD ${commit:0:10}"

camp_pid=
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  if [[ -n $camp_pid ]] && kill -0 "$camp_pid" 2>/dev/null; then
    say "stopping the campaign (process group $camp_pid)"
    kill -TERM -- "-$camp_pid" 2>/dev/null || true
    for _ in $(seq 20); do kill -0 "$camp_pid" 2>/dev/null || break; sleep 0.5; done
    kill -KILL -- "-$camp_pid" 2>/dev/null || true
  fi
  # anything still working in the clones (a build, a test run of an interrupted round)
  local p pids=()
  for p in /proc/[0-9]*; do
    [[ $(readlink "$p/cwd" 2>/dev/null) == "$W"* && ${p#/proc/} != "$$" ]] && pids+=("${p#/proc/}")
  done
  if ((${#pids[@]})); then
    kill -TERM "${pids[@]}" 2>/dev/null || true
    sleep 2
    kill -KILL "${pids[@]}" 2>/dev/null || true
  fi
  [[ ${SOAK_KEEP:-0} == 1 ]] || rm -rf --one-file-system "$W"
  exit "$rc"
}
trap cleanup EXIT
trap 'say "interrupted"; exit 130' INT TERM

clones=(test); [[ $CAMP == none ]] || clones+=(campaign)
for c in "${clones[@]}"; do
  git clone --quiet --no-hardlinks "$HERE" "$W/$c"
  git -C "$W/$c" checkout --quiet "$commit"
done
if [[ $CAMP != none ]]; then
say "clones of ${commit:0:10} in $W; building the campaign clone"
(cd "$W/campaign" && make --no-print-directory hil) >"$OUT/campaign-build.log" 2>&1
# the campaign, over and over, in its own process group (setsid) so it can be stopped whole
setsid bash -c "cd '$W/campaign' && n=0; while true; do n=\$((n+1));
  echo \"campaign round \$n \$(date -u +%T)\"; make --no-print-directory campaign CAMPAIGN=$CAMP \
  CAMPAIGN_OUT=$W/campaign-out-\$n WORKERS=2 || echo \"campaign round \$n: exit \$?\"; done" \
  >"$OUT/campaign.log" 2>&1 &
camp_pid=$!
say "campaign $CAMP running beside (log: $OUT/campaign.log)"
fi

passed=0
{
  echo "# make test beside a campaign, $ts"
  echo
  if [[ $CAMP == none ]]; then
    echo "Commit \`${commit:0:10}\`; no campaign of its own (SOAK_CAMPAIGN=none): what else ran is in the load column."
  else
    echo "Commit \`${commit:0:10}\`; beside it \`make campaign CAMPAIGN=$CAMP WORKERS=2\` in a loop."
  fi
  echo
  echo "| round | result | wall time | load avg at the end (1/5/15 min) |"
  echo "|---|---|---|---|"
} >"$OUT/report.md"
for r in $(seq "$ROUNDS"); do
  say "round $r/$ROUNDS: make test (log: $OUT/test-$r.log)"
  t=$(date +%s)
  set +e
  # in the background + wait: a TERM to this script is handled at once (bash runs a trap
  # only after a foreground child ends), and cleanup stops the round
  (cd "$W/test" && CI=true make test) >"$OUT/test-$r.log" 2>&1 &
  wait $!
  rc=$?
  set -e
  dt=$(($(date +%s) - t))
  res=PASS; ((rc == 0)) || res="FAIL (exit $rc)"
  echo "| $r | $res | $dt s | $(cut -d' ' -f1-3 /proc/loadavg) |" >>"$OUT/report.md"
  say "round $r: $res after $dt s, load $(cut -d' ' -f1-3 /proc/loadavg)"
  if ((rc != 0)); then
    grep -E "FAILED|Error|error:" "$OUT/test-$r.log" | head -20 | sed 's/^/test-soak:   /'
    break
  fi
  passed=$((passed + 1))
done
echo >>"$OUT/report.md"
[[ $CAMP == none ]] || echo "Campaign rounds started: $(grep -c '^campaign round [0-9]* [0-9]' "$OUT/campaign.log" || true)." >>"$OUT/report.md"
sed 's/^/test-soak: /' "$OUT/report.md"
((passed == ROUNDS))
