#!/usr/bin/env python3
"""Generate the firmware's robot tables from the model (URDF + actuator JSON).

    gen_model_c.py URDF ACTUATORS_JSON OUT_DIR   -> OUT_DIR/cb_model.h, OUT_DIR/cb_model.c

The firmware has no parser: everything it needs about the robot is a `static const` table
here. Only the Python standard library is used so that the build needs no virtualenv.
Joint order = the order of <joint> elements in the URDF (the firmware order, also used by
CAN and LCM). Link k+1 is the child of joint k; link 0 is the floating base (pelvis).
"""
import json
import math
import os
import sys
import xml.etree.ElementTree as ET


def vec(s, n=3):
    v = [float(x) for x in s.split()]
    if len(v) != n:
        raise SystemExit(f"gen_model_c: expected {n} numbers, got '{s}'")
    return v


def fail(msg):
    raise SystemExit(f"gen_model_c: {msg}")


def load(urdf_path, act_path):
    root = ET.parse(urdf_path).getroot()
    links = {}
    for L in root.findall("link"):
        inert = L.find("inertial")
        if inert is None:
            fail(f"link {L.get('name')} has no <inertial>")
        org = inert.find("origin")
        if org is not None and any(abs(x) > 0 for x in vec(org.get("rpy", "0 0 0"))):
            fail(f"link {L.get('name')}: rotated inertial frames are not supported")
        I = inert.find("inertia")
        links[L.get("name")] = {
            "name": L.get("name"),
            "mass": float(inert.find("mass").get("value")),
            "com": vec(org.get("xyz", "0 0 0")) if org is not None else [0.0] * 3,
            "I": [float(I.get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")],
            "collisions": [],
        }
        for c in L.findall("collision"):
            box = c.find("geometry/box")
            if box is None:
                continue
            co = c.find("origin")
            links[L.get("name")]["collisions"].append(
                {"center": vec(co.get("xyz")) if co is not None else [0.0] * 3,
                 "size": vec(box.get("size"))})
    joints = []
    for J in root.findall("joint"):
        if J.get("type") != "revolute":
            fail(f"joint {J.get('name')}: only revolute joints are supported")
        org = J.find("origin")
        if any(abs(x) > 0 for x in vec(org.get("rpy", "0 0 0"))):
            fail(f"joint {J.get('name')}: joint origins must carry no rotation")
        lim = J.find("limit")
        axis = vec(J.find("axis").get("xyz"))
        if abs(math.sqrt(sum(a * a for a in axis)) - 1.0) > 1e-12:
            fail(f"joint {J.get('name')}: axis is not a unit vector")
        joints.append({
            "name": J.get("name"), "parent": J.find("parent").get("link"),
            "child": J.find("child").get("link"), "xyz": vec(org.get("xyz")), "axis": axis,
            "lower": float(lim.get("lower")), "upper": float(lim.get("upper")),
            "effort": float(lim.get("effort")), "velocity": float(lim.get("velocity")),
        })
    with open(act_path) as f:
        act = json.load(f)
    return links, joints, act


def order_links(links, joints):
    children = {j["child"] for j in joints}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        fail(f"expected one root link, got {roots}")
    order = [roots[0]]
    for j in joints:
        if j["parent"] not in order:
            fail(f"joint {j['name']}: parent {j['parent']} comes after it (order joints "
                 "root-first)")
        order.append(j["child"])
    if len(order) != len(links):
        fail("every non-root link must be the child of exactly one joint")
    return order


def zero_posture_com(links, joints, order):
    """CoM in the base frame, zero posture (all link frames parallel to the base)."""
    pos = {order[0]: [0.0, 0.0, 0.0]}
    for j in joints:
        pos[j["child"]] = [p + o for p, o in zip(pos[j["parent"]], j["xyz"])]
    m = sum(links[n]["mass"] for n in order)
    c = [sum(links[n]["mass"] * (pos[n][k] + links[n]["com"][k]) for n in order) / m
         for k in range(3)]
    return m, c, pos


def f17(x):
    return f"{float(x):.17g}"


def arr(v):
    return "{" + ", ".join(f17(x) for x in v) + "}"


def class_of(name):
    for key, cls in (("hip", "CB_JOINT_CLASS_LEG"), ("knee", "CB_JOINT_CLASS_LEG"),
                     ("ankle", "CB_JOINT_CLASS_LEG"), ("torso", "CB_JOINT_CLASS_TORSO"),
                     ("neck", "CB_JOINT_CLASS_NECK")):
        if key in name:
            return cls
    return "CB_JOINT_CLASS_ARM"


SENSORS = {"rod_load_cell": 0, "base_load_pin": 1, "rod_end_load_pin": 2}


def sensor_of(name, a):
    """C initialiser 'kind, {axis}' of an actuator's force sensor (validated)."""
    kind = a.get("sensor", "rod_load_cell")
    if kind not in SENSORS:
        fail(f"actuator {name}: unknown sensor {kind!r} (one of {sorted(SENSORS)})")
    if SENSORS[kind] == 0:
        if "sensor_axis" in a:
            fail(f"actuator {name}: a rod_load_cell has no sensor_axis")
        return "0, {0.0, 0.0, 0.0}"
    n = a.get("sensor_axis")
    if not (isinstance(n, list) and len(n) == 3 and all(isinstance(x, (int, float)) for x in n)):
        fail(f"actuator {name}: sensor {kind} needs sensor_axis [x, y, z]")
    if abs(math.sqrt(sum(x * x for x in n)) - 1.0) > 1e-6:
        fail(f"actuator {name}: sensor_axis {n} is not a unit vector")
    return f"{SENSORS[kind]}, {arr(n)}"


def main(argv):
    if len(argv) != 4:
        raise SystemExit("usage: gen_model_c.py URDF ACTUATORS_JSON OUT_DIR")
    links, joints, act = load(argv[1], argv[2])
    order = order_links(links, joints)
    idx = {n: i for i, n in enumerate(order)}
    jidx = {j["name"]: i for i, j in enumerate(joints)}
    mass, com, zero_pos = zero_posture_com(links, joints, order)
    hyd = act["hydraulics"]
    valves = act["valves"]
    valve_names = sorted(valves)
    acts = {a["joint"]: a for a in act["actuators"]}
    missing = [j["name"] for j in joints if j["name"] not in acts]
    if missing:
        fail(f"no actuator for joints {missing}")
    feet = [n for n in order if links[n]["collisions"]]

    h = []
    h.append("/* GENERATED by tools/model/gen_model_c.py from proto/model/cb.urdf and")
    h.append(" * proto/model/cb_actuators.json. Do not edit: edit the model and run make. */")
    h.append("#ifndef CB_MODEL_H\n#define CB_MODEL_H\n")
    h.append(f"#define CB_N_JOINTS {len(joints)}")
    h.append(f"#define CB_N_LINKS {len(order)}")
    h.append(f"#define CB_N_CONTACTS {len(act['contacts'])}")
    h.append(f"#define CB_N_FRAMES {len(act['frames'])}")
    h.append(f"#define CB_N_SOLES {len(feet)}")
    h.append(f"#define CB_N_VALVE_TYPES {len(valve_names)}")
    h.append(f"/** Total mass (kg), sum of all link masses. */\n#define CB_TOTAL_MASS_KG {f17(mass)}")
    h.append("/** Zero-posture CoM in the base (pelvis) frame (m). */")
    for k, ax in enumerate("XYZ"):
        h.append(f"#define CB_ZERO_COM_{ax}_M {f17(com[k])}")
    root_h = -min(c["pos_m"][2] + zero_pos[links[c["link"]]["name"]][2] for c in act["contacts"])
    h.append("/** Height of the base frame above the soles in the zero posture (m). */")
    h.append(f"#define CB_ZERO_BASE_HEIGHT_M {f17(root_h)}")
    h.append("")
    for i, j in enumerate(joints):
        h.append(f"#define CB_J_{j['name'].upper()} {i}")
    for i, n in enumerate(order):
        h.append(f"#define CB_L_{n.upper()} {i}")
    for i, c in enumerate(act["contacts"]):
        h.append(f"#define CB_C_{c['name'].upper()} {i}")
    for i, c in enumerate(act["frames"]):
        h.append(f"#define CB_F_{c['name'].upper()} {i}")
    h.append("")
    h.append("typedef enum { CB_JOINT_CLASS_LEG, CB_JOINT_CLASS_TORSO, CB_JOINT_CLASS_ARM, "
             "CB_JOINT_CLASS_NECK } cb_joint_class_t;")
    h.append("""
/** Revolute joint k connects parent_link to child_link (= k + 1). Its frame is the parent
 *  frame translated by origin_m (no rotation); axis is a unit vector in that frame. */
typedef struct {
    const char *name;
    int parent_link;
    int child_link;
    double origin_m[3];
    double axis[3];
    double lower_rad, upper_rad;
    double effort_Nm, velocity_rad_s;
    cb_joint_class_t cls;
} cb_joint_desc_t;

/** Rigid link: mass, CoM in the link frame, inertia about the CoM in the link frame. */
typedef struct {
    const char *name;
    int parent_joint; /**< -1 for the base */
    double mass_kg;
    double com_m[3];
    double inertia_kgm2[6]; /**< ixx, iyy, izz, ixy, ixz, iyz */
} cb_link_desc_t;

/** A named point fixed in a link (preset contact points, task points, IMU). */
typedef struct {
    const char *name;
    int link;
    double pos_m[3];
} cb_point_desc_t;

/** A sole: collision box fixed in a foot link. */
typedef struct {
    int link;
    double center_m[3];
    double size_m[3];
} cb_sole_desc_t;

/** Servo valve type (flow control, 4 lands). */
typedef struct {
    const char *name;
    double rated_current_A;
    double rated_flow_m3_s; /**< at rated_dp_Pa total drop, rated current */
    double rated_dp_Pa;
    double bandwidth_hz;    /**< spool 2nd-order natural frequency */
    double damping;
    double leakage_m3_s_Pa;
} cb_valve_desc_t;

/** Double-acting cylinder driving joint `joint` through a crank linkage. Pins are in the
 *  joint frame (zero posture); the child pin rotates with the joint about its axis.
 *  Rod length L(q) = |R(axis, q) child_pin - parent_pin|; torque = F dL/dq. */
typedef struct {
    int joint;
    double bore_m, rod_m, stroke_m;
    double parent_pin_m[3];
    double child_pin_m[3];
    double piston_mass_kg;
    double hose_volume_m3;
    double viscous_friction_N_s_m;
    double coulomb_friction_N;
    int valve; /**< index into cb_valves */
    /** Force sensor (paper §IV-A L2/L3). Reading F_s = F_rod * g(q), g = u(q) . n(q),
     *  u = (R(axis, q) child_pin - parent_pin) / L: CB_SENSOR_ROD_LOAD_CELL in line with the
     *  rod (g = 1); CB_SENSOR_BASE_LOAD_PIN: load pin of the base pivot, sensitive axis n =
     *  sensor_axis fixed in the parent link; CB_SENSOR_ROD_END_LOAD_PIN: load pin of the
     *  rod-end pivot, n = R(axis, q) sensor_axis fixed in the child link. */
    int sensor;
    double sensor_axis[3]; /**< unit vector, joint frame, zero posture (0 for the rod cell) */
} cb_actuator_desc_t;

#define CB_SENSOR_ROD_LOAD_CELL 0
#define CB_SENSOR_BASE_LOAD_PIN 1
#define CB_SENSOR_ROD_END_LOAD_PIN 2
""")
    h.append(f"#define CB_SUPPLY_PA {f17(hyd['supply_Pa'])}")
    h.append(f"#define CB_TANK_PA {f17(hyd['tank_Pa'])}")
    h.append(f"#define CB_BULK_MODULUS_PA {f17(hyd['bulk_modulus_Pa'])}")
    h.append("")
    for decl in ("cb_joint_desc_t cb_joints[CB_N_JOINTS]", "cb_link_desc_t cb_links[CB_N_LINKS]",
                 "cb_point_desc_t cb_contacts[CB_N_CONTACTS]",
                 "cb_point_desc_t cb_frames[CB_N_FRAMES]", "cb_sole_desc_t cb_soles[CB_N_SOLES]",
                 "cb_valve_desc_t cb_valves[CB_N_VALVE_TYPES]",
                 "cb_actuator_desc_t cb_actuators[CB_N_JOINTS]"):
        h.append(f"extern const {decl};")
    h.append("\n#endif /* CB_MODEL_H */")

    c = ["/* GENERATED by tools/model/gen_model_c.py. Do not edit. */", '#include "cb_model.h"', ""]
    c.append("const cb_joint_desc_t cb_joints[CB_N_JOINTS] = {")
    for j in joints:
        c.append(f'    {{"{j["name"]}", {idx[j["parent"]]}, {idx[j["child"]]}, {arr(j["xyz"])}, '
                 f'{arr(j["axis"])}, {f17(j["lower"])}, {f17(j["upper"])}, {f17(j["effort"])}, '
                 f'{f17(j["velocity"])}, {class_of(j["name"])}}},')
    c.append("};\n")
    pj = {j["child"]: i for i, j in enumerate(joints)}
    c.append("const cb_link_desc_t cb_links[CB_N_LINKS] = {")
    for n in order:
        L = links[n]
        c.append(f'    {{"{n}", {pj.get(n, -1)}, {f17(L["mass"])}, {arr(L["com"])}, {arr(L["I"])}}},')
    c.append("};\n")
    for table, key in (("cb_contacts", "contacts"), ("cb_frames", "frames")):
        c.append(f"const cb_point_desc_t {table}[CB_N_{key.upper()}] = {{")
        for p in act[key]:
            if p["link"] not in idx:
                fail(f"point {p['name']}: unknown link {p['link']}")
            c.append(f'    {{"{p["name"]}", {idx[p["link"]]}, {arr(p["pos_m"])}}},')
        c.append("};\n")
    c.append("const cb_sole_desc_t cb_soles[CB_N_SOLES] = {")
    for n in feet:
        b = links[n]["collisions"][0]
        c.append(f"    {{{idx[n]}, {arr(b['center'])}, {arr(b['size'])}}},")
    c.append("};\n")
    c.append("const cb_valve_desc_t cb_valves[CB_N_VALVE_TYPES] = {")
    for n in valve_names:
        v = valves[n]
        c.append(f'    {{"{n}", {f17(v["rated_current_A"])}, {f17(v["rated_flow_m3_s"])}, '
                 f'{f17(v["rated_dp_Pa"])}, {f17(v["bandwidth_hz"])}, {f17(v["damping"])}, '
                 f'{f17(v["leakage_m3_s_Pa"])}}},')
    c.append("};\n")
    c.append("const cb_actuator_desc_t cb_actuators[CB_N_JOINTS] = {")
    for j in joints:
        a = acts[j["name"]]
        c.append(f'    {{{jidx[j["name"]]}, {f17(a["bore_m"])}, {f17(a["rod_m"])}, '
                 f'{f17(a["stroke_m"])}, {arr(a["parent_pin_m"])}, {arr(a["child_pin_m"])}, '
                 f'{f17(a["piston_mass_kg"])}, {f17(a["hose_volume_m3"])}, '
                 f'{f17(a["viscous_friction_N_s_m"])}, {f17(a["coulomb_friction_N"])}, '
                 f'{valve_names.index(a["valve"])}, {sensor_of(j["name"], a)}}}, '
                 f'/* {j["name"]} */')
    c.append("};")

    os.makedirs(argv[3], exist_ok=True)
    for name, lines in (("cb_model.h", h), ("cb_model.c", c)):
        tmp = os.path.join(argv[3], name + ".tmp")
        with open(tmp, "w") as f:
            f.write("\n".join(lines) + "\n")
        os.replace(tmp, os.path.join(argv[3], name))


if __name__ == "__main__":
    main(sys.argv)
