#!/usr/bin/env python3
"""Every paper scenario on both emulator engines (ODE, MuJoCo), side by side, graded on the
emulator's truth (docs/cross_sim.md). Each run is an isolated lean HIL run (tools/hil/run.py
--isolated --lean --sim E); runs go WORKERS at a time.

    cross_sim.py [--short] [--workers 2] [--out runs/cross_sim] [--only a,b] [--engines ode,mujoco]
                 [--experiments]
                 [--write-doc] [--tables-from A.json,B.json]

--experiments adds the one-property runs that explain the differences (docs/cross_sim.md
"Differences"); --write-doc rewrites the generated tables of docs/cross_sim.md.
"""
import argparse
import concurrent.futures as cf
import json
import os
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
RUN = [sys.executable, os.path.join(ROOT, "tools", "hil", "run.py")]
DOC = os.path.join(ROOT, "docs", "cross_sim.md")

PAPER = ["push_back", "side_push_liftoff", "push_torso", "push_hip", "push_knee", "squat_torso",
         "leg_reach", "arm_shake", "uneven_ground", "uneven_slope", "gcomp_hung"]
ENGINES = ["ode", "mujoco"]
#: session 5's MuJoCo contact (solref from the frequency on M/8, mixed with the terrain's MJCF
#: defaults, impedance 0.9), the base of the first one-property runs
S5 = {"contact": "timeconst", "ground_mix": True, "impedance": 0.9}
#: one-property runs on push_back: (tag, what changes, scenario overrides)
EXPERIMENTS = [
    ("mj_s5", "MuJoCo, session 5 contact (time constant, mixed with the terrain's, impedance 0.9)",
     {"sim": "mujoco", "mujoco": S5}),
    ("mj_s5_nomix", "s5, terrain values no longer mixed in (priority)",
     {"sim": "mujoco", "mujoco": dict(S5, ground_mix=False)}),
    ("mj_s5_pyramidal", "s5, elliptic -> pyramidal cones",
     {"sim": "mujoco", "mujoco": dict(S5, cone="pyramidal")}),
    ("mj_s5_impratio10", "s5, impratio 1 -> 10", {"sim": "mujoco", "mujoco": dict(S5, impratio=10)}),
    ("mj_s5_noslip5", "s5, noslip 0 -> 5 iterations",
     {"sim": "mujoco", "mujoco": dict(S5, noslip_iterations=5)}),
    ("mj_s5_iter200", "s5, Newton 50 -> 200 iterations, tolerance 1e-10 -> 0",
     {"sim": "mujoco", "mujoco": dict(S5, iterations=200, tolerance=0)}),
    ("mj_s5_d0.5", "s5, impedance 0.9 -> 0.5 (sinks 3x deeper)",
     {"sim": "mujoco", "mujoco": dict(S5, impedance=0.5)}),
    ("mj_s5_d0.2", "s5, impedance 0.9 -> 0.2 (sinks 5x deeper)",
     {"sim": "mujoco", "mujoco": dict(S5, impedance=0.2)}),
    ("mj_spring_d0.9", "spring contact (ODE's k, c in N/m), impedance 0.1 -> 0.9",
     {"sim": "mujoco", "mujoco": {"impedance": 0.9}}),
    ("mj_spring_d0.5", "spring contact, impedance 0.1 -> 0.5",
     {"sim": "mujoco", "mujoco": {"impedance": 0.5}}),
    ("mj_spring_pyramidal", "spring contact, elliptic -> pyramidal cones",
     {"sim": "mujoco", "mujoco": {"cone": "pyramidal"}}),
    ("ode_qs80", "ODE, QuickStep 20 -> 80 iterations (less numerical damping)",
     {"sim": "ode", "ode": {"iterations": 80}}),
]

#: figures per scenario: (label, where, key)
FIGS = [("settle s", "metrics", "com_settle_s"), ("CoP margin min m", "metrics", "cop_margin_min_m"),
        ("max |Σf_z/mg−1|", "metrics", "fz_sum_rel_max"), ("Σf_z ripple N", "metrics", "fz_sum_ripple_N"),
        ("CoP err max m", "quality", "cop_err_max_m"), ("corner f_z max N", "quality", "corner_fz_max_N"),
        ("CoM est rms m", "quality", "com_est_rms_m")]
