#!/usr/bin/env bash
# Install everything this project needs on a Debian 12 machine. Idempotent: a second run
# checks, finds nothing missing and says so. Works as root or through passwordless sudo.
#
#   bash tools/setup.sh          (make runs it by itself when build/.setup-stamp is missing)
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian packages (runtime, build, test). Keep sorted; docs/architecture.md says why each.
DEB_PACKAGES=(
  build-essential can-utils clang-format cppcheck default-jdk-headless default-jre-headless
  libcjson-dev libcmocka-dev libeigen3-dev liblcm-bin liblcm-dev liblcm-java libode-dev
  liburdfdom-headers-dev liburdfdom-tools python3 python3-venv
)
# Extra package sets, pulled in by the targets that need them (e.g. CB_SETUP_EXTRA=vcan).
case "${CB_SETUP_EXTRA:-}" in
  *vcan*) DEB_PACKAGES+=(qemu-system-x86 busybox-static cpio kmod) ;;
esac
case "${CB_SETUP_EXTRA:-}" in
  *mcu*) DEB_PACKAGES+=(gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm gcc-aarch64-linux-gnu qemu-user) ;;
esac
case "${CB_SETUP_EXTRA:-}" in
  *spy*) DEB_PACKAGES+=(xvfb x11-apps imagemagick) ;;
esac
case "${CB_SETUP_EXTRA:-}" in
  *fuzz*) DEB_PACKAGES+=(clang libclang-rt-14-dev llvm) ;;  # libFuzzer + ASan/UBSan (make fuzz)
esac
case "${CB_SETUP_EXTRA:-}" in
  *fresh*) DEB_PACKAGES+=(mmdebstrap) ;;  # make test-fresh: a bare Debian 12 root (tools/dev/test_fresh.sh)
esac
case "${CB_SETUP_EXTRA:-}" in
  *viz*) DEB_PACKAGES+=(chromium) ;;  # headless check of the 3-D replay (tests/viz)
esac
case "${CB_SETUP_EXTRA:-}" in
  *rt*) DEB_PACKAGES+=(stress-ng) ;;  # make bench-rt: the other core loaded (tools/hil/bench_rt.py)
esac

say() { printf 'setup: %s\n' "$*"; }

missing=()
for p in "${DEB_PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]})); then
  if [[ $(id -u) -eq 0 ]]; then
    SUDO=()
  elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
    SUDO=(sudo -n)
  else
    echo "setup: ERROR: missing Debian packages: ${missing[*]}" >&2
    echo "setup: ERROR: run as root, or give this user passwordless sudo, or install them:" >&2
    echo "         sudo apt-get install ${missing[*]}" >&2
    exit 1
  fi
  say "installing Debian packages: ${missing[*]}"
  "${SUDO[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -qq "${missing[@]}"
else
  say "Debian packages: all ${#DEB_PACKAGES[@]} present"
fi

# Project virtualenv with pinned PyPI versions.
PY=${PYTHON:-python3}
req_hash=$(cat tools/requirements.txt tools/pyproject.toml | sha256sum | cut -c1-16)
venv_stamp=.venv/.requirements-$req_hash
venv_was_current=0
if [[ -x .venv/bin/python && -f $venv_stamp ]]; then
  venv_was_current=1
  say "virtualenv .venv: up to date ($(.venv/bin/python --version))"
else
  if [[ ! -x .venv/bin/python ]]; then
    say "creating virtualenv .venv with $($PY --version)"
    "$PY" -m venv .venv
  fi
  say "installing pinned Python packages from tools/requirements.txt"
  .venv/bin/pip install -q --disable-pip-version-check -r tools/requirements.txt
  # the project's own tools as the package `cbtools` (tools/pyproject.toml), editable: imports
  # like `from cbtools.hil import metrics` resolve to this checkout's tools/ (docs/dev/tools.md)
  say "installing the project's tools (cbtools) editable from tools/"
  .venv/bin/pip install -q --disable-pip-version-check --no-build-isolation --no-deps -e tools
  rm -f .venv/.requirements-* && touch "$venv_stamp"
fi
# cbtools must resolve to THIS checkout (a venv shared with another clone or worktree points at
# that one's tools/: reinstall here, or give the worktree its own venv, docs/dev/tools.md)
here_tools=$(cd tools && pwd -P)
venv_py=$PWD/.venv/bin/python
got_tools=$(cd / && "$venv_py" -c 'import os, cbtools; print(os.path.realpath(os.path.dirname(cbtools.__file__)))' 2>/dev/null || true)
if [[ $got_tools != "$here_tools" ]]; then
  if [[ -L .venv && -n $got_tools && -d $got_tools ]]; then
    # a venv shared by symlink belongs to the checkout it points at: reinstalling from here
    # would switch every other user of it to this checkout's tools
    say "WARNING: .venv is shared (symlink) and its cbtools is $got_tools, not this checkout's;"
    say "  Python tools here will import that copy. Give this checkout its own venv (docs/dev/tools.md)."
  else
    say "cbtools resolves to '${got_tools:-nothing}', not $here_tools: installing it editable from here"
    .venv/bin/pip install -q --disable-pip-version-check --no-build-isolation --no-deps -e tools
  fi
fi
if ((${#missing[@]} == 0 && venv_was_current)); then
  say "nothing to do"
fi

# The robot key for command authentication (docs/lcm.md "Command authentication"), outside the
# tree, mode 0600; created once if absent (`make key` does the same), never printed.
if [[ -z ${CB_SETUP_EXTRA:-} ]]; then
  python3 tools/hil/cbauth.py key | sed 's/^key: /setup: /'
fi
