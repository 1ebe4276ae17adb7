#!/usr/bin/env python3
"""3-D replay of a HIL run: runs/<ts>/replay.html, one self-contained offline page.

The robot comes from the emulator's truth (truth.bin: base pose + q -> every link pose by
Pinocchio forward kinematics of proto/model/cb.urdf, drawn with the URDF's visual geometry),
the WBC's side from its flight recorder (wbc.rec). The page holds meshcat's viewer
(three.js, inlined: no network) and a small player: time slider, play at 1x, 0.25x, 0.1x.

Drawn: ground and terrain (slope, block), the robot, push forces (red) and spring hands
(magenta, hand point -> target) as arrows, the CoM (yellow) and its ground projection, the
measured CoP (green) and the WBC's desired CoP (blue), the support polygon (hull of the sole
corners carrying load), the contact forces at the sole corners: actual (truth, green) and
desired (WBC: the ground reaction -f_S it asks for, blue). Arrows: 1 mm per N (contacts), 2 mm per N (pushes).

    tools/hil/replay.py RUN_DIR [--hz 40] [--out FILE]
    import replay; replay.write(run_dir, scenario)      # what tools/hil/run.py calls

Subsampled to --hz (default 40 Hz; about 60 kB per simulated second plus 0.85 MB of viewer).
"""
import argparse
import base64
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
URDF = os.path.join(ROOT, "proto", "model", "cb.urdf")
ACTUATORS = os.path.join(ROOT, "proto", "model", "cb_actuators.json")

CONTACT_N_PER_M = 1000.0  # arrow length scale, contacts: 1 mm / N
PUSH_N_PER_M = 500.0      # pushes: 2 mm / N


class ReplayError(RuntimeError):
    pass


# ---- inputs ----------------------------------------------------------------------------------
def load_truth(run_dir):
    """truth.bin as {column: array} through its one reader, metrics.Truth."""
    from cbtools.hil import metrics
    try:
        tr = metrics.Truth(run_dir)
    except metrics.Unevaluable as e:
        raise ReplayError(f"{run_dir}: {e} (did the emulator run?)") from None
    return {name: tr[name] for name in tr.cols}


def load_wbc_rec(run_dir):
    """(t_s, cop_des_w, com_des_w, f_S_des_N, contact_pos_w, contact_active) from wbc.rec
    (u32 little-endian length + LCM-encoded cblcm.wbc_state), or None."""
    from cbtools.hil import records
    rows = [(m.t_us * 1e-6, m.cop_des_w, m.com_des_w, m.f_S_des_N, m.contact_pos_w,
             m.contact_active, m.mode) for m in records.messages(run_dir, strict=True)]
    if not rows:
        return None
    return {"t_s": np.array([r[0] for r in rows]),
            "cop_des_w": np.array([r[1] for r in rows], float),
            "com_des_w": np.array([r[2] for r in rows], float),
            "f_S_des_N": np.array([r[3] for r in rows], float),
            "contact_pos_w": np.array([r[4] for r in rows], float),
            "contact_active": np.array([r[5] for r in rows], int),
            "mode": np.array([r[6] for r in rows], int)}


def pushes_of(run_dir, scenario):
    """Every push of the run: the scenario's and the live ones (live_pushes.jsonl)."""
    out = []
    for p in (scenario or {}).get("pushes", []):
        out.append({"link": p["link"], "point_m": p["point_m"], "force_N": p["force_N"],
                    "t_s": p["t_s"], "duration_s": p["duration_s"],
                    "profile": p.get("profile", "step")})
    live = os.path.join(run_dir, "live_pushes.jsonl")
    if os.path.exists(live):
        for line in open(live):
            if line.strip():
                p = json.loads(line)
                out.append({"link": p["link_name"], "point_m": p["point_m"],
                            "force_N": p["force_N"], "t_s": p["t_s"],
                            "duration_s": p["duration_s"], "profile": p["profile"]})
    return out


def push_force(p, t):
    if not (p["t_s"] <= t < p["t_s"] + p["duration_s"]):
        return 0.0
    if p["profile"] == "half_sine":
        return float(np.sin(np.pi * (t - p["t_s"]) / p["duration_s"]))
    return 1.0


