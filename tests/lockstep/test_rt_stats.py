"""The real-time loop's histogram (firmware/port/hil/cb_rt_stats.c) against numpy on the same
samples: counts, overflow, exact min/max/mean, and each quantile = numpy's nearest-rank one,
np.quantile(x, q, method="inverted_cdf"), rounded up to its 1 us bin's upper edge, never above
the max (in the overflow, beyond 50 ms: the max). Not np.percentile(x, 99.9): 99.9 / 100 is
0.9990000000000001 there, one rank higher for n = 10 000."""
import json
import os
import subprocess

import numpy as np
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TOOL = os.path.join(ROOT, "build", os.environ.get("VARIANT", "rel"), "bin", "rt_stats_tool")
BIN_NS, LAST_NS = 1000, 50_000_000


def run_tool(samples):
    p = subprocess.run([TOOL], input="\n".join(str(int(v)) for v in samples) + "\n",
                       capture_output=True, text=True, timeout=60, check=True)
    return json.loads(p.stdout)


def expected_quantile(x, q):
    s = int(np.quantile(x, q, method="inverted_cdf"))
    if s >= LAST_NS:
        return int(x.max())
    return min((s // BIN_NS + 1) * BIN_NS, int(x.max()))


rng = np.random.default_rng(20261218)
CASES = {
    "exponential": rng.exponential(8_000, 20_000),
    "bimodal_tail": np.concatenate([rng.normal(3_000, 400, 9_900), rng.uniform(1e5, 6e6, 100)]),
    "overflow": np.concatenate([rng.exponential(2_000, 990), rng.uniform(5.1e7, 2e8, 10)]),
    "mostly_overflow": rng.uniform(4e7, 9e7, 1_000),
    "negative_clamped": rng.normal(500, 2_000, 5_000),
    "bin_edges": np.array([0, 999, 1000, 1001, 1999, 2000, 49_999_999, 50_000_000] * 125),
    "one": np.array([12_345]),
    "two": np.array([7, 123_456_789]),
    "n1000": rng.integers(0, 100_000, 1000),
    "n1001": rng.integers(0, 100_000, 1001),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_quantiles_match_numpy(name):
    raw = np.asarray(CASES[name]).astype(np.int64)
    x = np.clip(raw, 0, None)  # a negative latency is counted as 0
    r = run_tool(raw)
    assert r["n"] == len(x)
    assert r["overflow"] == int((x >= LAST_NS).sum())
    assert r["max_ns"] == int(x.max()) and r["min_ns"] == int(x.min())
    for key, q in (("p50_ns", 0.5), ("p99_ns", 0.99), ("p999_ns", 0.999), ("p100_ns", 1.0)):
        assert r[key] == expected_quantile(x, q), (key, r[key], expected_quantile(x, q))
        exact = np.quantile(x, q, method="inverted_cdf")
        assert exact <= r[key] <= exact + BIN_NS or r[key] == x.max()
    j = r["json"]
    assert j["n"] == len(x) and j["overflow"] == r["overflow"]
    assert j["p50_us"] <= j["p99_us"] <= j["p999_us"] <= j["max_us"]
    assert j["max_us"] == pytest.approx(x.max() / 1e3, abs=1e-3)
    assert j["mean_us"] == pytest.approx(x.mean() / 1e3, abs=1e-3)


def test_empty():
    r = run_tool([])
    assert r["n"] == 0 and r["p50_ns"] == -1 and r["p100_ns"] == -1
    assert r["json"]["p99_us"] is None and r["json"]["max_us"] is None
