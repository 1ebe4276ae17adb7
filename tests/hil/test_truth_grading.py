"""The pass/fail of a run comes from the emulator's truth, and a criterion that cannot be
evaluated fails with its reason. Each test doctors a copy of one real short push_back run
(the session fixture in conftest.py) and evaluates it with tools/hil/metrics.py."""
import os

import numpy as np
import pytest

from hilrun import truth_array

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

from cbtools.lcm import cblog
from cbtools.hil import metrics
from cbtools.hil import scenario




def evaluate(d, edit=None):
    s = scenario.load("push_back")
    if edit:
        edit(s)
    return metrics.evaluate(s, str(d), short=True)




def test_untouched_run_passes_on_truth(run_copy):
    r = evaluate(run_copy)
    assert r["pass"], r["reasons"]
    # judged on truth, with the controller's own numbers reported beside
    for k in ("com_settles", "cop_inside_support", "fz_sum_is_mg", "cop_leads_com"):
        assert r["checks"][k] is True
    assert r["metrics"]["cop_margin_min_m"] > 0.0
    assert "cop_des_max_abs_x_m" in r["reported"] and "com_settle_s_estimate" in r["reported"]
    for k in ("corner_fz_rms_N", "cop_err_rms_m", "tau_rms_Nm", "com_est_max_m"):
        assert k in r["quality"]
        assert r["checks"][f"quality.{k}"] is True


def test_records_removed_fail_with_reason(run_copy):
    (run_copy / "wbc.rec").unlink()
    (run_copy / "lcm.log").unlink()
    r = evaluate(run_copy)
    assert r["pass"] is False  # no longer a PASS on no_fall alone
    assert r["checks"]["no_fall"] is True
    assert r["checks"]["com_settles"] is False
    assert "wbc.rec missing" in r["reasons"]["com_settles"]
    assert "wbc.rec missing" in r["reasons"]["quality.com_est_max_m"]


def test_empty_records_fail_with_reason(run_copy):
    (run_copy / "wbc.rec").write_bytes(b"")
    r = evaluate(run_copy)
    assert not r["pass"] and "wbc.rec is empty" in r["reasons"]["cop_leads_com"]
    (run_copy / "truth.bin").write_bytes(b"")
    r = evaluate(run_copy)
    assert not r["pass"] and "truth.bin is empty" in r["reasons"]["truth"]


def test_no_push_inside_the_run_fails(run_copy):
    def late_pushes(s):
        for p in s["pushes"]:
            p["t_s"] += 100.0
    r = evaluate(run_copy, late_pushes)
    assert not r["pass"]
    assert "no push inside the run" in r["reasons"]["com_settles"]
    assert "no push inside the run" in r["reasons"]["cop_leads_com"]


def test_mode_never_reached_fails(run_copy):
    """Rewrite the flight recorder as if the mode machine had never left GCOMP."""
    data = (run_copy / "wbc.rec").read_bytes()
    out, i = bytearray(), 0
    while i + 4 <= len(data):
        n = int.from_bytes(data[i:i + 4], "little")
        msg = cblog.decode(data[i + 4:i + 4 + n])
        msg.mode = 3  # GCOMP
        b = msg.encode()
        out += len(b).to_bytes(4, "little") + b
        i += 4 + n
    (run_copy / "wbc.rec").write_bytes(bytes(out))
    r = evaluate(run_copy)
    assert not r["pass"]
    assert "mode BALANCE never reached" in r["reasons"]["com_settles"]
    assert "mode BALANCE never reached" in r["reasons"]["cop_inside_support"]


def test_fall_injected_into_truth_fails(run_copy):
    a, cols = truth_array(run_copy)
    k = a.shape[0] // 2
    a[k:, cols["fallen"]] = 1.0
    a.tofile(run_copy / "truth.bin")
    r = evaluate(run_copy)
    assert not r["pass"] and r["checks"]["no_fall"] is False
    assert f"fired at t = {a[k, cols['t_s']][0]:.3f} s" in r["reasons"]["no_fall"]


def test_true_com_not_the_estimate_decides(run_copy):
    """Move the true CoM 5 cm forward from the push on, estimate untouched: the controller's
    own numbers still look settled, the verdict does not."""
    a, cols = truth_array(run_copy)
    t = a[:, cols["t_s"]][:, 0]
    a[t >= 2.0, cols["com_w"].start] += 0.05
    a.tofile(run_copy / "truth.bin")
    r = evaluate(run_copy)
    assert r["checks"]["com_settles"] is False
    assert "never settles" in r["reasons"]["com_settles"]
    assert r["reported"]["com_settle_s_estimate"][0] < 3.0  # the estimate alone would pass
    assert r["checks"]["quality.com_est_max_m"] is False  # and the estimate error shows it


def test_true_cop_outside_the_feet_fails(run_copy):
    """A true CoP 2 cm behind the heels (the soles' rear edge) at one instant fails the margin."""
    a, cols = truth_array(run_copy)
    t = a[:, cols["t_s"]][:, 0]
    k = int(np.argmax(t >= 3.0))
    corners = a[k, cols["corner_pos_w"]].reshape(8, 3)
    a[k, cols["cop_w"].start] = corners[:, 0].min() - 0.02
    a.tofile(run_copy / "truth.bin")
    r = evaluate(run_copy)
    assert r["checks"]["cop_inside_support"] is False
    assert r["metrics"]["cop_margin_min_m"] == pytest.approx(-0.02, abs=2e-3)


def test_hull_margin_against_known_geometry():
    sq = metrics.hull_ccw(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(sq) == 4
    assert metrics.hull_margin(sq, np.array([0.5, 0.5])) == pytest.approx(0.5)
    assert metrics.hull_margin(sq, np.array([0.9, 0.5])) == pytest.approx(0.1)
    assert metrics.hull_margin(sq, np.array([1.2, 0.5])) == pytest.approx(-0.2)


def test_quality_bounds_tool_covers_the_run(run_copy):
    """tools/hil/quality_bounds.py proposes bounds that the run it came from meets, with the
    stated margin, and that the scenario schema accepts."""
    from cbtools.hil import quality_bounds
    s = scenario.load("push_back")
    b = quality_bounds.propose(s, [str(run_copy)], margin=1.5)
    s["pass"]["quality"] = b
    scenario.validate(s, "push_back")
    r = metrics.evaluate(s, str(run_copy), short=True)
    for k, v in b.items():
        assert r["checks"][f"quality.{k}"] is True
        if k != "tau_rms_Nm":
            assert v >= 1.5 * r["quality"][k] - 1e-12
            assert v <= 1.5 * r["quality"][k] * 1.1 + 1e-9  # rounded up to 2 digits, not more
    assert quality_bounds.round_up(0.00443, 1.5) == 0.0067
