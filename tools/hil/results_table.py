#!/usr/bin/env python3
"""Markdown tables of a set of HIL runs for docs/results.md: truth beside the controller's own
(desired / estimated) numbers, and the closed-loop quality metrics with their bounds.

    tools/hil/results_table.py RUN_DIR...      (each a `make hil run` output folder)

Judges each run again with its scenario file as it is now (bounds and criteria), keeps the
run's own summary.json for the rest; prints to stdout.
"""
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

from cbtools.hil import scenario as scen


def mm(x):
    return "–" if x is None else f"{1000 * x:.1f}"


def pct(x):
    return "–" if x is None else f"{100 * x:.2f}"


def seconds(v):
    if v is None:
        return "–"
    vs = v if isinstance(v, list) else [v]
    return " / ".join("never" if x == float("inf") else f"{x:.2f}" for x in vs)


def row_truth(r):
    m, rep = r.get("metrics", {}), r.get("reported", {})
    verdict = "PASS" if r.get("pass") else "FAIL: " + "; ".join(
        f"{k}" for k, ok in r.get("checks", {}).items() if not ok)
    settle = seconds(m.get("com_settle_s")) if "com_settle_s" in m else "–"
    settle_est = seconds(rep.get("com_settle_s_estimate")) if "com_settle_s_estimate" in rep else "–"
    cop_des = rep.get("cop_des_max_abs_x_m")
    return (f"| `{r['scenario']}` | {verdict} | {settle} | {settle_est} | "
            f"{mm(m.get('cop_margin_min_m'))} | {mm(cop_des)} | "
            f"{pct(m.get('fz_sum_rel_max'))} | {pct(rep.get('fz_des_sum_rel_max'))} |")


def row_quality(r, bounds):
    q = r.get("quality", {})

    def cell(k, scale=1.0, fmt="{:.1f}"):
        if k not in q:
            return "–"
        b = bounds.get(k)
        v = fmt.format(q[k] * scale)
        return v + (f" ({fmt.format(b * scale)})" if b is not None else " (n/a)")
    tau = q.get("tau_rms_Nm", {})
    tb = bounds.get("tau_rms_Nm", {})
    taus = ", ".join(f"{c} {tau[c]:.2f}" + (f" ({tb[c]:g})" if c in tb else "") for c in tau)
    return (f"| `{r['scenario']}` | {cell('corner_fz_rms_N')} | {cell('corner_fz_max_N')} | "
            f"{cell('cop_err_rms_m', 1000)} | {cell('cop_err_max_m', 1000)} | {taus} | "
            f"{cell('com_est_rms_m', 1000)} | {cell('com_est_max_m', 1000)} |")


def main(argv):
    from cbtools.hil import metrics
    runs = []
    for d in argv:  # judged again with the scenario files as they are now
        with open(os.path.join(d, "summary.json")) as f:
            r = json.load(f)
        r.update(metrics.evaluate(scen.load(r["scenario"]), d, short=r.get("short", False)))
        runs.append(r)
    print("| scenario | verdict (truth) | true CoM settles [s] | estimate settles [s] | "
          "true CoP margin min [mm] | desired CoP max \\|x\\| [mm] | Σ true f_z − mg max [%] | "
          "Σ desired f_z + mg max [%] |")
    print("|---|---|---|---|---|---|---|---|")
    for r in runs:
        print(row_truth(r))
    print()
    print("Actual vs desired (bound in the scenario file in parentheses):")
    print()
    print("| scenario | corner f_z RMS [N] | corner f_z max [N] | CoP err RMS [mm] | "
          "CoP err max [mm] | τ true − cmd RMS per class [N m] | CoM est. err RMS [mm] | "
          "CoM est. err max [mm] |")
    print("|---|---|---|---|---|---|---|---|")
    for r in runs:
        try:
            bounds = scen.load(r["scenario"])["pass"].get("quality", {})
        except scen.ScenarioError:
            bounds = {}
        print(row_quality(r, bounds))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
