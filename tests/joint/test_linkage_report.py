"""The committed linkage fit report (tools/linkage/fit_report.md) is what the fit tool
produces from the current model, and the generated tables meet the 0.5 % moment-arm target
(independent check with numpy: exact geometry re-derived here from the actuator JSON)."""
import json
import os
import re
import subprocess
import sys
import tempfile

import numpy as np
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TOOL = os.path.join(ROOT, "tools", "linkage", "fit_linkage.py")
MODEL = [os.path.join(ROOT, "proto", "model", "cb.urdf"),
         os.path.join(ROOT, "proto", "model", "cb_actuators.json")]


@pytest.fixture(scope="module")
def generated():
    """Run the fit tool once into a temporary folder: (report text, C table text)."""
    with tempfile.TemporaryDirectory() as tmp:
        report = os.path.join(tmp, "report.md")
        subprocess.run([sys.executable, TOOL, *MODEL, tmp, report], check=True)
        yield open(report).read(), open(os.path.join(tmp, "cb_linkage_poly.c")).read()


def test_committed_report_is_up_to_date(generated):
    fresh = generated[0]
    committed = open(os.path.join(ROOT, "tools", "linkage", "fit_report.md")).read()
    assert committed == fresh, "run `make linkage-report` and commit tools/linkage/fit_report.md"


def _tables(c_text):
    """Parse cb_linkage_poly[] from the generated C file (L, r, L2 gain g, L3 inverse h)."""
    body = c_text.split("cb_linkage_poly[CB_N_JOINTS] = {", 1)[1].split("};", 1)[0]
    nums = [float(x.rstrip("f")) for x in re.findall(r"-?\d[\d.e+-]*f", body)]
    ints = re.findall(r"f, (\d), *\n", body)
    per = len(nums) // len(ints)
    m = (per - 3) // 16  # CB_LINKAGE_MAX_SEG
    assert per == 3 + 16 * m and per * len(ints) == len(nums)
    out = []
    for k, n in enumerate(ints):
        v = nums[k * per:(k + 1) * per]
        tab = [np.array(v[3 + 4 * m * i:3 + 4 * m * (i + 1)]).reshape(m, 4) for i in range(4)]
        out.append({"lo": v[0], "hi": v[1], "n": int(n), "len": tab[0], "arm": tab[1],
                    "gain": tab[2], "inv": tab[3]})
    return out


def _eval(t, key, q):
    u = (q - t["lo"]) * t["n"] / (t["hi"] - t["lo"])
    seg = np.clip(np.floor(u).astype(int), 0, t["n"] - 1)
    tt = 2 * (u - seg) - 1
    cf = t[key][seg]
    return cf[:, 0] + tt * (cf[:, 1] + tt * (cf[:, 2] + tt * cf[:, 3]))


def _model():
    import xml.etree.ElementTree as ET
    act = {a["joint"]: a for a in json.load(open(MODEL[1]))["actuators"]}
    joints = ET.parse(MODEL[0]).getroot().findall("joint")
    return act, joints


def _rot(k, qq, v):
    """Rodrigues rotation of the vector v about unit k by each angle of qq (rows)."""
    return (np.outer(np.cos(qq), v) + np.outer(np.sin(qq), np.cross(k, v))
            + np.outer(1 - np.cos(qq), k * (k @ v)))


def test_generated_moment_arms_within_target(generated):
    act, joints = _model()
    tabs = _tables(generated[1])
    assert len(tabs) == len(joints) == 34
    for J, t in zip(joints, tabs):
        a = act[J.get("name")]
        k = np.array([float(x) for x in J.find("axis").get("xyz").split()])
        p, c = np.array(a["parent_pin_m"]), np.array(a["child_pin_m"])
        q = np.linspace(t["lo"], t["hi"], 1501)

        # Rodrigues, then r = dL/dq by complex-step-free central differences on a fine scale
        def L(qq):
            return np.linalg.norm(_rot(k, qq, c) - p, axis=1)
        h = 1e-6
        r = (L(q + h) - L(q - h)) / (2 * h)
        fit = _eval(t, "arm", q)
        assert np.max(np.abs(fit - r) / np.abs(r)) <= 0.005, J.get("name")


def test_generated_sensor_maps_match_statics(generated):
    """L2 / L3 of the tables against an independent static computation: for a joint torque
    tau the child link is in equilibrium under the rod force F u acting at the rod-end pin,
    so tau = ((R c) x (F u)) . k (the cross product, not dL/dq); the load pin reads F u . n
    (n fixed in the parent, or rotating with the child). Checked: the sensor reaction the
    tables give for tau (L2: g(q) tau / r(q)) and the torque they recover from a sensor
    reading (L3: r(q) h(q) F_s), both within 0.5 %; worst errors printed."""
    act, joints = _model()
    tabs = _tables(generated[1])
    worst = {"L2": 0.0, "L3": 0.0}
    n_pins = 0
    for J, t in zip(joints, tabs):
        a = act[J.get("name")]
        k = np.array([float(x) for x in J.find("axis").get("xyz").split()])
        p, c = np.array(a["parent_pin_m"]), np.array(a["child_pin_m"])
        q = np.linspace(t["lo"], t["hi"], 1501)
        rc = _rot(k, q, c)
        d = rc - p
        u = d / np.linalg.norm(d, axis=1)[:, None]
        arm_x = np.cross(rc, u) @ k  # torque per unit rod force, by the cross product
        kind = a.get("sensor", "rod_load_cell")
        if kind == "rod_load_cell":
            n = u
        elif kind == "base_load_pin":
            n = np.tile(np.array(a["sensor_axis"]), (len(q), 1))
        else:
            n = _rot(k, q, np.array(a["sensor_axis"]))
        tau = 100.0
        fs_exact = tau / arm_x * np.sum(u * n, axis=1)
        fs_tab = _eval(t, "gain", q) * tau / _eval(t, "arm", q)
        tau_tab = _eval(t, "arm", q) * _eval(t, "inv", q) * fs_exact
        e2 = np.max(np.abs(fs_tab / fs_exact - 1))
        e3 = np.max(np.abs(tau_tab / tau - 1))
        worst["L2"] = max(worst["L2"], e2)
        worst["L3"] = max(worst["L3"], e3)
        assert e2 <= 0.005 and e3 <= 0.005, (J.get("name"), e2, e3)
        if kind != "rod_load_cell":
            n_pins += 1
            # the arrangement matters: the sensor does not read the rod force
            assert np.min(np.sum(u * n, axis=1)) < 0.9, J.get("name")
    print(f"worst L2 (tau -> sensor reaction) {worst['L2']:.3%}, "
          f"L3 (sensor -> torque) {worst['L3']:.3%}, {n_pins} load pins")
    assert n_pins >= 6
