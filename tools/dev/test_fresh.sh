#!/usr/bin/env bash
# make test-fresh (issue 16): the README's two commands on a fresh Debian 12 machine.
#
#  1. A minimal Debian 12 root from the Debian registry: mmdebstrap --variant=apt with git and
#     make only (no project package; tools/setup.sh must install every one of them itself).
#  2. The host's network trust goes in, and nothing else: the CA bundle
#     (/etc/ssl/certs/ca-certificates.crt) and the local CAs it was built from
#     (/usr/local/share/ca-certificates/*.crt, so that the root's own update-ca-certificates,
#     run when setup installs ca-certificates, keeps them), /etc/pip.conf, the apt sources, and
#     the proxy / CA environment variables. Without the CA bundle pip fails certificate
#     verification here.
#  3. The committed HEAD of this checkout is cloned into the root (uncommitted changes are not
#     tested: a warning says so).
#  4. In the root, as a new user would: `make hil run`, then `make test`; each one's wall time
#     and exit code -> build/fresh/<ts>/report.json and report.md, full logs beside them.
#
# Needs root (mmdebstrap, chroot, bind mounts). Env: FRESH_KEEP=1 keeps the root afterwards;
# FRESH_DIR=path puts it there (default /var/tmp/cb-fresh-<ts>); FRESH_STEPS="hil test" (the
# default) or a subset; FRESH_TIMEOUT_S per step (default 5400, CI's hard limit).
# Ctrl-C or any failure: every process left in the root is killed and every mount undone.
set -euo pipefail
cd "$(dirname "$0")/../.."
HERE=$PWD
say() { printf 'test-fresh: %s\n' "$*"; }
die() { printf 'test-fresh: ERROR: %s\n' "$*" >&2; exit 2; }

[[ $(id -u) -eq 0 ]] || die "needs root (mmdebstrap, chroot and bind mounts); run it as root"
command -v mmdebstrap >/dev/null || die "mmdebstrap missing (make test-fresh installs it: CB_SETUP_EXTRA=fresh)"

ts=$(date -u +%Y%m%d-%H%M%S)
R=${FRESH_DIR:-/var/tmp/cb-fresh-$ts}
OUT=$HERE/build/fresh/$ts
STEPS=${FRESH_STEPS:-hil test}
TIMEOUT=${FRESH_TIMEOUT_S:-5400}
mkdir -p "$OUT"
[[ ! -e $R || -z $(ls -A "$R" 2>/dev/null) ]] || die "$R exists and is not empty"

commit=$(git rev-parse HEAD)
if [[ -n $(git status --porcelain --untracked-files=no) ]]; then
  say "WARNING: uncommitted changes here are NOT tested; the root gets the committed HEAD ${commit:0:10}"
fi

