"""Fault campaign (issue 11, `make faults`, docs/faults.md): every fault kind at 2-3 severities
against push_back, each run judged on what physically happened (the emulator's truth).

A campaign file of kind `faults` (hil/campaigns/faults.yaml) lists cases; each case is the base
scenario plus a `faults` list (firmware/port/hil/cb_fault_plan.h). tools/hil/campaign.py runs
them on Dask like any campaign; this module builds the run scenarios, classifies each run's
outcome from its truth record, and writes the report.

Outcome, from truth only (never from what the controller says about itself):
  balanced            no fall, and the campaign's pass criteria hold (CoM settles after the push)
  degraded but up     no fall, the pelvis stays within DESCENT_DROP_M of its height at the fault,
                      but the pass criteria fail (e.g. the CoM does not settle within bounds)
  controlled descent  the pelvis went down by more than DESCENT_DROP_M, or the fall detector
                      fired, while the CoM speed stayed below FALL_SPEED_M_S: the robot was
                      lowered, not dropped
  fell                the fall detector fired with the CoM moving faster than FALL_SPEED_M_S
A case whose outcome cannot be evaluated (no truth, run error) is `unevaluable`, a failure.

Detection latency and reaction come from the run's summary.json `faults` block (what the
firmware reported, on CB_FAULT); the outcome does not depend on them. The firmware's own
"no NaN reached a valve or a CAN frame" counters are reported beside an independent check: the
valve currents in the truth record are finite.
"""
import json
import math
import os

import numpy as np

OUTCOMES = ("balanced", "degraded but up", "controlled descent", "fell")
DESCENT_DROP_M = 0.05  # pelvis lower than at the fault by more than this: not "up"
FALL_SPEED_M_S = 1.0  # CoM speed above this while falling: uncontrolled
EXPAND_ALL = {"bus": ["r_leg", "l_leg", "torso_neck", "r_arm", "l_arm"]}


class FaultCampaignError(ValueError):
    pass


def layer_of(root, kind):
    """The kind's layer, from the C table (tools/hil/fault_kinds.py reads cb_fault_plan.c)."""
    from cbtools.hil import fault_kinds
    return fault_kinds.KINDS.get(kind, {}).get("layer", "?")


def validate(c, path):
    """Checks the `faults` block of a campaign file; raises FaultCampaignError."""
    cases = c.get("cases")
    if not isinstance(cases, list) or not cases:
        raise FaultCampaignError(f"{path}: kind faults needs a non-empty 'cases' list")
    names = set()
    for i, cs in enumerate(cases):
        where = f"{path}: cases[{i}]"
        if not isinstance(cs, dict) or "name" not in cs or "faults" not in cs:
            raise FaultCampaignError(f"{where}: needs 'name' and 'faults'")
        if cs["name"] in names:
            raise FaultCampaignError(f"{where}: duplicate name {cs['name']!r}")
        names.add(cs["name"])
        if not isinstance(cs["faults"], list) or not cs["faults"]:
            raise FaultCampaignError(f"{where} ({cs['name']}): 'faults' must be a non-empty list")
        if "pushes" in cs and not isinstance(cs["pushes"], list):
            raise FaultCampaignError(f"{where} ({cs['name']}): 'pushes' must be a list of "
                                     f"pushes (docs/scenarios.md), [] for none")
        for t in cs.get("target", []):
            if t not in OUTCOMES:
                raise FaultCampaignError(f"{where} ({cs['name']}): target {t!r} is not one of "
                                         f"{', '.join(OUTCOMES)}")


def expand(fault, t_default):
    """One campaign fault entry -> scenario fault entries (`bus: all` -> one per bus)."""
    out = [dict(fault)]
    for key, values in EXPAND_ALL.items():
        if fault.get(key) == "all":
            out = [dict(f, **{key: v}) for f in out for v in values]
    for f in out:
        f.setdefault("t_s", t_default)
    return out


def scenarios(c, base):
    """(case, scenario) for every case: the base scenario plus the case's faults."""
    t0 = float(c.get("fault_t_s", 1.5))
    for cs in c["cases"]:
        s = base()
        if "pass" in c:
            s["pass"] = dict(c["pass"])
        s["faults"] = [g for f in cs["faults"] for g in expand(f, t0)]
        if "pushes" in cs:  # a case's own pushes replace the base scenario's (issue 21)
            s["pushes"] = [dict(p) for p in cs["pushes"]]
        s["name"] = f"{c['name']}-{cs['name']}"
        yield cs, s


