"""`make faults` (tools/hil/faults.py): the campaign file is valid, and a run's outcome is
classified from the emulator's truth. The classifier is checked on doctored copies of one real
short push_back run (the session fixture in conftest.py): untouched (balanced), a soft descent,
a fast fall, a failed settle criterion, a missing truth record."""
import os

import numpy as np
import pytest

from hilrun import truth_array

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

from cbtools.hil import campaign
from cbtools.hil import faults

T_FAULT = 1.5






def classify(d, passed=True, reasons=None):
    s = {"faults": [{"kind": "wbc_die", "t_s": T_FAULT}], "pushes": []}
    return faults.classify(str(d), s, {"pass": passed, "reasons": reasons or {}})


def test_campaign_file_covers_every_kind_with_the_issue_targets():
    c = campaign.load_campaign(os.path.join(ROOT, "hil", "campaigns", "faults.yaml"))
    kinds = {f["kind"] for cs in c["cases"] for f in cs["faults"]}
    from cbtools.hil import fault_kinds
    assert kinds == set(fault_kinds.KINDS), set(fault_kinds.KINDS) ^ kinds  # every C kind
    per_kind = {}
    for cs in c["cases"]:
        per_kind[cs["faults"][0]["kind"]] = per_kind.get(cs["faults"][0]["kind"], 0) + 1
    # 2-3 severities per kind, except kinds with no severity (a process dies once)
    one_shot = {"joint_fw_die", "cmd_replay", "cmd_range_edge"}
    assert all(n >= 2 for k, n in per_kind.items() if k not in one_shot), per_kind
    by_name = {cs["name"]: cs for cs in c["cases"]}
    # the four targets issue 11 sets
    assert set(by_name["can_loss_10pct"]["target"]) == {"balanced", "degraded but up"}
    assert by_name["can_loss_10pct"]["faults"][0]["rate"] == pytest.approx(0.10)
    assert set(by_name["board_dead_arm"]["target"]) == {"balanced", "degraded but up"}
    # issue 21: the boards hold on their own, so no fall is acceptable too
    assert set(by_name["wbc_dies"]["target"]) == {"balanced", "degraded but up",
                                                  "controlled descent"}
    assert set(by_name["supply_15MPa_sudden"]["target"]) == {"balanced", "degraded but up"}
    # `bus: all` expands to one fault per bus, each with the campaign's start time
    sc = dict(campaign.fc.scenarios(c, lambda: campaign._base(c)).__next__()[1])
    assert [f["bus"] for f in sc["faults"]] == faults.EXPAND_ALL["bus"]
    assert all(f["t_s"] == c["fault_t_s"] for f in sc["faults"])


def test_bad_campaign_cases_are_refused(tmp_path):
    base = (ROOT + "/hil/campaigns/faults.yaml")
    text = open(base).read()
    assert "degraded but up, controlled descent]" in text
    for bad, msg in ((text.replace("degraded but up, controlled descent]", "survived]"),
                      "target 'survived' is not one of"),
                     (text.replace("name: cmd_replay,", "name: cmd_stale_20ms,"), "duplicate name"),
                     (text.replace("cases:", "cases_:"), "needs a non-empty 'cases' list")):
        p = tmp_path / "c.yaml"
        p.write_text(bad)
        with pytest.raises(campaign.CampaignError, match=msg):
            campaign.load_campaign(str(p))


def test_untouched_run_is_balanced(run_copy):
    r = classify(run_copy)
    assert r["outcome"] == "balanced", r
    assert r["valve_nan_truth"] == 0
    assert 0 < r["peak_com_error_m"] < 0.1  # the 120 N push moves the CoM a few cm
    assert r["pelvis_drop_m"] < faults.DESCENT_DROP_M


def test_failed_criterion_while_up_is_degraded(run_copy):
    r = classify(run_copy, passed=False, reasons={"com_settles": "not within 1 cm"})
    assert r["outcome"] == "degraded but up"
    assert "com_settles" in r["why"]


def lower_pelvis(d, drop_m, speed_m_s, fallen):
    """Doctor the truth: after T_FAULT + 0.5 s the pelvis goes down by drop_m at speed_m_s."""
    a, c = truth_array(d)
    t = a[:, c["t_s"]][:, 0]
    k = t >= T_FAULT + 0.5
    z = np.minimum((t[k] - t[k][0]) * speed_m_s, drop_m)
    a[k, c["base_pos_w"].start + 2] -= z
    a[k, c["com_w"].start + 2] -= z
    a[k, c["com_vel_w"].start + 2] = -speed_m_s * (z < drop_m)
    if fallen:
        a[k & (t > t[k][0] + drop_m / speed_m_s), c["fallen"]] = 1
    a.tofile(d / "truth.bin")


def test_slow_descent_is_controlled(run_copy):
    lower_pelvis(run_copy, 0.30, 0.3, fallen=True)  # lowered at 0.3 m/s onto the ground
    r = classify(run_copy)
    assert r["outcome"] == "controlled descent", r
    assert r["pelvis_drop_m"] == pytest.approx(0.30, abs=0.03)


def test_slow_sag_without_fall_detector_is_a_descent(run_copy):
    lower_pelvis(run_copy, 0.10, 0.2, fallen=False)
    assert classify(run_copy)["outcome"] == "controlled descent"


def test_fast_fall_is_a_fall(run_copy):
    lower_pelvis(run_copy, 0.50, 3.0, fallen=True)  # ~free fall speed from the CoM height
    r = classify(run_copy)
    assert r["outcome"] == "fell", r
    assert r["peak_com_speed_m_s"] > faults.FALL_SPEED_M_S


def test_missing_truth_is_unevaluable(run_copy):
    os.remove(run_copy / "truth.bin")
    r = classify(run_copy)
    assert r["outcome"] == "unevaluable" and "truth.bin missing" in r["why"]
    r = faults.classify(str(run_copy), {"faults": [{"kind": "wbc_die", "t_s": 1}]},
                        {"error": "run.py exit 3: cannot attach"})
    assert r["outcome"] == "unevaluable" and "exit 3" in r["why"]


def test_report_lists_unmet_targets(run_copy, tmp_path):
    rows = []
    for name, outcome, target in (("a", "balanced", ["balanced"]),
                                  ("b", "fell", ["controlled descent"]),
                                  ("c", "unevaluable", [])):
        rows.append({"case": name, "layer": "compute", "outcome": outcome, "target": target,
                     "why": "because", "run_dir": str(run_copy), "detected": "wbc: silent",
                     "latency_ms": 3.0, "reaction": "descent", "nan_blocked": 0,
                     "records_lost": 0, "peak_com_error_m": 0.02, "pelvis_drop_m": 0.0,
                     "valve_nan_truth": 0})
    c = {"name": "t", "scenario": "push_back", "duration_s": 6.0}
    unmet = faults.report(c, str(tmp_path), rows, 60.0, 2)
    assert [r["case"] for r in unmet] == ["b", "c"]
    md = (tmp_path / "report.md").read_text()
    assert "| b | compute | fell | controlled descent ✘ **not met**" in md
    assert "### b: fell" in md and "### c: unevaluable" in md