TRACK = ["com_rms_m", "foot_rms_m", "torso_rms_rad", "arm_moves_m", "com_over_support_m",
         "drift_deg_s", "liftoff_s", "landed", "foot_lift_m"]


def run_one(name, engine, out, short, overrides=None, tag=None):
    d = os.path.join(out, f"{name}-{tag or engine}")
    os.makedirs(d, exist_ok=True)
    scen = name
    if overrides:
        with open(os.path.join(ROOT, "hil", "scenarios", f"{name}.json")) as f:
            s = json.load(f)
        s.update(overrides)
        scen = os.path.join(d, f"{name}.json")
        with open(scen, "w") as f:
            json.dump(s, f, indent=1)
    argv = RUN + ["--scenario", scen, "--isolated", "--lean", "--no-plots", "--quiet",
                  "--run-dir", d] + (["--short"] if short else [])
    if not overrides:
        argv += ["--sim", engine]
    t0 = time.monotonic()
    p = subprocess.run(argv, capture_output=True, text=True, timeout=1800,
                       env=dict(os.environ, CB_FREE_PORT="1"))
    wall = time.monotonic() - t0
    try:
        with open(os.path.join(d, "summary.json")) as f:
            s = json.load(f)
    except (OSError, ValueError):
        s = {"pass": False, "error": (p.stderr or p.stdout)[-500:]}
    s["_wall_s"] = wall
    return name, tag or engine, s


def fmt(v):
    if isinstance(v, list):
        return ", ".join(fmt(x) for x in v) if v else "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}"
    if v is None:
        return "–"
    return str(v)


