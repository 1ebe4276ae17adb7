"""Monte Carlo over model error (issue 12, hil/campaigns/montecarlo.yaml, docs/robustness.md).

A campaign of kind `montecarlo` runs one push, at a fixed fraction of the nominal survivable
impulse, on N robots that each differ from the firmware's model. The parameters are drawn from
the distributions in the campaign file: mass, CoM offset, link inertias, valve bandwidth,
supply pressure, ground friction, sensor noise and IMU bias. The controller is never told.
Every run is the real HIL (campaign.run_one), judged on the emulator's truth.

Sampling: a Latin hypercube over the parameters' ranges (SALib.sample.latin), seeded, so the
campaign is reproducible and resumable (the same draws give the same run hashes).

Analysis (report.md, montecarlo.png):
- the survival rate, with its 95 % Wilson score interval;
- the sensitivity ranking:
  - of the survival: a logistic fit of survived ~ the standardised parameters (scipy), with
    Wald intervals, when the runs hold at least 5 falls and 5 survivals;
  - of the peak true CoM error after the push: SALib's moment-independent delta indices
    (Borgonovo; they work on any sample, not only a Sobol design), with bootstrap intervals.
"""
import math
import os

import numpy as np

#: parameter -> how it enters the scenario (docs/campaigns.md lists them)
PARAMS = {
    "mass_scale": lambda s, v: s.setdefault("model_error", {}).update(mass_scale=v),
    "com_offset_x_m": lambda s, v: _com(s, 0, v),
    "com_offset_y_m": lambda s, v: _com(s, 1, v),
    "inertia_scale": lambda s, v: s.setdefault("model_error", {}).update(inertia_scale=v),
    "valve_bandwidth_scale":
        lambda s, v: s.setdefault("model_error", {}).update(valve_bandwidth_scale=v),
    "supply_MPa": lambda s, v: s.setdefault("model_error", {}).update(supply_MPa=v),
    "mu": lambda s, v: s.setdefault("ground", {}).update(mu=v),
    "noise_scale": lambda s, v: s.setdefault("_noise_scale", v),
    "gyro_bias_x_rad_s": lambda s, v: _bias(s, 0, v),
    "gyro_bias_y_rad_s": lambda s, v: _bias(s, 1, v),
}


def _com(s, i, v):
    off = s.setdefault("model_error", {}).setdefault("com_offset_m", [0.0, 0.0, 0.0])
    off[i] = v


def _bias(s, i, v):
    b = s.setdefault("sensors", {}).setdefault("gyro_bias_rad_s", [0.0, 0.0, 0.0])
    b[i] = v


class MonteCarloError(ValueError):
    pass


def validate(c, path):
    for k in ("n_runs", "push", "parameters"):
        if k not in c:
            raise MonteCarloError(f"{path}: kind montecarlo needs '{k}'")
    if not isinstance(c["n_runs"], int) or not 1 <= c["n_runs"] <= 100000:
        raise MonteCarloError(f"{path}: n_runs must be an integer in [1, 100000]")
    p = c["push"]
    for k in ("link", "direction_deg", "duration_s", "impulse_N_s", "t_s"):
        if k not in p:
            raise MonteCarloError(f"{path}: push.{k} missing")
    if not isinstance(c["parameters"], dict) or not c["parameters"]:
        raise MonteCarloError(f"{path}: parameters must be a non-empty mapping")
    for name, d in c["parameters"].items():
        if name not in PARAMS:
            raise MonteCarloError(f"{path}: parameters.{name}: unknown (known: "
                                  f"{', '.join(PARAMS)})")
        if (not isinstance(d, dict) or list(d) != ["uniform"] or len(d["uniform"]) != 2
                or not d["uniform"][0] < d["uniform"][1]):
            raise MonteCarloError(f"{path}: parameters.{name}: expected {{uniform: [lo, hi]}} "
                                  "with lo < hi")


def problem(c):
    names = list(c["parameters"])
    return {"num_vars": len(names), "names": names,
            "bounds": [list(map(float, c["parameters"][n]["uniform"])) for n in names]}


def samples(c):
    """The (n_runs, n_params) Latin hypercube of the campaign (seeded)."""
    from SALib.sample import latin
    return latin.sample(problem(c), c["n_runs"], seed=int(c.get("seed", 1)))


def scenario(c, base, x, i):
    """Base scenario + the push + this robot's parameters."""
    s = base()
    p = c["push"]
    peak = p["impulse_N_s"] * math.pi / (2.0 * p["duration_s"])
    a = math.radians(p["direction_deg"])
    s["pushes"] = [{"link": p["link"], "point_m": p.get("point_m", [0.0, 0.0, 0.0]),
                    "force_N": [round(peak * math.cos(a), 9), round(peak * math.sin(a), 9), 0.0],
                    "t_s": p["t_s"], "duration_s": p["duration_s"], "profile": "half_sine"}]
    if "pass" in c:
        s["pass"] = dict(c["pass"])
    s.setdefault("gains", {}).update(c.get("gains", {}))
    for name, v in zip(problem(c)["names"], x):
        PARAMS[name](s, round(float(v), 9))
    k = s.pop("_noise_scale", 1.0)
    nom = c.get("nominal_noise", {})
    sens = s.setdefault("sensors", {})
    for key, v in nom.items():
        sens[key] = round(float(v) * k, 9)
    s["seed"] = 1000 + i  # the sensor noise draws differ per robot too
    s["name"] = f"{c['name']}-{i:04d}"
    return s


