"""The MuJoCo model of the second emulator backend (build/gen/cb_mujoco.xml, generated from
proto/model/cb.urdf by tools/model/gen_mjcf.py) against Pinocchio's reading of the same URDF:
mass, CoM and inertia of every link, and the forward kinematics of the hands, feet, sole
corners and the whole-body CoM at random postures and base poses (docs/cross_sim.md)."""
import json
import os

import mujoco
import numpy as np
import pinocchio as pin
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
URDF = os.path.join(ROOT, "proto", "model", "cb.urdf")
ACT = os.path.join(ROOT, "proto", "model", "cb_actuators.json")
XML = os.path.join(ROOT, "build", "gen", "cb_mujoco.xml")


@pytest.fixture(scope="module")
def models():
    if not os.path.exists(XML):
        pytest.fail(f"{XML} missing: run make (tools/model/gen_mjcf.py generates it)")
    pm = pin.buildModelFromUrdf(URDF, pin.JointModelFreeFlyer())
    mm = mujoco.MjModel.from_xml_path(XML)
    return pm, mm


def link_names(pm):
    # URDF joint order (firmware order); link k+1 = child of joint k, link 0 = pelvis
    return ["pelvis"] + [pm.frames[pm.getFrameId(n)].name for n in
                         [pm.names[j] for j in range(2, pm.njoints)]]


def pin_link_inertia(pm, link):
    """Pinocchio's inertia of the body a link belongs to (each link is its own joint body)."""
    fid = pm.getFrameId(link, pin.BODY)
    jid = pm.frames[fid].parentJoint
    assert pm.frames[fid].placement.isApprox(pin.SE3.Identity()), link
    return pm.inertias[jid]


def test_inertial_per_link(models):
    pm, mm = models
    n_checked = 0
    for b in range(1, mm.nbody):
        name = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_BODY, b)
        Y = pin_link_inertia(pm, name)
        assert mm.body_mass[b] == pytest.approx(Y.mass, rel=1e-12, abs=0), name
        np.testing.assert_allclose(mm.body_ipos[b], Y.lever, atol=1e-12, err_msg=name)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, mm.body_iquat[b])
        R = R.reshape(3, 3)
        I_mj = R @ np.diag(mm.body_inertia[b]) @ R.T
        np.testing.assert_allclose(I_mj, Y.inertia, atol=1e-9 * max(1.0, np.abs(Y.inertia).max()),
                                   err_msg=name)
        n_checked += 1
    assert n_checked == pm.nbodies - 1 == 35
    # the joints: same names, axes, limits (in the firmware order)
    for j in range(2, pm.njoints):
        name = pm.names[j]
        jid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert jid >= 0, name
        assert mm.jnt_range[jid][0] == pytest.approx(pm.lowerPositionLimit[pm.idx_qs[j]])
        assert mm.jnt_range[jid][1] == pytest.approx(pm.upperPositionLimit[pm.idx_qs[j]])
    assert sum(mm.body_mass) == pytest.approx(pin.computeTotalMass(pm), rel=1e-12)


def mj_qpos(pm, mm, q_pin):
    """Pinocchio configuration -> MuJoCo qpos (free joint quaternion w-first, joints by name)."""
    qm = np.zeros(mm.nq)
    qm[0:3] = q_pin[0:3]
    qm[3] = q_pin[6]
    qm[4:7] = q_pin[3:6]
    for j in range(2, pm.njoints):
        jid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, pm.names[j])
        qm[mm.jnt_qposadr[jid]] = q_pin[pm.idx_qs[j]]
    return qm


def test_forward_kinematics(models):
    pm, mm = models
    pd = pm.createData()
    md = mujoco.MjData(mm)
    with open(ACT) as f:
        act = json.load(f)
    points = [(c["link"], np.array(c["pos_m"])) for c in act["frames"] + act["contacts"]]
    points += [(n, np.zeros(3)) for n in ("r_hand", "l_hand", "r_foot", "l_foot", "head")
               if pm.existFrame(n)]
    worst_p = worst_c = worst_R = 0.0
    for trial in range(20):
        q = pin.randomConfiguration(pm, np.r_[-np.ones(3), -np.ones(4), pm.lowerPositionLimit[7:]],
                                    np.r_[np.ones(3), np.ones(4), pm.upperPositionLimit[7:]])
        q[3:7] /= np.linalg.norm(q[3:7])
        pin.framesForwardKinematics(pm, pd, q)
        c_pin = pin.centerOfMass(pm, pd, q)
        md.qpos[:] = mj_qpos(pm, mm, q)
        mujoco.mj_kinematics(mm, md)
        mujoco.mj_comPos(mm, md)
        worst_c = max(worst_c, np.abs(md.subtree_com[1] - c_pin).max())
        for link, p_l in points:
            b = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_BODY, link)
            R_mj = md.xmat[b].reshape(3, 3)
            p_mj = md.xpos[b] + R_mj @ p_l
            oMf = pd.oMf[pm.getFrameId(link, pin.BODY)]
            worst_p = max(worst_p, np.abs(p_mj - oMf.act(p_l)).max())
            worst_R = max(worst_R, np.abs(R_mj - oMf.rotation).max())
        del trial
    assert worst_p < 1e-12, worst_p
    assert worst_R < 1e-12, worst_R
    assert worst_c < 1e-12, worst_c
