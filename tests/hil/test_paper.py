"""Issue 22: the paper's experiments as written, short versions (docs/results.md, "Figures of
the paper"). Every verdict is the truth's (tools/hil/metrics.py). Each run is made once per
session and shared by the checks that read it; the comparisons (35) on/off, (33) with/without
the target velocity, (40) on/off, assert the measured difference the docs report."""
import json
import os

import pytest

from hilrun import run_hil

HERE = os.path.dirname(os.path.abspath(__file__))
_runs = {}


@pytest.fixture(scope="session")
def short_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("paper")

    def get(name):
        if name not in _runs:
            path = os.path.join(HERE, "scenarios", name + ".json")
            p, d = run_hil(base, path if os.path.exists(path) else name, "--no-plots")
            summary = json.loads((d / "summary.json").read_text()) if (d / "summary.json").exists() else {}
            _runs[name] = (p, d, summary)
        return _runs[name]
    return get


#: new scenarios of issue 22 that pass on truth (short versions)
PASSING = ["push_torso", "push_hip", "leg_reach", "push_torso_back", "push_hip_back", "squat_full", "arm_pull", "arm_pull_known",
           "hand_guided", "yaw_push", "leg_swing_yaw", "squat_orient", "hand_orient"]


@pytest.mark.parametrize("name", PASSING)
def test_paper_scenario_short_passes(short_run, name):
    p, d, s = short_run(name)
    assert p.returncode == 0, p.stdout + p.stderr
    assert s["pass"] is True and s["checks"], s


def test_side_pushes_yield_along_the_push(short_run):
    """Figs. 14-15: the pushed segment moves 1 cm along the (sideways) push before the true CoM
    does, and further (judged on truth, along the push direction)."""
    for name in ("push_torso", "push_hip"):
        sc = json.load(open(os.path.join(HERE, "..", "..", "hil", "scenarios", name + ".json")))
        f = sc["pushes"][0]["force_N"]
        assert f[0] == 0 and f[2] == 0 and abs(f[1]) > 0, "a side push"
        p, d, s = short_run(name)
        assert p.returncode == 0, p.stdout + p.stderr
        m = s["metrics"]
        assert s["checks"]["segment_yields_first"]
        assert m["segment_onset_t_s"] < m["com_onset_t_s"]
        assert m["segment_peak_m"] > 2 * m["com_peak_m"]


def test_anticipation_35_reduces_com_deviation(short_run):
    """§IV-C: the same hand pull, known a priori and fed forward by (35), moves the true CoM
    far less (full runs: 86 -> 13 mm) and the net horizontal force on the CoM is smaller."""
    _, _, off = short_run("arm_pull")
    _, _, on = short_run("arm_pull_known")
    a, b = off["metrics"], on["metrics"]
    assert b["com_dev_max_m"][0] < 0.3 * a["com_dev_max_m"][0], (a, b)
    assert b["net_horizontal_force_rms_N"][0] < 0.6 * a["net_horizontal_force_rms_N"][0]


def test_task_velocity_33_improves_foot_tracking(short_run):
    """(33) as written: the target velocity of the sinusoidal foot target in the damping term
    (full runs: true foot RMS 6.4 -> 3.9 mm)."""
    _, _, with_v = short_run("leg_reach")
    _, _, without = short_run("leg_reach_no_task_velocity")
    assert with_v["pass"] and without["metrics"]["foot_rms_error_m"] > 0
    assert with_v["metrics"]["foot_rms_error_m"] < 0.85 * without["metrics"]["foot_rms_error_m"]


def test_heading_control_40_holds_against_a_yaw_push(short_run):
    """(40): without heading control the same yaw push turns the base about 1 rad for good;
    with it the base heading comes back (full runs: 0.90 vs 2e-5 rad at the end)."""
    _, _, on = short_run("yaw_push")
    _, _, off = short_run("yaw_push_no_heading")
    assert on["metrics"]["base_yaw_dev_end_rad"] < 0.02
    assert off["metrics"]["base_yaw_dev_end_rad"] > 0.3
    assert off["checks"]["no_fall"]


def test_paper_settings_of_section_3d(short_run):
    """§III-D as written, a finding (docs/results.md): with (K_PC, K_DC) = (100, 50) the squat
    does not fall but the true CoM misses its target by several cm (full run 50.6 mm RMS,
    7.8 mm with (400, 300)); the asymmetric CoP box is used (desired CoP up to +0.10 m)."""
    p, d, s = short_run("squat_torso_paper")
    assert s["checks"]["no_fall"] and s["checks"]["torso_tracks"], s
    assert s["metrics"]["com_rms_error_m"] > 0.02, s["metrics"]
    assert s["reported"]["cop_des_max_abs_x_m"] <= 0.10 + 1e-9
    p, d, s = short_run("leg_reach_paper")
    assert s["checks"]["no_fall"], s
    assert s["metrics"]["foot_rms_error_m"] < 0.02


def test_hand_orientation_task_tracks_on_truth(short_run):
    """§III-C hand orientation task ("implemented similarly to (33)"): the true hand orientation
    (Pinocchio kinematics of the true base pose and joint angles) follows a 0.3 rad turn about
    the vertical to within 0.02 rad 1.5 s after it (full run: 4.7 mrad, within 0.02 rad after 0.27 s);
    the same timeline with the task's gains 0 leaves the hand 0.30 rad off (docs/results.md)."""
    _, _, on = short_run("hand_orient")
    _, _, off = short_run("hand_orient_no_task")
    assert on["pass"] and on["checks"]["orient_tracks"], on
    assert on["metrics"]["orient_settled_max_rad"] < 0.02
    assert off["checks"]["no_fall"] and off["checks"]["orient_tracks"] is False
    assert off["metrics"]["orient_settled_max_rad"] > 0.25
    assert "after the step settled" in off["reasons"]["orient_tracks"]


def test_hand_orientation_criterion_fails_on_a_doctored_run(short_run, tmp_path):
    """The criterion reads truth: the same run with the true right-wrist angle doctored 0.1 rad
    off from 2.5 s fails, and a scenario without orient_tasks cannot be evaluated (FAIL with
    its reason, not a skip)."""
    import shutil

    import numpy as np

    from cbtools.hil import metrics, scenario
    from hilrun import truth_array
    _, d, _ = short_run("hand_orient")
    c = tmp_path / "doctored"
    shutil.copytree(d, c)
    s = scenario.load("hand_orient")
    assert metrics.evaluate(s, str(c), short=True)["checks"]["orient_tracks"] is True
    a, cols = truth_array(c)
    t = a[:, cols["t_s"]][:, 0]
    a[t >= 2.5, cols["q_rad"].start + metrics.joint_index("r_wrist_flex")] += 0.1
    a.tofile(c / "truth.bin")
    r = metrics.evaluate(s, str(c), short=True)
    assert r["checks"]["orient_tracks"] is False and r["metrics"]["orient_settled_max_rad"] > 0.05
    del s["orient_tasks"]
    r = metrics.evaluate(s, str(c), short=True)
    assert r["checks"]["orient_tracks"] is False
    assert "has no orient_tasks" in r["reasons"]["orient_tracks"]
    assert np.isfinite(a).all()
