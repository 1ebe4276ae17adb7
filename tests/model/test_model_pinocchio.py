"""The model's consumers agree: check_urdf accepts the URDF, Pinocchio loads it, and its
total mass, zero-posture CoM and joint table match the generated firmware tables (1e-9)."""
import json
import os
import subprocess

import numpy as np
import pinocchio as pin
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
URDF = os.path.join(ROOT, "proto", "model", "cb.urdf")
DUMP = os.path.join(ROOT, "build", os.environ.get("VARIANT", "rel"), "bin", "cb_model_dump")


@pytest.fixture(scope="module")
def tables():
    return json.loads(subprocess.run([DUMP], check=True, capture_output=True, text=True).stdout)


@pytest.fixture(scope="module")
def model():
    # floating base at the origin: zero posture expressed in the base frame (a fixed-base
    # model would drop the pelvis inertia into the universe)
    return pin.buildModelFromUrdf(URDF, pin.JointModelFreeFlyer())


def test_check_urdf_accepts():
    out = subprocess.run(["check_urdf", URDF], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "Successfully Parsed XML" in out.stdout


def test_total_mass_matches(tables, model):
    m = pin.computeTotalMass(model)
    assert abs(m - tables["total_mass_kg"]) < 1e-9
    assert abs(tables["mass_sum_c_kg"] - tables["total_mass_kg"]) < 1e-9
    assert abs(m - 93.7) < 0.1


def test_zero_posture_com_matches(tables, model):
    data = model.createData()
    c = pin.centerOfMass(model, data, pin.neutral(model))
    np.testing.assert_allclose(c, tables["zero_com_m"], atol=1e-9, rtol=0)
    np.testing.assert_allclose(c, tables["zero_com_c_m"], atol=1e-9, rtol=0)


def test_joint_table_matches(tables, model):
    names = [j["name"] for j in tables["joints"]]
    assert sorted(names) == sorted(model.names[2:])  # [0] universe, [1] root_joint
    for j in tables["joints"]:
        jid = model.getJointId(j["name"])
        assert model.lowerPositionLimit[model.idx_qs[jid]] == pytest.approx(j["lower"], abs=1e-12)
        assert model.upperPositionLimit[model.idx_qs[jid]] == pytest.approx(j["upper"], abs=1e-12)
        np.testing.assert_allclose(model.jointPlacements[jid].translation, j["origin"], atol=1e-12)
        axis = {"JointModelRX": [1, 0, 0], "JointModelRY": [0, 1, 0], "JointModelRZ": [0, 0, 1]}
        assert axis[model.joints[jid].shortname()] == j["axis"]


def test_hip_height_and_contacts(tables, model):
    data = model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    foot = model.getFrameId("r_foot")
    sole_z = [data.oMf[foot].act(np.array(c["pos"]))[2] for c in tables["contacts"][:4]]
    hip = data.oMi[model.getJointId("r_hip_flex")].translation[2]
    assert abs(hip - max(sole_z) - 0.82) < 0.01
    assert abs(tables["zero_base_height_m"] + sole_z[0]) < 1e-12
