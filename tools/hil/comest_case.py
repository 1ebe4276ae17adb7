"""Issue 26: one estimator case as a scenario file, for the measurements in
docs/robustness/comest.md ("Session 7").

    .venv/bin/python tools/hil/comest_case.py OUT.json --offset -0.02 0 [--off] [--no-push]
        [--orient] [--set hold_s=0.05 ...] [--mass-scale 1.047] [--impulse 27.2]
    .venv/bin/python tools/hil/run.py --scenario OUT.json --lean --run-dir RUN
    cp OUT.json RUN/scenario.json && .venv/bin/python tools/hil/comest_table.py RUN

The case is push_back_comest (hil/scenarios) with the Monte Carlo's setting
(hil/campaigns/montecarlo_comest.yaml): K_PC,z = 5000 N/m, 5 s, one half-sine chest push
of 27.2 N s backward at t = 1.5 s over 0.3 s, settling judged from where the true CoM rested
before the push; plus an unknown CoM offset (model_error.com_offset_m, every link), the
estimator on (or --off), optionally the paper's base orientation moment (42)
(wbc_flags ORIENT_CONTROL) and any com_estimator row of firmware/wbc/wbc_comest_params.def.
"""
import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
BASE = os.path.join(HERE, "..", "..", "hil", "scenarios", "push_back_comest.json")


def build(a):
    s = json.load(open(BASE))
    s["name"] = os.path.splitext(os.path.basename(a.out))[0]
    s["description"] = "issue 26 case (tools/hil/comest_case.py): " + " ".join(sys.argv[2:])
    s["duration_s"] = s["short_duration_s"] = a.duration
    if a.no_push:
        s["pushes"], s["pass"] = [], {"no_fall": True}
    else:
        peak = a.impulse * math.pi / (2.0 * 0.3)  # half-sine: impulse = 2 F T / pi
        d = math.radians(a.direction)
        s["pushes"] = [{"link": "chest", "point_m": [0.0, 0.0, 0.25],
                        "force_N": [round(peak * math.cos(d), 9), round(peak * math.sin(d), 9), 0.0],
                        "t_s": 1.5, "duration_s": 0.3, "profile": "half_sine"}]
        s["pass"] = {"no_fall": True, "com_settle_m": 0.02, "com_settle_s": 3.0,
                     "com_settle_ref": "rest"}
    s["gains"] = dict(s["gains"], kp_com_z_N_m=5000.0)
    me = {"com_offset_m": [a.offset[0], a.offset[1], 0.0]}
    if a.mass_scale is not None:
        me["mass_scale"] = a.mass_scale
    s["model_error"] = me
    ce = {"enable": not a.off, "method": "ls"}
    for kv in a.set:
        k, v = kv.split("=", 1)
        ce[k] = float(v)
    s["com_estimator"] = ce
    if a.orient:
        s["wbc_flags"] = ["ORIENT_CONTROL"]
    return s


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("out")
    p.add_argument("--offset", nargs=2, type=float, default=[0.0, 0.0], metavar=("X_M", "Y_M"))
    p.add_argument("--off", action="store_true", help="estimator off (the paper controller)")
    p.add_argument("--no-push", action="store_true")
    p.add_argument("--orient", action="store_true", help="wbc_flags ORIENT_CONTROL, (42)")
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE")
    p.add_argument("--mass-scale", type=float)
    p.add_argument("--impulse", type=float, default=27.2)
    p.add_argument("--direction", type=float, default=180.0, help="deg, 0 = forward")
    p.add_argument("--duration", type=float, default=5.0)
    a = p.parse_args(argv)
    s = build(a)
    from cbtools.hil import scenario  # the driver's validator: a bad case fails here, naming the key
    try:
        scenario.validate(s, a.out)
    except scenario.ScenarioError as e:
        sys.exit(f"comest_case: {e}")
    with open(a.out, "w") as f:
        json.dump(s, f, indent=1)
    print(a.out)


if __name__ == "__main__":
    main()
