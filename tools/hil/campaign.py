#!/usr/bin/env python3
"""`make campaign CAMPAIGN=file`: many isolated HIL runs on Dask distributed.

Every run is one task: a scenario in (the base scenario of the campaign file plus this run's
overrides), the truth-graded verdict and metrics out. Each run is the real HIL (`run.py
--lean`: the unmodified firmware images over CAN against the emulator, private CAN buses and
shared memory, no LCM hub/logger), so any number proceed at once on one machine, or on a
cluster.

    tools/hil/campaign.py CAMPAIGN.yaml [--out DIR] [--workers N] [--scheduler tcp://host:8786]

- A `LocalCluster` with one single-threaded worker per core by default; `--scheduler` (or
  SCHEDULER=...) uses an existing cluster whose workers see this checkout at the same path.
- Resumable: a run's folder is named by a hash of its scenario and of the binaries (firmware
  images, emulator), and a folder with a summary.json is reused, so an interrupted campaign
  given the same --out reruns only what is missing (a rebuilt tree reruns everything).
- Every run folder keeps the scenario it ran (scenario.json): `make hil run SCENARIO=<that
  file>` reproduces it alone.
- Output: DIR/results.csv (one row per run), DIR/report.md, plots; progress on stdout.

Campaign files: docs/campaigns.md. Kinds: `fragility` (largest survivable push impulse per
direction x push point x duration, by bisection on the truth verdict), `grid` (a product of
parameter values, e.g. the (K_PC, K_DC) gain map), `faults` (scripted faults against a
base scenario, outcome classified on truth: tools/hil/faults.py, `make faults`) and
`montecarlo` (one push on robots drawn from model-error distributions: tools/hil/montecarlo.py).
"""
import argparse
import csv
import hashlib
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))

from cbtools.hil import faults as fc
from cbtools.hil import montecarlo as mc
from cbtools.hil import scenario as scen

G = 9.81
BUILD = ""  # build_id() of this checkout, set in main()


class CampaignError(ValueError):
    pass


# ---- the task: one isolated HIL run ---------------------------------------------------------

def build_id(root):
    """Hash of the binaries a run executes: a cached result is reused only for the same
    firmware images and emulator (a rebuilt tree reruns everything)."""
    h = hashlib.sha256()
    for b in ("cbsim", "cb_joint_fw", "cb_wbc_fw"):
        with open(os.path.join(root, "build", os.environ.get("VARIANT", "rel"), "bin", b), "rb") as f:
            h.update(hashlib.sha256(f.read()).digest())
    return h.hexdigest()[:16]


def run_one(root, s, out_dir, build, timeout_s=900):
    """Run scenario dict `s` in out_dir/runs/<hash>/ (reused if already finished with the same
    build). Pure function of its arguments, shipped to the Dask workers."""
    import hashlib as _h
    import json as _j
    import os as _o
    import subprocess as _sp
    import time as _t
    key = _h.sha256((_j.dumps(s, sort_keys=True) + build).encode()).hexdigest()[:16]
    d = _o.path.join(out_dir, "runs", key)
    summ = _o.path.join(d, "summary.json")
    if _o.path.exists(summ):
        with open(summ) as f:
            r = _j.load(f)
        r["cached"] = True
        return key, r
    _o.makedirs(d, exist_ok=True)
    sp = _o.path.join(d, "scenario.json")
    with open(sp, "w") as f:
        _j.dump(s, f, indent=1, sort_keys=True)
    from cbtools.hil import supervisor  # PDEATHSIG + own group: a killed worker takes its run down with it
    t0 = _t.monotonic()
    p = _sp.run([_o.path.join(root, ".venv", "bin", "python"), _o.path.join(root, "tools", "hil", "run.py"),
                 "--scenario", sp, "--run-dir", d, "--lean", "--quiet"],
                capture_output=True, text=True, timeout=timeout_s, preexec_fn=supervisor._child_setup,
                env=dict(_o.environ, CB_FREE_PORT="1"))
    with open(_o.path.join(d, "driver.log"), "w") as f:
        f.write(p.stdout + p.stderr)
    if p.returncode not in (0, 1) or not _o.path.exists(summ):
        return key, {"error": f"run.py exit {p.returncode}: {(p.stderr or p.stdout).strip()[-300:]}",
                     "pass": False, "wall_s": _t.monotonic() - t0}
    with open(summ) as f:
        r = _j.load(f)
    r["cached"] = False
    return key, r


