#!/usr/bin/env python3
"""Propose a scenario's closed-loop quality bounds (`"pass": {"quality": ...}`) from runs.

    tools/hil/quality_bounds.py SCENARIO RUN_DIR [RUN_DIR ...] [--margin 1.5] [--write]

Each bound is `margin` times the worst value over the given runs (say the short and the full
run of the scenario), rounded up to two significant digits. A hung robot gets the torque and
CoM-estimate bounds only (no ground contact). Prints the pass block; --write stores it in the
scenario file. This is how the shipped bounds were set (docs/scenarios.md).
"""
import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

from cbtools.hil import metrics
from cbtools.hil import scenario as scen

GROUND = ("corner_fz_rms_N", "corner_fz_max_N", "cop_err_rms_m", "cop_err_max_m")
ALWAYS = ("com_est_rms_m", "com_est_max_m")


def round_up(x, margin):
    """margin * x rounded up to two significant digits."""
    x *= margin
    if x <= 0:
        return 0.0
    e = math.floor(math.log10(x)) - 1
    return round(math.ceil(x / 10 ** e) * 10 ** e, 9)


def propose(s, run_dirs, margin=1.5):
    """Quality bounds for scenario dict s from its runs (each judged with every bound open)."""
    probe = json.loads(json.dumps(s))
    probe["pass"]["quality"] = {}
    qs = []
    for d in run_dirs:
        r = metrics.evaluate(probe, d)
        if not r.get("quality"):
            raise SystemExit(f"quality_bounds: {d}: no quality metrics ({r.get('reasons')})")
        qs.append(r["quality"])
    keys = ALWAYS + (() if s["mount"] == "hung" else GROUND)
    out = {k: round_up(max(q[k] for q in qs), margin) for k in keys}
    out["tau_rms_Nm"] = {c: round_up(max(q["tau_rms_Nm"][c] for q in qs), margin)
                         for c in metrics.JOINT_CLASSES}
    return out


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("scenario")
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--margin", type=float, default=1.5)
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args(argv)
    if not a.margin >= 1.0:
        print("quality_bounds: --margin must be >= 1", file=sys.stderr)
        return 2
    try:
        s = scen.load(a.scenario)
    except scen.ScenarioError as e:
        print(f"quality_bounds: {e}", file=sys.stderr)
        return 2
    s["pass"]["quality"] = propose(s, a.runs, a.margin)
    scen.validate(s, a.scenario)
    print(json.dumps(s["pass"], indent=1))
    if a.write:
        path = a.scenario if a.scenario.endswith(".json") else scen.path_of(a.scenario)
        with open(path) as f:
            raw = json.load(f)
        raw["pass"] = s["pass"]
        with open(path, "w") as f:
            json.dump(raw, f, indent=1)
            f.write("\n")
        print(f"quality_bounds: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
