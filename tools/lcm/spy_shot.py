"""Headless check of lcm-spy with the project's types, and the screenshot docs/spy.png.

Starts Xvfb on a free display, a hub on a free loopback port, cb_tlm_demo publishing the CB
channels in real time (and a few commands so CB_CMD / CB_CMD_ACK appear), lcm-spy (Debian
lcm.jar, launched through SpyShot so that decoded viewers for CB_WBC and CB_CMD_ACK are
opened), then captures the root window with `xwd -root | convert xwd:- PNG`. Everything it
started is stopped on exit.

    SPY_CP=<lcm.jar:jchart2d.jar:cblcm_types.jar> python tools/lcm/spy_shot.py DEMO OUT.png
(`make spy-shot` does this.)"""
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cbhub  # noqa: E402
import cblog  # noqa: E402
import cblcm  # noqa: E402
import lcm  # noqa: E402

ROOT = cbhub.__file__ and os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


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
        argv = ([sys.executable, demo_bin, "--scenario", "push_back", "--realtime", "--quiet",
                 "--no-plots", "--lcm-url", hub.url, "--run-dir", os.path.join(shot_dir, "run")]
                if hil else [demo_bin, "--url", hub.url, "--seconds", "60", "--realtime"])
        demo = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True, preexec_fn=cbhub._die_with_parent)
        procs.append(demo)
        spy = subprocess.Popen(["java", "-Djava.net.preferIPv4Stack=true", "-Xmx256m",
                                "-cp", cp + ":" + shot_dir, "SpyShot", "6000",
                                "CB_WBC,CB_CMD_ACK", "--", "-l", hub.url],
                               env=env, stdout=subprocess.DEVNULL, stderr=sys.stderr,
                               start_new_session=True, preexec_fn=cbhub._die_with_parent)
        procs.append(spy)
        # a few commands: one rejected (CoM outside the hull) after arming, so acks show text
        lc = lcm.LCM(hub.url)
        wbc = []
        lc.subscribe("CB_WBC", lambda c, d: wbc.append(cblcm.wbc_state.decode(d)))
        t_end = time.monotonic() + 10
        while not wbc and time.monotonic() < t_end:
            lc.handle_timeout(50)
        time.sleep(2)
        M = cblcm.command
        def latest_t_us():
            while lc.handle_timeout(0) > 0:  # one message per call: drain the backlog
                pass
            return wbc[-1].t_us

        script = [(M.MODE_GCOMP, True, 0, [0, 0, 0]),
                  (M.MODE_BALANCE, False, M.SET_COM, [0.02, 0.0, 0.85]),
                  (M.MODE_KEEP, False, M.SET_COM, [0.30, 0.0, 0.85])]
        if hil:  # the scenario drives the modes; only show a rejected command and its ack
            time.sleep(3)
            script = script[2:]
        for seq, (mode, arm, mask, com) in enumerate(script, start=1000 if hil else 1):
            c = M()
            c.t_us, c.seq, c.mode, c.set_mask = latest_t_us(), seq, mode, mask
            c.arm_key = M.ARM_KEY if arm else 0
            c.com_target_w = com
            c.task_link = [-1] * 4
            lc.publish("CB_CMD", c.encode())
            time.sleep(0.3)
        time.sleep(8)  # SpyShot opens the viewers 6 s after start; let them fill
        xwd = subprocess.run(["xwd", "-root", "-silent", "-display", f":{disp}"],
                             check=True, capture_output=True).stdout
        subprocess.run(["convert", "xwd:-", out_png], input=xwd, check=True)
        print(f"spy_shot: wrote {out_png} ({os.path.getsize(out_png)} bytes) from display :{disp}")
    finally:
        for p in reversed(procs):
            cbhub._kill_group(p, 15)
        hub.stop()


if __name__ == "__main__":
    main()