# ---- campaign file --------------------------------------------------------------------------

def load_campaign(path):
    import yaml
    if not os.path.exists(path):
        raise CampaignError(f"no campaign file {path} (they live in hil/campaigns/)")
    with open(path) as f:
        try:
            c = yaml.safe_load(f)
        except yaml.YAMLError as e:
            raise CampaignError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(c, dict):
        raise CampaignError(f"{path}: expected a mapping at the top")
    for k in ("name", "kind", "scenario"):
        if k not in c:
            raise CampaignError(f"{path}: missing key '{k}'")
    if c["kind"] not in ("fragility", "grid", "faults", "montecarlo"):
        raise CampaignError(f"{path}: kind must be 'fragility', 'grid', 'faults' or "
                            f"'montecarlo', got {c['kind']!r}")
    c["base"] = scen.load(c["scenario"])
    dur = c.get("duration_s", c["base"]["short_duration_s"])
    if not (isinstance(dur, (int, float)) and 0 < dur <= 600):
        raise CampaignError(f"{path}: duration_s must be in (0, 600], got {dur!r}")
    c["duration_s"] = float(dur)
    if c["kind"] == "fragility":
        f = c.get("fragility")
        if not isinstance(f, dict):
            raise CampaignError(f"{path}: kind fragility needs a 'fragility' block")
        for k in ("directions_deg", "points", "durations_s", "lo_N_s", "hi_N_s", "tol_N_s"):
            if k not in f:
                raise CampaignError(f"{path}: fragility.{k} missing")
        if not 0 <= f["lo_N_s"] < f["hi_N_s"] or f["tol_N_s"] <= 0:
            raise CampaignError(f"{path}: need 0 <= lo_N_s < hi_N_s and tol_N_s > 0")
        for name, pt in f["points"].items():
            if "link" not in pt:
                raise CampaignError(f"{path}: fragility.points.{name} needs 'link'")
    elif c["kind"] == "faults":
        try:
            fc.validate(c, path)
        except fc.FaultCampaignError as e:
            raise CampaignError(str(e)) from None
    elif c["kind"] == "montecarlo":
        try:
            mc.validate(c, path)
        except mc.MonteCarloError as e:
            raise CampaignError(str(e)) from None
    else:
        g = c.get("grid")
        if not isinstance(g, dict) or not g:
            raise CampaignError(f"{path}: kind grid needs a 'grid' block of parameter lists")
        for k, v in g.items():
            if k not in GRID_PARAMS:
                raise CampaignError(f"{path}: grid.{k}: unknown parameter (known: "
                                    f"{', '.join(sorted(GRID_PARAMS))})")
            if not isinstance(v, list) or not v:
                raise CampaignError(f"{path}: grid.{k} must be a non-empty list")
    try:  # every run's scenario goes through the one scenario schema: check one now
        if c["kind"] == "fragility":
            f = c["fragility"]
            sample = push_scenario(c, f["directions_deg"][0], next(iter(f["points"])),
                                   f["durations_s"][0], f["hi_N_s"])
        elif c["kind"] == "faults":
            for _, sample in fc.scenarios(c, lambda: _base(c)):  # every case's faults list
                scen.validate(sample, f"{path} ({sample['name']})")
        elif c["kind"] == "montecarlo":  # the corners of the parameter box
            bounds = mc.problem(c)["bounds"]
            for corner in (0, 1):
                sample = mc.scenario(c, lambda: _base(c), [b[corner] for b in bounds], 0)
                scen.validate(sample, f"{path} (corner {corner})")
        else:
            sample = next(grid_scenarios(c))[1]
        scen.validate(sample, f"{path} (a run's scenario)")
    except (KeyError, TypeError, StopIteration) as e:
        raise CampaignError(f"{path}: malformed campaign: {e!r}") from None
    return c


def _base(c):
    s = json.loads(json.dumps(c["base"]))
    s.update(json.loads(json.dumps(c.get("overrides", {}))))  # e.g. {"controller": "position"}
    s["duration_s"] = s["short_duration_s"] = c["duration_s"]
    s.pop("figure", None)
    return s


