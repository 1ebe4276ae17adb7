"""The firmware WBC checked from outside (build/bin/wbc_probe) against Pinocchio on the same
URDF (free-flyer model):

* static equilibrium: for 100 random standing postures in GCOMP (f_u = 0, desired CoP under
  the CoM), |G(q) - S^T tau - sum_i J_ci^T lambda_i| < 1e-6 with lambda_i = -f_S_i (the
  ground reaction of the distributed GAF). All 40 rows, so the base translation rows
  (sum f_S = f_P = M g) and the base attitude rows (moment about the CoM) balance too;
* contact Jacobians J_S = d(r_S - r_C)/dnu and the joint-space inertia (for (8)-(9)) equal
  Pinocchio's frame / CoM Jacobians and CRBA mapped to the probe's coordinates
  nu = [omega_world, dq] (base origin fixed);
* the 3 x 3 G = J_P I(q)^-1 J_P^T of (9), computed by the firmware without forming I(q)
  (tree-sparse factorization of the floating-base inertia), equals the dense product from
  Pinocchio's CRBA and frame Jacobians, I(q) restricted to the active joints.
"""
import json
import os
import subprocess

import numpy as np
import pinocchio as pin
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
URDF = os.path.join(ROOT, "proto", "model", "cb.urdf")
VARIANT = os.environ.get("VARIANT", "rel")
PROBE = os.path.join(ROOT, "build", VARIANT, "bin", "wbc_probe")
DUMP = os.path.join(ROOT, "build", VARIANT, "bin", "cb_model_dump")


@pytest.fixture(scope="module")
def tables():
    return json.loads(subprocess.run([DUMP], check=True, capture_output=True, text=True).stdout)


@pytest.fixture(scope="module")
def robot(tables):
    model = pin.buildModelFromUrdf(URDF, pin.JointModelFreeFlyer())
    fids = []
    for c in tables["contacts"]:
        body = model.frames[model.getFrameId(c["link"])]
        placement = body.placement * pin.SE3(np.eye(3), np.array(c["pos"], dtype=float))
        fids.append(model.addFrame(pin.Frame(c["name"] + "_pt", body.parentJoint,
                                             model.getFrameId(c["link"]), placement,
                                             pin.FrameType.OP_FRAME)))
    vidx = [model.joints[model.getJointId(j["name"])].idx_v for j in tables["joints"]]
    qidx = [model.joints[model.getJointId(j["name"])].idx_q for j in tables["joints"]]
    return model, fids, vidx, qidx


def run_probe(lines):
    text = "\n".join(json.dumps(line) for line in lines) + "\n"
    out = subprocess.run([PROBE], input=text, capture_output=True, text=True, check=True).stdout
    return [json.loads(s) for s in out.splitlines()]


def rand_quat(rng, tilt):
    roll, pitch = rng.uniform(-tilt, tilt, 2)
    yaw = rng.uniform(-np.pi, np.pi)
    R = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    q = pin.Quaternion(R)
    return np.array([q.w, q.x, q.y, q.z]), R


def standing_posture(rng, tables):
    q = np.zeros(34)
    names = [j["name"] for j in tables["joints"]]
    for i, j in enumerate(tables["joints"]):
        lo, hi = j["lower"], j["upper"]
        q[i] = np.clip(rng.normal(0.0, 0.25), lo, hi)
    for side in ("r_", "l_"):
        flex = rng.uniform(0.0, 0.5)
        q[names.index(side + "hip_flex")] = np.clip(-flex + rng.normal(0, 0.1), -1.8, 0.5)
        q[names.index(side + "knee")] = 2 * flex
        q[names.index(side + "ankle_flex")] = np.clip(-flex + rng.normal(0, 0.1), -0.7, 0.7)
    return q


def pin_config(robot, q_fw, R):
    model, _, _, qidx = robot
    qp = pin.neutral(model)
    qp[:3] = [0.1, -0.2, 0.9]  # base position is irrelevant (translation invariance)
    quat = pin.Quaternion(R)
    qp[3:7] = [quat.x, quat.y, quat.z, quat.w]
    for i, k in enumerate(qidx):
        qp[k] = q_fw[i]
    return qp