# ---- kinematics ------------------------------------------------------------------------------
class Kin:
    """Pinocchio model of cb.urdf with a free-flyer base; truth q (firmware joint order)
    -> Pinocchio configuration."""

    def __init__(self):
        import pinocchio as pin
        self.pin = pin
        self.model, self.visual = pin.buildModelsFromUrdf(
            URDF, root_joint=pin.JointModelFreeFlyer(), geometry_types=pin.GeometryType.VISUAL)
        self.data = self.model.createData()
        act = json.load(open(ACTUATORS))
        names = [a["joint"] for a in act["actuators"]]  # firmware order
        self.idx_q = [self.model.joints[self.model.getJointId(n)].idx_q for n in names]
        self.contacts = act["contacts"]
        self.frame = {c["link"]: self.model.getFrameId(c["link"]) for c in self.contacts}

    def config(self, base_pos, base_quat_wxyz, q_fw):
        q = np.zeros(self.model.nq)
        q[0:3] = base_pos
        w, x, y, z = base_quat_wxyz
        q[3:7] = (x, y, z, w)
        q[self.idx_q] = q_fw
        return q

    def update(self, q):
        self.pin.forwardKinematics(self.model, self.data, q)
        self.pin.updateFramePlacements(self.model, self.data)

    def joint_poses(self):
        """[(pos[3], quat xyzw[4])] of joints 1..njoints-1 (the link frames)."""
        out = []
        for j in range(1, self.model.njoints):
            M = self.data.oMi[j]
            out.append((M.translation.copy(), self.pin.Quaternion(M.rotation).coeffs().copy()))
        return out

    def link_point(self, link, p_l):
        M = self.data.oMf[self.model.getFrameId(link)]
        return M.act(np.asarray(p_l, float))

    def corners(self):
        return np.array([self.data.oMf[self.frame[c["link"]]].act(np.array(c["pos_m"]))
                         for c in self.contacts])


def hull2d(pts):
    """Convex hull (counter-clockwise) of 2-D points: the one the metrics judge the CoP on."""
    from cbtools.hil import metrics  # tools/hil, beside this file
    return [tuple(v) for v in metrics.hull_ccw(np.asarray(pts, float))]


# ---- scene (meshcat commands) ----------------------------------------------------------------
def _scene_commands(kin, scenario):
    import umsgpack
    import meshcat.geometry as g
    from meshcat.commands import SetObject, SetTransform, SetProperty
    from meshcat.path import Path
    import meshcat.transformations as tf
    cmds = []

    def emit(c):
        cmds.append(base64.b64encode(umsgpack.packb(c.lower())).decode())

    def P(*parts):
        return Path(tuple(parts))
    joint_names = [kin.model.names[j] for j in range(1, kin.model.njoints)]
    for go in kin.visual.geometryObjects:
        geo = go.geometry
        kind = type(geo).__name__
        rgba = go.meshColor
        color = int(rgba[0] * 255) << 16 | int(rgba[1] * 255) << 8 | int(rgba[2] * 255)
        M = go.placement.homogeneous.copy()
        if kind == "Box":
            mg = g.Box(list(2.0 * geo.halfSide))
        elif kind == "Cylinder":
            mg = g.Cylinder(2.0 * geo.halfLength, geo.radius)
            M = M @ tf.rotation_matrix(np.pi / 2, [1, 0, 0])  # meshcat cylinders lie along y
        elif kind == "Sphere":
            mg = g.Sphere(geo.radius)
        else:
            continue
        path = P("robot", kin.model.names[go.parentJoint], go.name)
        emit(SetObject(mg, g.MeshLambertMaterial(color=color), path))
        emit(SetTransform(M, path))
    # ground and terrain
    gr = (scenario or {}).get("ground", {}) or {}
    slope = np.deg2rad(gr.get("slope_deg", 0.0))
    Mg = tf.rotation_matrix(-slope, [0, 1, 0]) @ tf.translation_matrix([0, 0, -0.01])
    emit(SetObject(g.Box([8.0, 8.0, 0.02]), g.MeshLambertMaterial(color=0xb8b8b0),
                   P("terrain", "ground")))
    emit(SetTransform(Mg, P("terrain", "ground")))
    if "block" in gr:
        b = gr["block"]
        emit(SetObject(g.Box(b["size_m"]), g.MeshLambertMaterial(color=0x8a7a60),
                       P("terrain", "block")))
        emit(SetTransform(tf.translation_matrix(b["center_m"]), P("terrain", "block")))
    emit(SetProperty("visible", False, P("Grid")))
    return cmds, joint_names


