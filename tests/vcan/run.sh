#!/usr/bin/env bash
# make test-vcan: real SocketCAN check inside QEMU (DESIGN.md section 3: this kernel has no
# AF_CAN, Debian's kernel has the modules).
#
#  1. Debian kernel: the linux-image package that `apt-cache depends linux-image-amd64` names,
#     downloaded once into build/vcan/cache (apt-get download) and unpacked (vmlinuz + the
#     modules can-dev, can, can-raw, vcan).
#  2. initramfs: busybox-static, tests/vcan/init.sh as /init, the port-layer suite
#     (test_can_port), the stand-in WBC/boards (cb_can_standin), can-utils candump, and the
#     shared libraries `ldd` lists for them.
#  3. QEMU (TCG, no -enable-kvm): console on stdio -> build/vcan/out/console.log, logs over the
#     second serial port -> build/vcan/out/ttyS1.txt.
#  4. Host checks: port suite passed with socketcan; stand-in summaries; the candump -l logs
#     read by python-can and decoded with cantools (tools/can/check_trace.py --realtime), bus
#     load per bus (tools/can/busload.py).
#
# Env: VCAN_CYCLES (default 1000 = 1 s of 1 kHz traffic), VCAN_TIMEOUT_S (default 1800, a guard
# against a hung guest only: at load 12 the HIL stage alone took 313 s in TCG QEMU, and the
# whole guest run passed 480 s, the old limit; 163 s idle).
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
W=$ROOT/build/vcan
CACHE=$W/cache
OUT=$W/out
CYCLES=${VCAN_CYCLES:-1000}
TIMEOUT=${VCAN_TIMEOUT_S:-1800}
PY=$ROOT/.venv/bin/python
say() { printf 'test-vcan: %s\n' "$*"; }
t_start=$(date +%s)

CB_SETUP_EXTRA=vcan bash tools/setup.sh | sed 's/^/test-vcan: /'

