"""Parameters declared once (issue 23 item 6): the X-macro tables firmware/*/*.def that the C
code includes, read by cbtools.params for the scenario validation and the docs. Checked against
the compiled defaults and init() verdicts (build/rel/bin/cb_param_table), the C scenario parser's
verdict on the same file, and the docs' tables being current."""
import json
import math
import os
import subprocess

import numpy as np
import pytest

from cbtools import params
from cbtools.hil import scenario

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TABLE = os.path.join(ROOT, "build", "rel", "bin", "cb_param_table")


def _c(*args):
    if not os.path.exists(TABLE):
        pytest.fail(f"{TABLE} missing: build it (make build/rel/bin/cb_param_table)")
    r = subprocess.run([TABLE, *args], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_posbal_defaults_and_ranges_are_the_compiled_ones():
    c = _c()["posbal"]
    rows = params.read("posbal")["POSBAL_PARAM"]
    assert len(rows) == 22
    assert {r["field"]: float(r["default"]) for r in rows} == c["defaults"]
    for r in rows:
        assert r["lo"] <= r["default"] <= r["hi"], r["field"]
        # posbal_init accepts both ends and rejects one ulp outside and NaN
        assert c["range"][r["field"]] == [1, 1, 1, 1, 1], r["field"]


def test_jctl_defaults_class_gains_and_ranges_are_the_compiled_ones():
    c = _c()["jctl"]["by_class"]
    t = params.read("jctl")
    gains = {str(g["cls"]): g for g in t["JCTL_CLASS_GAINS"]}
    assert sorted(c) == sorted(gains) == ["0", "1", "2", "3"]
    f32 = np.float32
    for cls, got in c.items():
        d = got["defaults"]
        for r in t["JCTL_PARAM"]:
            assert f32(d[r["field"]]) == f32(r["default"]), (cls, r["field"])
        g = gains[cls]
        assert f32(d["pos_kp_Nm_rad"]) == f32(g["kp"])
        assert f32(d["pos_kd_Nms_rad"]) == f32(g["kd"])
        assert f32(d["safe_kd_Nms_rad"]) == f32(g["safe_kd"])
        assert f32(d["soft_limit_kp_Nm_rad"]) == f32(2 * g["kp"])
        for r in t["JCTL_PARAM"] + t["JCTL_PARAM_DERIVED"]:
            assert r["lo"] <= d[r["field"]] <= r["hi"], (cls, r["field"])
            assert got["range"][r["field"]] == [1, 1, 1, 1, 1], (cls, r["field"])


def test_wbc_defaults_and_class_damping_are_the_compiled_ones():
    c = _c()["wbc"]
    t = params.read("wbc")
    assert {r["field"]: float(r["default"]) for r in t["WBC_PARAM"]} == c["defaults"]
    by_cls = {r["cls"]: r["damping"] for r in t["WBC_CLASS_DAMPING"]}
    assert set(by_cls) == {"LEG", "TORSO", "ARM", "NECK"}
    for joint, (cls, d) in c["damping"].items():
        assert d == by_cls[cls], joint


def test_cmd_limits_are_the_compiled_ones():
    assert {k: float(v) for k, v in params.limits().items()} == _c()["cmd_limits"]["defaults"]


def test_comest_defaults_and_open_closed_ranges_agree_with_the_firmware():
    """wbc_comest_config_valid() and cbtools.params.in_range give the same verdict at each end
    of every row and one ulp either side (open ends reject the end itself; inf never passes)."""
    c = _c()["comest"]
    rows = params.read("comest")["COMEST_PARAM"]
    assert len(rows) == 21
    assert {r["field"]: float(r["default"]) for r in rows} == c["defaults"]
    for r in rows:
        lo, hi = r["lo"], r["hi"]
        xs = [math.nextafter(lo, -math.inf), lo, math.nextafter(lo, math.inf),
              math.nextafter(hi, -math.inf), hi, math.nextafter(hi, math.inf)]
        py = [int(math.isfinite(x) and params.in_range(r, x)) for x in xs]
        assert py == c["valid"][r["field"]], r["field"]
        assert params.in_range(r, r["default"]), r["field"]


def test_out_of_range_com_estimator_value_names_the_range_and_unit():
    s = scenario.load("push_back")
    s["com_estimator"] = {"m_max_rel": 0.5}
    with pytest.raises(scenario.ScenarioError,
                       match=r"com_estimator.m_max_rel: must be in \(0, 0.5\) 1, got 0.5"):
        scenario.validate(s)


def _posbal_scenario(tmp_path, section):
    s = scenario.load("posbal_sanity")
    s["posbal"] = section
    p = tmp_path / "s.json"
    p.write_text(json.dumps(s))
    return s, str(p)


@pytest.mark.parametrize("key,value", [("omega_n_rad_s", 20.5), ("k_zmp", -0.01),
                                       ("foot_leak_s", 0.0), ("zeta", "1")])
def test_out_of_range_posbal_value_is_rejected_by_both_with_a_clear_error(tmp_path, key, value):
    s, p = _posbal_scenario(tmp_path, {key: value})
    row = params.scenario_keys("posbal")[key]
    with pytest.raises(scenario.ScenarioError) as e:
        scenario.validate(s, p)
    msg = str(e.value)
    assert f"posbal.{key}" in msg and f"[{row['lo']:g}, {row['hi']:g}]" in msg and row["unit"] in msg
    c = _c(p)["scenario"]
    assert c["ok"] == 0 and f"posbal.{key}" in c["err"] and f"[{row['lo']:g}, {row['hi']:g}]" in c["err"]


def test_posbal_values_at_the_range_ends_are_accepted_by_both(tmp_path):
    keys = params.scenario_keys("posbal")
    for end in ("lo", "hi"):
        s, p = _posbal_scenario(tmp_path, {k: r[end] for k, r in keys.items()})
        scenario.validate(s, p)
        assert _c(p)["scenario"] == {"ok": 1, "err": ""}


def test_unknown_or_firmware_only_posbal_key_is_rejected_by_both(tmp_path):
    for k in ("omega_n", "lambda"):  # a typo; a row with scenario = 0
        s, p = _posbal_scenario(tmp_path, {k: 1e-3})
        with pytest.raises(scenario.ScenarioError, match=f"posbal.{k}: unknown key"):
            scenario.validate(s, p)
        c = _c(p)["scenario"]
        assert c["ok"] == 0 and f"posbal.{k}: unknown key" in c["err"]


def test_scenario_gains_are_checked_against_cmd_limits():
    s = scenario.load("push_back")
    hi = params.limits()["kp_com_max_N_m"]
    s["gains"] = {"kp_com_xy_N_m": hi}
    scenario.validate(s)
    s["gains"] = {"kp_com_xy_N_m": hi * 1.01}
    with pytest.raises(scenario.ScenarioError, match=r"gains.kp_com_xy_N_m: must be in \[0, 20000\]"):
        scenario.validate(s)
    s["gains"] = {"kp_com_x_N_m": 100}
    with pytest.raises(scenario.ScenarioError, match="unknown key"):
        scenario.validate(s)


def test_docs_tables_are_current_and_a_stale_one_is_found(tmp_path, monkeypatch):
    assert params.main(["--check"]) == 0
    text = open(os.path.join(ROOT, "docs", "parameters.md")).read()
    assert "<!-- BEGIN params posbal -->" in text
    stale = text.replace("| `omega_n_rad_s` | 1.5 |", "| `omega_n_rad_s` | 2.5 |")
    assert stale != text and params.render(stale) == text


def test_a_row_the_reader_cannot_parse_is_an_error(tmp_path, monkeypatch):
    bad = tmp_path / "firmware" / "wbc"
    bad.mkdir(parents=True)
    (bad / "posbal_params.def").write_text(
        'POSBAL_PARAM(zeta, 2.0 * 0.5, 0.1, 5.0, "1", 1, "computed")\n')
    monkeypatch.setattr(params, "ROOT", str(tmp_path))
    with pytest.raises(params.ParamError, match="not a literal"):
        params.read("posbal")
