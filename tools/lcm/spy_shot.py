"""Headless check of lcm-spy with the project's types, and the screenshot docs/spy.png.

Starts Xvfb on a free display, a hub on a free loopback port, cb_tlm_demo publishing the CB
channels in real time (and a few commands so CB_CMD / CB_CMD_ACK appear), lcm-spy (Debian
lcm.jar, launched through SpyShot so that decoded viewers for CB_WBC and CB_CMD_ACK are
opened), then captures the screen with `xwd -root | convert xwd:- PNG` twice:
  OUT.png         the channel table alone while the run is live (message counts, Hz, jitter,
                  bandwidth of every channel), taken before any decoded viewer opens;
  OUT_viewer.png  the table beside the decoded CB_JOINTS and CB_CMD_ACK viewers (a decoded viewer of
                  the 1 kHz CB_WBC slows lcm-spy below 1 kHz; its table row still counts it).
The rates printed by lcm-spy are also checked against the nominal ones scaled by the run's
real-time factor, and written beside the picture (OUT.txt). Everything it started is stopped on
exit.

    SPY_CP=<lcm.jar:jchart2d.jar:cblcm_types.jar> python tools/lcm/spy_shot.py DEMO OUT.png
(`make spy-shot` does this.)"""
import os
import subprocess
import sys
import threading
import time

from cbtools.lcm import cbhub
from cbtools.lcm import lcmtypes as cblcm
import lcm  # noqa: E402

ROOT = cbhub.__file__ and os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


VIEWER_DELAY_MS = 16000  # SpyShot opens the viewers this long after lcm-spy starts


def grab(disp, out_png, crop=None):
    xwd = subprocess.run(["xwd", "-root", "-silent", "-display", f":{disp}"],
                         check=True, capture_output=True).stdout
    subprocess.run(["convert", "xwd:-"] + (["-crop", crop, "+repage"] if crop else []) + [out_png],
                   input=xwd, check=True)
    print(f"spy_shot: wrote {out_png} ({os.path.getsize(out_png)} bytes) from display :{disp}")


def free_display():
    for n in range(90, 200):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            return n
    raise RuntimeError("no free X display")


