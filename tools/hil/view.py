#!/usr/bin/env python3
"""Live 3-D view of a running HIL from LCM (CB_TRUTH + CB_WBC), in the browser via meshcat.

    tools/hil/view.py [--url LCM_URL] [--fps 60] [--duration S] [--no-open]
    make hil view                       (next to a REALTIME run, e.g. SCENARIO=interactive)
    make hil run REALTIME=1 VIEW=1      (the run starts it)

Starts its own meshcat-server (127.0.0.1, web page URL printed; stopped at exit, also on
Ctrl-C or when this process is killed), draws the robot from every newest CB_TRUTH (base pose
+ q -> link poses by Pinocchio FK, the URDF's visual geometry), the push force, CoM, CoP
actual and desired, and the contact forces actual and desired (same colours as replay.html).
Frames go out at --fps (default 60) whenever new truth arrived; the achieved frame rate is
printed every 5 s.
"""
import argparse
import ctypes
import os
import re
import select
import signal
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import live  # noqa: E402
import replay  # noqa: E402

CONTACT_N_PER_M, PUSH_N_PER_M = replay.CONTACT_N_PER_M, replay.PUSH_N_PER_M


def _child_setup():
    os.setpgrp()
    try:
        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def start_server():
    """meshcat-server as our child: (proc, zmq_url, web_url)."""
    p = subprocess.Popen([sys.executable, "-u", "-m", "meshcat.servers.zmqserver"],
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                         preexec_fn=_child_setup)
    zmq = web = None
    deadline = time.monotonic() + 20
    while (zmq is None or web is None) and time.monotonic() < deadline:
        if p.poll() is not None:
            raise RuntimeError("meshcat-server exited at start")
        r, _, _ = select.select([p.stdout], [], [], 0.5)
        if r:
            line = p.stdout.readline().decode().strip()
            m = re.match(r"^zmq_url=(.*)$", line)
            zmq = m.group(1) if m else zmq
            m = re.match(r"^web_url=(.*)$", line)
            web = m.group(1) if m else web
    if zmq is None or web is None:
        stop_server(p)
        raise RuntimeError("meshcat-server did not report its URLs within 20 s")
    return p, zmq, web


def stop_server(p):
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=3)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


def arrow_matrix(p, f, scale):
    """Transform of a unit cylinder along +y (meshcat's) into an arrow from p along f."""
    L = float(np.linalg.norm(f)) / scale
    M = np.eye(4)
    if not L > 0.005:
        M[:3, :3] *= 1e-6
        return M
    y = np.asarray(f, float) / np.linalg.norm(f)
    a = np.array([1.0, 0, 0]) if abs(y[0]) < 0.9 else np.array([0, 0, 1.0])
    x = np.cross(y, a)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    M[:3, 0], M[:3, 1], M[:3, 2] = x, y * L, z
    M[:3, 3] = np.asarray(p, float) + 0.5 * L * y
    return M


