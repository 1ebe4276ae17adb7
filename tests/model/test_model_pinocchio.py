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


def test_visual_geometry_matches_emulator_shapes():
    """Every link has visual geometry, and it is the emulator's collision shape
    (hil/sim/cbsim.c add_body_geoms), re-derived here from Pinocchio's own model: feet = the
    sole collision box; a link whose farthest child joint is at distance d from its origin =
    a capsule on that segment (cylinder + two end spheres), r = sqrt(2 I_u / m), cylinder
    length d - 2 r; leaf links = a sphere at the CoM with r = sqrt(2.5 tr(I) / 3 / m)."""
    fb = pin.JointModelFreeFlyer()
    m, col, vis = pin.buildModelsFromUrdf(URDF, root_joint=fb, geometry_types=[
        pin.GeometryType.COLLISION, pin.GeometryType.VISUAL])
    by_joint = {}
    for g in vis.geometryObjects:
        by_joint.setdefault(g.parentJoint, []).append(g)
    assert sorted(by_joint) == list(range(1, m.njoints)), "a link without visual geometry"
    children = {j: [k for k in range(1, m.njoints) if m.parents[k] == j]
                for j in range(1, m.njoints)}
    n_capsules = 0
    for j, geoms in by_joint.items():
        kinds = sorted(type(g.geometry).__name__ for g in geoms)
        inertia = m.inertias[j]
        kids = children[j]
        far = max((m.jointPlacements[k].translation for k in kids),
                  key=np.linalg.norm, default=None)
        dn = 0.0 if far is None else float(np.linalg.norm(far))
        if m.names[j].endswith("ankle_abd"):  # the foot
            (box,) = [g for g in col.geometryObjects if g.parentJoint == j]
            assert kinds == ["Box"]
            assert np.allclose(geoms[0].geometry.halfSide, box.geometry.halfSide, atol=1e-12)
            assert np.allclose(geoms[0].placement.translation, box.placement.translation)
        elif kids and dn < 1e-6:  # connector link: visual-only joint housing
            assert kinds == ["Sphere"]
        elif kids:
            u = far / dn
            r = np.sqrt(2.0 * u @ inertia.inertia @ u / inertia.mass)
            if dn - 2 * r <= 0:
                assert kinds == ["Sphere"]
                assert abs(geoms[0].geometry.radius - (0.5 * dn + 0.5 * r)) < 1e-9
                continue
            n_capsules += 1
            assert kinds == ["Cylinder", "Sphere", "Sphere"]
            for g in geoms:
                p = g.placement.translation
                # on the segment origin -> farthest child joint
                assert np.linalg.norm(np.cross(p, u)) < 1e-9
                if type(g.geometry).__name__ == "Cylinder":
                    assert abs(g.geometry.radius - r) < 1e-9
                    assert abs(2 * g.geometry.halfLength - (dn - 2 * r)) < 1e-9
                    assert np.allclose(g.placement.rotation[:, 2], u, atol=1e-9)
                    assert np.allclose(p, 0.5 * far, atol=1e-9)
                else:
                    assert abs(g.geometry.radius - r) < 1e-9
                    assert min(abs(p @ u - r), abs(p @ u - (dn - r))) < 1e-9
        else:  # leaf: head, hands
            r = np.sqrt(2.5 * np.trace(inertia.inertia) / 3.0 / inertia.mass)
            assert kinds == ["Sphere"]
            assert abs(geoms[0].geometry.radius - r) < 1e-9
            assert np.allclose(geoms[0].placement.translation, inertia.lever, atol=1e-9)
    assert n_capsules >= 9  # chest, thighs, shanks, upper arms, forearms