def push_scenario(c, direction_deg, point, duration_s, impulse_N_s):
    """Base scenario with its pushes replaced by one half-sine push of the given impulse
    (∫ F dt = 2 F T / π) in the horizontal direction (0 = forward +x, 90 = left +y)."""
    f = c["fragility"]
    s = _base(c)
    pt = f["points"][point]
    peak = impulse_N_s * math.pi / (2.0 * duration_s)
    a = math.radians(direction_deg)
    s["pushes"] = [{"link": pt["link"], "point_m": pt.get("point_m", [0.0, 0.0, 0.0]),
                    "force_N": [round(peak * math.cos(a), 9), round(peak * math.sin(a), 9), 0.0],
                    "t_s": f.get("t_s", 1.5), "duration_s": duration_s, "profile": "half_sine"}]
    s["pass"] = dict(f.get("pass", {"no_fall": True}))
    s["name"] = f"{c['name']}-d{direction_deg:g}-{point}-T{duration_s:g}-I{impulse_N_s:.3f}"
    return s


def _set_gain(key):
    def f(s, v):
        s.setdefault("gains", {})[key] = float(v)
    return f


GRID_PARAMS = {
    "kp_com_xy_N_m": _set_gain("kp_com_xy_N_m"),
    "kd_com_xy_N_s_m": _set_gain("kd_com_xy_N_s_m"),
    "kp_com_z_N_m": _set_gain("kp_com_z_N_m"),
    "kd_com_z_N_s_m": _set_gain("kd_com_z_N_s_m"),
    # the emulator's physics engine (docs/cross_sim.md): sim: [ode, mujoco]
    "sim": lambda s, v: s.__setitem__("sim", str(v)),
    "push_scale": lambda s, v: [p.update(force_N=[x * float(v) for x in p["force_N"]])
                                for p in s.get("pushes", [])],
}


def grid_scenarios(c):
    import itertools
    g = c["grid"]
    keys = list(g)
    for vals in itertools.product(*(g[k] for k in keys)):
        s = _base(c)
        if "pass" in c:
            s["pass"] = dict(c["pass"])
        for k, v in zip(keys, vals):
            GRID_PARAMS[k](s, v)
        s["name"] = f"{c['name']}-" + "-".join(
            f"{k}{v:g}" if isinstance(v, (int, float)) else f"{k}-{v}" for k, v in zip(keys, vals))
        yield dict(zip(keys, vals)), s


# ---- LIP bound (for the fragility plot) -------------------------------------------------------

def lip_bound_N_s(direction_deg, mass_kg, com_height_m, support_xy):
    """Largest impulse a linear inverted pendulum standing on the support polygon survives
    without stepping: the capture point x + v/ω must stay inside, so v ≤ d ω with d the
    distance from the CoM projection (the origin) to the polygon's edge along the direction."""
    a = math.radians(direction_deg)
    u = (math.cos(a), math.sin(a))
    # ray from the origin: the smallest t with (t u) on an edge of the convex polygon
    best = math.inf
    n = len(support_xy)
    for i in range(n):
        (x1, y1), (x2, y2) = support_xy[i], support_xy[(i + 1) % n]
        ex, ey = x2 - x1, y2 - y1
        den = u[0] * ey - u[1] * ex
        if abs(den) < 1e-12:
            continue
        t = (x1 * ey - y1 * ex) / den
        s_ = (x1 * u[1] - y1 * u[0]) / den
        if t > 0 and -1e-9 <= s_ <= 1 + 1e-9:
            best = min(best, t)
    return mass_kg * best * math.sqrt(G / com_height_m)


# ---- driver ---------------------------------------------------------------------------------

class Progress:
    def __init__(self, total_hint):
        self.t0 = time.monotonic()
        self.done = self.failed = self.cached = 0
        self.total = total_hint

    def update(self, r, total=None):
        if total is not None:
            self.total = total
        self.done += 1
        self.cached += bool(r.get("cached"))
        self.failed += bool(r.get("error"))
        el = time.monotonic() - self.t0
        ran = max(self.done - self.cached, 1)
        eta = el / ran * max(self.total - self.done, 0)
        print(f"campaign: {self.done}/{self.total} runs done ({self.cached} reused), "
              f"{self.failed} errors, elapsed {el / 60:.1f} min, ETA {eta / 60:.1f} min", flush=True)


