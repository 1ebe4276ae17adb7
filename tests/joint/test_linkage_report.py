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
    """Parse cb_linkage_poly[] from the generated C file."""
    body = c_text.split("cb_linkage_poly[CB_N_JOINTS] = {", 1)[1].split("};", 1)[0]
    nums = [float(x.rstrip("f")) for x in re.findall(r"-?\d[\d.e+-]*f", body)]
    per = 3 + 2 * 4 * 4
    ints = re.findall(r"f, (\d), *\n", body)
    out = []
    for k, n in enumerate(ints):
        v = nums[k * per:(k + 1) * per]
        out.append({"lo": v[0], "hi": v[1], "n": int(n),
                    "arm": np.array(v[3 + 16:3 + 32]).reshape(4, 4)})
    return out


def test_generated_moment_arms_within_target(generated):
    import xml.etree.ElementTree as ET
    act = {a["joint"]: a for a in json.load(open(MODEL[1]))["actuators"]}
    joints = ET.parse(MODEL[0]).getroot().findall("joint")
    tabs = _tables(generated[1])
    assert len(tabs) == len(joints) == 34
    for J, t in zip(joints, tabs):
        a = act[J.get("name")]
        k = np.array([float(x) for x in J.find("axis").get("xyz").split()])
        p, c = np.array(a["parent_pin_m"]), np.array(a["child_pin_m"])
        q = np.linspace(t["lo"], t["hi"], 1501)
        # Rodrigues, then r = dL/dq by complex-step-free central differences on a fine scale
        def L(qq):
            rc = (np.outer(np.cos(qq), c) + np.outer(np.sin(qq), np.cross(k, c))
                  + np.outer(1 - np.cos(qq), k * (k @ c)))
            return np.linalg.norm(rc - p, axis=1)
        h = 1e-6
        r = (L(q + h) - L(q - h)) / (2 * h)
        u = (q - t["lo"]) * t["n"] / (t["hi"] - t["lo"])
        seg = np.clip(np.floor(u).astype(int), 0, t["n"] - 1)
        tt = 2 * (u - seg) - 1
        cf = t["arm"][seg]
        fit = cf[:, 0] + tt * (cf[:, 1] + tt * (cf[:, 2] + tt * cf[:, 3]))
        assert np.max(np.abs(fit - r) / np.abs(r)) <= 0.005, J.get("name")
