"""Issue 26: the online CoM offset / mass estimator (firmware/wbc/wbc_comest.h) in the real HIL,
graded on the emulator's truth. The robot's every link CoM is moved 1.5 cm (model_error) and
the controller is not told; its estimator (joint torque sensing of the legs) must find it:

* backward offset, no push: the controller's corrected CoM (comest.csv) must agree with the
  TRUE CoM relative to the support centre within 5 mm, and the true CoM rest within 1 cm of
  the support centre (without the estimator it rests 4-5 cm behind it). NOT met today: strict
  xfail with the measured reason (docs/robustness/comest.md), so a fix shows up;
* the same offset with the Monte Carlo push (27.2 N s backward at the chest): no fall and the
  true CoM back within 2 cm of the support centre within 3 s (the scenario's pass block);
* forward offset: a known limitation (docs/robustness.md "CoM estimator"): the paper balancer
  puts the true CoM on the toes (3.7 x the offset) within a second, the robot rocks there and
  the estimator, by design, does not adapt on that; strict xfail, so a fix shows up.
"""
import csv
import json

import numpy as np
import pytest

from hilrun import run_hil, truth_array

SCEN = "tests/hil/scenarios/{}.json"


def _run(tmp_path, name):
    p, d = run_hil(tmp_path, SCEN.format(name), "--no-plots", "--lean")
    assert p.returncode in (0, 1), p.stdout + p.stderr  # 1: criteria failed (judged below)
    assert "CoM/mass estimator ON" in (d / "cb_wbc_fw.log").read_text()
    return d


def _true_com_rel_support(d):
    """True CoM minus the support centre (mean of the sole centres), world x/y, per sample."""
    a, c = truth_array(d)
    sc = a[:, c["sole_center_w"]].reshape(-1, 2, 3).mean(axis=1)
    return a[:, c["t_s"]][:, 0], a[:, c["com_w"]][:, :2] - sc[:, :2]


def _comest(d):
    with open(d / "comest.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _converges(tmp_path, name):
    d = _run(tmp_path, name)
    s = json.loads((d / "summary.json").read_text())
    assert s["checks"]["no_fall"] is True, s.get("reasons")
    t, rel = _true_com_rel_support(d)
    e = _comest(d)
    assert (e["state"] != 3).all(), "no load-pin fault may latch on a healthy robot"
    tail = t > t[-1] - 0.5
    true_x = rel[tail, 0].mean()
    # the controller's CoM (model + estimate) against the truth, same frame (Σ_W: origin at
    # the support centre, x along the feet, which stay aligned with the world here)
    et = e["t_s"] > e["t_s"][-1] - 0.5
    belief_x = e["com_x"][et].mean()
    print(f"{name}: true CoM - support centre {true_x * 1e3:+.1f} mm, controller's CoM "
          f"{belief_x * 1e3:+.1f} mm, estimate d_x {e['d_x'][-1] * 1e3:+.1f} mm")
    assert abs(belief_x - true_x) < 0.005
    assert abs(true_x) < 0.01


@pytest.mark.xfail(strict=True, reason="measured 2026-12-18: the estimate ends 5-10 mm off and, x 3.7 "
                   "through push_back's K_PC = 400 N/m, the true CoM 2-4 cm past the centre "
                   "(docs/robustness/comest.md)")
def test_backward_offset_converges_on_truth(tmp_path):
    _converges(tmp_path, "comest_back")


@pytest.mark.xfail(strict=True, reason="forward offset: the robot rocks on its toes before the "
                   "estimate is in (docs/robustness.md, CoM estimator, limitations)")
def test_forward_offset_converges_on_truth(tmp_path):
    _converges(tmp_path, "comest_fwd")


def test_backward_offset_survives_the_push(tmp_path):
    d = _run(tmp_path, "comest_back_push")
    s = json.loads((d / "summary.json").read_text())
    assert s["pass"] is True, s.get("reasons")
    assert s["checks"]["no_fall"] and s["checks"]["com_settles"]
    e = _comest(d)
    # the push froze it: no adaptation from the push until well after it (push_hold_s)
    during = (e["t_s"] > 1.65) & (e["t_s"] < 2.5)
    assert (e["state"][during] != 2).all()