def diff_pct(a, b):
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b) and a:
        return max(diff_pct(x, y) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        den = max(abs(a), abs(b))
        return 0.0 if den == 0 else 100.0 * abs(a - b) / den
    return 0.0


def table(res, names):
    lines = ["| scenario | engine | truth verdict | failed | " +
             " | ".join(f[0] for f in FIGS) + " | tracking | emulator CPU s | whole-HIL RTF |",
             "|---|---|---|---|" + "---|" * len(FIGS) + "---|---|---|"]
    for n in names:
        for e in ENGINES:
            s = res.get((n, e))
            if s is None:
                continue
            failed = [k for k, ok in s.get("checks", {}).items() if not ok]
            figs = [fmt(s.get(w, {}).get(k)) for _, w, k in FIGS]
            trk = [f"{k}={fmt(s['metrics'][k])}" for k in TRACK if k in s.get("metrics", {})]
            lines.append(f"| {n} | {e} | {'PASS' if s.get('pass') else 'FAIL'} | "
                         f"{', '.join(failed) or '–'} | " + " | ".join(figs) +
                         f" | {'; '.join(trk) or '–'} | {fmt(s.get('cpu_s', {}).get('emulator'))} | "
                         f"{fmt(s.get('rtf'))} |")
    return "\n".join(lines)


def differences(res, names):
    out = []
    for n in names:
        a, b = res.get((n, "ode")), res.get((n, "mujoco"))
        if not a or not b:
            continue
        for sec in ("metrics", "quality"):
            for k, va in a.get(sec, {}).items():
                vb = b.get(sec, {}).get(k)
                if isinstance(va, dict):
                    for kk in va:
                        p = diff_pct(va[kk], (vb or {}).get(kk))
                        if p > 10:
                            out.append((n, f"{sec}.{k}.{kk}", va[kk], (vb or {}).get(kk), p))
                    continue
                p = diff_pct(va, vb)
                if p > 10 and k not in ("cop_margin_min_t_s",):
                    out.append((n, f"{sec}.{k}", va, vb, p))
    lines = ["| scenario | figure | ODE | MuJoCo | difference |", "|---|---|---|---|---|"]
    lines += [f"| {n} | {k} | {fmt(a)} | {fmt(b)} | {p:.0f} % |" for n, k, a, b, p in out]
    return "\n".join(lines)


def experiments_table(res):
    base = {"ode": res.get(("push_back", "ode")), "mujoco": res.get(("push_back", "mujoco"))}
    keys = [("metrics", "com_settle_s"), ("metrics", "quasi_static_s"),
            ("metrics", "fz_sum_ripple_N"), ("metrics", "cop_margin_min_m"),
            ("quality", "cop_err_max_m"), ("quality", "corner_fz_max_N"),
            ("quality", "corner_fz_rms_N"), ("quality", "com_est_rms_m")]
    rows = [("ode", "ODE as shipped (QuickStep 20)", base["ode"]),
            ("mujoco", "MuJoCo as shipped (spring contact, impedance 0.1, elliptic)",
             base["mujoco"])]
    rows += [(t, w, res.get(("push_back", t))) for t, w, _ in EXPERIMENTS]
    lines = ["| run | verdict | " + " | ".join(k for _, k in keys) + " | emulator CPU s |",
             "|---|---|" + "---|" * len(keys) + "---|"]
    for _, what, s in rows:
        if s is None:
            continue
        lines.append(f"| {what} | {'PASS' if s.get('pass') else 'FAIL'} | " +
                     " | ".join(fmt(s.get(w, {}).get(k)) for w, k in keys) +
                     f" | {fmt(s.get('cpu_s', {}).get('emulator'))} |")
    return "\n".join(lines)


def write_doc(blocks):
    with open(DOC) as f:
        text = f.read()
    for name, body in blocks.items():
        a, b = f"<!-- cross_sim:{name} -->", f"<!-- /cross_sim:{name} -->"
        if a in text and b in text:
            i, j = text.index(a) + len(a), text.index(b)
            text = text[:i] + "\n" + body + "\n" + text[j:]
    with open(DOC, "w") as f:
        f.write(text)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--short", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(ROOT, "runs", "cross_sim"))
    ap.add_argument("--only", default="")
    ap.add_argument("--engines", default=",".join(ENGINES),
                    help="engines of the scenario rows (e.g. mujoco after a MuJoCo-only change; "
                         "merge with the other engine's rows by --tables-from)")
    ap.add_argument("--experiments", action="store_true")
    ap.add_argument("--write-doc", action="store_true")
    ap.add_argument("--tables-from", default="",
                    help="no runs: the tables from these cross_sim.json files (comma-separated; "
                         "later files override earlier ones)")
    args = ap.parse_args(argv)
    if args.tables_from:
        res = {}
        for path in args.tables_from.split(","):
            with open(path) as f:
                res.update({tuple(k.split("|")): v for k, v in json.load(f).items()})
        names = [n for n in PAPER if any(k[0] == n for k in res)]
        blocks = {"table": table(res, names), "diffs": differences(res, names),
                  "experiments": experiments_table(res)}
        for v in blocks.values():
            print(v + "\n")
        if args.write_doc:
            write_doc(blocks)
        return 0
    names = [n for n in PAPER if not args.only or n in args.only.split(",")]
    os.makedirs(args.out, exist_ok=True)
    jobs = [(n, e, None, None) for n in names for e in args.engines.split(",")]
    if args.experiments:
        jobs += [("push_back", None, o, t) for t, _, o in EXPERIMENTS]
    res = {}
    cache = os.path.join(args.out, "cross_sim.json")
    t0 = time.monotonic()
    with cf.ThreadPoolExecutor(max_workers=args.workers) as ex:
        futs = [ex.submit(run_one, n, e, args.out, args.short, o, t) for n, e, o, t in jobs]
        for fu in cf.as_completed(futs):
            n, k, s = fu.result()
            res[(n, k)] = s
            print(f"cross_sim: {n} {k}: {'PASS' if s.get('pass') else 'FAIL'} "
                  f"({s['_wall_s']:.0f} s)", flush=True)
    wall = time.monotonic() - t0
    with open(cache, "w") as f:
        json.dump({f"{n}|{k}": v for (n, k), v in res.items()}, f, indent=1)
    blocks = {"table": table(res, names), "diffs": differences(res, names)}
    if args.experiments:
        blocks["experiments"] = experiments_table(res)
    for v in blocks.values():
        print(v + "\n")
    print(f"cross_sim: {len(jobs)} runs in {wall:.0f} s on {args.workers} workers")
    if args.write_doc:
        write_doc(blocks)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
