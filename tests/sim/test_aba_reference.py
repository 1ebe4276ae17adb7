"""Dynamics reference for both emulator engines (docs/cross_sim.md "Dynamics reference").

The hung robot (pelvis welded, no contact, no joint stops) under a recorded torque sequence
(build/rel/bin/cbsim_replay --record: the soft stand-in PD on ODE, 1 s) replayed open loop on
ODE and on MuJoCo, against Pinocchio's ABA integrated with RK4 at 0.05 ms (zero-order hold of
each 0.2 ms torque). Joint by joint, the largest angle error over the first 0.5 s and over 1 s.

Also: MuJoCo against the same ABA integrated with semi-implicit Euler at 0.2 ms (MuJoCo's own
scheme): they agree to round-off, so every MuJoCo error here is integration error, none is
model error (masses, inertias, kinematics, joint axes)."""
import os
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from cbtools.sim import aba_ref

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

BIN = os.path.join(ROOT, "build", "rel", "bin", "cbsim_replay")
NJ = 34
ROW = 2 + 2 * NJ

#: bounds on the largest |q - q_ref| (rad) per joint group, over [0, 0.5 s] and [0, 1 s]:
#: 2x what was measured (docs/cross_sim.md). Up to 0.5 s every joint stays within 6 mrad; after
#: that the wrist chains (light links, no gravity stiffness about the rotation axes) amplify
#: the step's integration error exponentially (about x10 per 0.1 s) on both engines.
GROUPS = {"legs": range(0, 14), "torso": range(14, 17),
          "arms": [17, 18, 19, 20, 24, 25, 26, 27], "wrists": [21, 22, 23, 28, 29, 30],
          "neck": range(31, 34)}
BOUND_05 = {"ode": {"legs": 2e-4, "torso": 2.2e-4, "arms": 1.3e-3, "wrists": 2.4e-3, "neck": 6.2e-4},
            "mujoco": {"legs": 2.4e-4, "torso": 2.4e-4, "arms": 4e-3, "wrists": 1.2e-2,
                       "neck": 8e-4}}
BOUND_1 = {"ode": {"legs": 3.2e-4, "torso": 3.8e-3, "arms": 0.092, "wrists": 1.44, "neck": 1.3e-2},
           "mujoco": {"legs": 4.2e-4, "torso": 6.8e-3, "arms": 0.64, "wrists": 6.4, "neck": 2.6e-2}}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    if not os.path.exists(BIN):
        pytest.fail(f"{BIN} missing: run make")
    d = tmp_path_factory.mktemp("aba")
    tau_f = str(d / "tau.bin")
    subprocess.run([BIN, "--record", tau_f, "-t", "1.0"], check=True, timeout=60)
    out = {}
    for e in ("ode", "mujoco"):
        f = str(d / f"q_{e}.bin")
        subprocess.run([BIN, "-e", e, "--tau", tau_f, "--out", f], check=True, timeout=60)
        out[e] = np.fromfile(f).reshape(-1, ROW)
    tau = np.fromfile(tau_f).reshape(-1, NJ)
    q0, dq0 = out["ode"][0, 1:1 + NJ], out["ode"][0, 1 + NJ:1 + 2 * NJ]
    np.testing.assert_allclose(out["mujoco"][0, 1:1 + NJ], q0, atol=1e-12)  # the same start
    q_ref, _ = aba_ref.integrate(q0, dq0, tau, sub=4)
    q_eul, _ = aba_ref.integrate_euler(q0, dq0, tau)
    return tau, out, q_ref, q_eul


def names():
    return [j.get("name") for j in ET.parse(aba_ref.URDF).getroot().findall("joint")]


def test_mujoco_is_exactly_euler_on_pinocchios_model(runs):
    _, out, _, q_eul = runs
    err = np.abs(out["mujoco"][:, 1:1 + NJ] - q_eul).max()
    assert err < 1e-9, err


@pytest.mark.parametrize("engine", ["ode", "mujoco"])
def test_engine_vs_aba_rk4(runs, engine):
    tau, out, q_ref, _ = runs
    a = out[engine]
    assert len(a) == len(tau) + 1 == 5001
    np.testing.assert_allclose(a[:, 0], np.arange(len(a)) * aba_ref.DT_EMU, atol=1e-12)
    e = np.abs(a[:, 1:1 + NJ] - q_ref)
    half = round(0.5 / aba_ref.DT_EMU) + 1
    e05, e1 = e[:half].max(0), e.max(0)
    n = names()
    print(f"\n{engine}: max |q - q_ABA| per joint, [0, 0.5 s] / [0, 1 s] (rad)")
    for j in range(NJ):
        print(f"  {n[j]:18s} {e05[j]:.2e} / {e1[j]:.2e}")
    bad = []
    for g, js in GROUPS.items():
        js = list(js)
        if e05[js].max() > BOUND_05[engine][g]:
            bad.append(f"{g} 0.5 s: {e05[js].max():.3g} > {BOUND_05[engine][g]}")
        if e1[js].max() > BOUND_1[engine][g]:
            bad.append(f"{g} 1 s: {e1[js].max():.3g} > {BOUND_1[engine][g]}")
    assert not bad, bad