mounts=()
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  # every process whose root is the fresh root (a HIL run, a hub, QEMU) goes first
  local pids=() p
  for p in /proc/[0-9]*; do
    [[ $(readlink "$p/root" 2>/dev/null) == "$R" ]] && pids+=("${p#/proc/}")
  done
  if ((${#pids[@]})); then
    say "stopping ${#pids[@]} process(es) left in the root"
    kill -TERM "${pids[@]}" 2>/dev/null || true
    sleep 2
    kill -KILL "${pids[@]}" 2>/dev/null || true
  fi
  local i
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do umount -l "${mounts[i]}" 2>/dev/null || true; done
  if [[ ${FRESH_KEEP:-0} == 1 ]]; then
    say "root kept in $R (FRESH_KEEP=1)"
  elif [[ -d $R ]]; then
    # only after every mount is gone: never remove through a bind mount into the host
    if grep -q " $R/" /proc/mounts; then
      say "WARNING: mounts remain under $R; not removing it"
    else
      rm -rf --one-file-system "$R"
    fi
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'say "interrupted"; exit 130' INT TERM

# ---- 1. the root --------------------------------------------------------------------------
t0=$(date +%s)
say "building a minimal Debian 12 root in $R (mmdebstrap --variant=apt, git + make only)"
mmdebstrap --quiet --variant=apt --include=git,make bookworm "$R" >"$OUT/mmdebstrap.log" 2>&1 \
  || { tail -20 "$OUT/mmdebstrap.log" >&2; die "mmdebstrap failed (log: $OUT/mmdebstrap.log)"; }
t_root=$(($(date +%s) - t0))
say "root ready in ${t_root} s ($(du -sh --one-file-system "$R" | cut -f1))"

# ---- 2. network trust, and nothing else ---------------------------------------------------
install -D -m 0644 /etc/ssl/certs/ca-certificates.crt "$R/etc/ssl/certs/ca-certificates.crt"
if compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
  mkdir -p "$R/usr/local/share/ca-certificates"
  cp /usr/local/share/ca-certificates/*.crt "$R/usr/local/share/ca-certificates/"
fi
[[ -f /etc/pip.conf ]] && install -m 0644 /etc/pip.conf "$R/etc/pip.conf"
if [[ -d /etc/apt/sources.list.d ]]; then
  rm -f "$R"/etc/apt/sources.list "$R"/etc/apt/sources.list.d/*
  cp /etc/apt/sources.list.d/*.sources "$R/etc/apt/sources.list.d/" 2>/dev/null || true
  cp /etc/apt/sources.list.d/*.list "$R/etc/apt/sources.list.d/" 2>/dev/null || true
fi
[[ -f /etc/apt/sources.list ]] && cp /etc/apt/sources.list "$R/etc/apt/sources.list"
cp -L /etc/resolv.conf "$R/etc/resolv.conf" 2>/dev/null || true
# the proxy and CA variables of this environment (names only listed in the report)
envs=(HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 TERM=dumb)
carried=()
while IFS='=' read -r k v; do
  if [[ $k =~ ^(https?_proxy|HTTPS?_PROXY|no_proxy|NO_PROXY|all_proxy|ALL_PROXY)$ ||
        $k =~ (^|_)(CA|CERT|CAINFO|CA_BUNDLE|CA_CERTS|CERT_FILE|CERT_DIR)($|_) ]]; then
    envs+=("$k=$v"); carried+=("$k")
  fi
done < <(env)

for m in proc sys dev dev/pts dev/shm; do
  mkdir -p "$R/$m"
  case $m in
    proc) mount -t proc proc "$R/proc" ;;
    *) mount --bind "/$m" "$R/$m" ;;
  esac
  mounts+=("$R/$m")
done

# ---- 3. the tree --------------------------------------------------------------------------
git clone --quiet --no-hardlinks "$HERE" "$R/root/cb"
git -C "$R/root/cb" checkout --quiet "$commit"
say "cloned ${commit:0:10} into the root (/root/cb)"

# ---- 4. the README's commands ---------------------------------------------------------------
declare -A rc secs
run_step() {  # name, command
  local name=$1 cmd=$2 t r
  say "[$name] $cmd  (log: $OUT/$name.log)"
  t=$(date +%s)
  set +e
  timeout --kill-after=30 "$TIMEOUT" chroot "$R" env -i "${envs[@]}" \
    bash -c "cd /root/cb && $cmd" </dev/null 2>&1 \
    | tee "$OUT/$name.log" | grep --line-buffered -E \
      '^(setup:|make test:|unit tests:|pytest|test-mcu: (PASS|FAIL|summary)|test-vcan: (PASS|FAIL)|fuzz-smoke:|  (PASS|FAIL)|PASS|FAIL|ERROR|[0-9]+ passed)' \
    | sed -u "s/^/test-fresh: [$name] /"
  r=${PIPESTATUS[0]}
  set -e
  rc[$name]=$r; secs[$name]=$(($(date +%s) - t))
  say "[$name] exit $r after ${secs[$name]} s"
}
for s in $STEPS; do
  case $s in
    hil) run_step hil "make hil run" ;;
    test) run_step test "make test" ;;
    *) die "unknown step '$s' (FRESH_STEPS: hil test)" ;;
  esac
done

# ---- report -------------------------------------------------------------------------------
ok=1
{
  echo "# make test-fresh, $ts"
  echo
  echo "Commit \`${commit:0:10}\` on a minimal Debian 12 root (mmdebstrap --variant=apt, git + make), root built in ${t_root} s."
  echo "Carried in: CA bundle, local CAs, /etc/pip.conf, apt sources, env ${carried[*]:-none}."
  echo
  echo "| command | result | wall time |"
  echo "|---|---|---|"
  for s in $STEPS; do
    n=$s; c="make test"; [[ $s == hil ]] && c="make hil run"
    res=PASS; ((rc[$n] == 0)) || { res="FAIL (exit ${rc[$n]})"; ok=0; }
    printf '| `%s` | %s | %d s (%s min) |\n' "$c" "$res" "${secs[$n]}" "$(awk -v s="${secs[$n]}" 'BEGIN{printf "%.1f", s/60}')"
  done
} >"$OUT/report.md"
{
  printf '{"commit": "%s", "root_s": %d, "load_at_start": "%s", "steps": [' "$commit" "$t_root" \
    "$(cut -d' ' -f1-3 /proc/loadavg)"
  sep=""
  for s in $STEPS; do printf '%s{"step": "%s", "rc": %d, "wall_s": %d}' "$sep" "$s" "${rc[$s]}" "${secs[$s]}"; sep=", "; done
  echo ']}'
} >"$OUT/report.json"
cat "$OUT/report.md" | sed 's/^/test-fresh: /'
say "report: $OUT/report.md"
((ok)) || exit 1