# ---- frames ----------------------------------------------------------------------------------
# One frame = these arrays (float32), in this order; the live view (view.py) streams exactly
# this layout, one binary websocket message per frame.
FRAME_KEYS = ("t", "links", "com", "cop", "cop_des", "push", "hand", "corner", "fz", "f_des",
              "poly")


def frame_of(kin, st):
    """One frame from a state dict: t, base_pos, base_quat_wxyz, q (firmware order), com,
    cop (NaN if none), corner_fz[8], push (point, force) or None, hand (point, target) or
    None, wbc (dict cop_des, contact_active[8], contact_pos[8][3], f_S[8][3]) or None."""
    nj = kin.model.njoints - 1
    kin.update(kin.config(st["base_pos"], st["base_quat_wxyz"], st["q"]))
    fr = {"t": np.array([st["t"]]), "links": np.zeros((nj, 7)),
          "com": np.asarray(st["com"], float), "cop": np.full(3, np.nan),
          "cop_des": np.full(3, np.nan), "push": np.zeros(6), "hand": np.zeros(6),
          "fz": np.asarray(st["corner_fz"], float), "f_des": np.zeros((8, 6)),
          "poly": np.full((8, 3), np.nan)}
    for j, (p, qx) in enumerate(kin.joint_poses()):
        fr["links"][j, :3], fr["links"][j, 3:] = p, qx
    c = kin.corners()
    fr["corner"] = c
    if fr["fz"].sum() > 1.0:
        fr["cop"] = np.asarray(st["cop"], float)
    loaded = [tuple(c[m, :2]) for m in range(8) if fr["fz"][m] > 1.0]
    zg = float(np.mean(c[:, 2]))
    for m, v in enumerate((hull2d(loaded) if loaded else [])[:8]):
        fr["poly"][m] = (v[0], v[1], zg + 0.002)
    if st.get("push") is not None:
        fr["push"][:3], fr["push"][3:] = st["push"]
    if st.get("hand") is not None:
        fr["hand"][:3], fr["hand"][3:] = st["hand"]
    w = st.get("wbc")
    if w is not None:
        fr["cop_des"] = np.asarray(w["cop_des"], float)
        for m in range(8):
            if w["contact_active"][m]:
                # f_S is what the robot applies to the ground (27): the ground reaction it
                # asks for is -f_S, comparable with the truth's
                fr["f_des"][m, :3] = w["contact_pos"][m]
                fr["f_des"][m, 3:] = -np.asarray(w["f_S"][m], float)
    return fr


def frame_bytes(fr):
    return b"".join(np.ascontiguousarray(fr[k], np.float32).tobytes() for k in FRAME_KEYS)


def build_frames(run_dir, scenario, hz):
    tr = load_truth(run_dir)
    wbc = load_wbc_rec(run_dir)
    kin = Kin()
    t_all = tr["t_s"]
    dt = max(1.0 / hz, float(np.median(np.diff(t_all))) if len(t_all) > 1 else 1.0 / hz)
    sel, nxt = [], t_all[0]
    for i, t in enumerate(t_all):
        if t >= nxt - 1e-9:
            sel.append(i)
            nxt = t + dt
    if sel[-1] != len(t_all) - 1:
        sel.append(len(t_all) - 1)
    pushes = pushes_of(run_dir, scenario)
    has_hand = bool((scenario or {}).get("hands"))
    frames = []
    for i in sel:
        t = t_all[i]
        st = {"t": t, "base_pos": tr["base_pos_w"][i], "base_quat_wxyz": tr["base_quat_w"][i],
              "q": tr["q_rad"][i], "com": tr["com_w"][i], "cop": tr["cop_w"][i],
              "corner_fz": tr["corner_fz_N"][i], "push": None, "wbc": None,
              "hand": (tr["hand_point_w"][i], tr["hand_target_w"][i]) if has_hand else None}
        kin.update(kin.config(st["base_pos"], st["base_quat_wxyz"], st["q"]))
        for p in pushes:
            s = push_force(p, t)
            if s != 0.0:
                st["push"] = (kin.link_point(p["link"], p["point_m"]),
                              s * np.asarray(p["force_N"], float))
                break
        if wbc is not None:
            w = min(np.searchsorted(wbc["t_s"], t - 1e-9), len(wbc["t_s"]) - 1)
            if wbc["mode"][w] in (3, 4):  # GCOMP / BALANCE: the controller is actuating
                st["wbc"] = {"cop_des": wbc["cop_des_w"][w],
                             "contact_active": wbc["contact_active"][w],
                             "contact_pos": wbc["contact_pos_w"][w], "f_S": wbc["f_S_des_N"][w]}
        frames.append(frame_of(kin, st))
    return kin, {k: np.stack([f[k] for f in frames]).astype(np.float32) for k in FRAME_KEYS}


