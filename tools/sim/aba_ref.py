"""Pinocchio ABA reference of the hung robot (pelvis welded upright, no contact, no joint
stops) under a torque sequence held constant over each 0.2 ms emulator step, integrated with
RK4 at a finer step (default 0.05 ms). docs/cross_sim.md "Dynamics reference"."""
import os

import numpy as np
import pinocchio as pin

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
URDF = os.path.join(ROOT, "proto", "model", "cb.urdf")
DT_EMU = 2e-4
G = 9.81  # CB_GRAVITY_M_S2 (firmware/common/cb_config.h)


def model():
    m = pin.buildModelFromUrdf(URDF)
    m.gravity.linear[:] = [0.0, 0.0, -G]
    # firmware joint order (URDF order) -> Pinocchio q index
    import xml.etree.ElementTree as ET
    names = [j.get("name") for j in ET.parse(URDF).getroot().findall("joint")]
    idx = np.array([m.idx_qs[m.getJointId(n)] for n in names])
    return m, idx


def integrate(q0_fw, dq0_fw, tau_fw, sub=4):
    """q0, dq0 (firmware order), tau rows (n, 34) per emulator step -> q, dq at every
    emulator step boundary (n + 1 rows, firmware order). RK4 with `sub` sub-steps per step."""
    m, idx = model()
    d = m.createData()
    q = np.zeros(m.nq)
    v = np.zeros(m.nv)
    q[idx] = q0_fw
    v[idx] = dq0_fw
    h = DT_EMU / sub
    out_q = np.empty((len(tau_fw) + 1, len(idx)))
    out_v = np.empty_like(out_q)
    out_q[0], out_v[0] = q[idx], v[idx]
    tau = np.zeros(m.nv)
    aba = pin.aba
    for k, row in enumerate(tau_fw):
        tau[idx] = row
        for _ in range(sub):  # all joints revolute: q integrates as a vector
            a1 = aba(m, d, q, v, tau)
            a2 = aba(m, d, q + 0.5 * h * v, v + 0.5 * h * a1, tau)
            v2 = v + 0.5 * h * a1
            v3 = v + 0.5 * h * a2
            a3 = aba(m, d, q + 0.5 * h * v2, v3, tau)
            v4 = v + h * a3
            a4 = aba(m, d, q + h * v3, v4, tau)
            q = q + h / 6.0 * (v + 2 * v2 + 2 * v3 + v4)
            v = v + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        out_q[k + 1], out_v[k + 1] = q[idx], v[idx]
    return out_q, out_v


def integrate_euler(q0_fw, dq0_fw, tau_fw):
    """The same dynamics with semi-implicit Euler at the emulator's step (v += h a(q, v);
    q += h v): MuJoCo's integrator, for telling integration error from model error."""
    m, idx = model()
    d = m.createData()
    q = np.zeros(m.nq)
    v = np.zeros(m.nv)
    q[idx] = q0_fw
    v[idx] = dq0_fw
    out_q = np.empty((len(tau_fw) + 1, len(idx)))
    out_v = np.empty_like(out_q)
    out_q[0], out_v[0] = q[idx], v[idx]
    tau = np.zeros(m.nv)
    for k, row in enumerate(tau_fw):
        tau[idx] = row
        v = v + DT_EMU * pin.aba(m, d, q, v, tau)
        q = q + DT_EMU * v
        out_q[k + 1], out_v[k + 1] = q[idx], v[idx]
    return out_q, out_v
