#!/usr/bin/env python3
"""Fit the joint images' linkage polynomials (paper §IV-A) from the exact model geometry.

For every joint k the cylinder rod length is L(q) = |R(axis_k, q) child_pin - parent_pin| and
the moment arm is r(q) = dL/dq (torque = F r for piston force F). The joint image evaluates both
as polynomials of at most third order ("The trigonometric functions are approximated by up to
third-order polynomials", §IV-A). Where a single cubic over the whole range of motion misses
the moment-arm target, the range is split into equal segments, one cubic each (piecewise
cubic, at most CB_LINKAGE_MAX_SEG segments).

The force sensor of a joint (§IV-A L2/L3: "most joints are not collocated with the force
sensors") reads F_s = g(q) F_rod. For an in-line rod load cell g = 1; for a load pin
g(q) = u(q) . n(q) (u: unit vector base pin -> rod-end pin, n: the pin's sensitive axis, fixed
in the parent link, or in the child link and rotating with q). The joint image evaluates
L2  F_s,des = g(q) F_des   and   L3  F_meas = h(q) F_s,   h = 1 / g,
each as its own cubic per segment (no division on the board), fitted like r(q).

Outputs (stdlib only, so `make` needs no venv):
  OUT_DIR/cb_linkage_poly.h, OUT_DIR/cb_linkage_poly.c   float tables for firmware/joint/
  REPORT (markdown)                                       per-joint fit errors

usage: fit_linkage.py URDF ACTUATORS_JSON OUT_DIR REPORT
"""
import math
import os
import struct
import sys

from cbtools.model import gen_model_c

MAX_SEG = 6
ARM_TOL = 0.0025      # design tolerance on max |r_fit - r| / |r| (issue 5 target: 0.005)
FIT_NODES = 48        # Chebyshev nodes per segment for the weighted least-squares fit
CHECK_POINTS = 2001   # dense grid over the range of motion for the reported errors
STROKE_MARGIN_NOTE = "piston at x = 0 when L = L_min - (stroke - (L_max - L_min)) / 2"


def f32(x):
    """Round to IEEE single precision (what the firmware table stores)."""
    return struct.unpack("f", struct.pack("f", float(x)))[0]


def rot(axis, q, v):
    """Rodrigues rotation of v about unit axis by q."""
    c, s = math.cos(q), math.sin(q)
    k = axis
    kxv = (k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0])
    kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2]
    return tuple(v[i] * c + kxv[i] * s + k[i] * kv * (1.0 - c) for i in range(3))


def rod_length(axis, pp, cp, q):
    r = rot(axis, q, cp)
    return math.sqrt(sum((r[i] - pp[i]) ** 2 for i in range(3)))


def moment_arm(axis, pp, cp, q):
    """Exact dL/dq = (R c - p) . (axis x R c) / L."""
    r = rot(axis, q, cp)
    d = tuple(r[i] - pp[i] for i in range(3))
    w = (axis[1] * r[2] - axis[2] * r[1], axis[2] * r[0] - axis[0] * r[2],
         axis[0] * r[1] - axis[1] * r[0])
    return sum(d[i] * w[i] for i in range(3)) / math.sqrt(sum(x * x for x in d))


def solve4(A, b):
    """Gaussian elimination with partial pivoting (4x4, well conditioned in t in [-1, 1])."""
    n = len(b)
    M = [row[:] + [b[i]] for i, row in enumerate(A)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c]))
        M[c], M[p] = M[p], M[c]
        for r in range(c + 1, n):
            f = M[r][c] / M[c][c]
            for k in range(c, n + 1):
                M[r][k] -= f * M[c][k]
    x = [0.0] * n
    for r in range(n - 1, -1, -1):
        x[r] = (M[r][n] - sum(M[r][k] * x[k] for k in range(r + 1, n))) / M[r][r]
    return x


def fit_cubic(f, q0, q1, relative):
    """Weighted least-squares cubic in t = (2q - q0 - q1)/(q1 - q0) on Chebyshev nodes."""
    A = [[0.0] * 4 for _ in range(4)]
    b = [0.0] * 4
    for i in range(FIT_NODES):
        t = math.cos(math.pi * (i + 0.5) / FIT_NODES)
        q = 0.5 * (q0 + q1) + 0.5 * (q1 - q0) * t
        y = f(q)
        w = 1.0 / (y * y) if relative else 1.0
        phi = (1.0, t, t * t, t * t * t)
        for r in range(4):
            b[r] += w * phi[r] * y
            for c in range(4):
                A[r][c] += w * phi[r] * phi[c]
    return [f32(c) for c in solve4(A, b)]


