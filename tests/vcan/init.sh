#!/bin/busybox sh
# /init of the test-vcan initramfs (tests/vcan/run.sh builds it). Runs inside QEMU on Debian's
# kernel: loads the CAN modules, creates vcan0..vcan4 (CAN FD), runs the port-layer suite over
# real SocketCAN, then the stand-in traffic recorded by can-utils candump -l, and sends the logs
# base64-encoded over the second serial port (/dev/ttyS1) between markers.
/bin/busybox --install -s /bin
export PATH=/bin:/usr/bin LD_LIBRARY_PATH=/lib/x86_64-linux-gnu
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mkdir -p /dev/shm /tmp && mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp
CYCLES=$(sed -n 's/.*cb_cycles=\([0-9]*\).*/\1/p' /proc/cmdline)
: "${CYCLES:=1000}"

say() { echo "CBVCAN: $*"; }
finish() {
  say "DONE rc=$1"
  sync
  poweroff -f
}

for m in can-dev can can-raw vcan; do
  insmod /lib/modules/$m.ko || { say "insmod $m failed"; finish 1; }
done
for i in 0 1 2 3 4 r_leg l_leg torso_neck r_arm l_arm; do
  case $i in [0-9]) n=vcan$i ;; *) n=$i ;; esac
  ip link add dev $n type vcan && ip link set $n mtu 72 && ip link set up $n ||
    { say "$n setup failed"; finish 1; }
done
ip -d link show vcan0 | head -3

say "PORT SUITE BEGIN"
CB_TEST_CAN_BACKEND=socketcan CB_TEST_CAN_IF0=vcan0 CB_TEST_CAN_IF1=vcan1 /bin/test_can_port
say "PORT SUITE RC=$?"

say "TRAFFIC BEGIN cycles=$CYCLES"
mkdir -p /tmp/out /tmp/rec
# one candump process records all five buses (the host splits the log per bus)
(cd /tmp/rec && exec candump -l -r 8388608 vcan0 vcan1 vcan2 vcan3 vcan4) &
CD=$!
sleep 1
export CB_CAN_BACKEND=socketcan
# The validators' frame-age limit is raised from 5 ms to 30 s, and the waits for an answer
# (-w) to 30 s / 60 s: a TCG guest on a shared host can be descheduled for seconds, real
# hardware is not. With 2 s, a fresh-root make test at load 12 (session 6) had one frame on
# each of 4 buses refused as STALE, 27 answers missing, and the suite failed. What this stage
# checks is SocketCAN itself (every frame, every value, the injected errors refused); the
# frame-age check has its own unit tests (tests/can/test_cb_can_rx.c).
/bin/cb_can_standin -R boards -T -a 30000000 -w 60000 -c "$CYCLES" -r /tmp/boards_ready \
  > /tmp/out/boards.json &
BOARDS=$!
# the WBC starts once the boards' sockets are bound (not after a fixed sleep: a descheduled
# guest could start the WBC first, and SocketCAN does not queue frames for a socket not yet
# bound); bounded at 60 s
n=0
while [ ! -e /tmp/boards_ready ] && [ $n -lt 1200 ]; do sleep 0.05; n=$((n + 1)); done
[ -e /tmp/boards_ready ] || say "boards stand-in not ready after 60 s"
/bin/cb_can_standin -R wbc -T -x -a 30000000 -w 30000 -c "$CYCLES" > /tmp/out/wbc.json
say "WBC RC=$?"
wait $BOARDS
say "BOARDS RC=$?"
sleep 0.5
kill -TERM $CD
wait
mv /tmp/rec/candump-*.log /tmp/out/candump.log
cat /tmp/out/wbc.json /tmp/out/boards.json
wc -l /tmp/out/*.log
say "TRAFFIC END"

# The real firmware images against the emulator over SocketCAN: the interfaces are named
# after the buses (r_leg ...), the images open them as on the robot; LCM stays in-process.
say "HIL BEGIN"
mkdir -p /tmp/hil /tmp/hilrec
(cd /tmp/hilrec && exec candump -l -r 8388608 r_leg l_leg torso_neck r_arm l_arm) &
CD=$!
sleep 1
export CB_CAN_BACKEND=socketcan LCM_DEFAULT_URL=memq:// CB_ROBOT_KEY=/etc/robot.key
/bin/cb_joint_fw --shm /cb_hil_vcan > /tmp/hil/cb_joint_fw.log 2>&1 &
JF=$!
/bin/cb_wbc_fw --shm /cb_hil_vcan --scenario /etc/vcan_hil.json --run-dir /tmp/hil > /tmp/hil/cb_wbc_fw.log 2>&1 &
WF=$!
/bin/cbsim --scenario /etc/vcan_hil.json --shm /cb_hil_vcan --run-dir /tmp/hil --peer-timeout-ms 60000 > /tmp/hil/emulator.out 2>&1
say "HIL EMULATOR RC=$?"
wait $JF; say "HIL JOINT RC=$?"
wait $WF; say "HIL WBC RC=$?"
sleep 0.5
kill -TERM $CD
wait
mv /tmp/hilrec/candump-*.log /tmp/hil/candump.log
tail -2 /tmp/hil/emulator.out /tmp/hil/cb_wbc_fw.log /tmp/hil/cb_joint_fw.log
say "HIL END"
mv /tmp/hil /tmp/out/hil

{
  echo "===CB-VCAN-LOGS-BEGIN==="
  tar -czf - -C /tmp out | base64
  echo "===CB-VCAN-LOGS-END==="
} > /dev/ttyS1
finish 0