def _b64(a):
    return base64.b64encode(np.ascontiguousarray(a, np.float32).tobytes()).decode()


def page(kin, scenario, fr, title, live_ws=None):
    """The HTML page: the scene, the frames (fr: FRAME_KEYS -> stacked float32 arrays) and
    the player; live_ws: a websocket path streaming frames instead (view.py)."""
    import meshcat
    cmds, joint_names = _scene_commands(kin, scenario)
    js = open(os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist",
                           "main.min.js")).read()
    data = {k: _b64(v) for k, v in fr.items()}
    meta = {"n_frames": int(len(fr["t"])), "joints": joint_names, "title": title,
            "contact_n_per_m": CONTACT_N_PER_M, "push_n_per_m": PUSH_N_PER_M,
            "keys": list(FRAME_KEYS), "live_ws": live_ws}
    return (PAGE.replace("@@MESHCAT_JS@@", js.replace("</script", "<\\/script"))
            .replace("@@COMMANDS@@", json.dumps(cmds))
            .replace("@@DATA@@", json.dumps(data))
            .replace("@@META@@", json.dumps(meta)))


def write(run_dir, scenario=None, hz=40.0, out=None):
    """Write run_dir/replay.html (or out); returns its path."""
    if scenario is None:
        summ = os.path.join(run_dir, "summary.json")
        name = json.load(open(summ)).get("scenario") if os.path.exists(summ) else None
        if name:
            from cbtools.hil import scenario as scen
            try:
                scenario = scen.load(name)
            except scen.ScenarioError:
                scenario = None
    kin, fr = build_frames(run_dir, scenario, hz)
    title = (scenario or {}).get("name", os.path.basename(run_dir))
    html = page(kin, scenario, fr, title)
    out = out or os.path.join(run_dir, "replay.html")
    with open(out, "w") as f:
        f.write(html)
    return out


