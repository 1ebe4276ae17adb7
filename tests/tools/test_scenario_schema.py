"""One scenario schema (tools/hil/scenario.py) for the runner, the campaigns and the docs:
every shipped scenario and campaign is valid, and each kind of bad field gets its own error."""
import glob
import json
import os

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

from cbtools.hil import campaign
from cbtools.hil import scenario


def test_shipped_scenarios_and_campaigns_are_valid():
    for n in scenario.all_names():
        scenario.load(n)
    for f in glob.glob(os.path.join(ROOT, "tests", "hil", "scenarios", "*.json")):
        scenario.load(f)
    for f in glob.glob(os.path.join(ROOT, "hil", "campaigns", "*.yaml")):
        campaign.load_campaign(f)


@pytest.mark.parametrize("edit, message", [
    (lambda p: p.update(cop_margn_m=0.01), "pass.cop_margn_m: unknown criterion"),
    (lambda p: p.update(no_fall="yes"), "pass.no_fall: expected true or false"),
    (lambda p: p.update(com_settle_m=float("nan")), "pass.com_settle_m: expected a finite number"),
    (lambda p: p.update(fz_sum_rel=-0.01), "pass.fz_sum_rel: must be >= 0"),
    (lambda p: p["quality"].update(cop_err=1), "pass.quality.cop_err: unknown quality metric"),
    (lambda p: p["quality"]["tau_rms_Nm"].update(legs=1), "tau_rms_Nm.legs: unknown joint class"),
])
def test_bad_pass_block_is_named(edit, message):
    s = json.loads(json.dumps(scenario.load("push_back")))
    edit(s["pass"])
    with pytest.raises(scenario.ScenarioError, match=message.replace("(", r"\(")):
        scenario.validate(s, "push_back")


def test_bad_campaign_is_named(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("name: x\nkind: grid\nscenario: push_back\ngrid: {kp_com_xy_N_m: [100]}\n"
                 "pass: {no_fal: true}\n")
    with pytest.raises(scenario.ScenarioError, match="pass.no_fal: unknown criterion"):
        campaign.load_campaign(str(f))
    f.write_text("name: x\nkind: spiral\nscenario: push_back\n")
    with pytest.raises(campaign.CampaignError, match="kind must be"):
        campaign.load_campaign(str(f))


@pytest.mark.parametrize("error, message", [
    ({"mass_scale": 3.0}, "mass_scale"),
    ({"supply_MPa": 0.5}, "supply_MPa"),
    ({"com_offset_m": [0.3, 0, 0]}, "com_offset_m"),
    ({"valve_bandwith_scale": 1.0}, "valve_bandwith_scale"),
])
def test_bad_model_error_is_refused_by_runner_and_emulator(error, message, tmp_path):
    """The Python schema and the emulator's own parser (hil/apps/scenario_cfg.c) refuse the same
    model_error, each naming the key; the emulator exits 2 before anything starts."""
    import subprocess
    s = json.loads(json.dumps(scenario.load("push_back")))
    s["model_error"] = error
    with pytest.raises(scenario.ScenarioError, match=message):
        scenario.validate(s, "push_back")
    f = tmp_path / "s.json"
    f.write_text(json.dumps(s))
    if message == "valve_bandwith_scale":
        return  # the C parser reads known keys only; unknown keys are the schema's job
    p = subprocess.run([os.path.join(ROOT, "build", "rel", "bin", "cbsim"), "--scenario", str(f),
                        "--shm", "/cb_schema_test", "--run-dir", str(tmp_path)],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and message in p.stderr, p.stderr


def test_model_error_in_range_is_valid():
    s = json.loads(json.dumps(scenario.load("push_back")))
    s["model_error"] = {"mass_scale": 1.05, "inertia_scale": 0.8, "com_offset_m": [0.02, 0, 0],
                        "valve_bandwidth_scale": 0.7, "supply_MPa": 17.0}
    scenario.validate(s, "push_back")


@pytest.mark.parametrize("block, message", [
    ({"enable": 1}, "com_estimator.enable"),
    ({"enable": True, "method": "kalman"}, "com_estimator.method"),
    ({"enable": True, "mass_source": "scale"}, "com_estimator.mass_source"),
    ({"enable": True, "tau_s": -0.1}, "com_estimator"),
    ({"enable": True, "d_max_m": 0.5}, "com_estimator"),
    ({"enable": True, "tau": 0.2}, "com_estimator.tau"),
])
def test_bad_com_estimator_is_refused_by_runner_and_wbc(block, message, tmp_path):
    """Issue 26: the Python schema and the WBC image's parser (hil/operator/comest_app.c,
    wbc_comest_config_valid) refuse the same com_estimator block; cb_wbc_fw exits 2 naming it,
    before it attaches to the lockstep (nothing runs half-configured)."""
    import subprocess
    s = json.loads(json.dumps(scenario.load("push_back")))
    s["com_estimator"] = block
    with pytest.raises(scenario.ScenarioError, match=message):
        scenario.validate(s, "push_back")
    f = tmp_path / "s.json"
    f.write_text(json.dumps(s))
    p = subprocess.run([os.path.join(ROOT, "build", "rel", "bin", "cb_wbc_fw"), "--scenario",
                        str(f), "--shm", "/cb_schema_test_none"],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "com_estimator" in p.stderr, p.stderr


def test_com_estimator_in_range_is_valid():
    s = json.loads(json.dumps(scenario.load("push_back_comest")))
    assert s["com_estimator"]["enable"] is True
    s["com_estimator"].update({"method": "cop_integral", "mass_source": "pins", "tau_s": 0.3,
                               "sole_margin_m": -0.01, "hold_s": 0.0})
    scenario.validate(s, "push_back_comest")


@pytest.mark.parametrize("edit, message", [
    (lambda o: o.update(kp_Nm_rad=float("nan")), "orient_tasks\\[0\\].kp_Nm_rad"),
    (lambda o: o.update(kp_Nm_rad=5000.0), "orient_tasks\\[0\\]: out of range"),
    (lambda o: o.update(step_rad=[0.0, 0.0, 2.0]), "orient_tasks\\[0\\]: out of range"),
    (lambda o: o.update(sine_freq_hz=30.0), "orient_tasks\\[0\\]: out of range"),
    (lambda o: o.update(frame="head"), "orient_tasks\\[0\\].frame"),
    (lambda o: o.update(gain=1), "orient_tasks\\[0\\].gain: unknown key"),
])
def test_bad_orient_task_is_refused_by_runner_and_wbc(edit, message, tmp_path):
    """§III-C orientation task: the Python schema and the WBC image's parser
    (hil/operator/operator_script.c) refuse the same bad "orient_tasks" entry; cb_wbc_fw exits
    2 naming it, before it runs (nothing applied half-way)."""
    import subprocess
    s = json.loads(json.dumps(scenario.load("hand_orient")))
    edit(s["orient_tasks"][0])
    with pytest.raises(scenario.ScenarioError, match=message):
        scenario.validate(s, "hand_orient")
    f = tmp_path / "s.json"
    f.write_text(json.dumps(s).replace("NaN", "\"nan\""))  # JSON has no NaN: a string
    p = subprocess.run([os.path.join(ROOT, "build", "rel", "bin", "cb_wbc_fw"), "--scenario",
                        str(f), "--shm", "/cb_schema_test_none"],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "orient_tasks" in p.stderr, p.stderr
