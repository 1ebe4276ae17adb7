#!/usr/bin/env python3
"""The quick fragility map (8 directions, chest) of both engines in one polar plot.

    cross_fragility.py ODE_CAMPAIGN_DIR MUJOCO_CAMPAIGN_DIR OUT.png

Each directory is the output of `make campaign CAMPAIGN=hil/campaigns/fragility_quick.yaml`
(resp. fragility_quick_mujoco.yaml). Per direction the survivable impulse is bracketed by the
largest impulse survived and the smallest one that was not; the plot draws the bracket's
middle and the bracket as a band, and the table (stdout, markdown) gives both ends."""
import csv
import math
import os
import sys


def brackets(d):
    with open(os.path.join(d, "results.csv")) as f:
        rows = list(csv.DictReader(f))
    out = {}
    for r in rows:
        a = float(r["direction_deg"])
        imp = float(r["impulse_N_s"])
        lo, hi = out.get(a, (0.0, math.inf))
        if r["survived"] in ("True", "true", "1"):
            lo = max(lo, imp)
        else:
            hi = min(hi, imp)
        out[a] = (lo, hi)
    return dict(sorted(out.items()))


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    b = {"ODE": brackets(argv[0]), "MuJoCo": brackets(argv[1])}
    print("| direction (deg) | ODE survived / fell (N·s) | MuJoCo survived / fell (N·s) |")
    print("|---|---|---|")
    for a in b["ODE"]:
        cells = []
        for e in ("ODE", "MuJoCo"):
            lo, hi = b[e].get(a, (math.nan, math.nan))
            cells.append(f"{lo:g} / {'–' if hi == math.inf else f'{hi:g}'}")
        print(f"| {a:g} | {cells[0]} | {cells[1]} |")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="polar")
    for e, col in (("ODE", "tab:blue"), ("MuJoCo", "tab:red")):
        dirs = list(b[e])
        th = [math.radians(a) for a in dirs] + [math.radians(dirs[0])]
        lo = [b[e][a][0] for a in dirs]
        hi = [b[e][a][1] if b[e][a][1] != math.inf else b[e][a][0] for a in dirs]
        mid = [0.5 * (x + y) for x, y in zip(lo, hi)]
        ax.plot(th, mid + mid[:1], "-o", color=col, label=f"{e} (bracket middle)")
        ax.fill_between(th, lo + lo[:1], hi + hi[:1], color=col, alpha=0.2)
    ax.set_title("Largest survivable chest push (0.3 s half-sine, N·s)\n"
                 "0° = forward (+x), 90° = left (+y); band = bisection bracket", fontsize=9)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.12), fontsize=8)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=90)
    print(f"\nwrote {argv[2]}")


if __name__ == "__main__":
    main(sys.argv[1:])
