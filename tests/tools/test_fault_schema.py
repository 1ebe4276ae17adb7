"""The `faults` list has one schema: the C table (firmware/port/hil/cb_fault_plan.c) that the
HIL processes parse with, read by tools/hil/fault_kinds.py for the scenario validation. Checked
against the compiled table (build/rel/bin/cb_fault_table) and, entry by entry, against the C
parser's verdict and message on good and bad lists."""
import json
import os
import subprocess

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TABLE = os.path.join(ROOT, "build", "rel", "bin", "cb_fault_table")

from cbtools.hil import fault_kinds as faults
from cbtools.hil import scenario


def _c(args):
    if not os.path.exists(TABLE):
        pytest.fail(f"{TABLE} missing: build it (make build/rel/bin/cb_fault_table)")
    return subprocess.run([TABLE] + args, capture_output=True, text=True)


def test_python_reads_the_compiled_table():
    c = json.loads(_c([]).stdout)
    py = {k: {"layer": v["layer"], "target": v["target"], "params": [list(p) for p in v["params"]]}
          for k, v in faults.KINDS.items()}
    assert len(py) == 28
    assert py == c


def _every_kind_at(where):
    """One entry per kind with every parameter at its lower / default / upper value."""
    joint = faults.joint_names()[3]
    out = []
    for name, k in faults.KINDS.items():
        e = {"kind": name, "t_s": 1.0, "dur_s": 0.5}
        if k["target"]:
            e[k["target"]] = {"bus": "r_leg", "joint": joint, "axis": "z"}[k["target"]]
        for key, d, lo, hi in k["params"]:
            e[key] = {"lo": lo, "def": d, "hi": hi}[where]
        out.append(e)
    return out


BAD = [
    [{"kind": "can_los", "t_s": 1}],
    [{"kind": "can_loss", "bus": "r_leg"}],
    [{"kind": "can_loss", "t_s": 1}],
    [{"kind": "can_loss", "t_s": 1, "bus": "r_legs"}],
    [{"kind": "can_loss", "t_s": 1, "bus": "r_leg", "rate": 1.5}],
    [{"kind": "can_loss", "t_s": 1, "bus": "r_leg", "burst": 0}],
    [{"kind": "can_loss", "t_s": 1, "bus": "r_leg", "rate": "0.1"}],
    [{"kind": "can_loss", "t_s": 1, "bus": "r_leg", "rat": 0.1}],
    [{"kind": "can_loss", "t_s": -1, "bus": "r_leg"}],
    [{"kind": "supply_drop", "t_s": 1, "to_MPa": 30}],
    [{"kind": "gyro_bias", "t_s": 1, "axis": "w"}],
    [{"kind": "encoder_stuck", "t_s": 1, "joint": "r_elbw"}],
    [{"kind": "imu_dropout", "t_s": 1, "nan": True}],
    ["can_loss"],
    {"kind": "can_loss"},
    [{"kind": "wbc_die", "t_s": 1}] * 33,
    [{"kind": "wbc_die", "t_s": 1, "restart_after_s": -1}],
    [{"kind": "wbc_die", "t_s": 1, "restart_after_s": "1"}],
    [{"kind": "wbc_die", "t_s": 1, "restart_after_s": 601}],
    # issue 21: a restarted WBC takes the robot back once: its wbc_die must be the only one
    [{"kind": "wbc_die", "t_s": 1}, {"kind": "wbc_die", "t_s": 2, "restart_after_s": 1}],
]


@pytest.mark.parametrize("fl", [_every_kind_at("lo"), _every_kind_at("def"),
                                _every_kind_at("hi")] + BAD)
def test_same_verdict_and_message_as_the_c_parser(tmp_path, fl):
    f = tmp_path / "s.json"
    f.write_text(json.dumps({"seed": 1, "faults": fl}))
    c = _c(["--check", str(f)])
    try:
        faults.validate(fl, "faults")
        py = None
    except ValueError as e:
        py = str(e)
    if c.returncode == 0:
        assert py is None, py
        assert c.stdout.strip() == f"ok {len(fl)}"
    else:
        msg = c.stdout.strip().removeprefix("error: ")
        assert py is not None, f"C rejects ({msg}), Python accepts"
        # the C message starts the Python one (which may add the known names); list-level
        # messages carry the list's name in front
        c_msg = msg.replace("'faults' must", "must")
        assert py.startswith(c_msg) or py == "faults: " + c_msg, (msg, py)


def test_scenario_validation_names_the_bad_fault():
    s = json.loads(json.dumps(scenario.load("push_back")))
    s["faults"] = [{"kind": "can_loss", "t_s": 1, "bus": "r_leg"},
                   {"kind": "loadcell_offset", "t_s": 1, "joint": "r_knee", "offset_N": 1e9}]
    with pytest.raises(scenario.ScenarioError,
                       match=r"faults\[1\] \(loadcell_offset\): 'offset_N' = 1e\+09 outside"):
        scenario.validate(s, "push_back")
    s["faults"] = s["faults"][:1]
    scenario.validate(s, "push_back")


def test_scenario_restart_must_fall_inside_the_run():
    s = json.loads(json.dumps(scenario.load("push_back")))
    s["faults"] = [{"kind": "wbc_die", "t_s": 5.0, "restart_after_s": 9.0}]
    with pytest.raises(scenario.ScenarioError, match=r"the WBC restarts at 14 s .*duration_s 14"):
        scenario.validate(s, "push_back")
    s["faults"][0]["restart_after_s"] = 1.0
    scenario.validate(s, "push_back")