def run(c, client, out, prog, root, build, base):
    from dask.distributed import as_completed

    from cbtools.hil.campaign import run_one
    X = samples(c)
    prog.total = len(X)
    names = problem(c)["names"]
    futs = []
    for i, x in enumerate(X):
        s = scenario(c, base, x, i)
        fu = client.submit(run_one, root, s, out, build, pure=False)
        fu.i, fu.x = i, x
        futs.append(fu)
    rows = {}
    for fu in as_completed(futs):
        key, r = fu.result()
        m = r.get("metrics", {})
        rows[fu.i] = dict({n: float(v) for n, v in zip(names, fu.x)}, run=fu.i, hash=key,
                          survived=bool(r.get("pass")) and not r.get("error"),
                          fallen=m.get("fallen"), error=r.get("error", ""),
                          com_max_error_m=(m.get("com_max_error_m") or [None])[0],
                          com_settle_s=(m.get("com_settle_s") or [None])[0],
                          wall_s=round(r.get("wall_s", 0.0), 2),
                          reasons="; ".join(f"{k}: {v}" for k, v in r.get("reasons", {}).items()))
        prog.update(r)
    return [rows[i] for i in sorted(rows)]


def wilson(k, n, z=1.959964):
    """95 % Wilson score interval of a binomial proportion k / n."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (c - h, c + h)


def logistic(X, y):
    """Logistic fit of y (0/1) on standardised X: (coefficients, standard errors) per column,
    the intercept first. Newton iterations on the log-likelihood (scipy.optimize), Wald errors
    from the inverse Hessian."""
    from scipy.optimize import minimize
    Z = (X - X.mean(0)) / X.std(0)
    A = np.hstack([np.ones((len(Z), 1)), Z])

    def nll(b):
        t = A @ b
        return float(np.sum(np.logaddexp(0.0, t) - y * t))

    def grad(b):
        return A.T @ (1.0 / (1.0 + np.exp(-(A @ b))) - y)

    def hess(b):
        p = 1.0 / (1.0 + np.exp(-(A @ b)))
        return (A * (p * (1 - p))[:, None]).T @ A

    res = minimize(nll, np.zeros(A.shape[1]), jac=grad, hess=hess, method="trust-exact")
    cov = np.linalg.pinv(hess(res.x))
    return res.x, np.sqrt(np.clip(np.diag(cov), 0.0, None))


def analyse(c, rows):
    names = problem(c)["names"]
    ok = [r for r in rows if not r["error"]]
    X = np.array([[r[n] for n in names] for r in ok]) if ok else np.zeros((0, len(names)))
    y = np.array([1.0 if r["survived"] else 0.0 for r in ok])
    k, n = int(y.sum()), len(y)
    out = {"n": n, "survived": k, "errors": len(rows) - n, "rate": k / n if n else float("nan"),
           "ci95": wilson(k, n), "names": names}
    if n - k >= 5 and k >= 5:
        b, se = logistic(X, y)
        out["logistic"] = [(nm, float(b[i + 1]), float(se[i + 1])) for i, nm in enumerate(names)]
    else:
        out["logistic_why"] = (f"{n - k} failures and {k} survivals: a logistic fit needs at "
                               "least 5 of each")
    # falls alone: "survived" also asks the CoM to settle, which an effect can spoil in both
    # directions (not monotone, so a logistic fit of it can miss the effect)
    fell = np.array([1.0 if r.get("fallen") in (True, "True") else 0.0 for r in ok])
    nf = int(fell.sum())
    out["fell"], out["fell_ci95"] = nf, wilson(nf, n)
    if nf >= 5 and n - nf >= 5:
        b, se = logistic(X, fell)
        out["logistic_fall"] = [(nm, float(b[i + 1]), float(se[i + 1]))
                                for i, nm in enumerate(names)]
    err = np.array([r["com_max_error_m"] if r["com_max_error_m"] is not None else np.nan
                    for r in ok])
    good = np.isfinite(err)
    if good.sum() >= 20:
        from SALib.analyze import delta
        res = delta.analyze(problem(c), X[good], err[good],
                            num_resamples=int(c.get("delta_resamples", 100)),
                            seed=int(c.get("seed", 1)), print_to_console=False)
        out["delta"] = [(nm, float(res["delta_raw"][i]), float(res["delta_raw_conf"][i]),
                         float(res["S1"][i])) for i, nm in enumerate(names)]
        out["err"] = err[good]
    return out


def report(c, out, rows, wall_s, workers):
    a = analyse(c, rows)
    p = c["push"]
    lines = [f"# Monte Carlo over model error: `{c['name']}`", "", c.get("description", "").strip(),
             "",
             f"{len(rows)} runs on {workers} workers in {wall_s / 60:.1f} min; base `{c['scenario']}`, "
             f"{c['duration_s']:g} s runs; push {p['impulse_N_s']:g} N·s half-sine "
             f"{p['duration_s']:g} s at `{p['link']}`, direction {p['direction_deg']:g}°, "
             f"t = {p['t_s']:g} s. Survived = the pass criteria on the emulator's truth "
             f"({', '.join(f'{k}: {v}' for k, v in c.get('pass', {}).items())}).", "",
             "## Survival", "",
             f"**{a['survived']} of {a['n']} survived: {a['rate'] * 100:.1f} %, 95 % Wilson "
             f"interval [{a['ci95'][0] * 100:.1f} %, {a['ci95'][1] * 100:.1f} %].**"
             + (f" {a['errors']} runs ended in an error (not counted)." if a["errors"] else ""),
             "", "## Parameters (Latin hypercube, uniform)", "",
             "| parameter | range |", "|---|---|"]
    for nm in a["names"]:
        lo, hi = c["parameters"][nm]["uniform"]
        lines.append(f"| {nm} | [{lo:g}, {hi:g}] |")
    lines += ["", "## Sensitivity", ""]
    if "logistic" in a:
        lines += ["Survival, logistic fit on standardised parameters (coefficient per standard "
                  "deviation; ± 1.96 SE):", "", "| rank | parameter | coefficient | 95 % interval |",
                  "|---|---|---|---|"]
        for i, (nm, b, se) in enumerate(sorted(a["logistic"], key=lambda t: -abs(t[1]))):
            lines.append(f"| {i + 1} | {nm} | {b:+.2f} | [{b - 1.96 * se:+.2f}, {b + 1.96 * se:+.2f}] |")
        lines.append("")
    else:
        lines += [f"Survival: no logistic fit ({a['logistic_why']}).", ""]
    if "logistic_fall" in a:
        lines += [f"Falls ({a['fell']} of {a['n']}, 95 % interval [{a['fell_ci95'][0] * 100:.1f} %, "
                  f"{a['fell_ci95'][1] * 100:.1f} %]), logistic fit of falling on the standardised "
                  "parameters:", "", "| rank | parameter | coefficient | 95 % interval |",
                  "|---|---|---|---|"]
        for i, (nm, b, se) in enumerate(sorted(a["logistic_fall"], key=lambda t: -abs(t[1]))):
            lines.append(f"| {i + 1} | {nm} | {b:+.2f} | [{b - 1.96 * se:+.2f}, {b + 1.96 * se:+.2f}] |")
        lines.append("")
    if "delta" in a:
        lines += ["Peak true CoM error after the push, SALib delta (moment-independent) and S1 "
                  f"indices, {c.get('delta_resamples', 100)} bootstrap resamples:", "",
                  "| rank | parameter | delta | ± 95 % | S1 |", "|---|---|---|---|---|"]
        for i, (nm, d, dc, s1) in enumerate(sorted(a["delta"], key=lambda t: -t[1])):
            lines.append(f"| {i + 1} | {nm} | {d:.3f} | {dc:.3f} | {s1:.3f} |")
        lines.append("")
    lines += ["![Monte Carlo](montecarlo.png)", ""]
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(lines))
    try:
        plot(c, out, rows, a)
    except Exception as e:  # noqa: BLE001 - the report stays, without the figure
        with open(os.path.join(out, "report.md"), "a") as f:
            f.write(f"\n(figure not drawn: {e})\n")
    return a


def plot(c, out, rows, a):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = a["names"]
    ok = [r for r in rows if not r["error"]]
    top = [t[0] for t in sorted(a.get("delta", [(n, 0, 0, 0) for n in names]), key=lambda t: -t[1])][:4]
    fig, ax = plt.subplots(1, len(top) + 1, figsize=(3.2 * (len(top) + 1), 3.2))
    for j, nm in enumerate(top):
        x = [r[nm] for r in ok]
        e = [(r["com_max_error_m"] or np.nan) * 100 for r in ok]
        col = ["C0" if r["survived"] else "C3" for r in ok]
        ax[j].scatter(x, e, c=col, s=8)
        ax[j].set_xlabel(nm)
        ax[j].set_ylabel("peak true CoM error (cm)" if j == 0 else "")
    if "delta" in a:
        d = sorted(a["delta"], key=lambda t: t[1])
        ax[-1].barh([t[0] for t in d], [t[1] for t in d], xerr=[t[2] for t in d], color="C1")
        ax[-1].set_xlabel("delta index")
        ax[-1].tick_params(axis="y", labelsize=7)
    fig.suptitle(f"{c['name']}: {a['survived']}/{a['n']} survived "
                 f"(95 % CI {a['ci95'][0] * 100:.0f}-{a['ci95'][1] * 100:.0f} %); red = fell or "
                 "did not settle", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "montecarlo.png"), dpi=90)
    plt.close(fig)