def _row(key, params, r):
    m = r.get("metrics", {})
    return dict(params, hash=key, passed=bool(r.get("pass")), fallen=m.get("fallen"),
                error=r.get("error", ""), wall_s=round(r.get("wall_s", 0.0), 2),
                com_max_error_m=(m.get("com_max_error_m") or [None])[0],
                com_settle_s=(m.get("com_settle_s") or [None])[0],
                cop_margin_min_m=m.get("cop_margin_min_m"), rtf=r.get("rtf"),
                **{f"cpu_{k}_s": v for k, v in r.get("cpu_s", {}).items()},
                reasons="; ".join(f"{k}: {v}" for k, v in r.get("reasons", {}).items()))


def cost_line(rows):
    """Mean wall and CPU time per run, by part (the runs that really ran, not reused ones)."""
    parts = ("emulator", "joint_fw", "wbc_fw", "io_other", "driver")
    ran = [r for r in rows if r.get("cpu_emulator_s") is not None]
    if not ran:
        return "Where the time goes: no run measured its CPU time."
    mean = {p: sum(r.get(f"cpu_{p}_s") or 0.0 for r in ran) / len(ran) for p in parts}
    wall = sum(r["wall_s"] for r in ran) / len(ran)
    return ("Where the time goes, mean per run (CPU s): " +
            ", ".join(f"{p} {mean[p]:.1f}" for p in parts) +
            f"; wall {wall:.1f} s per run (runs overlap on the workers).")


def run_fragility(c, client, out, prog):
    """Bisection per case, all cases concurrently: a case submits its next impulse as soon as
    the previous verdict arrives, so the workers stay busy."""
    from dask.distributed import as_completed
    f = c["fragility"]
    cases = [(d, p, T) for T in f["durations_s"] for p in f["points"] for d in f["directions_deg"]]
    n_steps = math.ceil(math.log2((f["hi_N_s"] - f["lo_N_s"]) / f["tol_N_s"]))
    prog.total = len(cases) * n_steps
    state = {cs: [float(f["lo_N_s"]), float(f["hi_N_s"])] for cs in cases}
    rows, futs = [], as_completed()

    def submit(cs):
        lo, hi = state[cs]
        mid = round(0.5 * (lo + hi), 6)
        s = push_scenario(c, cs[0], cs[1], cs[2], mid)
        fu = client.submit(run_one, ROOT, s, out, BUILD, pure=False)
        fu.case, fu.impulse = cs, mid
        futs.add(fu)

    for cs in cases:
        submit(cs)
    for fu in futs:
        key, r = fu.result()
        cs, imp = fu.case, fu.impulse
        survived = bool(r.get("pass")) and not r.get("error")
        rows.append(_row(key, {"direction_deg": cs[0], "point": cs[1], "push_duration_s": cs[2],
                               "impulse_N_s": imp, "survived": survived}, r))
        state[cs][0 if survived else 1] = imp
        prog.update(r)
        if state[cs][1] - state[cs][0] > f["tol_N_s"] + 1e-9:
            submit(cs)
    return rows, {cs: tuple(v) for cs, v in state.items()}


def run_grid(c, client, out, prog):
    from dask.distributed import as_completed
    items = list(grid_scenarios(c))
    prog.total = len(items)
    futs = []
    for params, s in items:
        fu = client.submit(run_one, ROOT, s, out, BUILD, pure=False)
        fu.params = params
        futs.append(fu)
    rows = []
    for fu in as_completed(futs):
        key, r = fu.result()
        rows.append(_row(key, fu.params, r))
        prog.update(r)
    return rows, None