def classify(run_dir, s, r):
    """Outcome of one run from its truth record (+ the verdict run.py computed on truth).
    Returns a dict of report fields."""
    from cbtools.hil.metrics import Truth, Unevaluable
    out = {"outcome": "unevaluable", "why": ""}
    if r.get("error"):
        out["why"] = r["error"]
        return out
    try:
        tr = Truth(run_dir)
        t, com, vcom = tr["t_s"], tr["com_w"], tr["com_vel_w"]
        base, fallen, valve = tr["base_pos_w"], tr["fallen"], tr["valve_current_A"]
    except Unevaluable as e:
        out["why"] = str(e)
        return out
    t_f = min(f["t_s"] for f in s["faults"])
    after = t >= t_f
    if not after.any():
        out["why"] = f"the run ended (t = {t[-1]:.2f} s) before the first fault at {t_f:.2f} s"
        return out
    i0 = int(np.argmax(after))
    drop = float(base[i0, 2] - base[after, 2].min())
    speed = np.linalg.norm(vcom[after], axis=1)
    err_xy = np.hypot(com[after, 0] - com[i0, 0], com[after, 1] - com[i0, 1])
    fell_at = float(t[np.argmax(fallen > 0)]) if (fallen > 0).any() else None
    out.update(peak_com_error_m=float(err_xy.max()), pelvis_drop_m=drop,
               peak_com_speed_m_s=float(speed.max()), fall_t_s=fell_at,
               valve_nan_truth=int((~np.isfinite(valve)).sum()), t_end_s=float(t[-1]))
    if fell_at is not None and speed.max() > FALL_SPEED_M_S:
        out["outcome"] = "fell"
        out["why"] = (f"fall detector at t = {fell_at:.2f} s, CoM speed up to "
                      f"{speed.max():.2f} m/s")
    elif fell_at is not None or drop > DESCENT_DROP_M:
        out["outcome"] = "controlled descent"
        out["why"] = (f"pelvis down {drop * 100:.0f} cm, CoM speed at most {speed.max():.2f} m/s"
                      + (f", on the ground at t = {fell_at:.2f} s" if fell_at is not None else ""))
    elif r.get("pass"):
        out["outcome"] = "balanced"
    else:
        out["outcome"] = "degraded but up"
        out["why"] = "; ".join(f"{k}: {v}" for k, v in r.get("reasons", {}).items())
    return out


def detection(s, r):
    """Detection latency and reaction of the first injected fault, from summary.json."""
    fb = r.get("faults")
    if not isinstance(fb, dict):
        return {"detected": "not reported", "latency_ms": None, "reaction": "",
                "nan_blocked": None, "records_lost": None}
    det = [d for d in fb.get("detected", []) if d.get("injected") is not None]
    first = min(det, key=lambda d: d.get("t_s", math.inf)) if det else None
    nb = fb.get("nan_blocked", {})
    return {"detected": (f"{first.get('source', '?')}: {first.get('kind', '?')}" if first
                         else "not detected"),
            "latency_ms": first.get("latency_ms") if first else None,
            "reaction": first.get("reaction", "") if first else "",
            "nan_blocked": sum(v for v in nb.values() if isinstance(v, (int, float))),
            "records_lost": fb.get("records_lost")}