def main():
    demo_bin, out_png = sys.argv[1], sys.argv[2]
    cp = os.environ["SPY_CP"]
    shot_dir = os.path.join(ROOT, "build", "gen", "lcm", "spyshot")
    os.makedirs(shot_dir, exist_ok=True)
    subprocess.run(["javac", "-nowarn", "-cp", cp, "-d", shot_dir,
                    os.path.join(ROOT, "tools", "lcm", "SpyShot.java")], check=True)
    disp = free_display()
    procs = []
    env = dict(os.environ, DISPLAY=f":{disp}")
    xvfb = subprocess.Popen(["Xvfb", f":{disp}", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, preexec_fn=cbhub._die_with_parent)
    procs.append(xvfb)
    hub = cbhub.Hub()
    try:
        for _ in range(100):
            if os.path.exists(f"/tmp/.X11-unix/X{disp}"):
                break
            time.sleep(0.05)
        hub.start()
        hil = demo_bin.endswith("run.py")  # the live HIL run instead of the demo publisher
        argv = ([sys.executable, demo_bin, "--scenario", "interactive", "--realtime", "--quiet",
                 "--no-plots", "--lcm-url", hub.url, "--run-dir", os.path.join(shot_dir, "run")]
                if hil else [demo_bin, "--url", hub.url, "--seconds", "60", "--realtime"])
        demo = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True, preexec_fn=cbhub._die_with_parent)
        procs.append(demo)
        spy = subprocess.Popen(["java", "-Djava.net.preferIPv4Stack=true", "-Xmx256m",
                                "-cp", cp + ":" + shot_dir, "SpyShot", str(VIEWER_DELAY_MS),
                                "CB_JOINTS,CB_CMD_ACK", "--", "-l", hub.url],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               start_new_session=True, preexec_fn=cbhub._die_with_parent)
        procs.append(spy)
        said = {}  # SpyShot's progress lines -> when they came

        def relay():
            for line in iter(spy.stderr.readline, b""):
                text = line.decode(errors="replace").rstrip()
                said[text] = time.monotonic()
                print(text, file=sys.stderr, flush=True)
        threading.Thread(target=relay, daemon=True).start()

        def wait_said(text, timeout_s):
            t_end = time.monotonic() + timeout_s
            while text not in said:
                if time.monotonic() > t_end or spy.poll() is not None:
                    raise SystemExit(f"spy_shot: lcm-spy never said '{text}'")
                time.sleep(0.05)
        # a few commands: one rejected (CoM outside the hull) after arming, so acks show text
        t_spy = time.monotonic()
        lc = lcm.LCM(hub.url)
        wbc = []
        last = {}
        counts, bad = {}, {}
        types = {"CB_WBC": cblcm.wbc_state, "CB_STATE": cblcm.robot_state,
                 "CB_JOINTS": cblcm.joint_status, "CB_TRUTH": cblcm.truth,
                 "CB_CMD": cblcm.command, "CB_CMD_ACK": cblcm.command_ack, "CB_PUSH": cblcm.push,
                 "CB_FAULT": cblcm.fault}

        def on_msg(ch, data):
            # every message decoded by python-lcm, an independent check of lcm-spy's
            # "Undecodable" column (which also counts exceptions of its open viewers)
            counts[ch] = counts.get(ch, 0) + 1
            try:
                m = types[ch].decode(data)
            except Exception:  # noqa: BLE001 - counted and reported
                bad[ch] = bad.get(ch, 0) + 1
                return
            if ch == "CB_WBC":
                last["wbc"] = m
        lc.subscribe(".*", on_msg)
        # read continuously: over tcpq a subscriber that stops reading backs up the hub, and
        # with it every publisher (the rates lcm-spy shows would then be this tool's fault)
        stop = threading.Event()
        reader = threading.Thread(target=lambda: [lc.handle_timeout(20) for _ in iter(stop.is_set, True)],
                                  daemon=True)
        reader.start()
        t_end = time.monotonic() + 30
        while "wbc" not in last and time.monotonic() < t_end:
            time.sleep(0.05)
        wbc = [last["wbc"]] if "wbc" in last else []
        if not wbc:
            raise SystemExit("spy_shot: no CB_WBC within 30 s: the run did not start")
        wait_said("SpyShot: table ready", 60)  # lcm-spy subscribed: it counts from here
        if hil:  # a live push, so CB_PUSH is in the table too (the tool confirms it on truth)
            subprocess.run([sys.executable, os.path.join(ROOT, "tools", "hil", "push.py"),
                            "--at", "chest", "--dir", "back", "--impulse", "10", "--url", hub.url],
                           stdout=sys.stderr, timeout=30)
        # the rates, while live: lcm-spy averages over its last seconds
        t_sim0, t0, n0 = last["wbc"].t_us, time.monotonic(), dict(counts)
        time.sleep(5)
        dt = time.monotonic() - t0
        rtf = (last["wbc"].t_us - t_sim0) * 1e-6 / dt
        rates = {ch: (n - n0.get(ch, 0)) / dt for ch, n in sorted(counts.items())}
        grab(disp, out_png, crop="900x260+0+0")
        load = os.getloadavg()[0]
        with open(os.path.splitext(out_png)[0] + ".txt", "w") as f:
            f.write(f"{os.path.basename(out_png)}: lcm-spy during a live `interactive` run, "
                    f"{time.strftime('%Y-%m-%d %H:%M')}, load average {load:.1f} on "
                    f"{os.cpu_count()} cores\n"
                    f"real-time factor while the picture was taken: {rtf:.2f} "
                    f"(nominal rates x RTF: CB_WBC/CB_STATE {1000 * rtf:.0f} Hz, "
                    f"CB_TRUTH {200 * rtf:.0f} Hz, CB_JOINTS {100 * rtf:.0f} Hz)\n"
                    "rates a python-lcm subscriber on the same hub counted over the same 5 s: "
                    + ", ".join(f"{ch} {r:.0f} Hz" for ch, r in rates.items() if r > 0) + "\n")
        print(f"spy_shot: real-time factor {rtf:.2f} while the table was captured")
        M = cblcm.command
        def latest_t_us():
            return last["wbc"].t_us

        script = [(M.MODE_GCOMP, True, 0, [0, 0, 0]),
                  (M.MODE_BALANCE, False, M.SET_COM, [0.02, 0.0, 0.85]),
                  (M.MODE_KEEP, False, M.SET_COM, [0.30, 0.0, 0.85])]
        if hil:  # the scenario drives the modes; show one signed command the WBC rejects
            time.sleep(3)  # (CoM target outside the feet), through the operator's CLI
            subprocess.run([sys.executable, os.path.join(ROOT, "tools", "hil", "cmd.py"), "com",
                            "0.30", "0.0", "0.85", "--url", hub.url], stdout=sys.stderr,
                           stderr=sys.stderr, timeout=30)
            script = []
        for seq, (mode, arm, mask, com) in enumerate(script, start=1):
            c = M()
            c.t_us, c.seq, c.mode, c.set_mask = latest_t_us(), seq, mode, mask
            c.arm_key = M.ARM_KEY if arm else 0
            c.com_target_w = com
            c.task_link = [-1] * 4
            lc.publish("CB_CMD", c.encode())
            time.sleep(0.3)
        # SpyShot opens the viewers VIEWER_DELAY_MS after its start; let them fill and paint
        wait_said("SpyShot: tiled", VIEWER_DELAY_MS / 1000 + 60)
        time.sleep(4)
        grab(disp, os.path.splitext(out_png)[0] + "_viewer.png")
        with open(os.path.splitext(out_png)[0] + ".txt", "a") as f:
            f.write("messages python-lcm received and decoded during the whole capture: "
                    + ", ".join(f"{ch} {n} ({bad.get(ch, 0)} undecodable)"
                                for ch, n in sorted(counts.items())) + "\n")
    finally:
        if "stop" in locals():
            stop.set()
        for p in reversed(procs):
            cbhub._kill_group(p, 15)
        hub.stop()
    # the WBC's own telemetry counters (pushed into its ring / dropped because the ring was full
    # / published to the hub), written at its exit: where any message of the capture was lost
    log = os.path.join(shot_dir, "run", "cb_wbc_fw.log")
    if os.path.exists(log) and demo_bin.endswith("run.py"):
        stopped = [ln for ln in open(log, errors="replace") if "stopped after" in ln]
        if stopped:
            with open(os.path.splitext(out_png)[0] + ".txt", "a") as f:
                f.write("the WBC's telemetry counters at the end of the run: "
                        + stopped[-1].split("; ", 1)[-1].split("; 0 CAN")[0].strip() + "\n")


if __name__ == "__main__":
    main()
