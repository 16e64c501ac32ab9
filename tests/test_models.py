"""The committed URDF and MJCF: generated, valid, and the same robot."""

from __future__ import annotations

import itertools
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from puma_redundancy.robot import puma560 as P
from puma_redundancy.robot.model import MJCF_PATH, URDF_PATH, RobotModel
from puma_redundancy.robot.plant import LINK_GEOMS, OBSTACLE_GEOM, Plant


#: Random states compared between Pinocchio and MuJoCo, per payload.
N_STATES = 100
#: Joint speeds of the random states [rad/s]: well beyond the 2 rad/s limits, so that the
#: velocity-dependent bias terms are large enough to be compared.
DQ_RANGE = 5.0
#: The thesis's payload [kg].
PAYLOAD = 27.0


def test_committed_models_are_generated(build_models):
    assert URDF_PATH.read_text() == build_models.urdf(), "models/*.urdf is stale: run python scripts/build_models.py"
    assert MJCF_PATH.read_text() == build_models.mjcf(), "models/*.xml is stale: run python scripts/build_models.py"


def _check_urdf_executable() -> str:
    beside = Path(sys.executable).parent / "check_urdf"
    found = str(beside) if beside.exists() else shutil.which("check_urdf")
    if found is None:
        pytest.fail("urdfdom's check_urdf not found beside the interpreter nor on PATH "
                    "(it ships with the cmeel-urdfdom wheel that pin depends on)")
    return found


def test_urdf_passes_check_urdf(tmp_path):
    exe = _check_urdf_executable()
    ok = subprocess.run([exe, str(URDF_PATH)], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "Successfully Parsed XML" in ok.stdout
    # The checker does reject a broken file (a revolute joint without limits).
    broken = tmp_path / "broken.urdf"
    broken.write_text(URDF_PATH.read_text().replace("<limit ", "<nolimit ", 1))
    assert subprocess.run([exe, str(broken)], capture_output=True).returncode != 0


def test_urdf_loads_in_pinocchio_with_published_limits():
    model = pin.buildModelFromUrdf(str(URDF_PATH))
    assert model.nq == model.nv == 3
    names = [model.names[j] for j in range(1, model.njoints)]
    assert names == list(P.JOINT_NAMES)
    assert [model.joints[j].shortname() for j in range(1, model.njoints)] == ["JointModelRY"] * 3
    np.testing.assert_array_equal(model.effortLimit, [186.6, 89.4, 20.1])
    np.testing.assert_allclose(model.lowerPositionLimit, P.Q_MIN, rtol=0, atol=1e-9)
    np.testing.assert_allclose(model.upperPositionLimit, P.Q_MAX, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(model.velocityLimit, P.QDOT_MAX)
    assert model.existFrame("tool")


def test_mjcf_compiles_without_warnings(capfd):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mujoco.MjSpec.from_file(str(MJCF_PATH)).compile()
        m = mujoco.MjModel.from_xml_path(str(MJCF_PATH))
        d = mujoco.MjData(m)
        mujoco.mj_step(m, d)
    assert [str(w.message) for w in caught] == []
    assert capfd.readouterr().err == ""  # MuJoCo prints C-level warnings on stderr
    assert all(w.number == 0 for w in d.warning)


def test_mjcf_joints_actuators_gravity():
    m = mujoco.MjModel.from_xml_path(str(MJCF_PATH))
    assert m.nq == m.nv == m.nu == 3
    assert [m.joint(j).name for j in range(m.njnt)] == list(P.JOINT_NAMES)
    assert np.all(m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    np.testing.assert_allclose(m.jnt_axis, np.tile([0.0, 1.0, 0.0], (3, 1)))
    np.testing.assert_allclose(m.dof_armature, P.ARMATURE, rtol=1e-9)
    np.testing.assert_allclose(m.jnt_range, np.column_stack([P.Q_MIN, P.Q_MAX]), atol=1e-9)
    effort = np.array(P.EFFORT_LIMIT)
    np.testing.assert_array_equal(m.actuator_ctrlrange, np.column_stack([-effort, effort]))
    np.testing.assert_array_equal(m.actuator_forcerange, np.column_stack([-effort, effort]))
    assert np.all(m.actuator_ctrllimited) and np.all(m.actuator_forcelimited)
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -9.81])


def _collides(m, a: int, b: int) -> bool:
    return bool((m.geom_contype[a] & m.geom_conaffinity[b]) or (m.geom_contype[b] & m.geom_conaffinity[a]))


def test_mjcf_collision_filter():
    m = mujoco.MjModel.from_xml_path(str(MJCF_PATH))
    links = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in LINK_GEOMS]
    assert -1 not in links
    obstacle = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, OBSTACLE_GEOM)
    for a, b in itertools.combinations(links, 2):
        assert not _collides(m, a, b), (m.geom(a).name, m.geom(b).name)
    for a in links:
        assert _collides(m, a, obstacle), m.geom(a).name
    pedestal = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "pedestal")
    assert not any(_collides(m, pedestal, g) for g in range(m.ngeom))


@pytest.mark.parametrize("payload", [0.0, PAYLOAD])
def test_pinocchio_and_mujoco_are_the_same_robot(payload, rng):
    model = RobotModel.planar_puma()
    plant = Plant(None)
    model.set_payload(payload)
    plant.set_payload(payload)
    m, d = plant.model, plant.data
    jacp = np.zeros((3, m.nv))
    M_mj = np.zeros((m.nv, m.nv))
    worst = dict(x=0.0, J=0.0, M=0.0, bias=0.0)
    for _ in range(N_STATES):
        q = rng.uniform(P.Q_MIN, P.Q_MAX)
        dq = rng.uniform(-DQ_RANGE, DQ_RANGE, 3)
        d.qpos[:], d.qvel[:] = q, dq
        mujoco.mj_forward(m, d)
        kin = model.compute(q, dq)
        mujoco.mj_jacSite(m, d, jacp, None, plant.site_id)
        mujoco.mj_fullM(m, d, M_mj)
        worst["x"] = max(worst["x"], np.abs(d.site_xpos[plant.site_id][[0, 2]] - kin.x).max())
        worst["J"] = max(worst["J"], np.abs(jacp[[0, 2]] - kin.J).max())
        worst["M"] = max(worst["M"], np.abs(M_mj - kin.M).max() / np.abs(kin.M).max())
        worst["bias"] = max(worst["bias"], np.abs(d.qfrc_bias - kin.nle).max() / np.abs(kin.nle).max())
    assert worst["x"] <= 1e-9, worst
    assert worst["J"] <= 1e-9, worst
    assert worst["M"] <= 1e-8, worst
    assert worst["bias"] <= 1e-8, worst
