#!/usr/bin/env python3
"""`make hil run`: run one scenario of the CB HIL end to end.

Starts the LCM hub and logger, the CAN bus recorders, the joint-board firmware, the WBC
firmware and the emulator (lockstep time master); shows progress; stops everything on the
end of the run, on Ctrl-C, or as soon as one part dies (saying which; noticed at once through
pidfds) unless the scenario scripts that death (faults wbc_die / joint_fw_die: the emulator
keeps the survivors running and the run is graded as usual; a wbc_die with restart_after_s
starts a new WBC when the emulator asks for it, docs/faults.md "A restarted WBC"); then
evaluates the scenario's
pass criteria, writes runs/<timestamp>-<scenario>/summary.json (with a `faults` block:
tools/hil/fault_report.py, docs/faults.md) and the plots.

    tools/hil/run.py [--scenario NAME] [--realtime] [--short] [--runs-dir DIR] [--no-plots]
                     [--pil m7 | --pil m4f [--pil-board JOINT]]   (docs/mcu.md "Processor in the loop")
    tools/hil/run.py --list
Exit code: 0 pass, 1 criteria failed, 2 bad input, 3 a part failed, 130 interrupted.
"""
import argparse
import atexit
import datetime
import json
import os
import re
import shutil
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))

from cbtools.hil import scenario as scen
from cbtools.hil import shm_segments
from cbtools.hil import supervisor as sup

BIN = os.path.join(ROOT, "build", os.environ.get("VARIANT", "rel"), "bin")


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenario", default="push_back")
    ap.add_argument("--realtime", action="store_true",
                    help="pace the emulator to wall time; the WBC runs its own 1 ms tick "
                         "(SCHED_FIFO, mlockall, CPU affinity; summary.json \"realtime\", "
                         "docs/performance.md \"Real time\")")
    ap.add_argument("--rt-cpu", type=int, default=None,
                    help="with --realtime: the WBC's control thread on this CPU (default: the last)")
    ap.add_argument("--rt-prio", type=int, default=None,
                    help="with --realtime: its SCHED_FIFO priority, 1..99 (default 80)")
    ap.add_argument("--short", action="store_true", help="short version (as in make test)")
    ap.add_argument("--record-board", metavar="JOINT",
                    help="cb_joint_fw records this board's inputs and outputs for the bare-metal "
                         "replay (joint_<name>_in.bin / _hil.bin in the run dir, docs/mcu.md)")
    ap.add_argument("--record-wbc", action="store_true",
                    help="cb_wbc_fw records wbc_step's inputs and outputs every tick for the "
                         "bare-metal replay (wbc_in.bin / wbc_hil.bin in the run dir, docs/mcu.md)")
    ap.add_argument("--pil-board", metavar="JOINT", default="r_knee",
                    help="with --pil m4f: the joint board that is the M4F image (default r_knee)")
    ap.add_argument("--pil", choices=("m7", "host", "m4f"), default=None,
                    help="processor in the loop: the WBC board image (build/mcu/cb_wbc_pil_m7.elf) "
                         "computes the WBC in qemu-system-arm -M mps2-an500 (docs/mcu.md); host: "
                         "the same image built for the host (the bridge's check)")
    ap.add_argument("--runs-dir", default=os.path.join(ROOT, "runs"))
    ap.add_argument("--run-dir", default=None, help="exact output folder (overrides --runs-dir)")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--lcm-url", default=os.environ.get("LCM_DEFAULT_URL"))
    ap.add_argument("--can-backend", default=os.environ.get("CB_CAN_BACKEND", "vbus"))
    ap.add_argument("--list", action="store_true", help="list the scenarios")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    ap.add_argument("--isolated", action="store_true",
                    help="private CAN buses (CB_CAN_NS) even if the default ones are free")
    ap.add_argument("--lean", action="store_true",
                    help="campaign mode: isolated, no LCM hub/logger (memq://), no CAN traces "
                         "unless --traces, no plots; keeps truth, wbc.rec and the verdict")
    ap.add_argument("--traces", action="store_true", help="with --lean: record the CAN traces")
    ap.add_argument("--view", action="store_true", help="live 3-D view (tools/hil/view.py)")
    ap.add_argument("--sim", choices=("ode", "mujoco"),
                    help="override the scenario's \"sim\" (the emulator's physics engine, "
                         "docs/cross_sim.md); the run uses a copy of the scenario")
    ap.add_argument("--controller", choices=("compliant", "position"),
                    help="override the scenario's \"controller\" (issue 14: the compliant WBC or "
                         "the position-based baseline); the run uses a copy of the scenario")
    return ap.parse_args(argv)


def list_scenarios():
    for name in scen.all_names():
        s = scen.load(name)
        print(f"{name:20s} {s['paper']:14s} {s['description']}")


