"""Plots of a HIL run (PNG into the run folder), drawn from the LCM log (what the firmware
published) and the emulator's ground truth.

- overview.png: every scenario: true CoM and CoP (in Σ_W) beside the estimate, the target and
  the desired CoP; true vs desired normal forces per sole; CoM estimate and CoP errors; joint
  torque tracking per joint class; external force, fall flag.
- fig10.png: the panels of the paper's Fig. 10: x and y of the CoM and desired CoP with the
  ±0.135 m limits; desired normal contact forces at the fore corners (S1+S2, S5+S6, sum) and
  rear corners (S3+S4, S7+S8, sum) with -mg.
"""
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cbtools.hil import metrics

MG = 93.7 * 9.81


def _finish(fig, axes, run_dir, name, title, dpi=80):
    """Grid + legends on every axis, title, save as run_dir/name.png, close."""
    for a in np.ravel(axes):
        a.grid(alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(loc="upper right", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = os.path.join(run_dir, name + ".png")
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _wbc(run_dir):
    """The WBC's messages: the flight recorder (every cycle), else the LCM log."""
    w = metrics.load_recorder(run_dir)
    if w is None:
        w = metrics.load_wbc(run_dir)
    if w is None or len(w.t_us) == 0:
        return None
    return w


def fig10(s, run_dir, w):
    t = w.t_us * 1e-6
    com, cop, fS = w["com_w"], w["cop_des_w"], w["f_S_des_N"]
    lim = s.get("pass", {}).get("cop_limit_m", 0.135)
    fig, ax = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for k, name in enumerate("xy"):
        a = ax[0][k]
        a.plot(t, com[:, k], label=f"{name}_C (CoM)")
        a.plot(t, cop[:, k], label=f"desired CoP {name}_P", alpha=0.8)
        a.axhline(lim, ls="--", c="k", lw=0.8)
        a.axhline(-lim, ls="--", c="k", lw=0.8)
        a.set_ylabel(f"{name} [m]")
    fz = fS[:, :, 2]
    fore = (fz[:, 0] + fz[:, 1], fz[:, 4] + fz[:, 5])
    rear = (fz[:, 2] + fz[:, 3], fz[:, 6] + fz[:, 7])
    for col, (pair, title) in enumerate(((fore, "fore corners"), (rear, "rear corners"))):
        a = ax[1][col]
        a.plot(t, pair[0], label="right sole")
        a.plot(t, pair[1], label="left sole")
        a.plot(t, pair[0] + pair[1], label="sum")
        a.axhline(-MG / 2, ls=":", c="gray", lw=0.8)
        a.set_title(f"desired normal forces, {title} (22)", fontsize=9)
        a.set_ylabel("f_zS [N]")
    a = ax[2][0]
    a.plot(t, fz.sum(axis=1), label="sum of desired f_zSj")
    a.axhline(-MG, ls="--", c="k", lw=0.8, label="-mg")
    a.set_ylabel("[N]")
    a.set_xlabel("t [s]")
    tr = metrics.Truth(run_dir)
    a = ax[2][1]
    a.plot(tr["t_s"], tr["ext_force_w"][:, 0], label="applied push F_x (truth)")
    a.set_ylabel("[N]")
    a.set_xlabel("t [s]")
    return _finish(fig, ax, run_dir, "fig10",
                   f"{s['name']}: paper {s['paper']} (CB HIL: ODE + hydraulics + firmware)", dpi=90)


def _rolling_rms(x, k):
    return np.sqrt(np.convolve(np.square(x), np.ones(k) / k, mode="same"))


def overview(s, run_dir, w):
    """Truth beside the controller's desired and estimated numbers, and the closed-loop
    quality metrics (actual vs desired) over time."""
    tr = metrics.Truth(run_dir)
    run = metrics.Run(s, run_dir)
    try:
        rec = run.rec
    except metrics.Unevaluable:
        rec = None
    fig, ax = plt.subplots(7, 1, figsize=(10, 15), sharex=True)
    if rec is not None:
        t = run.tw
        com_t = run.com_true_sw()
        cop_t = run.to_sw(run.at("cop_w"))
        for k, n in enumerate("xyz"):
            a = ax[0 if k < 2 else 2]
            a.plot(t, com_t[:, k], label=f"CoM {n} (truth)")
            a.plot(t, rec["com_w"][:, k], ":", label=f"CoM {n} (estimate)")
            a.plot(t, rec["com_des_w"][:, k], "--", lw=0.8, label=f"target {n}")
        for k, n in enumerate("xy"):
            ax[1].plot(t, cop_t[:, k], label=f"CoP {n} (truth)")
            ax[1].plot(t, rec["cop_des_w"][:, k], "--", alpha=0.8, label=f"desired CoP {n}")
        fz_des = -rec["f_S_des_N"][:, :, 2]
        fz_act = run.at("corner_fz_N")
        for side, sl in (("right", slice(0, 4)), ("left", slice(4, 8))):
            ax[3].plot(t, fz_act[:, sl].sum(axis=1), label=f"{side} sole (truth)")
            ax[3].plot(t, fz_des[:, sl].sum(axis=1), "--", label=f"{side} sole (desired)")
        est = rec["com_w"] - com_t
        ax[4].plot(t, 1000 * np.linalg.norm(est, axis=1), label="|CoM estimate - truth|")
        ax[4].plot(t, 1000 * np.linalg.norm(cop_t[:, :2] - rec["cop_des_w"][:, :2], axis=1),
                   alpha=0.7, label="|CoP truth - desired|")
        tau_t = run.at("tau_Nm", lag_s=1e-3)
        for cls, js in metrics.JOINT_CLASSES.items():
            e = (tau_t[:, list(js)] - rec["tau_cmd_Nm"][:, list(js)])
            ax[5].plot(t, _rolling_rms(np.sqrt(np.mean(e ** 2, axis=1)), 50), label=f"{cls}")
        ax[5].set_yscale("log")
    ax[3].plot(tr["t_s"], tr["sole_force_r_w"][:, 2] + tr["sole_force_l_w"][:, 2], "k",
               alpha=0.5, lw=0.8, label="Σ (truth)")
    ax[3].axhline(tr.mass_kg * metrics.G, ls=":", c="k", label="m g")
    ax[6].plot(tr["t_s"], tr["ext_force_w"], label=["F_ext x", "F_ext y", "F_ext z"])
    ax[6].plot(tr["t_s"], 100 * tr["fallen"], "k", label="fallen x100")
    labels = ("CoM x, y in Σ_W [m]", "CoP x, y in Σ_W [m]", "CoM z [m]", "normal force [N]",
              "error [mm]", "τ true - cmd,\nRMS 50 ms [N m]", "external force [N]")
    for a, lab in zip(ax, labels):
        a.set_ylabel(lab)
    ax[-1].set_xlabel("t [s]")
    return _finish(fig, ax, run_dir, "overview",
                   f"{s['name']} ({s['paper']}): truth (solid) vs desired/estimate (dashed/dotted)")


def fig8(s, run_dir, w):
    """Paper Fig. 8: swing-foot targets vs actual, CoM x, y (Σ_W: support-foot centre)."""
    t = w.t_us * 1e-6
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for k, n in enumerate("xyz"):
        ax[k].plot(t, w["task_des_w"][:, 2, k], "--", label=f"{n}_F,d (target)")
        ax[k].plot(t, w["task_pos_w"][:, 2, k], label=f"{n}_F (right foot)")
        ax[k].set_ylabel(f"{n} [m]")
    ax[3].plot(t, w["com_w"][:, 0], label="x_C")
    ax[3].plot(t, w["com_w"][:, 1], label="y_C")
    ax[3].set_ylabel("CoM [m]")
    ax[3].set_xlabel("t [s]")
    return _finish(fig, ax, run_dir, "fig8",
                   f"{s['name']}: paper {s['paper']} (swing-foot reaching while balancing)")


def fig6(s, run_dir, w):
    """Paper Fig. 6: CoM (x, y, z) and desired CoP (x, y) with their desired values."""
    t = w.t_us * 1e-6
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for k, n in enumerate("xyz"):
        ax[k].plot(t, w["com_w"][:, k], label=f"{n}_C")
        ax[k].plot(t, w["com_des_w"][:, k], "--", label=f"{n}_C d")
        if k < 2:
            ax[k].plot(t, w["cop_des_w"][:, k], alpha=0.6, label=f"{n}_P (desired CoP)")
        ax[k].set_ylabel(f"{n} [m]")
    tr = metrics.Truth(run_dir)
    a2 = ax[2].twinx()
    a2.plot(tr["t_s"], tr["q_rad"][:, 14], "g", alpha=0.5, label="torso_flex [rad] (right axis)")
    a2.legend(loc="lower right", fontsize=8)
    ax[2].set_xlabel("t [s]")
    return _finish(fig, ax, run_dir, "fig6", f"{s['name']}: paper {s['paper']} (balanced squat)")


def fig13(s, run_dir, w):
    """Paper Fig. 13: lateral CoM and desired CoP; desired normal forces per sole; true
    sole contact (lift-off)."""
    t = w.t_us * 1e-6
    tr = metrics.Truth(run_dir)
    fz = w["f_S_des_N"][:, :, 2]
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    ax[0].plot(t, w["com_w"][:, 1], label="y_C")
    ax[0].plot(t, w["cop_des_w"][:, 1], label="desired CoP y_P")
    ax[0].set_ylabel("y [m]")
    ax[1].plot(t, fz[:, :4].sum(axis=1), label="right sole Σ f_zS (desired)")
    ax[1].plot(t, fz[:, 4:].sum(axis=1), label="left sole Σ f_zS (desired)")
    ax[1].axhline(-MG, ls="--", c="k", lw=0.8)
    ax[1].set_ylabel("[N]")
    ax[2].plot(tr["t_s"], tr["sole_contact"][:, 0], label="right sole in contact (truth)")
    ax[2].plot(tr["t_s"], tr["sole_contact"][:, 1] * 0.9, label="left sole in contact x0.9")
    ax[2].set_xlabel("t [s]")
    return _finish(fig, ax, run_dir, "fig13",
                   f"{s['name']}: paper {s['paper']} (side push, one foot lifts off)")


def strip(s, run_dir, w):
    """Figs. 14-16: the compensatory motion as a strip of frames (tools/hil/strip.py)."""
    from cbtools.hil import strip as strip_
    return strip_.write(run_dir, s)


FIGURES = {"fig10": fig10, "fig8": fig8, "fig6": fig6, "fig13": fig13, "strip": strip}


def render(s, run_dir):
    """Overview for every scenario, plus the paper figure the scenario names ("figure")."""
    w = _wbc(run_dir)
    paths = [overview(s, run_dir, w)]
    if w is not None and s.get("figure") in FIGURES:
        paths.append(FIGURES[s["figure"]](s, run_dir, w))
    return paths
