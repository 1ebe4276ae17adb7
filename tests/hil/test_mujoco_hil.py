"""The whole HIL on the MuJoCo engine (docs/cross_sim.md): the unmodified firmware images
against `cbsim --sim mujoco`, short push_back graded on the emulator's truth, and the fault
layer (supply drop, gyro bias, stuck encoder) injecting on this engine too."""
import json
import math
import os

import numpy as np

from hilrun import run_hil, truth_array

SCEN = os.path.join(os.path.dirname(__file__), "scenarios")


def test_push_back_short_on_mujoco(tmp_path):
    """Every criterion of the scenario at its own bound, the closed-loop quality bounds (1.5 x
    the worst ODE run, docs/scenarios.md) included: MuJoCo's contact is ODE's corner spring in
    N/m with a small rigid part (docs/cross_sim.md "Contact")."""
    p, d = run_hil(tmp_path, "push_back", "--sim", "mujoco", "--isolated", "--lean", "--no-plots")
    assert p.returncode in (0, 1), p.stdout[-2000:] + p.stderr[-2000:]
    s = json.loads((d / "summary.json").read_text())
    assert s["sim"] == "mujoco"
    assert "engine mujoco" in (d / "emulator.out").read_text()
    failed = {k for k, ok in s["checks"].items() if not ok}
    assert not failed and s["pass"], s["reasons"]
    m = s["metrics"]
    assert not m["fallen"] and m["wbc_cycles"] == 6000
    assert s["checks"]["com_settles"] and s["checks"]["cop_inside_support"]
    assert s["checks"]["fz_sum_is_mg"] and s["checks"]["cop_leads_com"]


def test_fault_injection_on_mujoco(tmp_path):
    p, d = run_hil(tmp_path, os.path.join(SCEN, "fault_inject_hyd_imu.json"), "--sim", "mujoco",
                   "--lean")
    assert p.returncode in (0, 1), p.stderr[-2000:]
    assert "engine mujoco" in (d / "emulator.out").read_text()
    a, cols = truth_array(d)
    c = {k: a[:, v] for k, v in cols.items()}
    tk = c["t_s"][:, 0] - 2e-4
    want = np.where(tk < 1.0 - 1e-9, 21e6,
                    np.where(tk < 1.2 - 1e-9, 21e6 + (15e6 - 21e6) * (tk - 1.0) / 0.2, 15e6))
    assert np.allclose(c["supply_Pa"][:, 0], want, rtol=0, atol=1.0)
    g = c["wire_gyro_b"] - c["sensor_gyro_b"]
    on = (tk >= 1.2 - 1e-9) & (tk < 1.7 - 1e-9)
    assert np.allclose(g[on, 1], math.radians(3.0), atol=1e-12) and on.sum() > 100
    assert np.all(g[~on] == 0.0)
    # the fault reaches the physics: the chamber supply is lower, the robot still stands
    assert not c["fallen"].any()

