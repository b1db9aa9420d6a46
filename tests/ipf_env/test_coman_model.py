"""The MuJoCo COMAN model derived from IIT's URDF (ipf_env/coman/assets)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

ASSETS = Path(__file__).resolve().parents[2] / "ipf_env" / "coman" / "assets"
SCENES = ["scene.xml", "scene_point_feet.xml", "scene_stairs.xml", "scene_passage.xml"]
WRISTS = ("ForearmPlate", "Wrj1", "Wrj2")
HOME_PELVIS = 0.4668


def load(name: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(ASSETS / name))
    return model, mujoco.MjData(model)


def warnings(data: mujoco.MjData) -> dict[str, int]:
    return {name: data.warning[int(w)].number for name, w in mujoco.mjtWarning.__members__.items()
            if name != "mjNWARNING" and data.warning[int(w)].number}


@pytest.mark.parametrize("name", ["model.xml", "model_point_feet.xml"])
def test_mass_joints_actuators(name):
    """Total mass 31.46 kg, 29 hinges + one free joint on Waist, one position actuator per hinge."""
    model, _ = load(name)
    assert abs(model.body_subtreemass[0] - 31.46) < 0.05
    types = list(model.jnt_type)
    assert types.count(mujoco.mjtJoint.mjJNT_HINGE) == 29 and types.count(mujoco.mjtJoint.mjJNT_FREE) == 1
    free = types.index(mujoco.mjtJoint.mjJNT_FREE)
    assert model.joint(free).name == "root" and model.body(model.jnt_bodyid[free]).name == "Waist"
    hinges = {model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE}
    assert model.nu == 29 and {model.actuator(a).name for a in range(model.nu)} == hinges
    for a in range(model.nu):
        act = model.actuator(a)
        joint = model.joint(model.actuator_trnid[a, 0])
        assert act.name == joint.name
        limit = 5.0 if act.name[1:] in WRISTS else 50.0
        np.testing.assert_allclose(model.actuator_forcerange[a], [-limit, limit])
        assert model.actuator_forcelimited[a] and model.actuator_ctrllimited[a] and model.jnt_limited[joint.id]
        np.testing.assert_allclose(model.actuator_ctrlrange[a], model.jnt_range[joint.id])
        assert model.actuator_biasprm[a, 1] == -model.actuator_gainprm[a, 0] < 0  # position servo


def test_standing_heights_straight_legs():
    """All joints at 0: gaze 0.941 m and pelvis 0.5168 m above the soles."""
    model, data = load("model.xml")
    data.qpos[3] = 1.0
    mujoco.mj_forward(model, data)
    sole = 0.5 * (data.site("l_sole").xpos[2] + data.site("r_sole").xpos[2])
    assert abs(data.site("gaze").xpos[2] - sole - 0.941) < 0.005
    assert abs(data.site("pelvis").xpos[2] - sole - 0.5168) < 0.002
    np.testing.assert_allclose(data.site("pelvis").xpos, data.body("Waist").xpos, atol=1e-12)


def test_collision_scheme():
    """Robot geoms never collide with each other, only with the environment."""
    model, data = load("scene.xml")
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    floor = model.geom("floor").id
    assert data.ncon > 0 and all(floor in (c.geom1, c.geom2) for c in data.contact[: data.ncon])
    robot = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0 and model.geom_contype[g]]
    assert robot and all(
        not (model.geom_contype[a] & model.geom_conaffinity[b] or model.geom_contype[b] & model.geom_conaffinity[a])
        for a in robot for b in robot)


@pytest.mark.parametrize("name", SCENES)
def test_home_keyframe_noisy_ctrl(name):
    """Home keyframe: soles on the floor, 1 s with noisy ctrl raises no MuJoCo warning, state stays finite."""
    model, data = load(name)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    for site in ("l_sole", "r_sole"):
        assert abs(data.site(site).xpos[2]) < 1e-4
    assert abs(data.site("pelvis").xpos[2] - HOME_PELVIS) < 1e-6
    rng = np.random.default_rng(7)
    ctrl0 = model.key_ctrl[0].copy()
    for _ in range(500):
        data.ctrl[:] = ctrl0 + rng.normal(0.0, 0.02, model.nu)
        mujoco.mj_step(model, data)
    assert warnings(data) == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


def test_finite_feet_stands_in_home_pose():
    """Finite feet, home ctrl held for 1 s: the pelvis stays within 2 cm of 0.4668 m."""
    model, data = load("scene.xml")
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert warnings(data) == {}
    assert abs(data.qpos[2] - HOME_PELVIS) < 0.02


#: MjModel array prefixes compared by the derivation test: everything that defines the robot
#: and its scenes (kinematics, inertia, joints, dofs, geoms, sites, actuators, keyframes).
MODEL_ARRAYS = ("body_", "jnt_", "dof_", "geom_", "site_", "actuator_", "key_", "cam_", "light_", "mat_")


def model_arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    out = {}
    for name in dir(model):
        if name.startswith(MODEL_ARRAYS):
            value = getattr(model, name)
            if isinstance(value, np.ndarray):
                out[name] = value
    return out


def names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) for i in range(count)]


def test_derivation_is_reproducible(tmp_path):
    """derive_mjcf.py regenerates, from the vendored source/, models equal to the shipped ones.

    Compared compiled (MjModel arrays and names), not as text: the header names the MuJoCo
    version that wrote a file, and the text layout of mj_saveLastXML is not part of the model.
    """
    source = ASSETS / "source"
    assert (source / "coman.urdf").is_file() and (source / "LICENSE").is_file()
    subprocess.run([sys.executable, str(ASSETS / "derive_mjcf.py"), "--out", str(tmp_path)],
                   check=True, capture_output=True)
    for name in ["model.xml", "model_point_feet.xml", *SCENES]:
        shipped = mujoco.MjModel.from_xml_path(str(ASSETS / name))
        derived = mujoco.MjModel.from_xml_path(str(tmp_path / name))
        for obj, count in ((mujoco.mjtObj.mjOBJ_BODY, "nbody"), (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
                           (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"), (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
                           (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu")):
            assert names(derived, obj, getattr(derived, count)) == names(shipped, obj, getattr(shipped, count)), \
                (name, count)
        a, b = model_arrays(shipped), model_arrays(derived)
        assert a.keys() == b.keys()
        for key in a:
            assert a[key].shape == b[key].shape and np.allclose(a[key], b[key], rtol=1e-9, atol=1e-12), (name, key)
        assert (derived.opt.timestep, derived.opt.integrator, derived.opt.cone) == \
            (shipped.opt.timestep, shipped.opt.integrator, shipped.opt.cone)


def test_derivation_detects_a_changed_model(tmp_path):
    """The comparison above is not vacuous: a 1 g change of one link's mass is seen."""
    shipped = mujoco.MjModel.from_xml_path(str(ASSETS / "model.xml"))
    changed = mujoco.MjModel.from_xml_path(str(ASSETS / "model.xml"))
    changed.body_mass[1] += 1e-3
    a, b = model_arrays(shipped), model_arrays(changed)
    assert [k for k in a if not np.allclose(a[k], b[k], rtol=1e-9, atol=1e-12)] == ["body_mass"]