def start_lcm(su, run_dir, url):
    """Hub (unless the user gave a URL of their own) + lcm-logger. Returns the URL."""
    env = {}
    if url is None:
        port = sup.free_port() if os.environ.get("CI") or os.environ.get("CB_FREE_PORT") else 7700
        if port == 7700 and not _port_free(7700):
            port = sup.free_port()
        url = f"tcpq://127.0.0.1:{port}"
        from cbtools.lcm import cbhub
        su.start("lcm-hub", cbhub.hub_command(port))
        _wait_port(port, su, timeout=15)
    env["LCM_DEFAULT_URL"] = url
    logger = shutil.which("lcm-logger")
    if logger:
        su.start("lcm-logger", [logger, f"--lcm-url={url}", "--quiet", "--force",
                                os.path.join(run_dir, "lcm.log")], env=env, essential=False)
    return url


def wait_lcm_log(su, run_dir, log_path, url, timeout_s=120.0):
    """Every message the WBC and the emulator published is in lcm.log before the logger is
    stopped: their own counts at exit ("LCM ... published N") against the log's events.
    Outside publishers (a live push, a command) only add to the log. A log still short after
    timeout_s is reported, not hidden: summary.json lcm_log.complete = false."""
    from cbtools.lcm import cbhub
    expected, parts = 0, {}
    for part, name in (("wbc", "cb_wbc_fw.log"), ("emulator", "emulator.out"),
                       ("emulator", "emulator.log")):
        p = os.path.join(run_dir, name)
        if os.path.exists(p):
            for m in re.finditer(r"LCM pushed (\d+) dropped (\d+) published (\d+)",
                                 open(p, errors="replace").read()):
                # pushed: into the part's wait-free queue; dropped: the queue was full (the
                # control loop never waits on telemetry); published: handed to the hub
                parts[part] = dict(zip(("pushed", "dropped", "published"), map(int, m.groups())))
                expected += parts[part]["published"]
    logger = next((p for name, p, *_ in su.parts if name == "lcm-logger"), None)
    n, waited = cbhub.wait_logged(log_path, expected, timeout_s, proc=logger, url=url)
    out = {"expected_from_parts": expected, "logged": n, "wait_s": round(waited, 3),
           "complete": n >= expected, "parts": parts}
    if n < expected:
        print(f"hil: WARNING: lcm.log holds {n} of the {expected} messages the WBC and the "
              f"emulator published after {timeout_s:g} s (hub or logger behind)", file=sys.stderr)
    return out


def _port_free(port):
    import socket
    s = socket.socket()
    try:
        s.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def _wait_port(port, su, timeout):
    import socket
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        su.check()
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return
        except OSError:
            time.sleep(0.1)
    raise sup.PartFailed("lcm-hub", "no listen", "lcm-hub.log")


def can_buses():
    from cbtools.can import cb_can_layout
    return list(cb_can_layout.BUSES)


def bus_loads(run_dir, buses):
    """Load per bus from this run's traces. Worst-case bit stuffing for every frame (cached
    by frame shape); exact stuffing on the first 2000 frames, scaled (cbtrace is exact but
    slow in Python)."""
    from cbtools.can import cbtrace
    out = {}
    for b in buses:
        path = os.path.join(run_dir, f"{b}.log")
        if not os.path.exists(path):
            continue
        msgs = list(cbtrace.read_log(path))
        if not msgs:
            out[b] = {"frames": 0, "load_worst": 0.0, "load_exact": 0.0}
            continue
        cache = {}
        busy = 0.0
        for msg in msgs:
            key = (msg.is_fd, msg.bitrate_switch, msg.is_extended_id, msg.dlc)
            if key not in cache:
                cache[key] = cbtrace.frame_time_s(msg, exact=False)
            busy += cache[key]
        sample = msgs[:2000]
        ratio = (sum(cbtrace.frame_time_s(m, exact=True) for m in sample)
                 / sum(cbtrace.frame_time_s(m, exact=False) for m in sample))
        dur = cbtrace._duration(msgs)
        out[b] = {"frames": len(msgs), "duration_s": round(dur, 6),
                  "load_worst": round(busy / dur, 6), "load_exact": round(busy * ratio / dur, 6)}
    return out


PROGRESS = re.compile(r"progress t_s=([\d.]+) rtf=([\d.]+) fallen=(\d) com_z=([-\d.]+)"
                      r" mode=(\d+) com_err_xy=([-\d.]+) com_err_z=([-\d.]+) z_ctrl=(\d)")
MODE_NAMES = {0: "KEEP", 1: "IDLE", 2: "GCOMP_HUNG", 3: "GCOMP", 4: "BALANCE", 5: "FAULT",
              6: "DESCENT"}