class View:
    def __init__(self, vis, kin):
        import meshcat.geometry as g
        import meshcat.transformations as tf
        self.vis, self.kin, self.tf = vis, kin, tf
        for go in kin.visual.geometryObjects:
            geo, kind = go.geometry, type(go.geometry).__name__
            rgba = go.meshColor
            mat = g.MeshLambertMaterial(color=int(rgba[0] * 255) << 16 | int(rgba[1] * 255) << 8
                                        | int(rgba[2] * 255))
            M = go.placement.homogeneous.copy()
            if kind == "Box":
                obj = g.Box(list(2.0 * geo.halfSide))
            elif kind == "Cylinder":
                obj = g.Cylinder(2.0 * geo.halfLength, geo.radius)
                M = M @ tf.rotation_matrix(np.pi / 2, [1, 0, 0])
            elif kind == "Sphere":
                obj = g.Sphere(geo.radius)
            else:
                continue
            node = vis["robot"][kin.model.names[go.parentJoint]][go.name]
            node.set_object(obj, mat)
            node.set_transform(M)
        vis["terrain/ground"].set_object(g.Box([8.0, 8.0, 0.02]),
                                         g.MeshLambertMaterial(color=0xb8b8b0))
        vis["terrain/ground"].set_transform(tf.translation_matrix([0, 0, -0.01]))
        vis["Grid"].set_property("visible", False)
        for name, color, r in (("com", 0xffd000, 0.03), ("com_ground", 0xffd000, 0.015),
                               ("cop", 0x20c040, 0.014), ("cop_des", 0x3070ff, 0.014)):
            vis["markers"][name].set_object(g.Sphere(r), g.MeshBasicMaterial(color=color))
        self.arrows = {"push": 0xff2020}
        self.arrows.update({f"f_act_{i}": 0x20c040 for i in range(8)})
        self.arrows.update({f"f_des_{i}": 0x3070ff for i in range(8)})
        for name, color in self.arrows.items():
            vis["arrows"][name].set_object(g.Cylinder(1.0, 0.006),
                                           g.MeshBasicMaterial(color=color))
            vis["arrows"][name].set_transform(arrow_matrix([0, 0, 0], [0, 0, 0], 1.0))
        self.names = [kin.model.names[j] for j in range(1, kin.model.njoints)]

    def draw(self, t, w):
        kin, tf, vis = self.kin, self.tf, self.vis
        kin.update(kin.config(t.base_pos_w, t.base_quat_wb, t.q_rad))
        for j, name in enumerate(self.names, start=1):
            vis["robot"][name].set_transform(kin.data.oMi[j].homogeneous)
        corners = kin.corners()
        zg = float(np.mean(corners[:, 2]))
        vis["markers/com"].set_transform(tf.translation_matrix(t.com_w))
        vis["markers/com_ground"].set_transform(tf.translation_matrix([t.com_w[0], t.com_w[1], zg]))
        cop = np.asarray(t.cop_w, float)
        vis["markers/cop"].set_transform(tf.translation_matrix(cop) if np.isfinite(cop).all()
                                         else arrow_matrix([0, 0, 0], [0, 0, 0], 1.0))
        if w is not None and w.mode in (3, 4):
            vis["markers/cop_des"].set_transform(tf.translation_matrix(w.cop_des_w))
        f = np.asarray(t.ext_force_N, float)
        vis["arrows/push"].set_transform(
            arrow_matrix(np.asarray(t.ext_point_w) - f / PUSH_N_PER_M, f, PUSH_N_PER_M)
            if t.push_active else arrow_matrix([0, 0, 0], [0, 0, 0], 1.0))
        for i in range(8):
            vis["arrows"][f"f_act_{i}"].set_transform(
                arrow_matrix(corners[i], t.contact_force_N[i], CONTACT_N_PER_M))
            if w is not None:
                on = w.mode in (3, 4) and w.contact_active[i]
                fd = -np.asarray(w.f_S_des_N[i]) if on else np.zeros(3)
                p = np.asarray(w.contact_pos_w[i]) + [0.012, 0, 0]
                vis["arrows"][f"f_des_{i}"].set_transform(arrow_matrix(p, fd, CONTACT_N_PER_M))


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--url", default=None, help="LCM URL (default $LCM_DEFAULT_URL or 7700 hub)")
    ap.add_argument("--fps", type=float, default=60.0)
    ap.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    ap.add_argument("--no-open", action="store_true", help="do not open a browser")
    a = ap.parse_args(argv)
    if not (1.0 <= a.fps <= 240.0):
        print("view: --fps must be within 1..240", file=sys.stderr)
        return 2
    try:
        lc = live.connect(a.url)
    except live.LiveError as e:
        print(f"view: {e}", file=sys.stderr)
        return 2
    from cblcm import truth, wbc_state
    import meshcat
    newest = {"t": None, "w": None, "n": 0}

    def on_truth(ch, data):
        newest["t"] = truth.decode(data)
        newest["n"] += 1

    def on_wbc(ch, data):
        newest["w"] = wbc_state.decode(data)
    lc.subscribe("CB_TRUTH", on_truth)
    lc.subscribe("CB_WBC", on_wbc)
    server, zmq_url, web_url = start_server()
    def on_term(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, on_term)  # the run's supervisor stops us with SIGTERM
    try:
        vis = meshcat.Visualizer(zmq_url=zmq_url)
        view = View(vis, replay.Kin())
        print(f"view: open {web_url} (live CB_TRUTH from {live.url_of(a.url)}); Ctrl-C stops",
              flush=True)
        if not a.no_open and os.environ.get("DISPLAY"):
            subprocess.Popen(["xdg-open", web_url], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        period, t_end = 1.0 / a.fps, (time.monotonic() + a.duration if a.duration else None)
        frames, shown, t_rep, next_frame = 0, None, time.monotonic(), time.monotonic()
        while t_end is None or time.monotonic() < t_end:
            r, _, _ = select.select([lc.fileno()], [], [], max(0.0, next_frame - time.monotonic()))
            if r:
                lc.handle()
            if time.monotonic() < next_frame:
                continue
            next_frame += period
            if next_frame < time.monotonic():  # fell behind: no catch-up burst
                next_frame = time.monotonic() + period
            if newest["t"] is not None and newest["n"] != shown:
                shown = newest["n"]
                view.draw(newest["t"], newest["w"])
                frames += 1
            now = time.monotonic()
            if now - t_rep >= 5.0:
                sim = newest["t"].t_us * 1e-6 if newest["t"] is not None else float("nan")
                print(f"view: {frames / (now - t_rep):5.1f} frames/s, sim t = {sim:.2f} s",
                      flush=True)
                frames, t_rep = 0, now
    except KeyboardInterrupt:
        pass
    finally:
        stop_server(server)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