def test_rotational_jacobians_do_not_depend_on_the_point(rng):
    """The whole-body QP takes a body's rotational Jacobian and its time derivative from the call that
    gives the translational ones at another point (the swing foot at its ankle site): MuJoCo's rows
    are bit for bit those at the body's origin, and the rotational velocity they give is MuJoCo's
    own (mj_objectVelocity) at a random state."""
    model, data = load("scene.xml")
    data.qpos[:] = model.key_qpos[0]
    data.qpos[7:] += rng.uniform(-0.3, 0.3, model.nq - 7)
    data.qvel[:] = rng.standard_normal(model.nv)
    mujoco.mj_forward(model, data)
    nv = model.nv
    for name in ("LFoot", "RFoot", "Waist", "DWYTorso"):
        body = model.body(name).id
        point = data.xpos[body] + rng.uniform(-0.2, 0.2, 3)
        jr0, jr1, jdr0, jdr1 = (np.zeros((3, nv)) for _ in range(4))
        jp, jdp = np.zeros((3, nv)), np.zeros((3, nv))
        mujoco.mj_jac(model, data, None, jr0, data.xpos[body], body)
        mujoco.mj_jac(model, data, jp, jr1, point, body)
        mujoco.mj_jacDot(model, data, None, jdr0, data.xpos[body], body)
        mujoco.mj_jacDot(model, data, jdp, jdr1, point, body)
        assert np.array_equal(jr0, jr1) and np.array_equal(jdr0, jdr1)
        vel = np.zeros(6)  # [rotation, translation], world frame
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, vel, 0)
        np.testing.assert_allclose(jr1 @ data.qvel, vel[:3], atol=1e-10)
