"""Monte Carlo over model error (tools/hil/montecarlo.py): the sampling, the scenario each
robot gets, and the statistics, checked against independent references (scipy's Wilson
interval, a logistic model with known coefficients)."""
import os

import numpy as np
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

from cbtools.hil import campaign
from cbtools.hil import montecarlo as mc
from cbtools.hil import scenario

CAMPAIGN = os.path.join(ROOT, "hil", "campaigns", "montecarlo.yaml")


def test_samples_are_reproducible_and_fill_the_box():
    c = campaign.load_campaign(CAMPAIGN)
    assert c["n_runs"] >= 300  # issue 12: at least 300 runs
    X, X2 = mc.samples(c), mc.samples(c)
    assert X.shape == (c["n_runs"], len(c["parameters"]))
    assert np.array_equal(X, X2)  # same seed, same robots: the campaign resumes
    for j, (lo, hi) in enumerate(mc.problem(c)["bounds"]):
        assert lo <= X[:, j].min() < lo + 0.01 * (hi - lo)  # Latin hypercube: one per stratum
        assert hi - 0.01 * (hi - lo) < X[:, j].max() <= hi
        strata = np.floor((X[:, j] - lo) / (hi - lo) * len(X)).astype(int)
        assert sorted(strata) == list(range(len(X)))


def test_each_robot_gets_its_parameters_in_the_scenario():
    c = campaign.load_campaign(CAMPAIGN)
    names = mc.problem(c)["names"]
    x = [np.mean(b) for b in mc.problem(c)["bounds"]]
    x[names.index("mass_scale")] = 1.04
    x[names.index("com_offset_y_m")] = -0.015
    x[names.index("noise_scale")] = 2.5
    s = mc.scenario(c, lambda: campaign._base(c), x, 7)
    scenario.validate(s, "mc")
    assert s["model_error"]["mass_scale"] == pytest.approx(1.04)
    assert s["model_error"]["com_offset_m"][1] == pytest.approx(-0.015)
    assert s["ground"]["mu"] == pytest.approx(0.75)
    assert s["sensors"]["gyro_noise_rad_s"] == pytest.approx(2.5 * c["nominal_noise"]["gyro_noise_rad_s"])
    assert s["gains"]["kp_com_z_N_m"] == 5000.0 and s["seed"] == 1007
    (p,) = s["pushes"]
    impulse = 2 * np.hypot(*p["force_N"][:2]) * p["duration_s"] / np.pi  # half-sine
    assert impulse == pytest.approx(c["push"]["impulse_N_s"])
    assert p["force_N"][0] < 0 and abs(p["force_N"][1]) < 1e-6  # 180 deg: backward


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (287, 300), (300, 300), (150, 300)])
def test_wilson_interval_matches_scipy(k, n):
    from scipy.stats import binomtest
    ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = mc.wilson(k, n)
    assert lo == pytest.approx(ref.low, abs=1e-6) and hi == pytest.approx(ref.high, abs=1e-6)


def test_logistic_fit_recovers_a_known_model():
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, size=(3000, 3))
    z = (X - X.mean(0)) / X.std(0)
    b_true = np.array([1.0, -2.0, 0.0, 0.7])  # intercept, then per standardised column
    p = 1 / (1 + np.exp(-(b_true[0] + z @ b_true[1:])))
    y = (rng.uniform(size=len(p)) < p).astype(float)
    b, se = mc.logistic(X, y)
    assert np.all(np.abs(b - b_true) < 4 * se + 1e-9), (b, se)
    assert se[1] < 0.2


def test_analysis_ranks_the_parameter_that_matters():
    """Synthetic campaign rows: the peak error depends on mass_scale only."""
    c = campaign.load_campaign(CAMPAIGN)
    names = mc.problem(c)["names"]
    X = mc.samples(c)
    rows = []
    for i, x in enumerate(X):
        m = x[names.index("mass_scale")]
        err = 0.07 + 2.0 * (m - 1.0) ** 2 + 0.001 * np.sin(7 * i)
        rows.append(dict(zip(names, x), run=i, error="", survived=bool(m < 1.03),
                         com_max_error_m=err))
    c["delta_resamples"] = 5  # the indices themselves do not depend on it, only their intervals
    a = mc.analyse(c, rows)
    assert a["n"] == len(X) and 0 < a["survived"] < len(X)
    top = max(a["delta"], key=lambda t: t[1])
    assert top[0] == "mass_scale", a["delta"]
    lg = max(a["logistic"], key=lambda t: abs(t[1]))
    assert lg[0] == "mass_scale" and lg[1] < 0  # heavier robots fall


def test_bad_montecarlo_campaigns_are_refused(tmp_path):
    text = open(CAMPAIGN).read()
    for bad, msg in ((text.replace("mu: {uniform: [0.5, 1.0]}", "mu: {uniform: [1.0, 0.5]}"),
                      "parameters.mu: expected"),
                     (text.replace("  noise_scale:", "  noise_scal:"), "noise_scal: unknown"),
                     (text.replace("n_runs: 300", "n_runs: 0"), "n_runs must be")):
        p = tmp_path / "c.yaml"
        p.write_text(bad)
        with pytest.raises(campaign.CampaignError, match=msg):
            campaign.load_campaign(str(p))