JOINT_FW = "joint firmware (cb_joint_fw)"
WBC_FW = "wbc firmware (cb_wbc_fw)"
#: scripted deaths (fault kind -> the part that dies)
SCRIPTED_DEATHS = {"wbc_die": WBC_FW, "joint_fw_die": JOINT_FW}
#: issue 21: the WBC that replaces a dead one (wbc_die with restart_after_s); its log is
#: cb_wbc_fw_2.log, its flight record wbc.2.rec
WBC_FW2 = "restarted wbc firmware (cb_wbc_fw_2)"


def _restart_wbc(su, wbc_argv, env, line, result):
    """The emulator holds the lockstep for a new WBC ("rejoin_wait {json}", a scenario's
    wbc_die with restart_after_s): start it, supervised like the first one."""
    result["wbc_restart"] = {"wait": json.loads(line[len("rejoin_wait "):])}
    p = su.start(WBC_FW2, [a for a in wbc_argv if a != "--record-golden"] + ["--restart"], env=env)
    result["wbc_restart"]["pids"] = [q.pid for n, q, *_ in su.parts if n == WBC_FW] + [p.pid]


def _emulator_events(sim, su):
    """The emulator's output lines and the deaths of any part, as they happen: yields
    ("line", bytes) and ("death", None). Waits on the emulator's stdout and every part's
    pidfd at once, so a dead child is seen the moment it exits."""
    import selectors
    sel = selectors.DefaultSelector()
    fd = sim.stdout.fileno()
    os.set_blocking(fd, False)
    sel.register(fd, selectors.EVENT_READ, "out")
    watched = set()
    buf = b""
    while True:
        live = set(su.fds())
        for pfd in watched - live:
            sel.unregister(pfd)
        for pfd in live - watched:
            sel.register(pfd, selectors.EVENT_READ, "pid")
        watched = live
        for key, _ in sel.select(timeout=1.0):
            if key.data == "pid":
                if key.fd in watched:
                    sel.unregister(key.fd)
                    watched.discard(key.fd)
                yield ("death", None)
                continue
            try:
                chunk = os.read(fd, 65536)
            except BlockingIOError:
                continue
            if not chunk:
                if buf:
                    yield ("line", buf)
                sel.close()
                return
            buf += chunk
            *lines, buf = buf.split(b"\n")
            for raw in lines:
                yield ("line", raw)


def _com_err_text(m):
    """Horizontal CoM error (the balance error); the height apart, and only labelled as an
    error when the height is under control (with K_PC,z = 0 the robot sinks a few cm)."""
    xy, z = 100 * float(m.group(6)), 100 * float(m.group(7))
    if m.group(8) == "1":
        return f"CoM error {xy:5.2f} cm horiz, {z:+5.2f} cm height"
    return f"CoM error {xy:5.2f} cm horiz (height uncontrolled, {z:+5.2f} cm)"


def cpu_split(run_dir, done_line):
    """Where a run's CPU time went (s): the emulator, the 34 joint boards, the WBC (each
    reports its own at exit), the rest of the children (CAN recorder, LCM hub and logger), and
    this driver so far."""
    import resource
    out = {}
    m = re.search(r"cpu_s=([\d.]+)", done_line)
    if m:
        out["emulator"] = float(m.group(1))
    for key, log in (("joint_fw", "cb_joint_fw.log"), ("wbc_fw", "cb_wbc_fw.log"),
                     ("wbc_fw_2", "cb_wbc_fw_2.log")):
        try:
            m = re.search(r"cpu_s=([\d.]+)", open(os.path.join(run_dir, log)).read())
        except OSError:
            m = None
        if m:
            out[key] = float(m.group(1))
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    me = resource.getrusage(resource.RUSAGE_SELF)
    out["io_other"] = round(max(ch.ru_utime + ch.ru_stime - sum(out.values()), 0.0), 3)
    out["driver"] = round(me.ru_utime + me.ru_stime, 3)
    return out


def _unlink_buses(buses, ns):
    for b in buses:
        try:
            os.unlink(f"/dev/shm/cb_vbus_{ns + '.' if ns else ''}{b}")
        except FileNotFoundError:
            pass


def _show(path):
    rel = os.path.relpath(path, ROOT)
    return path if rel.startswith("..") else rel