def test_static_equilibrium_100_postures(tables, robot):
    model, fids, vidx, _ = robot
    data = model.createData()
    rng = np.random.default_rng(20070101)
    cands = []
    lines = []
    for _ in range(600):
        q = standing_posture(rng, tables)
        quat, R = rand_quat(rng, 0.1)
        cands.append((q, R))
        lines.append({"reset": True, "mode": "gcomp", "q": q.tolist(), "dq": [0.0] * 34,
                      "quat": quat.tolist(), "omega": [0, 0, 0], "contacts": [1] * 8})
    outs = run_probe(lines)
    checked = 0
    worst = 0.0
    for (q, R), o in zip(cands, outs):
        assert o["status"] == "CB_OK", o["status"]
        if o["flags"] & 1:  # WBC_OUT_COP_CLAMPED: CoM not above the support, not a standing case
            continue
        assert np.all(np.isfinite(o["tau"]))
        qp = pin_config(robot, q, R)
        G = pin.computeGeneralizedGravity(model, data, qp)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        Rw = pin.rpy.rpyToMatrix(0, 0, o["world_yaw"])  # Σ_W -> estimator (= Pinocchio world)
        res = G.copy()
        for j, k in enumerate(vidx):
            res[k] -= o["tau"][j]
        for i, fid in enumerate(fids):
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, :]
            lam = -(Rw @ np.array(o["f_S"][i]))
            res -= J.T @ lam
        worst = max(worst, np.max(np.abs(res)))
        assert np.max(np.abs(res)) < 1e-6, (checked, np.abs(res).max(), np.argmax(np.abs(res)))
        # and the distribution really is under the CoM, pushing everywhere
        cop = np.array(o["cop"][:2])
        assert np.allclose(cop, o["com"][:2], atol=1e-9)
        checked += 1
        if checked == 100:
            break
    assert checked == 100, f"only {checked} standing postures had the CoM over the support"
    print(f"static equilibrium: 100 postures, worst residual {worst:.3g}")


def nu_map(robot, R):
    """T: probe coordinates nu = [omega_world, dq_fw] -> Pinocchio v (base origin fixed)."""
    model, _, vidx, _ = robot
    T = np.zeros((model.nv, 3 + 34))
    T[3:6, 0:3] = R.T  # omega_local = R^T omega_world, v_local = 0
    for j, k in enumerate(vidx):
        T[k, 3 + j] = 1.0
    return T


def test_jacobians_and_inertia_match_pinocchio(tables, robot):
    model, fids, _, _ = robot
    data = model.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = standing_posture(rng, tables)
        quat, R = rand_quat(rng, 0.5)
        o = run_probe([{"mode": "idle", "q": q.tolist(), "quat": quat.tolist(),
                        "dump_inertia": True, "dump_jacobians": True}])[0]
        qp = pin_config(robot, q, R)
        T = nu_map(robot, R)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        Jc = pin.jacobianCenterOfMass(model, data, qp)
        for i, fid in enumerate(fids):
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, :]
            ref = (J - Jc) @ T
            got = np.array(o["J_S"][i]).reshape(3, 37)
            np.testing.assert_allclose(got, ref, atol=1e-10, rtol=0)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        H = T.T @ M @ T
        np.testing.assert_allclose(np.array(o["H"]).reshape(37, 37), H, atol=1e-9, rtol=0)
        m = pin.computeTotalMass(model)
        Jct = Jc @ T
        Icom = H - m * Jct.T @ Jct
        np.testing.assert_allclose(np.array(o["I_com"]).reshape(37, 37), Icom, atol=1e-9, rtol=0)


