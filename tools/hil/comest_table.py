"""Issue 26: the CoM / mass estimator's convergence, graded on the emulator's truth.

    .venv/bin/python tools/hil/comest_table.py RUN_DIR...     # markdown table on stdout

Each RUN_DIR is a run with `"com_estimator": {"enable": true}` (its comest.csv) and a
`model_error` (scenario.json or the run's copy). Per run:
- the controller's CoM belief (model CoM + estimate, comest.csv `com_x/com_y`, Σ_W) against the
  TRUE CoM relative to the support centre (truth.bin), per 10 ms sample: the estimate's error
  on truth; `t_3mm` = from when it stays within 3 mm (x and y) to the end, `err_end` its mean
  over the last 0.5 s;
- the mass estimate against the true mass (model mass x model_error.mass_scale): `t_1%` = from
  when it stays within 1 %;
- the true CoM's distance from the support centre at the end (mean of the last 0.5 s), and
  whether the robot fell (truth).
"""
import argparse
import csv
import json
import os
import sys

import numpy as np

MODEL_MASS_KG = 93.7  # CB_TOTAL_MASS_KG (build/gen/cb_model.h)


def _truth(d):
    """truth.bin as {column: (N, k) array} through its one reader, metrics.Truth."""
    from cbtools.hil import metrics
    tr = metrics.Truth(d)
    return {name: tr.d[:, a:b] for name, (a, b) in tr.cols.items()}


def _stays_from(t, ok):
    """First time from which ok holds to the end (inf if it does not hold at the end)."""
    if not ok[-1]:
        return float("inf")
    bad = np.nonzero(~ok)[0]
    return float(t[bad[-1] + 1]) if len(bad) else float(t[0])


def _scenario(d):
    for name in ("scenario.json", "scenario_used.json"):
        p = os.path.join(d, name)
        if os.path.exists(p):
            return json.load(open(p))
    sib = os.path.normpath(d) + ".json"  # run.py --scenario X.json --run-dir X
    if os.path.exists(sib):
        return json.load(open(sib))
    raise ValueError(f"no scenario.json in {d} and no {sib}")


def row(d, scenario=None):
    s = scenario or _scenario(d)
    me = s.get("model_error", {})
    off = me.get("com_offset_m", [0.0, 0.0, 0.0])
    m_true = MODEL_MASS_KG * me.get("mass_scale", 1.0)
    T = _truth(d)
    t = T["t_s"][:, 0]
    sc = T["sole_center_w"].reshape(-1, 2, 3).mean(axis=1)
    rel = T["com_w"][:, :2] - sc[:, :2]
    with open(os.path.join(d, "comest.csv")) as f:
        rows = list(csv.DictReader(f))
    e = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    te = e["t_s"]
    tr = np.column_stack([np.interp(te, t, rel[:, 0]), np.interp(te, t, rel[:, 1])])
    err = np.column_stack([e["com_x"], e["com_y"]]) - tr
    ok3 = (np.abs(err) < 0.003).all(axis=1)
    okm = np.abs(e["mass_kg"] / m_true - 1.0) < 0.01
    tail = te > te[-1] - 0.5
    ttail = t > t[-1] - 0.5
    fell = bool(T["fallen"][:, 0].max() > 0.5)
    return {"run": os.path.basename(os.path.normpath(d)),
            "offset_cm": (100 * off[0], 100 * off[1]), "mass_true": m_true,
            "t_3mm": _stays_from(te, ok3), "err_end_mm": 1e3 * np.abs(err[tail]).mean(axis=0),
            "d_end_cm": (100 * e["d_x"][-1], 100 * e["d_y"][-1]),
            "mass_end": float(e["mass_kg"][-1]), "t_1pct": _stays_from(te, okm),
            "com_end_cm": 100 * rel[ttail].mean(axis=0), "fell": fell,
            "adapt_frac": float((e["state"] == 2).mean())}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args(argv)
    print("| run | true offset x, y [cm] | estimate at the end [cm] | error on truth, last 0.5 s "
          "x / y [mm] | within 3 mm from [s] | mass true / est. [kg] | within 1 % from [s] | "
          "true CoM - support centre, end [cm] | fell | time adapting |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for d in a.runs:
        try:
            r = row(d)
        except (OSError, KeyError, ValueError) as ex:
            print(f"| {d} | cannot be evaluated: {ex} |||||||||", file=sys.stdout)
            continue
        f = (lambda x: "never" if x == float("inf") else f"{x:.2f}")
        print(f"| {r['run']} | {r['offset_cm'][0]:+.1f}, {r['offset_cm'][1]:+.1f} | "
              f"{r['d_end_cm'][0]:+.2f}, {r['d_end_cm'][1]:+.2f} | "
              f"{r['err_end_mm'][0]:.1f} / {r['err_end_mm'][1]:.1f} | {f(r['t_3mm'])} | "
              f"{r['mass_true']:.1f} / {r['mass_end']:.1f} | {f(r['t_1pct'])} | "
              f"{r['com_end_cm'][0]:+.1f}, {r['com_end_cm'][1]:+.1f} | "
              f"{'yes' if r['fell'] else 'no'} | {100 * r['adapt_frac']:.0f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