def sensor_gain(axis, pp, cp, kind, n0, q):
    """Exact g(q) = F_sensor / F_rod (1 for the in-line rod cell)."""
    if kind == "rod_load_cell":
        return 1.0
    r = rot(axis, q, cp)
    n = rot(axis, q, n0) if kind == "rod_end_load_pin" else tuple(n0)
    d = tuple(r[i] - pp[i] for i in range(3))
    return sum(d[i] * n[i] for i in range(3)) / math.sqrt(sum(x * x for x in d))


def eval_pw(segs, lo, hi, q):
    n = len(segs)
    u = (q - lo) * n / (hi - lo)
    k = min(max(int(math.floor(u)), 0), n - 1)
    t = 2.0 * (u - k) - 1.0
    c = segs[k]
    return c[0] + t * (c[1] + t * (c[2] + t * c[3]))


def fit_joint(j, a):
    axis, pp, cp = j["axis"], a["parent_pin_m"], a["child_pin_m"]
    lo, hi = j["lower"], j["upper"]
    kind, n0 = a.get("sensor", "rod_load_cell"), a.get("sensor_axis", (0.0, 0.0, 0.0))
    L = lambda q: rod_length(axis, pp, cp, q)  # noqa: E731
    r = lambda q: moment_arm(axis, pp, cp, q)  # noqa: E731
    g = lambda q: sensor_gain(axis, pp, cp, kind, n0, q)  # noqa: E731
    h = lambda q: 1.0 / sensor_gain(axis, pp, cp, kind, n0, q)  # noqa: E731
    grid = [lo + (hi - lo) * i / (CHECK_POINTS - 1) for i in range(CHECK_POINTS)]
    gmin = min(g(q) for q in grid)
    if not gmin >= 0.1:
        raise SystemExit(f"fit_linkage: {j['name']}: sensor gain down to {gmin:.3f} in the "
                         "range (a load pin must keep g >= 0.1: L3 divides by it)")

    def errs(n):
        w = (hi - lo) / n
        seg = [(lo + k * w, lo + (k + 1) * w) for k in range(n)]
        arm = [fit_cubic(r, a0, a1, True) for a0, a1 in seg]
        ln = [fit_cubic(L, a0, a1, False) for a0, a1 in seg]
        if kind == "rod_load_cell":  # exact identity tables
            gs = hs = [[1.0, 0.0, 0.0, 0.0] for _ in seg]
        else:
            gs = [fit_cubic(g, a0, a1, True) for a0, a1 in seg]
            hs = [fit_cubic(h, a0, a1, True) for a0, a1 in seg]
        e_arm = max(abs(eval_pw(arm, lo, hi, q) - r(q)) / abs(r(q)) for q in grid)
        e_len = max(abs(eval_pw(ln, lo, hi, q) - L(q)) for q in grid)
        e_g = max(abs(eval_pw(gs, lo, hi, q) - g(q)) / g(q) for q in grid)
        e_h = max(abs(eval_pw(hs, lo, hi, q) - h(q)) / h(q) for q in grid)
        return arm, ln, gs, hs, e_arm, e_len, e_g, e_h

    single = errs(1)
    best = None
    for n in range(1, MAX_SEG + 1):
        best = (n,) + errs(n)
        if max(best[5], best[7], best[8]) <= ARM_TOL:
            break
    n, arm, ln, gs, hs, e_arm, e_len, e_g, e_h = best
    lens = [L(q) for q in grid]
    arms = [r(q) for q in grid]
    return {
        "n": n, "arm": arm, "len": ln, "gain": gs, "inv": hs, "e_arm": e_arm, "e_len": e_len,
        "e_gain": e_g, "e_inv": e_h, "e_gain_single": single[6], "e_inv_single": single[7],
        "e_arm_single": single[4], "e_len_single": single[5], "kind": kind, "g_min": gmin,
        "L_min": min(lens), "L_max": max(lens),
        "r_min": min(arms, key=abs), "r_max": max(arms, key=abs),
    }


def cf(x):
    """C float literal that round-trips the single-precision value."""
    s = f"{f32(x):.9g}"
    if not any(ch in s for ch in ".en"):
        s += ".0"
    return s + "f"