# ---- 1. kernel ----------------------------------------------------------------------------
mkdir -p "$CACHE"
pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}' || true)
if [[ -z $pkg ]]; then
  say "apt-cache knows no linux-image-amd64 dependency; running apt-get update"
  apt-get update -qq || true
  pkg=$(apt-cache depends linux-image-amd64 | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
fi
deb=$(ls "$CACHE"/"${pkg}"_*.deb 2>/dev/null | head -1 || true)
if [[ -z $deb ]]; then
  say "downloading $pkg into $CACHE"
  (cd "$CACHE" && apt-get download "$pkg" 2>&1 | grep -v '^W: Download is performed unsandboxed' || true)
  deb=$(ls "$CACHE"/"${pkg}"_*.deb | head -1)
fi
kver=${pkg#linux-image-}
KDIR=$W/kernel-$kver
if [[ ! -f $KDIR/.stamp ]]; then
  say "unpacking $(basename "$deb") (vmlinuz + CAN modules)"
  rm -rf "$KDIR" && mkdir -p "$KDIR"
  # dpkg -x, restricted to the files we need (the whole package is ~400 MB unpacked)
  dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$KDIR" --wildcards \
    "./boot/vmlinuz-$kver" \
    "./lib/modules/$kver/kernel/drivers/net/can/dev/can-dev.ko" \
    "./lib/modules/$kver/kernel/drivers/net/can/vcan.ko" \
    "./lib/modules/$kver/kernel/net/can/can.ko" \
    "./lib/modules/$kver/kernel/net/can/can-raw.ko"
  touch "$KDIR/.stamp"
fi
MODS=$KDIR/lib/modules/$kver/kernel

# ---- 2. programs and initramfs --------------------------------------------------------------
make --no-print-directory -j2 VARIANT=rel build/rel/tests/test_can_port build/rel/bin/cb_can_standin \
  build/rel/bin/cb_vbus_dump build/rel/bin/cbsim build/rel/bin/cb_joint_fw build/rel/bin/cb_wbc_fw >/dev/null
ROOTFS=$W/rootfs
rm -rf "$ROOTFS" && mkdir -p "$ROOTFS"/{bin,lib/modules,proc,sys,dev,tmp,etc}
cp /bin/busybox "$ROOTFS/bin/busybox"
cp tests/vcan/init.sh "$ROOTFS/init" && chmod +x "$ROOTFS/init"
cp "$MODS/drivers/net/can/dev/can-dev.ko" "$MODS/net/can/can.ko" "$MODS/net/can/can-raw.ko" \
  "$MODS/drivers/net/can/vcan.ko" "$ROOTFS/lib/modules/"
cp tests/vcan/vcan_hil.json "$ROOTFS/etc/vcan_hil.json"
# the run's robot key (issue 11: the WBC accepts only signed commands but a plain stop)
python3 tools/hil/cbauth.py key --path "$ROOTFS/etc/robot.key" --force >/dev/null
BINS=(build/rel/tests/test_can_port build/rel/bin/cb_can_standin "$(command -v candump)"
      build/rel/bin/cbsim build/rel/bin/cb_joint_fw build/rel/bin/cb_wbc_fw)
for b in "${BINS[@]}"; do
  cp "$b" "$ROOTFS/bin/"
  for lib in $(ldd "$b" | awk '/=> \//{print $3} /^\s*\/lib/{print $1}'); do
    mkdir -p "$ROOTFS$(dirname "$lib")"
    cp -L "$lib" "$ROOTFS$lib"
  done
done
# the dynamic loader at its canonical path
mkdir -p "$ROOTFS/lib64" && cp -L /lib64/ld-linux-x86-64.so.2 "$ROOTFS/lib64/"
(cd "$ROOTFS" && find . | cpio -o -H newc --quiet | gzip -1) > "$W/initrd.gz"
say "initramfs $(du -h "$W/initrd.gz" | cut -f1) (kernel $kver)"

# ---- 3. boot -------------------------------------------------------------------------------
rm -rf "$OUT" && mkdir -p "$OUT"
say "booting QEMU (TCG), $CYCLES cycles of traffic"
t_boot=$(date +%s)
set +e
timeout "$TIMEOUT" qemu-system-x86_64 -cpu max -m 512 -smp ${VCAN_SMP:-2} -display none -no-reboot -monitor none \
  -serial stdio -serial "file:$OUT/ttyS1.txt" \
  -kernel "$KDIR/boot/vmlinuz-$kver" -initrd "$W/initrd.gz" \
  -append "console=ttyS0 panic=-1 quiet loglevel=3 cb_cycles=$CYCLES" </dev/null >"$OUT/console.log" 2>&1
qrc=$?
set -e
t_qemu=$(( $(date +%s) - t_boot ))
say "QEMU exited rc=$qrc after ${t_qemu}s; console in $OUT/console.log"
tr -d '\r' <"$OUT/console.log" >"$OUT/console.txt"

# ---- 4. checks -----------------------------------------------------------------------------
fail=0
check() { if eval "$2"; then say "ok: $1"; else say "FAIL: $1"; fail=1; fi; }
check "guest finished" "grep -q 'CBVCAN: DONE rc=0' '$OUT/console.txt'"
check "port suite on SocketCAN passed" "grep -q 'CBVCAN: PORT SUITE RC=0' '$OUT/console.txt'"
grep -E '^\[  (PASSED|SKIPPED|FAILED) +\]|^port suite:' "$OUT/console.txt" | sed 's/^/test-vcan:   /' || true
check "stand-in WBC ok" "grep -q 'CBVCAN: WBC RC=0' '$OUT/console.txt'"
check "stand-in boards ok" "grep -q 'CBVCAN: BOARDS RC=0' '$OUT/console.txt'"
if grep -q '===CB-VCAN-LOGS-END===' "$OUT/ttyS1.txt" 2>/dev/null; then
  tr -d '\r' <"$OUT/ttyS1.txt" | sed -n '/===CB-VCAN-LOGS-BEGIN===/,/===CB-VCAN-LOGS-END===/p' |
    sed '1d;$d' | base64 -d | tar -xz -C "$OUT"
  # one candump -l log of the five buses -> one log per bus (same format)
  awk -v d="$OUT/out" '{ print > (d "/" $2 ".log") }' "$OUT/out/candump.log"
  logs=("$OUT"/out/vcan{0,1,2,3,4}.log)
  "$PY" - "$OUT/out/wbc.json" "$OUT/out/boards.json" "$CYCLES" <<'EOF' || fail=1
import json, sys
wbc, boards, n = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), int(sys.argv[3])
ok = wbc["ok"] and wbc["accepted"] == 34 * n and boards["ok"] and boards["accepted"] == 5 * n
rej0 = boards["buses"][0]["rejected"]
ok &= rej0 == {"UNKNOWN_ID": 1, "LENGTH": 1, "DUPLICATE": 1}
ok &= all(b["rejected"] == {} for b in boards["buses"][1:])
print("test-vcan: %s: WBC accepted %d/%d states, boards accepted %d/%d commands, bus 0 rejected %s"
      % ("ok" if ok else "FAIL", wbc["accepted"], 34 * n, boards["accepted"], 5 * n, rej0))
print("test-vcan: real-time: %d of %d cycles slipped (answers later than the next 1 ms tick)"
      % (wbc["slipped"], n))
sys.exit(0 if ok else 1)
EOF
  slipped=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["slipped"])' "$OUT/out/wbc.json")
  maxf=1.25
  if ((slipped * 20 > CYCLES)); then
    say "WARNING: the guest could not keep 1 kHz (TCG on a loaded host): no upper bound on the period"
    maxf=0
  fi
  if "$PY" tools/can/check_trace.py --realtime --inject --max-period-factor "$maxf" --cycles "$CYCLES" "${logs[@]}" >"$OUT/check_trace.txt"; then
    say "ok: candump -l traces decoded with cantools, periods and values consistent"
  else
    say "FAIL: trace check"; grep PROBLEM "$OUT/check_trace.txt" | head -20; fail=1
  fi
  "$PY" - "$OUT/check_trace.txt" <<'EOF'