def _claim_buses(args):
    """The CAN buses of this run. An interactive run takes the default names
    (/dev/shm/cb_vbus_<bus>, like vcan0 on a laptop) when no other run holds them; otherwise,
    and always with --isolated/--lean, it gets a private set (CB_CAN_NS=<ns>), so any number of
    runs proceed at once. Returns (namespace or "", held lock file or None)."""
    import fcntl
    if args.can_backend != "vbus":
        return "", None  # SocketCAN: the interfaces named by the user
    if not (args.isolated or args.lean):
        f = shm_segments.open_lock()  # O_NOFOLLOW, this user's regular file only
        if f is None:
            print(f"hil: {shm_segments.LOCK_PATH} is not this user's regular file (a symlink, "
                  "another user's?); this run gets its own CAN buses", flush=True)
            return shm_segments.new_namespace(), None
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return "", f
        except BlockingIOError:
            f.close()
            print("hil: the default CAN buses are in use by another run; this run gets its own",
                  flush=True)
    return shm_segments.new_namespace(), None


def _robot_key(run_dir, interactive):
    """The key the WBC verifies commands with (docs/lcm.md "Command authentication"):
    $CB_ROBOT_KEY if set; the user's robot key for an interactive session (`make cmd` signs
    with it; created like `make key` if absent); else a fresh per-run key, run_dir/robot.key
    (mode 0600), which the scripted operator signs with."""
    from cbtools.hil import cbauth
    if os.environ.get("CB_ROBOT_KEY"):
        path = os.environ["CB_ROBOT_KEY"]
    elif interactive:
        path = cbauth.create_key()[0]
    else:
        path = cbauth.create_key(os.path.join(run_dir, "robot.key"), force=True)[0]
    try:
        cbauth.load_key(path)  # the WBC would refuse it: say so here, not in its log
    except cbauth.KeyError_ as e:
        raise SystemExit(f"hil: {e}")
    return path


def _timing(run_dir):
    """The WBC's loop-timing histogram summary (timing.json, written by cb_wbc_fw at exit)."""
    path = os.path.join(run_dir, "timing.json")
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        return {"wbc_timing": json.load(f)}


def _realtime(run_dir):
    """--realtime: the WBC's loop statistics, from its exit log ("cb_wbc_fw: realtime {json}",
    firmware/apps/wbc_fw_rt.c) with its set-up lines (affinity, mlockall, SCHED_FIFO)."""
    try:
        log = open(os.path.join(run_dir, "cb_wbc_fw.log")).read().splitlines()
    except OSError:
        log = []
    out = {"setup": [ln[len("cb_wbc_fw: realtime: "):] for ln in log
                     if ln.startswith("cb_wbc_fw: realtime: ")]}
    js = [ln for ln in log if ln.startswith("cb_wbc_fw: realtime {")]
    if js:
        out.update(json.loads(js[-1][len("cb_wbc_fw: realtime "):]))
    else:
        out["error"] = "the WBC printed no realtime statistics (cb_wbc_fw.log)"
    return out


def format_realtime(rt):
    """The summary's realtime section in a few lines."""
    if "error" in rt:
        return f"hil: realtime WBC: {rt['error']}"

    def h(x):
        if not x or not x.get("n"):
            return "no samples"
        return (f"p50 {x['p50_us']:.0f} / p99 {x['p99_us']:.0f} / p99.9 {x['p999_us']:.0f} / "
                f"max {x['max_us']:.0f} us")
    return "\n".join([
        f"hil: realtime WBC: {rt['sched']}{' %d' % rt['priority'] if rt['priority'] else ''}, "
        f"CPU {rt['cpu']}{'' if rt['affinity'] else ' (affinity refused)'}, mlockall "
        f"{'yes' if rt['mlockall'] else 'refused'}, {rt['period_us']} us tick",
        f"hil:   wake-up latency {h(rt['wake_latency'])}",
        f"hil:   input wait      {h(rt['input_wait'])}",
        f"hil:   compute         {h(rt['compute'])}",
        f"hil:   overruns {rt['overruns']} of {rt['ticks']} ticks "
        f"({rt['overruns_input_late']} through the emulator's late inputs), "
        f"{rt['skipped_deadlines']} deadlines skipped"])


def _replay(s, run_dir):
    """runs/<ts>/replay.html, the offline 3-D replay (tools/hil/replay.py). A failure here is
    reported but does not change the run's verdict."""
    try:
        from cbtools.hil import replay
        print(f"hil: 3-D replay {_show(replay.write(run_dir, s))} (open it in a browser)")
    except Exception as e:  # noqa: BLE001 - the run itself is done; say what went wrong
        print(f"hil: WARNING: no 3-D replay: {type(e).__name__}: {e}", file=sys.stderr)