PAGE = r"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>CB replay</title>
<style>
 body { margin: 0; font: 13px sans-serif; overflow: hidden; }
 #meshcat-pane { width: 100vw; height: 100vh; }
 #bar { position: absolute; left: 0; right: 0; bottom: 0; padding: 6px 10px;
        background: rgba(20, 20, 30, 0.75); color: #eee; display: flex; gap: 8px;
        align-items: center; }
 #bar button { font: 13px sans-serif; }
 #slider { flex: 1; }
 #legend { position: absolute; left: 8px; top: 8px; color: #eee; background: rgba(20,20,30,0.6);
           padding: 6px 8px; line-height: 1.5; }
 .sw { display: inline-block; width: 10px; height: 10px; margin-right: 4px; }
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="legend"><b id="title"></b><br>
 <span class="sw" style="background:#ff2020"></span>push (2 mm/N)
 <span class="sw" style="background:#e040e0"></span>spring hand<br>
 <span class="sw" style="background:#20c040"></span>contact force, actual (1 mm/N)
 <span class="sw" style="background:#3070ff"></span>desired (WBC, &minus;f&#772;<sub>S</sub>)<br>
 <span class="sw" style="background:#ffd000"></span>CoM + ground projection
 <span class="sw" style="background:#20c040"></span>CoP actual
 <span class="sw" style="background:#3070ff"></span>CoP desired
 <span class="sw" style="background:#ffffff"></span>support polygon</div>
<div id="bar">
 <button id="p1">&#9654; 1&times;</button><button id="p025">0.25&times;</button>
 <button id="p01">0.1&times;</button><button id="pause">&#10074;&#10074;</button>
 <input id="slider" type="range" min="0" value="0" step="1"><span id="time">t = 0.000 s</span>
</div>
<script>@@MESHCAT_JS@@</script>
<script>
window.addEventListener("error", e => console.error("CB_REPLAY_ERROR " + e.message));
(function () {
  const META = @@META@@, CMDS = @@COMMANDS@@, RAW = @@DATA@@;
  const viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  window.viewer = viewer;
  const THREE = MeshCat.THREE;
  function bytes(b64) { const s = atob(b64), u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; ++i) u[i] = s.charCodeAt(i); return u; }
  for (const c of CMDS) viewer.handle_command_bytearray(bytes(c));
  // view: front-right, orbit target at pelvis height (meshcat's camera frame is y-up:
  // (x, y, z) there = world (x, -z, y))
  viewer.camera.position.set(0.9, 0.9, 1.8); viewer.controls.target.set(0, 0.6, 0);
  viewer.controls.update();
  const D = {}; for (const k in RAW) D[k] = new Float32Array(bytes(RAW[k]).buffer);
  const NF = META.n_frames, NJ = META.joints.length;
  document.getElementById("title").textContent = "CB replay: " + META.title;
  const nodes = META.joints.map(n => viewer.scene_tree.find(["robot", n]).object);
  const hideRobot = location.hash.indexOf("norobot") >= 0;
  viewer.scene_tree.find(["robot"]).object.visible = !hideRobot;
  const scene = viewer.scene;
  function arrow(color) { const a = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1),
      new THREE.Vector3(), 0.1, color, 0.04, 0.025); a.visible = false;
    a.line.material.depthTest = false; a.cone.material.depthTest = false;  // drawn on top
    a.line.material.linewidth = 2; a.renderOrder = 11; scene.add(a); return a; }
  function ball(color, r) { const m = new THREE.Mesh(new THREE.SphereGeometry(r, 16, 12),
      new THREE.MeshBasicMaterial({color: color, depthTest: false}));
      m.renderOrder = 10; scene.add(m); return m; }  // drawn through the body
  const aPush = arrow(0xff2020), aHand = arrow(0xe040e0);
  const aAct = [], aDes = [];
  for (let i = 0; i < 8; ++i) { aAct.push(arrow(0x20c040)); aDes.push(arrow(0x3070ff)); }
  const bCom = ball(0xffd000, 0.03), bComG = ball(0xffd000, 0.015);
  const bCop = ball(0x20c040, 0.014), bCopD = ball(0x3070ff, 0.014);
  const polyGeo = new THREE.BufferGeometry();
  polyGeo.setAttribute("position", new THREE.BufferAttribute(new Float32Array(24), 3));
  const poly = new THREE.LineLoop(polyGeo, new THREE.LineBasicMaterial({color: 0xffffff}));
  scene.add(poly);
  const v0 = new THREE.Vector3(), v1 = new THREE.Vector3();
  function setArrow(a, px, py, pz, fx, fy, fz, scale) {
    const L = Math.hypot(fx, fy, fz) / scale;
    if (!(L > 0.005)) { a.visible = false; return; }
    a.visible = true; a.position.set(px, py, pz);
    a.setDirection(v1.set(fx, fy, fz).normalize());
    a.setLength(L, Math.min(0.05, 0.3 * L), Math.min(0.03, 0.2 * L));
  }
  function setBall(b, arr, i, z) { const x = arr[3 * i], y = arr[3 * i + 1];
    b.visible = isFinite(x); if (b.visible) b.position.set(x, y, z === undefined ? arr[3 * i + 2] : z); }
  let frame = 0;
  function show(i) {
    frame = Math.max(0, Math.min(NF - 1, i | 0));
    const L = D.links;
    for (let j = 0; j < NJ; ++j) { const o = 7 * (frame * NJ + j), n = nodes[j];
      n.position.set(L[o], L[o + 1], L[o + 2]); n.quaternion.set(L[o + 3], L[o + 4], L[o + 5], L[o + 6]); }
    setBall(bCom, D.com, frame);
    const cz = D.corner[24 * frame + 2];
    setBall(bComG, D.com, frame, isFinite(cz) ? cz : 0.0);
    setBall(bCop, D.cop, frame); setBall(bCopD, D.cop_des, frame);
    const P = D.push, p = 6 * frame;
    setArrow(aPush, P[p] - P[p + 3] / META.push_n_per_m, P[p + 1] - P[p + 4] / META.push_n_per_m,
             P[p + 2] - P[p + 5] / META.push_n_per_m, P[p + 3], P[p + 4], P[p + 5], META.push_n_per_m);
    const H = D.hand;
    setArrow(aHand, H[p], H[p + 1], H[p + 2], H[p + 3] - H[p], H[p + 4] - H[p + 1], H[p + 5] - H[p + 2], 1.0);
    for (let m = 0; m < 8; ++m) {
      const c = 3 * (8 * frame + m), fzv = D.fz[8 * frame + m];
      setArrow(aAct[m], D.corner[c], D.corner[c + 1], D.corner[c + 2], 0, 0, fzv, META.contact_n_per_m);
      const f = 6 * (8 * frame + m), F = D.f_des;
      setArrow(aDes[m], F[f] + 0.012, F[f + 1], F[f + 2], F[f + 3], F[f + 4], F[f + 5], META.contact_n_per_m);
    }
    const pos = polyGeo.attributes.position.array; let n = 0;
    for (let m = 0; m < 8; ++m) { const o = 3 * (8 * frame + m);
      if (!isFinite(D.poly[o])) break; pos[3 * n] = D.poly[o]; pos[3 * n + 1] = D.poly[o + 1];
      pos[3 * n + 2] = D.poly[o + 2]; ++n; }
    polyGeo.setDrawRange(0, n); polyGeo.attributes.position.needsUpdate = true; poly.visible = n >= 2;
    slider.value = frame;
    document.getElementById("time").textContent = "t = " + D.t[frame].toFixed(3) + " s";
    viewer.set_dirty();
  }
  const slider = document.getElementById("slider");
  slider.max = NF - 1;
  slider.addEventListener("input", () => { speed = 0; show(+slider.value); simT = D.t[frame]; });
  let speed = 0, simT = D.t[0], last = null;
  function play(s) { speed = s; last = null; if (frame >= NF - 1) { simT = D.t[0]; show(0); } }
  document.getElementById("p1").onclick = () => play(1.0);
  document.getElementById("p025").onclick = () => play(0.25);
  document.getElementById("p01").onclick = () => play(0.1);
  document.getElementById("pause").onclick = () => { speed = 0; };
  function tick(now) {
    if (speed > 0) {
      if (last !== null) simT += speed * (now - last) * 1e-3;
      last = now;
      let i = frame; while (i < NF - 1 && D.t[i + 1] <= simT) ++i;
      if (i !== frame) show(i);
      if (i >= NF - 1) speed = 0;
    } else { last = null; }
    requestAnimationFrame(tick);
  }
  if (META.live_ws) {  // live view (tools/hil/view.py): one binary frame per message
    document.getElementById("title").textContent = "CB live: " + META.title;
    for (const id of ["p1", "p025", "p01", "pause", "slider"]) document.getElementById(id).style.display = "none";
    let n = 0, t0 = performance.now();
    const ws = new WebSocket("ws://" + location.host + META.live_ws);
    ws.binaryType = "arraybuffer";
    ws.onmessage = (ev) => {
      const f = new Float32Array(ev.data); let o = 0;
      for (const k of META.keys) { const len = D[k].length; D[k].set(f.subarray(o, o + len)); o += len; }
      show(0); ++n;
      const now = performance.now();
      if (now - t0 >= 2000) { console.log("CB_LIVE_FPS " + (1000 * n / (now - t0)).toFixed(1)); n = 0; t0 = now; }
    };
    ws.onclose = () => { document.getElementById("time").textContent += " (run ended)"; };
  }
  const m = location.hash.match(/t=([0-9.]+)/);
  if (m) { const t = +m[1]; let i = 0; while (i < NF - 1 && D.t[i + 1] <= t) ++i; show(i); simT = D.t[i]; }
  else { show(0); }
  requestAnimationFrame(tick);
  console.log("CB_REPLAY_OK frames=" + NF + " joints=" + NJ);
})();
</script></body></html>
"""


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("run_dir")
    ap.add_argument("--hz", type=float, default=40.0, help="frames per simulated second")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    if not (1.0 <= a.hz <= 500.0):
        print("replay: --hz must be within 1..500", file=sys.stderr)
        return 2
    try:
        path = write(a.run_dir, hz=a.hz, out=a.out)
    except ReplayError as e:
        print(f"replay: {e}", file=sys.stderr)
        return 2
    print(f"replay: wrote {path} ({os.path.getsize(path) / 1e6:.1f} MB); open it in a browser")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