def test_inv_inertia_of_9_matches_pinocchio(tables, robot):
    """(9): G = J_P I^-1 J_P^T, J_P = sum_i w_i J_S,i, I = CoM-locked inertia (3) over the base
    attitude and the active joints; the firmware's O(n) solve against numpy on Pinocchio's
    CRBA, for random postures, attitudes, weights and locked joints."""
    model, fids, _, _ = robot
    data = model.createData()
    m = pin.computeTotalMass(model)
    rng = np.random.default_rng(9)
    for trial in range(8):
        q = standing_posture(rng, tables)
        quat, R = rand_quat(rng, 0.5)
        w = rng.uniform(0.0, 1.0, 8)
        w /= w.sum()
        active = (rng.uniform(0, 1, 34) < (1.0 if trial == 0 else 0.8)).astype(int)
        o = run_probe([{"mode": "idle", "q": q.tolist(), "quat": quat.tolist(),
                        "joints_active": active.tolist(), "dump_inv_inertia": w.tolist()}])[0]
        qp = pin_config(robot, q, R)
        T = nu_map(robot, R)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        Jc = pin.jacobianCenterOfMass(model, data, qp)
        JP = sum(wi * (pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, :] - Jc) @ T
                 for wi, fid in zip(w, fids))
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        H = T.T @ M @ T
        Jct = Jc @ T
        Icom = H - m * Jct.T @ Jct
        idx = [0, 1, 2] + [3 + j for j in range(34) if active[j]]
        Ia = Icom[np.ix_(idx, idx)]
        ref = JP[:, idx] @ np.linalg.solve(Ia, JP[:, idx].T)
        got = np.array(o["G_inv_inertia"]).reshape(3, 3)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_hung_mode_equals_pinocchio_gravity(tables, robot):
    """GCOMP_HUNG: tau_j = G_j(q) (joint rows of Pinocchio's generalized gravity)."""
    model, _, vidx, _ = robot
    data = model.createData()
    rng = np.random.default_rng(99)
    for _ in range(20):
        q = standing_posture(rng, tables)
        quat, R = rand_quat(rng, 0.6)
        o = run_probe([{"mode": "hung", "q": q.tolist(), "dq": [0.0] * 34,
                        "quat": quat.tolist()}])[0]
        assert o["status"] == "CB_OK"
        G = pin.computeGeneralizedGravity(model, data, pin_config(robot, q, R))
        np.testing.assert_allclose(o["tau"], G[vidx], atol=1e-9, rtol=0)


def test_static_equilibrium_with_hand_forces(tables, robot):
    """(33)-(35) + (41): hands push with f_F (target offsets), the GAF is compensated in
    advance (force and moment) and the task yaw moment by (41); ground + hand reactions then
    balance gravity on all 40 rows. Feet flat and coplanar here: the simple ZMP (30) puts
    every contact at z_P, so on non-coplanar contacts horizontal forces leave a small
    base-attitude moment (docs/wbc.md, limitations)."""
    model, fids, vidx, _ = robot
    data = model.createData()
    hands = []
    for name in ("r_hand", "l_hand"):
        body = model.frames[model.getFrameId(name)]
        placement = body.placement * pin.SE3(np.eye(3), np.array([0, 0, -0.08]))
        hands.append(model.addFrame(pin.Frame(name + "_pt", body.parentJoint,
                                              model.getFrameId(name), placement,
                                              pin.FrameType.OP_FRAME)))
    data = model.createData()
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(200):
        q = standing_posture(rng, tables)
        names = [j["name"] for j in tables["joints"]]
        a = rng.uniform(0.0, 0.5)
        for side in ("r_", "l_"):  # flat feet at the same height
            for jn, v in (("hip_flex", -a), ("hip_abd", 0), ("hip_rot", 0), ("knee", 2 * a),
                          ("ankle_rot", 0), ("ankle_flex", -a), ("ankle_abd", 0)):
                q[names.index(side + jn)] = v
        quat, R = rand_quat(rng, 0.0)
        base = {"reset": True, "mode": "gcomp", "q": q.tolist(), "dq": [0.0] * 34,
                "quat": quat.tolist(), "contacts": [1] * 8}
        o0 = run_probe([base])[0]
        tasks = [{"index": i, "target": (np.array(o0["task_pos"][i]) + rng.uniform(-0.05, 0.05, 3)).tolist(),
                  "kp": 300, "kd": 0} for i in (0, 1)]
        o = run_probe([dict(base, tasks=tasks, flags=["task_comp", "yaw_swing"])])[0]
        if o["status"] != "CB_OK" or o["flags"] & 1:
            continue
        qp = pin_config(robot, q, R)
        G = pin.computeGeneralizedGravity(model, data, qp)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        Rw = pin.rpy.rpyToMatrix(0, 0, o["world_yaw"])
        res = G.copy()
        for j, k in enumerate(vidx):
            res[k] -= o["tau"][j]
        pts = [(fid, o["f_S"][i]) for i, fid in enumerate(fids)] + \
              [(fid, o["f_F"][i]) for i, fid in enumerate(hands)]
        for fid, f in pts:
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, :]
            res -= J.T @ (-(Rw @ np.array(f)))
        assert np.max(np.abs(np.array(o["f_F"][:2]))) > 1.0
        assert np.max(np.abs(res)) < 1e-6, np.abs(res).max()
        checked += 1
        if checked == 20:
            break
    assert checked == 20
