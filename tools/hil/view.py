"""Live 3-D view of a running HIL from LCM (CB_TRUTH + CB_WBC), in the browser.

    tools/hil/view.py [--url LCM_URL] [--port 7010] [--fps 60] [--scenario NAME]
                      [--duration S] [--no-open]
    make hil view                       (next to a REALTIME run, e.g. SCENARIO=interactive)
    make hil run REALTIME=1 VIEW=1      (the run starts it)

The page is the replay's (tools/hil/replay.py: meshcat's three.js viewer, same scene, colours
and markers), served on 127.0.0.1:PORT; this process subscribes CB_TRUTH and CB_WBC and
streams the newest state to it over a websocket, one binary frame (replay.FRAME_KEYS) per
draw, at up to --fps whenever new truth arrived. Why not meshcat-server: it handles about
700-1200 commands/s on this machine (measured, one set_transform = 0.84 ms), i.e. 12-14 frames/s
for the ~60 objects of a frame; one message per frame has no such limit. Frames sent per
second are printed every 5 s; the page logs what it draws (CB_LIVE_FPS) to its console.
"""
import argparse
import os
import signal
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
from cbtools.hil import live
from cbtools.hil import replay


def state_of(t, w):
    """replay.frame_of state from a CB_TRUTH (and CB_WBC) message."""
    st = {"t": t.t_us * 1e-6, "base_pos": t.base_pos_w, "base_quat_wxyz": t.base_quat_wb,
          "q": t.q_rad, "com": t.com_w, "cop": t.cop_w,
          "corner_fz": [f[2] for f in t.contact_force_N], "hand": None, "wbc": None,
          "push": (t.ext_point_w, t.ext_force_N) if t.push_active else None}
    if w is not None and w.mode in (3, 4):
        st["wbc"] = {"cop_des": w.cop_des_w, "contact_active": w.contact_active,
                     "contact_pos": w.contact_pos_w, "f_S": w.f_S_des_N}
    return st


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--url", default=None, help="LCM URL (default $LCM_DEFAULT_URL or 7700 hub)")
    ap.add_argument("--port", type=int, default=7010, help="web page port (127.0.0.1)")
    ap.add_argument("--fps", type=float, default=60.0)
    ap.add_argument("--scenario", default=None, help="scenario name, for its terrain")
    ap.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    ap.add_argument("--no-open", action="store_true", help="do not open a browser")
    a = ap.parse_args(argv)
    if not (1.0 <= a.fps <= 240.0):
        print("view: --fps must be within 1..240", file=sys.stderr)
        return 2
    scenario = None
    if a.scenario:
        from cbtools.hil import scenario as scen
        try:
            scenario = scen.load(a.scenario)
        except scen.ScenarioError as e:
            print(f"view: {e}", file=sys.stderr)
            return 2
    try:
        lc = live.connect(a.url)
    except live.LiveError as e:
        print(f"view: {e}", file=sys.stderr)
        return 2
    import tornado.ioloop
    import tornado.web
    import tornado.websocket
    from cbtools.lcm.lcmtypes import truth, wbc_state
    kin = replay.Kin()
    rest = {"t": 0.0, "base_pos": [0, 0, 0.8], "base_quat_wxyz": [1, 0, 0, 0],
            "q": np.zeros(34), "com": [0, 0, 0.8], "cop": [np.nan] * 3, "corner_fz": np.zeros(8)}
    fr0 = {k: v[None].astype(np.float32) if v.ndim else v.reshape(1).astype(np.float32)
           for k, v in replay.frame_of(kin, rest).items()}
    html = replay.page(kin, scenario, fr0, (scenario or {}).get("name", "HIL"), live_ws="/frames")
    clients = set()
    newest = {"truth": None, "wbc": None, "n": 0, "shown": 0, "sent": 0}

    class Page(tornado.web.RequestHandler):
        def get(self):
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.write(html)

    class Frames(tornado.websocket.WebSocketHandler):
        def open(self):
            clients.add(self)

        def on_close(self):
            clients.discard(self)

    app = tornado.web.Application([(r"/", Page), (r"/frames", Frames)])
    try:
        server = app.listen(a.port, address="127.0.0.1")
    except OSError as e:
        print(f"view: cannot listen on 127.0.0.1:{a.port} ({e}); pick another --port",
              file=sys.stderr)
        return 2
    loop = tornado.ioloop.IOLoop.current()
    lc.subscribe("CB_TRUTH", lambda ch, d: newest.update(truth=d, n=newest["n"] + 1))
    lc.subscribe("CB_WBC", lambda ch, d: newest.update(wbc=d))  # decoded per frame only
    loop.add_handler(lc.fileno(), lambda fd, ev: lc.handle(), tornado.ioloop.IOLoop.READ)

    def draw():
        if newest["truth"] is None or newest["n"] == newest["shown"] or not clients:
            return
        newest["shown"] = newest["n"]
        t = truth.decode(newest["truth"])
        w = wbc_state.decode(newest["wbc"]) if newest["wbc"] is not None else None
        msg = replay.frame_bytes(replay.frame_of(kin, state_of(t, w)))
        for c in list(clients):
            try:
                c.write_message(msg, binary=True)
            except tornado.websocket.WebSocketClosedError:
                clients.discard(c)
        newest["sent"] += 1

    t_rep = [time.monotonic(), 0]

    def report():
        now = time.monotonic()
        n = newest["sent"] - t_rep[1]
        sim = truth.decode(newest["truth"]).t_us * 1e-6 if newest["truth"] else float("nan")
        print(f"view: {n / (now - t_rep[0]):5.1f} frames/s to {len(clients)} page(s), "
              f"sim t = {sim:.2f} s", flush=True)
        t_rep[:] = [now, newest["sent"]]
    tornado.ioloop.PeriodicCallback(draw, 1000.0 / a.fps).start()
    tornado.ioloop.PeriodicCallback(report, 5000.0).start()
    if a.duration:
        loop.call_later(a.duration, loop.stop)

    def on_signal(signum, frame):
        loop.add_callback_from_signal(loop.stop)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)  # the run's supervisor stops us with SIGTERM
    web = f"http://127.0.0.1:{a.port}/"
    print(f"view: open {web} (live CB_TRUTH from {live.url_of(a.url)}); Ctrl-C stops",
          flush=True)
    if not a.no_open and os.environ.get("DISPLAY"):
        subprocess.Popen(["xdg-open", web], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        loop.start()
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