def plot_case(run_dir, s, png, title):
    """CoM error, pelvis height and CoM speed over time, fault window shaded."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from cbtools.hil.metrics import Truth
    tr = Truth(run_dir)
    t, com, vcom, base = tr["t_s"], tr["com_w"], tr["com_vel_w"], tr["base_pos_w"]
    fig, ax = plt.subplots(3, 1, figsize=(7, 5.5), sharex=True)
    ax[0].plot(t, (com[:, 0] - com[0, 0]) * 100, label="x")
    ax[0].plot(t, (com[:, 1] - com[0, 1]) * 100, label="y")
    ax[0].set_ylabel("true CoM − start (cm)")
    ax[0].legend(loc="best", fontsize=8)
    ax[1].plot(t, base[:, 2], color="k")
    ax[1].set_ylabel("pelvis z (m)")
    ax[2].plot(t, np.linalg.norm(vcom, axis=1), color="C3")
    ax[2].axhline(FALL_SPEED_M_S, ls="--", color="grey", lw=0.8)
    ax[2].set_ylabel("|CoM vel| (m/s)")
    ax[2].set_xlabel("t (s)")
    for f in s["faults"]:
        t1 = f["t_s"] + f["dur_s"] if f.get("dur_s") else t[-1]
        for a in ax:
            a.axvspan(f["t_s"], t1, color="C1", alpha=0.12, lw=0)
    for p in s.get("pushes", []):
        for a in ax:
            if p["t_s"] <= t[-1]:
                a.axvline(p["t_s"], color="C2", lw=0.8)
    ax[2].set_xlim(t[0], t[-1])
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def _fmt(v, fmt):
    return "—" if v is None else format(v, fmt)


def report(c, out, rows, wall_s, workers):
    """runs/faults-<ts>/report.md: one row per case, targets, plots for unmet targets."""
    lines = [f"# Fault campaign `{c['name']}`", "",
             c.get("description", "").strip(), "",
             f"{len(rows)} runs on {workers} workers in {wall_s / 60:.1f} min. Base scenario "
             f"`{c['scenario']}`, {c['duration_s']:g} s per run, faults from "
             f"t = {c.get('fault_t_s', 1.5):g} s (push at 2.0 s). Outcome from the emulator's "
             "truth (tools/hil/faults.py: balanced / degraded but up / controlled descent / "
             "fell); detection and reaction as the firmware reported them (summary.json "
             "`faults`, CB_FAULT).", "",
             "| case | layer | outcome | target | detected by | latency (ms) | reaction | "
             "peak CoM err (cm) | pelvis drop (cm) | NaN blocked | NaN at valves (truth) | "
             "records lost |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    unmet = []
    for r in rows:
        tgt = r.get("target") or []
        met = (r["outcome"] in tgt) if tgt else None
        mark = "" if met is None else (" ✔" if met else " ✘ **not met**")
        if met is False or r["outcome"] == "unevaluable":
            unmet.append(r)
        lines.append(
            f"| {r['case']} | {r['layer']} | {r['outcome']} | {' or '.join(tgt) or '—'}{mark} | "
            f"{r['detected']} | {_fmt(r['latency_ms'], '.1f')} | {r['reaction'] or '—'} | "
            f"{_fmt(r.get('peak_com_error_m') and r['peak_com_error_m'] * 100, '.1f')} | "
            f"{_fmt(r.get('pelvis_drop_m') is not None and r['pelvis_drop_m'] * 100 or None, '.1f')} | "
            f"{_fmt(r['nan_blocked'], 'd')} | {_fmt(r.get('valve_nan_truth'), 'd')} | "
            f"{_fmt(r['records_lost'], 'd')} |")
    counts = {o: sum(r["outcome"] == o for r in rows) for o in OUTCOMES + ("unevaluable",)}
    lines += ["", "Outcomes: " + ", ".join(f"{o} {n}" for o, n in counts.items() if n) + ".", ""]
    if unmet:
        lines += ["## Targets not met, and why", ""]
        for r in unmet:
            lines += [f"### {r['case']}: {r['outcome']}", "",
                      f"Target: {' or '.join(r.get('target') or []) or '—'}. {r['why']}", "",
                      f"Run folder `{os.path.relpath(r['run_dir'], out)}` (reproduce alone: "
                      f"`make hil run SCENARIO={os.path.join(r['run_dir'], 'scenario.json')}`).",
                      ""]
            if r.get("plot"):
                lines += [f"![{r['case']}]({os.path.relpath(r['plot'], out)})", ""]
    else:
        lines += ["Every target met.", ""]
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(lines))
    return unmet


def run(c, client, out, prog, root, build, base):
    """Submit every case, classify as they finish; rows in case order."""
    from dask.distributed import as_completed

    from cbtools.hil.campaign import run_one
    items = list(scenarios(c, base))
    prog.total = len(items)
    futs = []
    for cs, s in items:
        fu = client.submit(run_one, root, s, out, build, pure=False)
        fu.case, fu.scen = cs, s
        futs.append(fu)
    done = {}
    for fu in as_completed(futs):
        key, r = fu.result()
        cs, s = fu.case, fu.scen
        rd = os.path.join(out, "runs", key)
        row = {"case": cs["name"], "layer": layer_of(root, s["faults"][0]["kind"]),
               "target": cs.get("target", []), "hash": key, "run_dir": rd,
               "wall_s": round(r.get("wall_s", 0.0), 1), "error": r.get("error", "")}
        row.update(classify(rd, s, r))
        row.update(detection(s, r))
        if (row.get("target") and row["outcome"] not in row["target"]) or row["outcome"] == "fell":
            try:
                png = os.path.join(out, f"{cs['name']}.png")
                plot_case(rd, s, png, f"{cs['name']}: {row['outcome']}")
                row["plot"] = png
            except Exception as e:  # noqa: BLE001 - the report says the plot is missing
                row["why"] += f" (no plot: {e})"
        done[cs["name"]] = row
        prog.update(r)
    return [done[cs["name"]] for cs, _ in items if cs["name"] in done]


def write_json(out, rows):
    with open(os.path.join(out, "results.json"), "w") as f:
        json.dump(rows, f, indent=1, default=str)