def write_results(out, rows):
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(os.path.join(out, "results.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def support_polygon():
    """Both soles side by side in the default stance (sole centres at y = ±0.09 m in the
    emulator's truth, soles 0.27 x 0.12 m), counter-clockwise, about the support centre."""
    return [(0.135, -0.15), (0.135, 0.15), (-0.135, 0.15), (-0.135, -0.15)]


def report_fragility(c, out, rows, brackets, wall_s, workers):
    import numpy as np
    f = c["fragility"]
    lines = [f"# Campaign {c['name']}: push fragility", "",
             f"{c.get('description', '')}", "",
             f"Base scenario `{c['scenario']}`, {c['duration_s']:g} s runs, push at "
             f"{f.get('t_s', 1.5):g} s; survival = {', '.join(f.get('pass', {'no_fall': True}))} "
             f"(emulator truth); bisection to ±{f['tol_N_s'] / 2:g} N·s in "
             f"[{f['lo_N_s']:g}, {f['hi_N_s']:g}] N·s. {len(rows)} runs on {workers} workers in "
             f"{wall_s / 60:.1f} min ({len(rows) / (wall_s / 3600):.0f} runs/hour).", "",
             cost_line(rows), "",
             "| push point | duration [s] | direction [deg] | survived up to [N·s] | failed from [N·s] (fell or did not settle) | LIP bound [N·s] |",
             "|---|---|---|---|---|---|"]
    poly = support_polygon()
    z = f.get("com_height_m", 0.85)
    for (d, p, T), (lo, hi) in sorted(brackets.items(), key=lambda x: (x[0][1], x[0][2], x[0][0])):
        lines.append(f"| {p} | {T:g} | {d:g} | {lo:.1f} | {hi:.1f} | "
                     f"{lip_bound_N_s(d, 93.7, z, poly):.1f} |")
    with open(os.path.join(out, "report.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n\n![polar plot](fragility.png)\n")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection="polar")
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(th, [lip_bound_N_s(math.degrees(t), 93.7, z, poly) for t in th], "k--",
            label=f"LIP bound (feet, z = {z:g} m)")
    groups = {}
    for (d, p, T), (lo, hi) in brackets.items():
        groups.setdefault((p, T), []).append((d, lo, hi))
    for (p, T), v in sorted(groups.items()):
        v.sort()
        ds = [math.radians(x[0]) for x in v] + [math.radians(v[0][0])]
        los = [x[1] for x in v] + [v[0][1]]
        ax.plot(ds, los, "o-", label=f"{p}, {T:g} s (survived)")
    ax.set_theta_zero_location("N")  # forward push points up
    ax.set_title(f"{c['name']}: largest survived impulse [N·s] (0° = forward, 90° = left)")
    ax.legend(loc="lower left", fontsize=8, bbox_to_anchor=(-0.1, -0.12))
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fragility.png"), dpi=90)
    plt.close(fig)


def report_grid(c, out, rows, wall_s, workers):
    keys = list(c["grid"])
    lines = [f"# Campaign {c['name']}: grid", "", f"{c.get('description', '')}", "",
             f"Base scenario `{c['scenario']}`, {c['duration_s']:g} s runs, {len(rows)} runs on "
             f"{workers} workers in {wall_s / 60:.1f} min "
             f"({len(rows) / max(wall_s / 3600, 1e-9):.0f} runs/hour).", "", cost_line(rows), "",
             "| " + " | ".join(keys) + " | verdict (truth) | fell | true CoM max error [m] | settles [s] | reasons |",
             "|" + "---|" * (len(keys) + 5)]
    for r in sorted(rows, key=lambda r: [r[k] for k in keys]):
        lines.append("| " + " | ".join(_g(r[k]) for k in keys) +
                     f" | {'PASS' if r['passed'] else 'FAIL'} | {r['fallen']} | "
                     f"{r['com_max_error_m'] if r['com_max_error_m'] is None else round(r['com_max_error_m'], 4)} | "
                     f"{_fmt_s(r['com_settle_s'])} | {r['reasons'][:120]} |")
    png = grid_plot(c, out, rows) if len(keys) == 2 else None
    with open(os.path.join(out, "report.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n" + (f"\n![grid]({png})\n" if png else ""))


def _g(v):
    """A grid value: numbers as %g, names (sim: ode, mujoco) as they are."""
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


def _fmt_s(v):
    return "–" if v is None else ("never" if v == math.inf else f"{v:.2f}")


def grid_plot(c, out, rows):
    """Two-parameter grid: fell / up but not settled / passed, with the settling time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    kx, ky = list(c["grid"])
    xs, ys = sorted(c["grid"][kx]), sorted(c["grid"][ky])
    fig, ax = plt.subplots(figsize=(7, 5))
    for r in rows:
        i, j = xs.index(r[kx]), ys.index(r[ky])
        col = "tab:red" if r["fallen"] else ("tab:green" if r["passed"] else "tab:orange")
        ax.add_patch(plt.Rectangle((i - 0.45, j - 0.45), 0.9, 0.9, color=col, alpha=0.7))
        st = r["com_settle_s"]
        txt = "fell" if r["fallen"] else ("up, not settled" if st in (None, math.inf)
                                          else f"{st:.2f} s")
        ax.text(i, j, txt, ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(xs)), [_g(x) for x in xs])
    ax.set_yticks(range(len(ys)), [_g(y) for y in ys])
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_ylim(-0.5, len(ys) - 0.5)
    ax.set_xlabel(kx)
    ax.set_ylabel(ky)
    ax.set_title(f"{c['name']}: red fell, orange up but not settled, green passed (settling time)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "grid.png"), dpi=90)
    plt.close(fig)
    return "grid.png"


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("campaign")
    ap.add_argument("--out", help="output folder (default runs/campaign-<ts>-<name>); give an "
                                  "existing one to resume")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--scheduler", default=os.environ.get("SCHEDULER") or None)
    args = ap.parse_args(argv)
    try:
        c = load_campaign(args.campaign)
    except (CampaignError, scen.ScenarioError) as e:
        print(f"campaign: {e}", file=sys.stderr)
        return 2
    stamp = (time.strftime("faults-%Y%m%d-%H%M%S") if c["kind"] == "faults"  # issue 11's name
             else time.strftime("campaign-%Y%m%d-%H%M%S-") + c["name"])
    out = args.out or os.path.join(ROOT, "runs", stamp)
    out = os.path.abspath(out)
    os.makedirs(os.path.join(out, "runs"), exist_ok=True)
    from dask.distributed import Client, LocalCluster
    if args.scheduler:
        client, cluster, workers = Client(args.scheduler), None, "cluster"
        workers = len(client.scheduler_info().get("workers", {}))
        print(f"campaign: {c['name']} on {args.scheduler} ({workers} workers), output {out}")
    else:
        # threads: each task is a run.py subprocess (the GIL is not in the way), and the
        # runs stay children of this process (PDEATHSIG), so Ctrl-C or a kill leaves no orphans
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=False,
                               dashboard_address=None)
        client, workers = Client(cluster), args.workers
        print(f"campaign: {c['name']} on a LocalCluster of {workers} workers, output {out}")
    global BUILD
    BUILD = build_id(ROOT)
    prog = Progress(0)
    t0 = time.monotonic()
    try:
        if c["kind"] == "fragility":
            rows, brackets = run_fragility(c, client, out, prog)
        elif c["kind"] == "faults":
            rows, brackets = fc.run(c, client, out, prog, ROOT, BUILD, lambda: _base(c)), None
        elif c["kind"] == "montecarlo":
            rows, brackets = mc.run(c, client, out, prog, ROOT, BUILD, lambda: _base(c)), None
        else:
            rows, brackets = run_grid(c, client, out, prog)
    except KeyboardInterrupt:
        print("\ncampaign: interrupted; finished runs are kept, rerun with "
              f"--out {out} to resume", file=sys.stderr)
        return 130
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    wall = time.monotonic() - t0
    write_results(out, rows)
    unmet = []
    if c["kind"] == "fragility":
        report_fragility(c, out, rows, brackets, wall, workers)
    elif c["kind"] == "montecarlo":
        a = mc.report(c, out, rows, wall, workers)
        print(f"campaign: survived {a['survived']}/{a['n']} ({a['rate'] * 100:.1f} %, 95 % CI "
              f"{a['ci95'][0] * 100:.1f}-{a['ci95'][1] * 100:.1f} %)")
    elif c["kind"] == "faults":
        fc.write_json(out, rows)
        unmet = fc.report(c, out, rows, wall, workers)
        print(f"campaign: fault targets not met: {len(unmet)}"
              + (f" ({', '.join(r['case'] for r in unmet)})" if unmet else ""))
    else:
        report_grid(c, out, rows, wall, workers)
    errors = sum(bool(r["error"]) for r in rows)
    print(f"campaign: {len(rows)} runs ({prog.cached} reused), {errors} errors, "
          f"{wall / 60:.1f} min; {os.path.join(out, 'report.md')}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