def _forward_ctrl_c(sim):
    """Interactive sessions: the first Ctrl-C goes to the emulator, which ends the lockstep
    (the firmware exits 0, truth.bin is complete); its output ends and the run finishes as
    usual. A second Ctrl-C aborts the run (every part stopped)."""
    import signal

    def abort(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    def on_int(signum, frame):
        signal.signal(signal.SIGINT, abort)
        print("\nhil: Ctrl-C: ending the interactive session (summary and replay follow)",
              flush=True)
        sim.send_signal(signal.SIGINT)
    signal.signal(signal.SIGINT, on_int)


#: position-mode gains of the boards for the position-based baseline (issue 14), joint-space
#: N m/rad and N m s/rad at mid range per actuator class (32/25/20/16 mm bore), used unless
#: the scenario gives "board_position_gains": {"kp_Nm_rad": [4], "kd_Nms_rad": [4]}. How they
#: were chosen: docs/comparison.md ("Gains").
POSBAL_BOARD_GAINS = {"kp_Nm_rad": [6000.0, 2000.0, 600.0, 40.0],
                      "kd_Nms_rad": [200.0, 60.0, 20.0, 2.0]}


def board_gain_args(s):
    """cb_joint_fw arguments for the scenario's controller: stiff position servos for the
    position-based baseline, the boards' defaults otherwise."""
    if s.get("controller", "compliant") != "position":
        return []
    g = s.get("board_position_gains", POSBAL_BOARD_GAINS)
    vals = []
    for kp, kd in zip(g["kp_Nm_rad"], g["kd_Nms_rad"]):
        vals += [kp, kd]
    return ["--pos-gains", ",".join(f"{v:g}" for v in vals)]


def _with_controller(args, s, run_dir):
    """--controller / --sim: the scenario with its "controller" / "sim" replaced, written into
    the run dir (the firmware images and the emulator read that copy). Returns (scenario,
    path)."""
    s = dict(s)
    if args.controller:
        s["controller"] = args.controller
    if args.sim:
        s["sim"] = args.sim
    path = os.path.join(run_dir, "scenario.json")
    with open(path, "w") as f:
        json.dump(s, f, indent=1)
    return scen.validate(s, path), path


PIL_IMAGE = {"m7": ("cb_wbc_pil_m7.elf", "mps2-an500", "cortex-m7"),
             "m4f": ("cb_joint_pil_m4f.elf", "mps2-an386", "cortex-m4")}
PIL_PART = "wbc image (qemu_wbc)"
PIL_JOINT_PART = "joint image (qemu_joint)"
PIL_CLOCK_HZ = 400e6  # a Cortex-M7 WBC computer (STM32H7 class), IPC 1 assumed (docs/mcu.md)


def _start_pil(su, run_dir, args, env):
    """--pil: the channel's two FIFOs and QEMU running the WBC board image, owned by the
    supervisor (stopped with the run, on Ctrl-C and when the driver dies). Returns the
    cb_wbc_fw arguments of the bridge."""
    to_image, from_image = (os.path.join(run_dir, n) for n in ("pil_to_image", "pil_from_image"))
    if args.pil == "host":
        image = os.path.join(BIN, "cb_wbc_pil_host")
        argv = [image, to_image, from_image]  # argv[0] is the name, as arg=pil in QEMU
    else:
        elf_name, machine, cpu = PIL_IMAGE[args.pil]
        image = os.environ.get("CB_PIL_ELF") or os.path.join(ROOT, "build", "mcu", elf_name)
        semi = ",".join(["enable=on", "target=native", "arg=pil", "arg=" + to_image,
                         "arg=" + from_image])
        argv = [shutil.which("qemu-system-arm") or "qemu-system-arm", "-M", machine, "-cpu", cpu,
                "-nographic", "-monitor", "none", "-serial", "none", "-icount", "shift=0,sleep=off",
                "-semihosting-config", semi, "-kernel", image]
    part = PIL_JOINT_PART if args.pil == "m4f" else PIL_PART
    if args.pil != "host" and shutil.which("qemu-system-arm") is None:
        raise sup.PartFailed(part, "qemu-system-arm not found",
                             "install it: CB_SETUP_EXTRA=mcu bash tools/setup.sh (make hil PIL=m7 does)")
    if not os.path.exists(image):
        raise sup.PartFailed(part, f"image {_show(image)} missing",
                             "build it: make mcu" if args.pil != "host" else "build it: make all")
    for path in (to_image, from_image):
        if os.path.lexists(path):
            os.unlink(path)
        os.mkfifo(path, 0o600)
    su.start(part, argv, env=env)
    if args.pil == "m4f":
        return ["--pil", run_dir, "--pil-board", args.pil_board]
    return ["--pil", run_dir]


def _pil_figures(run_dir, result):
    """--pil: the image's cost per tick and the channel's (pil.json, written by the bridge)."""
    try:
        with open(os.path.join(run_dir, "pil.json")) as f:
            p = json.load(f)
    except (OSError, ValueError) as e:
        return {"error": f"the bridge wrote no pil.json ({e})"}
    ins = p["insn_per_tick"]
    p["clock_hz"] = PIL_CLOCK_HZ
    p["ipc_assumed"] = 1.0
    if not ins.get("max"):  # the host-built image has no instruction counter
        return p
    p["tick_us_at_clock"] = {k: ins[k] / PIL_CLOCK_HZ * 1e6 if ins[k] is not None else None
                             for k in ("p50", "p99", "max")}
    p["margin_to_1ms"] = 1.0 - ins["max"] / (PIL_CLOCK_HZ * 1e-3)
    if result.get("wall_s") and p.get("ticks"):
        p["wall_per_tick_us_run"] = result["wall_s"] / p["ticks"] * 1e6
    p["rtf"] = result.get("rtf")
    return p


PIL_M4F_HZ = 170e6  # a Cortex-M4F joint board (STM32G4 class), IPC 1 assumed


def _pil_joint_figures(run_dir, result):
    """--pil m4f: the joint image's cost per 200 us tick (pil_joint.json, cb_joint_fw)."""
    try:
        with open(os.path.join(run_dir, "pil_joint.json")) as f:
            p = json.load(f)
    except (OSError, ValueError) as e:
        return {"error": f"cb_joint_fw wrote no pil_joint.json ({e})"}
    ins = p["insn_per_tick"]
    p["clock_hz"] = PIL_M4F_HZ
    p["ipc_assumed"] = 1.0
    if ins.get("max"):
        p["tick_us_at_clock"] = {k: ins[k] / PIL_M4F_HZ * 1e6 if ins[k] is not None else None
                                 for k in ("p50", "p99", "max")}
        p["margin_to_200us"] = 1.0 - ins["max"] / (PIL_M4F_HZ * 200e-6)
    p["rtf"] = result.get("rtf")
    return p


def format_pil(p):
    if "error" in p:
        return f"hil: PIL: {p['error']}"
    if p.get("image") == "joint":
        i, w, t = p["insn_per_tick"], p["tick_wall_us"], p.get("tick_us_at_clock", {})
        return (f"hil: PIL m4f: board {p['board']}, {p['ticks']} ticks in QEMU, instructions/tick "
                f"p50 {i['p50']} p99 {i['p99']} max {i['max']} = {t.get('max', 0):.1f} us max at "
                f"{p['clock_hz'] / 1e6:.0f} MHz, IPC 1 (margin to 200 us "
                f"{100 * p.get('margin_to_200us', 0):.0f} %); overruns {p['overruns']}; tick round "
                f"trip p50 {w['p50']} us; RTF {p['rtf']}")
    i, w, e = p["insn_per_tick"], p["tick_wall_us"], p["echo_wall_us"]
    if "tick_us_at_clock" not in p:
        return (f"hil: PIL (host-built image): {p['ticks']} ticks; tick round trip p50 "
                f"{w['p50']} us, echo p50 {e['p50']} us; RTF {p['rtf']}")
    t = p["tick_us_at_clock"]
    return (f"hil: PIL m7: {p['ticks']} ticks in QEMU, instructions/tick p50 {i['p50']:.0f} p99 "
            f"{i['p99']:.0f} max {i['max']:.0f} (+-{i['bin']:.0f}) = {t['max']:.0f} us max "
            f"at {p['clock_hz'] / 1e6:.0f} MHz, IPC 1 (margin to 1 ms {100 * p['margin_to_1ms']:.0f} %);"
            f" overruns {p['overruns']}; tick round trip p50 {w['p50']} us, echo p50 "
            f"{e['p50']} us; RTF {p['rtf']}")


def run(args):
    s = scen.load(args.scenario)
    interactive = bool(s.get("interactive")) and not args.short  # until Ctrl-C, real time
    args.realtime = args.realtime or interactive
    shm_segments.reclaim_dead()  # segments of runs killed with SIGKILL (issue 21)
    ns, lock = _claim_buses(args)  # noqa: F841  (the lock is held until the process exits)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = args.run_dir or os.path.join(args.runs_dir, f"{stamp}-{s['name']}")
    os.makedirs(run_dir, exist_ok=True)
    shm = f"/cb_hil_{os.getpid()}"
    dur = s["short_duration_s"] if args.short else s["duration_s"]
    print(f"hil: scenario {s['name']} ({s['paper']}), {dur:g} s{' (short)' if args.short else ''}"
          f", output {_show(run_dir)}")
    scen_file = scen.path_of(s["name"]) if not args.scenario.endswith(".json") else args.scenario
    if args.controller or args.sim:
        s, scen_file = _with_controller(args, s, run_dir)
    t0 = time.monotonic()
    result = {"scenario": s["name"], "paper": s["paper"], "short": bool(args.short),
              "controller": s.get("controller", "compliant"), "sim": s.get("sim", "ode"),
              "duration_s": dur, "realtime": bool(args.realtime)}
    if ns:
        result["can_namespace"] = ns
    with sup.Supervisor(run_dir) as su:
        if args.lean:
            url = "memq://"  # telemetry stays inside each process: no hub, no logger
        else:
            url = start_lcm(su, run_dir, args.lcm_url)
        env = {"LCM_DEFAULT_URL": url, "CB_CAN_BACKEND": args.can_backend,
               "CB_RUN_DIR": run_dir, "CB_SHM": shm, "CB_CAN_NS": ns}
        if args.lean:  # campaign runs share the cores: waiting processes sleep, not poll
            env["CB_LS_SPIN"] = os.environ.get("CB_LS_SPIN", "0")
        env["CB_ROBOT_KEY"] = _robot_key(run_dir, interactive)  # issue 11 (cbauth.py)
        result["lcm_url"] = url
        log_path = os.path.join(run_dir, "lcm.log")
        if not args.lean and shutil.which("lcm-logger"):
            # the logger is subscribed once a probe it was sent is in its file (a sleep here
            # lost the start of the log on a loaded machine)
            from cbtools.lcm import cbhub
            cbhub.wait_recording(url, log_path, timeout=60)
        common = ["--shm", shm, "--run-dir", run_dir, "--scenario", scen_file]
        if args.short:
            common.append("--short")
        # CAN traces: one candump -l log per bus, stamped in simulated time
        buses = can_buses()
        if args.can_backend == "vbus":
            _unlink_buses(buses, ns)  # fresh buses for this run
            if ns:
                atexit.register(_unlink_buses, buses, ns)  # a private set leaves nothing behind
        record = not args.lean or args.traces
        if record:
            ready = os.path.join(run_dir, ".can-recorder-ready")
            su.start("can-recorder", [os.path.join(BIN, "cb_vbus_dump"), "-b", args.can_backend,
                                      "-d", run_dir, "-r", ready] + buses, env=env)
            t_wait = time.monotonic()
            while not os.path.exists(ready):
                su.check()
                if time.monotonic() - t_wait > 10:
                    raise sup.PartFailed("can-recorder", "not ready", "cb_vbus_dump.log")
                time.sleep(0.02)
        ideal = ["--ideal-torque"] if s.get("actuation") == "torque" else []
        ideal += board_gain_args(s)
        if args.record_board:
            ideal += ["--record-board", args.record_board]
        if args.pil == "m4f":  # one board is the M4F image (before cb_joint_fw, which opens it)
            ideal += _start_pil(su, run_dir, args, env)
        su.start(JOINT_FW, [os.path.join(BIN, "cb_joint_fw")] + common + ideal, env=env)
        wbc_rec = ["--record-golden"] if args.record_wbc else []
        if args.realtime:  # its own 1 ms tick (firmware/apps/wbc_fw_rt.c)
            wbc_rec.append("--realtime")
            if args.rt_cpu is not None:
                wbc_rec += ["--rt-cpu", str(args.rt_cpu)]
            if args.rt_prio is not None:
                wbc_rec += ["--rt-prio", str(args.rt_prio)]
        if args.pil in ("m7", "host"):
            wbc_rec += _start_pil(su, run_dir, args, env)
        wbc_argv = [os.path.join(BIN, "cb_wbc_fw")] + common + wbc_rec
        su.start(WBC_FW, wbc_argv, env=env)
        for f in s.get("faults", []):
            if f.get("kind") in SCRIPTED_DEATHS:
                su.expect_death(SCRIPTED_DEATHS[f["kind"]])
        emu_faults = []  # the emulator's detections ("fault {json}" lines)
        sim_argv = [os.path.join(BIN, "cbsim")] + common + (["--realtime"] if args.realtime else [])
        if interactive:
            sim_argv.append("--forever")
            print("hil: interactive: balancing until Ctrl-C; push with `make push`, command with"
                  f" `make cmd` (LCM {url})", flush=True)
        if args.view:
            su.start("viewer", [sys.executable, os.path.join(HERE, "view.py"), "--url", url],
                     env=env, essential=False)
        import subprocess
        # the emulator ends the run: its exit is handled below, not by su.check()
        sim = su.start("emulator", sim_argv, env=env, stdout=subprocess.PIPE, essential=False)
        last = None
        if interactive:  # Ctrl-C ends the session like the end of a scripted run
            _forward_ctrl_c(sim)
        for what, raw in _emulator_events(sim, su):
            if what == "death":
                su.check()  # an unscripted death of an essential part stops the run at once
                continue
            line = raw.decode(errors="replace").rstrip()
            if line.startswith("fault {"):
                emu_faults.append(json.loads(line[len("fault "):]))
            elif line.startswith("rejoin_wait {"):
                _restart_wbc(su, wbc_argv, env, line, result)
            elif line.startswith("rejoined {"):
                result["wbc_restart"]["rejoined"] = json.loads(line[len("rejoined "):])
            m = PROGRESS.match(line)
            if m:
                t, rtf = float(m.group(1)), float(m.group(2))
                last = line
                if not args.quiet and (sys.stdout.isatty() or abs(t - round(t)) < 1e-6):
                    pct = 100.0 * t / dur if dur else 100.0
                    mode = MODE_NAMES.get(int(m.group(5)), m.group(5))
                    sup.progress_line(f"hil: t={t:6.2f}/{dur:g} s ({pct:5.1f} %) RTF {rtf:4.2f}"
                                      f"  mode {mode:10s} {_com_err_text(m)}"
                                      f"{'  FALLEN' if m.group(3) == '1' else ''}")
                su.check()  # a dead firmware image stops the run at once
            elif line:
                with open(os.path.join(run_dir, "emulator.out"), "a") as f:
                    f.write(line + "\n")
                if line.startswith("done"):
                    result["emulator_done"] = line
                elif line.startswith(("lockstep_wall_s ", "physics_split_s ")):
                    # docs/performance.md "Lockstep": where the emulator's wall time goes
                    result[line.split()[0]] = {k: float(v) for k, v in
                                               (kv.split("=") for kv in line.split()[1:])}
        rc = sim.wait()
        if interactive and rc == 130:
            rc = 0  # stopped by the user: a normal end of an interactive session
            result["interrupted_by_user"] = True
        if not args.quiet and last:
            sup.progress_line("hil: emulator finished", final=True)
        su.mark_done("emulator")
        result["emulator_done"] = result.get("emulator_done", "")
        m = re.search(r"rtf=([\d.]+)", result["emulator_done"])
        if m:
            result["rtf"] = float(m.group(1))
        if rc != 0:
            # say which part failed: the emulator names a dead peer on stderr
            err = open(os.path.join(run_dir, "emulator.log")).read().strip()
            raise sup.PartFailed("emulator", rc, err.splitlines()[-1] if err else "emulator.log")
        pil_parts = {"m4f": (PIL_JOINT_PART,), None: ()}.get(args.pil, (PIL_PART,))
        restart_parts = (WBC_FW2,) if "wbc_restart" in result else ()
        for part in (JOINT_FW, WBC_FW) + pil_parts + restart_parts:
            su.mark_done(part)
            if su.wait(part, timeout=5) not in (0,) and not su.died_as_scripted(part):
                raise sup.PartFailed(part, "non-zero exit", "see its log in the run folder")
        if not args.lean and shutil.which("lcm-logger"):
            result["lcm_log"] = wait_lcm_log(su, run_dir, log_path, url)
        if record:
            su.mark_done("can-recorder")
        su.stop_all()  # the recorder drains on SIGTERM
    result["bus_load"] = bus_loads(run_dir, buses)
    result["cpu_s"] = cpu_split(run_dir, result.get("emulator_done", ""))
    result["wall_s"] = time.monotonic() - t0
    from cbtools.hil import metrics
    result.update(metrics.evaluate(s, run_dir, short=args.short))
    result.update(_timing(run_dir))
    if args.realtime:
        result["realtime"] = _realtime(run_dir)
    if args.pil == "m4f":
        result["pil"] = _pil_joint_figures(run_dir, result)
    elif args.pil:
        result["pil"] = _pil_figures(run_dir, result)
    from cbtools.hil import fault_report
    result["faults"] = fault_report.block(s, run_dir, emu_faults, result.get("emulator_done", ""),
                                          dur)
    with open(os.path.join(run_dir, "summary.json"), "w") as f:
        json.dump(result, f, indent=1, sort_keys=True)
    if not (args.no_plots or args.lean):
        from cbtools.hil import plots
        plots.render(s, run_dir)
    if not args.lean:
        _replay(s, run_dir)
    print(metrics.format_summary(result))
    if isinstance(result.get("realtime"), dict):  # a lockstep run's is just False
        print(format_realtime(result["realtime"]))
    if args.pil:
        print(format_pil(result["pil"]))
    return 0 if result.get("pass") else 1


def main(argv):
    args = parse_args(argv)
    try:
        if args.list:
            try:
                list_scenarios()
            except BrokenPipeError:  # `run.py --list | head`: the reader has what it wanted
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        s = scen.load(args.scenario)
        if s.get("compare") and not (args.controller or args.lean):  # issue 14: both, one figure
            from cbtools.hil import compare
            compare.run_pair(args.scenario, short=args.short)
            return 0
        return run(args)
    except scen.ScenarioError as e:
        print(f"hil: {e}", file=sys.stderr)
        return 2
    except sup.PartFailed as e:
        print(f"\nhil: FAILED: {e.name} stopped the run ({e.code}): {e.log}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("\nhil: interrupted; all parts stopped", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