def main(argv):
    if len(argv) != 5:
        raise SystemExit(__doc__)
    _links, joints, act = gen_model_c.load(argv[1], argv[2])
    out_dir, report = argv[3], argv[4]
    acts = {a["joint"]: a for a in act["actuators"]}
    hyd = act["hydraulics"]
    valves = act["valves"]
    fits = [fit_joint(j, acts[j["name"]]) for j in joints]
    worst = max(f["e_arm"] for f in fits)
    if worst > 0.005:
        raise SystemExit(f"fit_linkage: moment-arm error {worst:.4%} exceeds the 0.5 % target "
                         f"even with {MAX_SEG} segments")
    worst_s = max(max(f["e_gain"], f["e_inv"]) for f in fits)
    if worst_s > 0.005:
        raise SystemExit(f"fit_linkage: sensor-kinematics error {worst_s:.4%} exceeds the 0.5 % "
                         f"target even with {MAX_SEG} segments")

    h = ["/* GENERATED by tools/linkage/fit_linkage.py from proto/model/cb.urdf and",
         " * proto/model/cb_actuators.json. Do not edit: edit the model and run make. */",
         "#ifndef CB_LINKAGE_POLY_H", "#define CB_LINKAGE_POLY_H", "",
         '#include "cb_model.h"', "",
         f"#define CB_LINKAGE_MAX_SEG {MAX_SEG}", "",
         "/** Piecewise-cubic linkage kinematics of one joint (paper §IV-A), single precision.",
         " *  The range [q_lo_rad, q_hi_rad] (the joint limits) is cut into n_seg equal segments;",
         " *  on segment k, with u = (q - q_lo_rad) * seg_per_rad and t = 2 (u - k) - 1 in [-1, 1],",
         " *  value = c[k][0] + t (c[k][1] + t (c[k][2] + t c[k][3])). Outside the range the end",
         " *  segments extrapolate. len_m: rod length L(q) (m); arm_m: moment arm dL/dq (m/rad);",
         " *  sens_gain: L2 force-sensor gain g(q) = F_sensor / F_rod; sens_inv: L3 h(q) = 1 / g",
         " *  (both exactly 1 for an in-line rod load cell). */",
         "typedef struct {",
         "    float q_lo_rad, q_hi_rad;",
         "    float seg_per_rad;",
         "    int n_seg;",
         "    float len_m[CB_LINKAGE_MAX_SEG][4];",
         "    float arm_m[CB_LINKAGE_MAX_SEG][4];",
         "    float sens_gain[CB_LINKAGE_MAX_SEG][4];",
         "    float sens_inv[CB_LINKAGE_MAX_SEG][4];",
         "} cb_linkage_poly_t;", "",
         "/** Actuator constants of one joint board, single precision (from cb_actuators.json).",
         " *  Piston position x = L - len_retracted_m in [0, stroke_m]; chamber A (cap side, area",
         " *  area_a_m2) grows with x, chamber B (rod side, area_b_m2) shrinks. valve_kv is the",
         " *  flow per land at full spool opening per sqrt(Pa) of land pressure drop. */",
         "typedef struct {",
         "    float area_a_m2, area_b_m2;",
         "    float stroke_m, len_retracted_m;",
         "    float hose_volume_m3;",
         "    float valve_rated_current_A;",
         "    float valve_kv_m3_s_sqrtPa;",
         "    float valve_bandwidth_hz, valve_damping;",
         "    float valve_leakage_m3_s_Pa; /**< catalogue land conductance (null leakage) */",
         "    float q_lower_rad, q_upper_rad;",
         "    float effort_Nm;",
         "    int actuator_class; /**< 0: 32 mm bore, 1: 25 mm, 2: 20 mm, 3: 16 mm (wrist, neck) */",
         "    int sensor; /**< CB_SENSOR_* (cb_model.h): 0 in-line rod load cell, else load pin */",
         "} cb_joint_hw_t;", "",
         f"#define CB_HW_SUPPLY_PA {cf(hyd['supply_Pa'])}",
         f"#define CB_HW_TANK_PA {cf(hyd['tank_Pa'])}",
         f"#define CB_HW_BULK_MODULUS_PA {cf(hyd['bulk_modulus_Pa'])}", "",
         "extern const cb_linkage_poly_t cb_linkage_poly[CB_N_JOINTS];",
         "extern const cb_joint_hw_t cb_joint_hw[CB_N_JOINTS];", "",
         "#endif /* CB_LINKAGE_POLY_H */", ""]

    def tbl(rows):
        pad = [[0.0] * 4] * (MAX_SEG - len(rows))
        return "{" + ", ".join("{" + ", ".join(cf(x) for x in row) + "}" for row in rows + pad) + "}"

    c = ["/* GENERATED by tools/linkage/fit_linkage.py. Do not edit. */",
         '#include "cb_linkage_poly.h"', "",
         "const cb_linkage_poly_t cb_linkage_poly[CB_N_JOINTS] = {"]
    for j, f in zip(joints, fits):
        spr = f["n"] / (j["upper"] - j["lower"])
        c.append(f"    {{{cf(j['lower'])}, {cf(j['upper'])}, {cf(spr)}, {f['n']},")
        c.append(f"     {tbl(f['len'])},")
        c.append(f"     {tbl(f['arm'])},")
        c.append(f"     {tbl(f['gain'])},")
        c.append(f"     {tbl(f['inv'])}}}, /* {j['name']} */")
    c.append("};")
    c.append("")
    c.append("const cb_joint_hw_t cb_joint_hw[CB_N_JOINTS] = {")
    for j, f in zip(joints, fits):
        a = acts[j["name"]]
        v = valves[a["valve"]]
        area_a = math.pi / 4 * a["bore_m"] ** 2
        area_b = area_a - math.pi / 4 * a["rod_m"] ** 2
        l_ret = f["L_min"] - 0.5 * (a["stroke_m"] - (f["L_max"] - f["L_min"]))
        kv = v["rated_flow_m3_s"] / math.sqrt(0.5 * v["rated_dp_Pa"])
        vals = [area_a, area_b, a["stroke_m"], l_ret, a["hose_volume_m3"],
                v["rated_current_A"], kv, v["bandwidth_hz"], v["damping"], v["leakage_m3_s_Pa"],
                j["lower"], j["upper"], j["effort"]]
        cls = {0.032: 0, 0.025: 1, 0.020: 2, 0.016: 3}[a["bore_m"]]
        sens = {"rod_load_cell": 0, "base_load_pin": 1, "rod_end_load_pin": 2}[f["kind"]]
        c.append("    {" + ", ".join(cf(x) for x in vals) + f", {cls}, {sens}}}, "
                 f"/* {j['name']} */")
    c.append("};")
    c.append("")

    md = ["# Linkage polynomial fit report", "",
          "Generated by `tools/linkage/fit_linkage.py` (run by `make`) from `proto/model/cb.urdf` "
          "and `proto/model/cb_actuators.json`. Errors are over the joint's range of motion "
          f"({CHECK_POINTS} points), with the coefficients rounded to single precision as stored "
          "in `build/gen/cb_linkage_poly.c`.", "",
          f"Moment-arm target: max relative error <= 0.5 % (issue 5); design tolerance "
          f"{ARM_TOL:.2%}: the smallest number of equal cubic segments (1..{MAX_SEG}) meeting it "
          "is used. `1 cubic` columns show a single third-order polynomial over the whole range.", "",
          "| # | joint | range (rad) | r min..max (mm) | 1 cubic: arm err | 1 cubic: L err (um) "
          "| segments | arm err | L err (um) |",
          "|---|---|---|---|---|---|---|---|---|"]
    for k, (j, f) in enumerate(zip(joints, fits)):
        md.append(f"| {k} | {j['name']} | {j['lower']:+.2f}..{j['upper']:+.2f} | "
                  f"{1e3 * f['r_min']:.1f}..{1e3 * f['r_max']:.1f} | {f['e_arm_single']:.3%} | "
                  f"{1e6 * f['e_len_single']:.1f} | {f['n']} | {f['e_arm']:.3%} | "
                  f"{1e6 * f['e_len']:.2f} |")
    multi = [j["name"] for j, f in zip(joints, fits) if f["n"] > 1]
    bad1 = [j["name"] for j, f in zip(joints, fits) if f["e_arm_single"] > 0.005]
    md += ["", f"Worst moment-arm error with the tables: {worst:.3%}.", "",
           f"A single cubic misses the 0.5 % target on {len(bad1)} joints"
           + (": " + ", ".join(bad1) if bad1 else "") + ".",
           f"Piecewise cubics (more than one segment) are used on {len(multi)} joints"
           + (": " + ", ".join(multi) if multi else "") + ".", "",
           "## Force-sensor kinematics (L2, L3)", "",
           "Joints whose force sensor is not an in-line rod load cell (`sensor` in "
           "`cb_actuators.json`). L2: sensor gain g(q) = F_sensor / F_rod (desired sensor "
           "reaction = g F_des); L3: h(q) = 1 / g (actuator reaction = h F_sensor). Relative "
           "errors of the stored tables over the range; the segments are shared with L and r "
           f"(chosen so that r, g and h all meet {ARM_TOL:.2%}). The other joints have "
           "g = h = 1 exactly.", "",
           "| # | joint | sensor | g min..max | 1 cubic: g err | 1 cubic: h err | segments "
           "| L2 g err | L3 h err |",
           "|---|---|---|---|---|---|---|---|---|"]
    for k, (j, f) in enumerate(zip(joints, fits)):
        if f["kind"] == "rod_load_cell":
            continue
        md.append(f"| {k} | {j['name']} | {f['kind']} | {f['g_min']:.3f}..1.000 | "
                  f"{f['e_gain_single']:.3%} | {f['e_inv_single']:.3%} | {f['n']} | "
                  f"{f['e_gain']:.3%} | {f['e_inv']:.3%} |")
    md += ["", f"Worst sensor-kinematics error with the tables: {worst_s:.3%}.", ""]

    os.makedirs(out_dir, exist_ok=True)
    for name, lines in (("cb_linkage_poly.h", h), ("cb_linkage_poly.c", c)):
        with open(os.path.join(out_dir, name), "w") as fh:
            fh.write("\n".join(lines))
    with open(report, "w") as fh:
        fh.write("\n".join(md))


if __name__ == "__main__":
    main(sys.argv)
