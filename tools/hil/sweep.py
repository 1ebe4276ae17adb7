#!/usr/bin/env python3
"""`make sweep`: the largest torso push impulse CB survives without stepping, per direction,
by bisection over full HIL runs (firmware over CAN + hydraulics + ODE).

    tools/hil/sweep.py [--directions back,forward,lateral] [--iterations 6] [--out DIR]

Each trial is the push_back setup with one half-sine push of 0.2 s at the chest, scaled in
magnitude; "survived" = no fall and the CoM back within 2 cm of its target at the end.
Impulse of a half-sine of peak F over T: 2 F T / pi. Results: DIR/sweep.json and a table.
For reference, a linear-inverted-pendulum bound for CB without stepping is about 30-45 N s.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
DURATION = 0.2
DIRS = {"back": [-1.0, 0.0, 0.0], "forward": [1.0, 0.0, 0.0], "lateral": [0.0, -1.0, 0.0]}


def trial(direction, peak_N, workdir, i):
    with open(os.path.join(ROOT, "hil", "scenarios", "push_back.json")) as f:
        s = json.load(f)
    s["name"] = f"sweep_{direction}"
    s["duration_s"] = 7.0
    s["short_duration_s"] = 7.0
    s["pushes"] = [{"link": "chest", "point_m": [0.0, 0.0, 0.25],
                    "force_N": [peak_N * c for c in DIRS[direction]], "t_s": 2.0,
                    "duration_s": DURATION, "profile": "half_sine"}]
    s["pass"] = {"no_fall": True, "com_settle_m": 0.02, "com_settle_s": 4.5}
    path = os.path.join(workdir, f"{direction}_{i}.json")
    with open(path, "w") as f:
        json.dump(s, f)
    run_dir = os.path.join(workdir, f"run_{direction}_{i}")
    p = subprocess.run([sys.executable, os.path.join(HERE, "run.py"), "--scenario", path,
                        "--run-dir", run_dir, "--quiet", "--no-plots"],
                       capture_output=True, text=True, env=dict(os.environ, CB_FREE_PORT="1"))
    if p.returncode not in (0, 1):
        raise SystemExit(f"sweep: trial failed to run ({p.returncode}):\n{p.stderr}")
    with open(os.path.join(run_dir, "summary.json")) as f:
        return json.load(f)["pass"]


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--directions", default="back,forward,lateral")
    ap.add_argument("--iterations", type=int, default=6)
    ap.add_argument("--lo", type=float, default=50.0, help="peak force known to survive (N)")
    ap.add_argument("--hi", type=float, default=600.0, help="peak force known to fail (N)")
    ap.add_argument("--out", default=os.path.join(ROOT, "runs", "sweep"))
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    results = {}
    with tempfile.TemporaryDirectory(dir=a.out) as work:
        for d in a.directions.split(","):
            lo, hi = a.lo, a.hi
            for i in range(a.iterations):
                mid = 0.5 * (lo + hi)
                ok = trial(d, mid, work, i)
                print(f"sweep: {d:8s} trial {i + 1}/{a.iterations}: peak {mid:6.1f} N "
                      f"({2 * mid * DURATION / math.pi:5.1f} N s) -> "
                      f"{'survived' if ok else 'fell / did not recover'}", flush=True)
                lo, hi = (mid, hi) if ok else (lo, mid)
            results[d] = {"peak_force_N": lo, "impulse_N_s": 2 * lo * DURATION / math.pi,
                          "bracket_impulse_N_s": [2 * lo * DURATION / math.pi,
                                                  2 * hi * DURATION / math.pi]}
    with open(os.path.join(a.out, "sweep.json"), "w") as f:
        json.dump(results, f, indent=1)
    print("\nlargest torso push survived without stepping (0.2 s half-sine at the chest):")
    for d, r in results.items():
        print(f"  {d:8s} {r['impulse_N_s']:5.1f} N s  (bracket {r['bracket_impulse_N_s'][0]:.1f}"
              f"-{r['bracket_impulse_N_s'][1]:.1f} N s)")
    print("  reference: linear-inverted-pendulum bound for CB without stepping ~30-45 N s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
