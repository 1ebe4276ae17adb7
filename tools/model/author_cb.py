#!/usr/bin/env python3
"""Author the CB humanoid model: writes proto/model/cb.urdf and proto/model/cb_actuators.json.

These two files are the single source of truth for the robot (docs/model.md). This script is
the design record of how they were made: segment masses from de Leva (1996) scaled to CB's
93.7 kg, segment lengths chosen for CB's 0.82 m hip height and ~1.57 m stature, and one
hydraulic cylinder + linkage per joint. Edit the tables here and re-run
    python3 tools/model/author_cb.py
(`make` then regenerates the firmware tables from the written files).

Conventions: x forward, y left, z up; zero posture = upright, arms hanging; every joint
origin has no rotation (link frames stay parallel to the pelvis in the zero posture), axes
are unit x, y or z. Angles in rad, lengths in m, masses in kg.
"""
import json
import math
import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OUT_DIR = os.path.join(ROOT, "proto", "model")

TOTAL_MASS_KG = 93.7
HIP_HEIGHT_M = 0.82

# de Leva (1996), Table 4, male: segment mass as % of body mass.
DE_LEVA_MASS_PCT = {
    "head": 6.94, "trunk_upper": 15.96, "trunk_middle": 16.33, "trunk_lower": 11.17,
    "upper_arm": 2.71, "forearm": 1.62, "hand": 0.61,
    "thigh": 14.16, "shank": 4.33, "foot": 1.37,
}
assert abs(sum(DE_LEVA_MASS_PCT.values()) + sum(DE_LEVA_MASS_PCT[k] for k in
           ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")) - 100.0) < 1e-9


def seg_mass(name):
    return DE_LEVA_MASS_PCT[name] / 100.0 * TOTAL_MASS_KG


# Segment lengths (m). Leg: thigh + shank + ankle height = hip height.
THIGH_L, SHANK_L, ANKLE_H = 0.38, 0.37, 0.07
assert abs(THIGH_L + SHANK_L + ANKLE_H - HIP_HEIGHT_M) < 1e-12
HIP_Y = 0.09          # hip joint lateral offset
WAIST_Z = 0.10        # torso joints above hip line
NECK_Z = 0.44         # neck joints above torso joints
SHOULDER_Y, SHOULDER_Z = 0.20, 0.36
UPPER_ARM_L, FOREARM_L = 0.28, 0.26
SOLE = (0.27, 0.12, 0.02)  # length, width, depth

# Small intermediate links between coincident joint axes get a fixed mass, taken from the
# segment they belong to (documented in docs/model.md).
HIP_LINK_KG, ANKLE_LINK_KG, WAIST_LINK_KG = 0.6, 0.4, 0.8
SHOULDER_LINK_KG, WRIST_LINK_KG, NECK_LINK_KG = 0.3, 0.1, 0.3


def box_inertia(m, lx, ly, lz):
    return (m * (ly * ly + lz * lz) / 12.0, m * (lx * lx + lz * lz) / 12.0,
            m * (lx * lx + ly * ly) / 12.0)


def gyration_inertia(m, length, k_sag, k_trans, k_long):
    """de Leva radii of gyration (fraction of segment length) about sagittal (y, flexion),
    transverse (x) and longitudinal (z) axes."""
    return (m * (k_trans * length) ** 2, m * (k_sag * length) ** 2, m * (k_long * length) ** 2)


links = []   # dicts: name, mass, com, inertia(ixx, iyy, izz)
joints = []  # dicts: name, parent, child, xyz, axis, lower, upper, effort, velocity
actuators = []


def link(name, mass, com, inertia):
    links.append({"name": name, "mass": mass, "com": com, "inertia": inertia})


def small_link(name, mass):
    link(name, mass, (0.0, 0.0, 0.0), box_inertia(mass, 0.08, 0.08, 0.08))


def joint(name, parent, child, xyz, axis, lower, upper, effort, vel=6.0):
    joints.append({"name": name, "parent": parent, "child": child, "xyz": xyz,
                   "axis": axis, "lower": lower, "upper": upper, "effort": effort,
                   "velocity": vel})


AX = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}

# ---- trunk ---------------------------------------------------------------------------
m_pelvis = seg_mass("trunk_lower")
link("pelvis", m_pelvis, (0.0, 0.0, 0.03), box_inertia(m_pelvis, 0.22, 0.30, 0.16))
m_chest = seg_mass("trunk_upper") + seg_mass("trunk_middle") - 2 * WAIST_LINK_KG
small_link("waist_1", WAIST_LINK_KG)
small_link("waist_2", WAIST_LINK_KG)
link("chest", m_chest, (0.0, 0.0, 0.20), box_inertia(m_chest, 0.24, 0.36, 0.44))
joint("torso_flex", "pelvis", "waist_1", (0.0, 0.0, WAIST_Z), AX["y"], -0.5, 0.9, 500.0)
joint("torso_abd", "waist_1", "waist_2", (0.0, 0.0, 0.0), AX["x"], -0.5, 0.5, 500.0)
joint("torso_rot", "waist_2", "chest", (0.0, 0.0, 0.0), AX["z"], -0.7, 0.7, 300.0)

m_head = seg_mass("head") - 2 * NECK_LINK_KG
small_link("neck_1", NECK_LINK_KG)
small_link("neck_2", NECK_LINK_KG)
link("head", m_head, (0.0, 0.0, 0.12), gyration_inertia(m_head, 0.24, 0.303, 0.315, 0.261))
joint("neck_flex", "chest", "neck_1", (0.0, 0.0, NECK_Z), AX["y"], -0.6, 0.6, 40.0)
joint("neck_abd", "neck_1", "neck_2", (0.0, 0.0, 0.0), AX["x"], -0.5, 0.5, 40.0)
joint("neck_rot", "neck_2", "head", (0.0, 0.0, 0.0), AX["z"], -0.8, 0.8, 30.0)

# ---- legs ----------------------------------------------------------------------------
for side, sy in (("r", -1.0), ("l", 1.0)):
    m_thigh = seg_mass("thigh") - 2 * HIP_LINK_KG
    m_shank = seg_mass("shank") - 2 * ANKLE_LINK_KG
    m_foot = seg_mass("foot")
    small_link(f"{side}_hip_1", HIP_LINK_KG)
    small_link(f"{side}_hip_2", HIP_LINK_KG)
    link(f"{side}_thigh", m_thigh, (0.0, 0.0, -0.4095 * THIGH_L),
         gyration_inertia(m_thigh, THIGH_L, 0.329, 0.329, 0.149))
    link(f"{side}_shank", m_shank, (0.0, 0.0, -0.4459 * SHANK_L),
         gyration_inertia(m_shank, SHANK_L, 0.255, 0.249, 0.103))
    small_link(f"{side}_ankle_1", ANKLE_LINK_KG)
    small_link(f"{side}_ankle_2", ANKLE_LINK_KG)
    link(f"{side}_foot", m_foot, (0.02, 0.0, -0.045), box_inertia(m_foot, SOLE[0], SOLE[1], 0.06))
    # abduction sign: positive roll about +x moves a right leg's foot to +y (inward);
    # limits are mirrored so that both legs abduct (outward) by the same amount.
    abd_lo, abd_hi = (-0.6, 0.4) if side == "r" else (-0.4, 0.6)
    rot_lo, rot_hi = (-0.6, 0.5) if side == "r" else (-0.5, 0.6)
    joint(f"{side}_hip_flex", "pelvis", f"{side}_hip_1", (0.0, sy * HIP_Y, 0.0), AX["y"],
          -1.8, 0.5, 600.0)
    joint(f"{side}_hip_abd", f"{side}_hip_1", f"{side}_hip_2", (0.0, 0.0, 0.0), AX["x"],
          abd_lo, abd_hi, 500.0)
    joint(f"{side}_hip_rot", f"{side}_hip_2", f"{side}_thigh", (0.0, 0.0, 0.0), AX["z"],
          rot_lo, rot_hi, 200.0)
    joint(f"{side}_knee", f"{side}_thigh", f"{side}_shank", (0.0, 0.0, -THIGH_L), AX["y"],
          0.0, 2.2, 600.0)
    joint(f"{side}_ankle_rot", f"{side}_shank", f"{side}_ankle_1", (0.0, 0.0, -SHANK_L),
          AX["z"], -0.5, 0.5, 150.0)
    joint(f"{side}_ankle_flex", f"{side}_ankle_1", f"{side}_ankle_2", (0.0, 0.0, 0.0),
          AX["y"], -0.7, 0.7, 400.0)
    joint(f"{side}_ankle_abd", f"{side}_ankle_2", f"{side}_foot", (0.0, 0.0, 0.0), AX["x"],
          -0.4, 0.4, 300.0)

# ---- arms ----------------------------------------------------------------------------
for side, sy in (("r", -1.0), ("l", 1.0)):
    m_upper = seg_mass("upper_arm") - 2 * SHOULDER_LINK_KG
    m_fore = seg_mass("forearm") - 2 * WRIST_LINK_KG
    m_hand = seg_mass("hand")
    small_link(f"{side}_shoulder_1", SHOULDER_LINK_KG)
    small_link(f"{side}_shoulder_2", SHOULDER_LINK_KG)
    link(f"{side}_upper_arm", m_upper, (0.0, 0.0, -0.5772 * UPPER_ARM_L),
         gyration_inertia(m_upper, UPPER_ARM_L, 0.285, 0.269, 0.158))
    link(f"{side}_forearm", m_fore, (0.0, 0.0, -0.4574 * FOREARM_L),
         gyration_inertia(m_fore, FOREARM_L, 0.276, 0.265, 0.121))
    small_link(f"{side}_wrist_1", WRIST_LINK_KG)
    small_link(f"{side}_wrist_2", WRIST_LINK_KG)
    link(f"{side}_hand", m_hand, (0.0, 0.0, -0.07),
         gyration_inertia(m_hand, 0.18, 0.628 * 0.5, 0.513 * 0.5, 0.401 * 0.5))
    abd_lo, abd_hi = (-1.5, 0.3) if side == "r" else (-0.3, 1.5)
    joint(f"{side}_shoulder_flex", "chest", f"{side}_shoulder_1",
          (0.0, sy * SHOULDER_Y, SHOULDER_Z), AX["y"], -2.0, 0.8, 150.0)
    joint(f"{side}_shoulder_abd", f"{side}_shoulder_1", f"{side}_shoulder_2", (0.0, 0.0, 0.0),
          AX["x"], abd_lo, abd_hi, 150.0)
    joint(f"{side}_shoulder_rot", f"{side}_shoulder_2", f"{side}_upper_arm", (0.0, 0.0, 0.0),
          AX["z"], -0.9, 0.9, 80.0)
    joint(f"{side}_elbow", f"{side}_upper_arm", f"{side}_forearm", (0.0, 0.0, -UPPER_ARM_L),
          AX["y"], -2.0, 0.0, 100.0)
    joint(f"{side}_wrist_rot", f"{side}_forearm", f"{side}_wrist_1", (0.0, 0.0, -FOREARM_L),
          AX["z"], -1.0, 1.0, 30.0)
    joint(f"{side}_wrist_flex", f"{side}_wrist_1", f"{side}_wrist_2", (0.0, 0.0, 0.0), AX["y"],
          -0.8, 0.8, 30.0)
    joint(f"{side}_wrist_abd", f"{side}_wrist_2", f"{side}_hand", (0.0, 0.0, 0.0), AX["x"],
          -0.4, 0.4, 30.0)

# Firmware joint order (the order of every joint array in firmware, CAN and LCM):
# right leg, left leg, torso, right arm, left arm, neck.
ORDER_PREFIX = ["r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle", "torso",
                "r_shoulder", "r_elbow", "r_wrist", "l_shoulder", "l_elbow", "l_wrist", "neck"]
joints.sort(key=lambda j: next(i for i, p in enumerate(ORDER_PREFIX) if j["name"].startswith(p)))
assert len(joints) == 34, len(joints)

# ---- actuators: one double-acting cylinder + crank linkage per joint ------------------
# Planar crank: in the plane normal to the joint axis, the cylinder's base pin sits on the
# parent side at radius `a` from the axis, its rod-end pin on the child at radius `b`.
# psi = theta + psi0 is the angle between the two pins seen from the axis, so
#   L(theta) = sqrt(a^2 + b^2 - 2 a b cos(psi)),  dL/dtheta = a b sin(psi) / L.
# psi0 is chosen so psi stays inside [0.45, 2.7] rad over the range of motion (one-to-one,
# moment arm never below ~40 % of its peak). Pins are stored as 3-D points (joint frame,
# zero posture) so consumers need no knowledge of this construction.
def unit_perp(axis):
    """Two unit vectors spanning the plane normal to `axis` (right-handed: u x v = axis)."""
    if axis == AX["x"]:
        return (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    if axis == AX["y"]:
        return (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)
    return (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)


def actuator_size(name):
    """bore, rod, a, b (m) by joint class."""
    if any(k in name for k in ("hip_flex", "knee", "ankle_flex", "hip_abd", "torso_flex",
                               "torso_abd")):
        return 0.032, 0.016, 0.055, 0.28
    if any(k in name for k in ("hip_rot", "ankle_abd", "ankle_rot", "torso_rot")):
        return 0.025, 0.012, 0.045, 0.20
    if any(k in name for k in ("shoulder", "elbow")):
        return 0.020, 0.010, 0.040, 0.18
    return 0.016, 0.008, 0.030, 0.12   # wrists, neck


# ---- force sensors (paper §IV-A: "most joints are not collocated with the force sensors") --
# Default: an in-line load cell on the rod (sensor reading = rod force; L2/L3 identity).
# The leg pitch joints (hip flexion, knee, ankle flexion) instead carry a load pin: the
# strain-gauged clevis pin of the cylinder's base pivot, on the parent link. It reads the
# component of the cylinder force along its sensitive axis, fixed in the parent link, while
# the cylinder swings with the joint (by about the joint's range: 2.3 / 2.2 / 1.4 rad), so
#   F_sensor = F_rod * (u(q) . n),  u(q) = (R(axis, q) child_pin - parent_pin) / L(q),
# a one-to-one trigonometric function of q bounded by the range of motion (the cosine of the
# cylinder's angle from the pin axis). The axis n is the direction of the middle of the
# cylinder's angular swing, which maximises the worst-case sensitivity over the range.
# These are the joints whose cylinders swing most relative to the link carrying the base
# pivot, and the ones balance depends on; the narrow-range joints keep rod load cells.
NON_COLLOCATED = ("hip_flex", "knee", "ankle_flex")


def base_load_pin(j, pa, pb):
    """Sensitive axis of a base load pin (unit vector, joint frame = parent-fixed)."""
    ax = j["axis"]
    u_, v_ = unit_perp(ax)
    angles = []
    for k in range(401):
        th = j["lower"] + (j["upper"] - j["lower"]) * k / 400.0
        c, s = math.cos(th), math.sin(th)
        kc = (ax[1] * pb[2] - ax[2] * pb[1], ax[2] * pb[0] - ax[0] * pb[2],
              ax[0] * pb[1] - ax[1] * pb[0])
        kp = sum(ax[i] * pb[i] for i in range(3))
        rc = [pb[i] * c + kc[i] * s + ax[i] * kp * (1.0 - c) for i in range(3)]
        d = [rc[i] - pa[i] for i in range(3)]
        angles.append(math.atan2(sum(d[i] * v_[i] for i in range(3)),
                                 sum(d[i] * u_[i] for i in range(3))))
    mid = 0.5 * (min(angles) + max(angles))
    n = [math.cos(mid) * u_[i] + math.sin(mid) * v_[i] for i in range(3)]
    return {"sensor": "base_load_pin", "sensor_axis": [round(x, 9) for x in n]}


for j in joints:
    bore, rod, a, b = actuator_size(j["name"])
    mid = 0.5 * (j["lower"] + j["upper"])
    psi0 = 0.5 * (0.45 + 2.7) - mid      # centre the range of motion on psi = 1.575
    u, v = unit_perp(j["axis"])
    # parent pin at angle 0 in (u, v); child pin at angle psi0 (zero posture)
    pa = tuple(a * ui for ui in u)
    pb = tuple(b * (math.cos(psi0) * ui + math.sin(psi0) * vi) for ui, vi in zip(u, v))
    lens = []
    for k in range(201):
        th = j["lower"] + (j["upper"] - j["lower"]) * k / 200.0
        psi = th + psi0
        lens.append(math.sqrt(a * a + b * b - 2 * a * b * math.cos(psi)))
    stroke = max(lens) - min(lens) + 0.01
    actuators.append({
        "joint": j["name"],
        "bore_m": bore, "rod_m": rod, "stroke_m": round(stroke, 6),
        "parent_pin_m": [round(x, 9) for x in pa],
        "child_pin_m": [round(x, 9) for x in pb],
        "piston_mass_kg": 0.3 if bore >= 0.025 else 0.1,
        "hose_volume_m3": 2.0e-6 if bore >= 0.025 else 1.0e-6,
        "viscous_friction_N_s_m": 200.0,
        "coulomb_friction_N": 20.0,
        "valve": "moog_e024" if bore >= 0.025 else "moog_e024_small",
        "sensor": "rod_load_cell",
    })
    if any(k in j["name"] for k in NON_COLLOCATED):
        actuators[-1].update(base_load_pin(j, pa, pb))

VALVES = {
    # Moog E024-series-like 2-stage flow control valve (Moog E024 catalog: 100 Hz-class
    # -90 deg response at 21 MPa). Rated flow at 7 MPa total valve drop (3.5 MPa per land).
    "moog_e024": {"rated_current_A": 0.010, "rated_flow_m3_s": 1.0e-4,
                  "rated_dp_Pa": 7.0e6, "bandwidth_hz": 120.0, "damping": 0.7,
                  "leakage_m3_s_Pa": 1.0e-13},
    "moog_e024_small": {"rated_current_A": 0.010, "rated_flow_m3_s": 3.0e-5,
                        "rated_dp_Pa": 7.0e6, "bandwidth_hz": 150.0, "damping": 0.7,
                        "leakage_m3_s_Pa": 5.0e-14},
}
HYDRAULICS = {"supply_Pa": 21.0e6, "tank_Pa": 0.2e6, "bulk_modulus_Pa": 7.0e8,
              "fluid": "MIL-H-5606 mineral oil with entrained air (effective modulus)"}


def fmt(x):
    return repr(float(round(x, 12)))


def v3(t):
    return " ".join(fmt(x) for x in t)


# ---- visual geometry ------------------------------------------------------------------
# The same coarse shapes the emulator collides with (hil/sim/cbsim.c, add_body_geoms), so the
# 3-D views show what touches the ground: feet = the sole box; a link with child joints away
# from its origin = a capsule from the origin to its farthest child joint, radius from the
# axial inertia of a solid cylinder (I = m r^2 / 2), ends pulled in by r (URDF has no capsule:
# a cylinder plus two end spheres); leaf links (head, hands) = a sphere at the CoM with
# I = 2/5 m r^2 (mean of the three axes). Connector links between coincident joint axes have
# no collision shape in the emulator; they get a small visual-only sphere (the joint housing).
CONNECTOR_VISUAL_R = 0.035
COLORS = {"trunk": (0.55, 0.60, 0.70, 1.0), "leg": (0.30, 0.45, 0.70, 1.0),
          "arm": (0.35, 0.60, 0.45, 1.0), "head": (0.80, 0.75, 0.60, 1.0),
          "foot": (0.25, 0.25, 0.30, 1.0), "connector": (0.85, 0.55, 0.20, 1.0)}


def _color_of(name, connector):
    if connector:
        return "connector"
    if name.endswith("_foot"):
        return "foot"
    if name == "head":
        return "head"
    if any(k in name for k in ("thigh", "shank")):
        return "leg"
    if any(k in name for k in ("arm", "hand")):
        return "arm"
    return "trunk"


def _rpy_from_z(u):
    """rpy (URDF fixed-axis X-Y-Z) of a rotation taking +z onto the unit vector u."""
    ux, uy, uz = u
    pitch = math.atan2(math.hypot(ux, uy), uz)
    if math.hypot(ux, uy) < 1e-12:
        return (0.0, 0.0 if uz > 0 else math.pi, 0.0)
    yaw = math.atan2(uy, ux)
    return (0.0, pitch, yaw)


def visual_shapes(L):
    """[(kind, params, xyz, rpy)] for link L, kind in box / cylinder / sphere."""
    name = L["name"]
    if name.endswith("_foot"):
        return [("box", SOLE, (0.0, 0.0, -ANKLE_H + SOLE[2] / 2), (0.0, 0.0, 0.0))]
    kids = [j for j in joints if j["parent"] == name]
    far = max(kids, key=lambda j: math.sqrt(sum(x * x for x in j["xyz"])), default=None)
    dn = math.sqrt(sum(x * x for x in far["xyz"])) if far else 0.0
    ixx, iyy, izz = L["inertia"]
    m = L["mass"]
    if kids and dn <= 1e-6:
        return [("sphere", (CONNECTOR_VISUAL_R,), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))]
    if kids:
        u = tuple(x / dn for x in far["xyz"])
        iu = ixx * u[0] ** 2 + iyy * u[1] ** 2 + izz * u[2] ** 2
        r = math.sqrt(2.0 * iu / m)
        mid = tuple(0.5 * x for x in far["xyz"])
        length = dn - 2.0 * r
        if length <= 0.0:
            return [("sphere", (0.5 * dn + 0.5 * r,), mid, (0.0, 0.0, 0.0))]
        ends = [tuple(c + sg * 0.5 * length * ui for c, ui in zip(mid, u)) for sg in (-1, 1)]
        return ([("cylinder", (r, length), mid, _rpy_from_z(u))]
                + [("sphere", (r,), e, (0.0, 0.0, 0.0)) for e in ends])
    r = math.sqrt(2.5 * (ixx + iyy + izz) / 3.0 / m)
    return [("sphere", (r,), L["com"], (0.0, 0.0, 0.0))]


def visual_xml(L):
    shapes = visual_shapes(L)
    connector = len(shapes) == 1 and shapes[0][0] == "sphere" and \
        shapes[0][1][0] == CONNECTOR_VISUAL_R and shapes[0][2] == (0.0, 0.0, 0.0)
    cname = _color_of(L["name"], connector)
    rgba = " ".join(fmt(x) for x in COLORS[cname])
    out = []
    for i, (kind, par, xyz, rpy) in enumerate(shapes):
        if kind == "box":
            geo = f'<box size="{v3(par)}"/>'
        elif kind == "cylinder":
            geo = f'<cylinder radius="{fmt(par[0])}" length="{fmt(par[1])}"/>'
        else:
            geo = f'<sphere radius="{fmt(par[0])}"/>'
        out += [f'    <visual name="{L["name"]}_{kind}_{i}">',
                f'      <origin xyz="{v3(xyz)}" rpy="{v3(rpy)}"/>',
                f"      <geometry>{geo}</geometry>",
                f'      <material name="{cname}"><color rgba="{rgba}"/></material>',
                "    </visual>"]
    return out


def write_urdf(path):
    out = ['<?xml version="1.0"?>',
           "<!-- CB humanoid (Hyon, Hale & Cheng, IEEE T-RO 2007). Written by",
           "     tools/model/author_cb.py; see docs/model.md for sources. -->",
           '<robot name="cb">']
    for L in links:
        ixx, iyy, izz = L["inertia"]
        out += [f'  <link name="{L["name"]}">', "    <inertial>",
                f'      <origin xyz="{v3(L["com"])}" rpy="0 0 0"/>',
                f'      <mass value="{fmt(L["mass"])}"/>',
                f'      <inertia ixx="{fmt(ixx)}" ixy="0" ixz="0" iyy="{fmt(iyy)}" iyz="0" '
                f'izz="{fmt(izz)}"/>', "    </inertial>"]
        out += visual_xml(L)
        if L["name"].endswith("_foot"):
            c = (0.0, 0.0, -ANKLE_H + SOLE[2] / 2)
            out += ['    <collision name="sole">', f'      <origin xyz="{v3(c)}" rpy="0 0 0"/>',
                    f'      <geometry><box size="{v3(SOLE)}"/></geometry>', "    </collision>"]
        out.append("  </link>")
    for j in joints:
        out += [f'  <joint name="{j["name"]}" type="revolute">',
                f'    <parent link="{j["parent"]}"/>', f'    <child link="{j["child"]}"/>',
                f'    <origin xyz="{v3(j["xyz"])}" rpy="0 0 0"/>',
                f'    <axis xyz="{v3(j["axis"])}"/>',
                f'    <limit lower="{fmt(j["lower"])}" upper="{fmt(j["upper"])}" '
                f'effort="{fmt(j["effort"])}" velocity="{fmt(j["velocity"])}"/>',
                "  </joint>"]
    out.append("</robot>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def write_actuators(path):
    hx, hy = SOLE[0] / 2, SOLE[1] / 2
    z = -ANKLE_H
    contacts = []
    # Paper Fig. 4(a) numbering: S1,S2 right fore; S3,S4 right rear; S5,S6 left fore; S7,S8
    # left rear (outer corner first).
    for side, sy in (("r", -1.0), ("l", 1.0)):
        for fr, sx in (("fore", 1.0), ("rear", -1.0)):
            for io, s in (("outer", 1.0), ("inner", -1.0)):
                contacts.append({"name": f"{side}_sole_{fr}_{io}", "link": f"{side}_foot",
                                 "pos_m": [sx * hx, sy * s * hy, z]})
    doc = {
        "about": "CB hydraulic actuators, linkages and preset contact points. Units: SI. "
                 "Pins are in the joint frame (origin on the joint axis, axes parallel to the "
                 "parent link frame) in the zero posture; the child pin rotates with the "
                 "joint. Rod length L = |child_pin(theta) - parent_pin|; piston force F>0 "
                 "extends the rod; joint torque = F * dL/dtheta.",
        "hydraulics": HYDRAULICS,
        "valves": VALVES,
        "actuators": actuators,
        "contacts": contacts,
        "frames": [
            {"name": "r_hand_point", "link": "r_hand", "pos_m": [0.0, 0.0, -0.08]},
            {"name": "l_hand_point", "link": "l_hand", "pos_m": [0.0, 0.0, -0.08]},
            {"name": "r_sole_center", "link": "r_foot", "pos_m": [0.0, 0.0, z]},
            {"name": "l_sole_center", "link": "l_foot", "pos_m": [0.0, 0.0, z]},
            {"name": "imu", "link": "pelvis", "pos_m": [0.0, 0.0, 0.0]},
        ],
    }
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


def main():
    os.makedirs(OUT_DIR, exist_ok=True)
    write_urdf(os.path.join(OUT_DIR, "cb.urdf"))
    write_actuators(os.path.join(OUT_DIR, "cb_actuators.json"))
    total = sum(L["mass"] for L in links)
    print(f"wrote {OUT_DIR}/cb.urdf ({len(links)} links, {len(joints)} joints, "
          f"{total:.6f} kg) and cb_actuators.json", file=sys.stderr)


if __name__ == "__main__":
    main()