import json, sys
txt = open(sys.argv[1]).read()
rep = json.loads(txt[:txt.rindex("}") + 1])
for bus, r in rep.items():
    print("test-vcan:   %-10s %4d commands, median period %7.1f us (max %8.1f), %d states/joint"
          % (bus, r["commands"], r.get("cmd_period_median_us", 0), r.get("cmd_period_max_us", 0),
             min(r["states"].values())))
EOF
  "$PY" tools/can/busload.py "${logs[@]}" | sed 's/^/test-vcan:   /'
  check "HIL emulator finished" "grep -q 'CBVCAN: HIL EMULATOR RC=0' '$OUT/console.txt'"
  check "HIL firmware images stopped cleanly" "grep -q 'CBVCAN: HIL JOINT RC=0' '$OUT/console.txt' && grep -q 'CBVCAN: HIL WBC RC=0' '$OUT/console.txt'"
  if "$PY" tests/vcan/check_hil.py "$OUT/out/hil" | sed 's/^/test-vcan:   /'; then
    say "ok: firmware images over SocketCAN: traces decoded, consistent with the run"
  else
    say "FAIL: HIL over SocketCAN"; fail=1
  fi
else
  say "FAIL: no logs on ttyS1"; fail=1
fi
if ((fail)); then
  tail -40 "$OUT/console.txt" | sed 's/^/test-vcan: guest: /'
fi
say "$( ((fail)) && echo FAILED || echo passed ) in $(( $(date +%s) - t_start ))s (QEMU ${t_qemu}s)"
exit $fail
