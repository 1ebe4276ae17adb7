#!/usr/bin/env python3
"""Strip of frames of a HIL run: the compensatory motion as the paper shows it (Figs. 14-16,
one drawing of the robot per instant), rendered offline from the emulator's truth.

Each panel is the true robot (truth.bin: base pose + joint angles -> every link by Pinocchio
forward kinematics of proto/model/cb.urdf, the same model as the 3-D replay) drawn as a stick
figure, looking along the push's horizontal normal (a side push is seen from behind, a
backward push from the side), with the push force (red arrow, its size at that instant), the
true CoM (yellow) and its ground projection, and a grey ghost of the pose just before the push.

    tools/hil/strip.py RUN_DIR [--n 6] [--span 1.6] [--out FILE]
    strip.write(run_dir, scenario)      # what tools/hil/plots.py calls for "figure": "strip"

Instants: from the push start, n frames over `span` seconds (default 6 over 1.6 s).
"""
import argparse
import json
import os
import sys

import numpy as np

from cbtools.hil import replay


def _segments(kin):
    """(parent joint position, joint position) of every joint: the stick figure."""
    m, d = kin.model, kin.data
    out = []
    for j in range(2, m.njoints):
        out.append((d.oMi[m.parents[j]].translation.copy(), d.oMi[j].translation.copy()))
    return out


def _pose(kin, tr, i):
    kin.update(kin.config(tr["base_pos_w"][i], tr["base_quat_w"][i], tr["q_rad"][i]))
    segs = _segments(kin)
    soles = kin.corners()
    return segs, soles


def write(run_dir, scenario=None, n=6, span_s=1.6, out=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if scenario is None:
        with open(os.path.join(run_dir, "summary.json")) as f:
            name = json.load(f)["scenario"]
        from cbtools.hil import scenario as scen
        scenario = scen.load(name)
    pushes = replay.pushes_of(run_dir, scenario)
    if not pushes:
        raise replay.ReplayError("strip: the run has no push to show")
    p = pushes[0]
    tr = replay.load_truth(run_dir)
    t = tr["t_s"]
    f = np.asarray(p["force_N"], float)
    fh = f[:2] / max(np.linalg.norm(f[:2]), 1e-9)
    # view axis: horizontal, normal to the push; screen x = along the push
    u = np.array([fh[0], fh[1], 0.0])
    times = p["t_s"] + np.linspace(0.0, span_s, n)
    kin = replay.Kin()
    i_ghost = int(np.searchsorted(t, p["t_s"] - 0.05))
    ghost, _ = _pose(kin, tr, i_ghost)
    o = tr["com_w"][i_ghost].copy()

    def sx(v):
        return (np.asarray(v) - o) @ u

    fig, axes = plt.subplots(1, n, figsize=(2.4 * n, 4.2), sharey=True)
    for k, (ax, tk) in enumerate(zip(np.atleast_1d(axes), times)):
        i = int(min(np.searchsorted(t, tk), len(t) - 1))
        segs, soles = _pose(kin, tr, i)
        for a, b in ghost:
            ax.plot([sx(a), sx(b)], [a[2], b[2]], color="0.8", lw=2.5, zorder=1)
        for a, b in segs:
            ax.plot([sx(a), sx(b)], [a[2], b[2]], color="tab:blue", lw=2.0, zorder=2)
        ax.plot(sx(soles), soles[:, 2], "k.", ms=3, zorder=3)
        c = tr["com_w"][i]
        ax.plot([sx(c)], [c[2]], "o", color="gold", mec="k", ms=7, zorder=4)
        ax.plot([sx(c)], [0.0], "^", color="gold", mec="k", ms=6, zorder=4)
        pf = tr["push_force_w"][i]
        pp = tr["push_point_w"][i]
        if np.linalg.norm(pf) > 1.0:
            L = pf @ u / 400.0  # 2.5 mm per N
            ax.annotate("", xy=(sx(pp), pp[2]), xytext=(sx(pp) - L, pp[2]),
                        arrowprops=dict(arrowstyle="->", color="red", lw=2))
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlim(-0.45, 0.45)
        ax.set_ylim(-0.05, 1.75)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t[i] - p['t_s']:+.2f} s", fontsize=9)
        ax.set_xticks([-0.3, 0.0, 0.3])
        if k == 0:
            ax.set_ylabel("z [m]")
        ax.set_xlabel("along the push [m]", fontsize=8)
    fig.suptitle(f"{scenario.get('name', '')}: paper {scenario.get('paper', '')} -- push "
                 f"{np.linalg.norm(f):.0f} N on {p['link']} at t = {p['t_s']:g} s (truth; "
                 "grey: before the push, yellow: CoM)", fontsize=10)
    fig.tight_layout()
    path = out or os.path.join(run_dir, "strip.png")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("run_dir")
    ap.add_argument("--n", type=int, default=6, help="frames (4-6 as in the paper)")
    ap.add_argument("--span", type=float, default=1.6, help="seconds from the push start")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    try:
        print(write(a.run_dir, n=a.n, span_s=a.span, out=a.out))
    except (replay.ReplayError, OSError) as e:
        print(f"strip: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
