"""Robot descriptions: every registered robot (and the hand-written MJCF arm) is the same
robot for Pinocchio and MuJoCo, its plant has the structure the loop relies on, the full
PUMA reduces to the planar one, and bad input is refused in one line."""

from __future__ import annotations

import subprocess
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from puma_redundancy.errors import InvalidParameter, UnknownName
from puma_redundancy.robot import puma560 as P
from puma_redundancy.robot.description import (
    AGREEMENT_TOL,
    MODELS_DIR,
    ROBOTS,
    RobotDescription,
    check_agreement,
    register_robot,
    robot_description,
    robot_names,
)
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.robot.plant_spec import _ARMATURE_RTOL

ROOT = Path(__file__).resolve().parents[1]
ARM4 = ROOT / "examples" / "robots" / "arm4.xml"
REGISTERED = ("panda", "puma560", "puma560_planar", "ur5", "xarm7")
ALL = REGISTERED + (str(ARM4),)
#: Random states of the tests' agreement check: other states than load()'s (seed 0, 5 states).
N_STATES, SEED = 20, 7
#: A point payload [kg] (the thesis's).
PAYLOAD = 27.0


def _loaded(name):
    return robot_description(name).load()


def test_the_registered_robots():
    assert set(REGISTERED) <= set(robot_names())


@pytest.mark.parametrize("name", ALL, ids=lambda n: Path(n).stem)
def test_pinocchio_and_mujoco_agree(name):
    worst = check_agreement(_loaded(name), n_states=N_STATES, seed=SEED)
    assert set(worst) == {"tool_position", "tool_orientation", "mass_matrix", "bias"}
    assert max(worst.values()) <= AGREEMENT_TOL, worst


def _frame_jacobian(model, q, frame):
    data = model.createData()
    return pin.computeFrameJacobian(model, data, q, model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)


@pytest.mark.parametrize("name", ALL, ids=lambda n: Path(n).stem)
def test_model_is_revolute_with_limits_and_home_inside(name):
    loaded = _loaded(name)
    m = loaded.model
    assert m.nq == m.nv == len(loaded.joint_names)
    assert all(m.joints[j].shortname().startswith(("JointModelR",)) for j in range(1, m.njoints))
    assert np.all(m.lowerPositionLimit < m.upperPositionLimit)
    assert np.all(np.isfinite(m.effortLimit) & (m.effortLimit > 0))
    assert np.all(np.isfinite(m.velocityLimit) & (m.velocityLimit > 0))
    assert np.all(loaded.home >= m.lowerPositionLimit) and np.all(loaded.home <= m.upperPositionLimit)
    assert loaded.model is not loaded.model  # a fresh copy each time: a payload on one is not on another


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7"])
def test_home_is_not_singular(name):
    loaded = _loaded(name)
    J = _frame_jacobian(loaded.model, loaded.home, loaded.tool_frame)
    assert np.linalg.svd(J, compute_uv=False).min() > 0.1


def test_panda_home_is_the_ready_pose_and_fingers_are_gone():
    loaded = _loaded("panda")
    np.testing.assert_array_equal(loaded.home, (0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4))
    assert loaded.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    spec = loaded.plant_spec()
    assert [j.name for j in spec.joints] == list(loaded.joint_names)


def test_arm4_takes_its_file_s_home_keyframe_limits_and_site_frame():
    loaded = _loaded(str(ARM4))
    np.testing.assert_array_equal(loaded.home, [0.0, 0.4, 1.2, 0.8])
    m = loaded.model
    np.testing.assert_array_equal(m.effortLimit, [40, 60, 30, 10])
    np.testing.assert_array_equal(m.velocityLimit, [2.0, 2.0, 2.5, 3.0])
    np.testing.assert_array_equal(m.armature, [0.5, 0.8, 0.3, 0.1])
    assert m.frames[m.getFrameId("tool")].type == pin.FrameType.OP_FRAME  # Pinocchio names the site's frame after it


# -- the planar PUMA is today's model ---------------------------------------------------------

def test_planar_description_builds_planar_puma_model():
    ours = _loaded("puma560_planar").model
    ref = RobotModel.planar_puma().model
    assert ours.nq == ref.nq and [ours.names[j] for j in range(ours.njoints)] == list(ref.names)
    for j in range(ref.njoints):
        np.testing.assert_array_equal(ours.inertias[j].toDynamicParameters(), ref.inertias[j].toDynamicParameters())
        np.testing.assert_array_equal(ours.jointPlacements[j].homogeneous, ref.jointPlacements[j].homogeneous)
    for field in ("armature", "lowerPositionLimit", "upperPositionLimit", "velocityLimit", "effortLimit"):
        np.testing.assert_array_equal(getattr(ours, field), getattr(ref, field))
    np.testing.assert_array_equal(ours.frames[ours.getFrameId("tool")].placement.homogeneous,
                                  ref.frames[ref.getFrameId("tool")].placement.homogeneous)


def test_full_puma_with_joints_1_4_6_locked_is_the_planar_puma():
    """θ = −q on θ2, θ3, θ5 (the planar model's convention): the Jacobian columns change sign,
    so M is the same and the torques change sign; the tool is offset by d3 along y alone."""
    full = ROBOTS.get("puma560")()
    locked = replace(full, name="puma560_locked_146",
                     locked=tuple((P.FULL_JOINT_NAMES[i], 0.0) for i in (0, 3, 5)),
                     armature=tuple(full.armature[i] for i in P.ACTIVE), home=tuple(full.home[i] for i in P.ACTIVE),
                     deceleration=tuple(full.deceleration[i] for i in P.ACTIVE))
    assert locked.deceleration == P.DECELERATION  # the full arm's β on the planar chain's joints
    mf = locked.load().model
    mp = _loaded("puma560_planar").model
    df, dp = mf.createData(), mp.createData()
    ff, fp = mf.getFrameId("tool"), mp.getFrameId("tool")
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, dq, ddq = rng.uniform(-2.5, 2.5, (3, 3))
        pin.framesForwardKinematics(mf, df, -q)
        pin.framesForwardKinematics(mp, dp, q)
        offset = df.oMf[ff].translation - dp.oMf[fp].translation
        np.testing.assert_allclose(offset, [0.0, -P.DH[2][0], 0.0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(pin.crba(mf, df, -q), pin.crba(mp, dp, q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(pin.rnea(mf, df, -q, -dq, -ddq), -pin.rnea(mp, dp, q, dq, ddq), rtol=0, atol=1e-11)


def test_committed_full_puma_files_are_generated(build_models):
    assert (MODELS_DIR / "puma560.urdf").read_text() == build_models.full_urdf(), "run python scripts/build_models.py"
    assert (MODELS_DIR / "puma560.xml").read_text() == build_models.full_mjcf(), "run python scripts/build_models.py"


def test_full_puma_carries_the_published_parameters():
    m = _loaded("puma560").model
    np.testing.assert_allclose(m.armature, [jm * g**2 for jm, g in zip(P.MOTOR_INERTIA, P.GEAR_RATIO)], rtol=1e-14)
    np.testing.assert_array_equal(m.effortLimit, [97.6, 186.6, 89.4, 24.2, 20.1, 21.3])
    np.testing.assert_allclose(np.rad2deg(m.upperPositionLimit), [160, 225, 45, 170, 100, 266], rtol=1e-12)
    masses = [m.inertias[j].mass for j in range(2, m.njoints)]
    np.testing.assert_allclose(masses, P.LINK_MASS[1:], rtol=1e-14)


# -- the plant spec --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ALL, ids=lambda n: Path(n).stem)
def test_plant_spec_structure(name):
    loaded = _loaded(name)
    model = loaded.model
    mj = loaded.plant_spec().compile()
    names = tuple(mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(mj.njnt))
    assert names == loaded.joint_names and mj.nq == mj.nv == model.nq
    assert np.all(mj.jnt_type == mujoco.mjtJoint.mjJNT_HINGE) and not mj.jnt_limited.any()
    assert not (mj.dof_damping.any() or mj.dof_frictionloss.any() or mj.jnt_stiffness.any())
    # a file's armature is kept where it is the model's to its printed digits (plant_spec)
    np.testing.assert_allclose(mj.dof_armature, model.armature, rtol=_ARMATURE_RTOL, atol=0)
    assert mj.nu == model.nq
    assert tuple(mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(mj.nu)) == names
    np.testing.assert_array_equal(mj.actuator_trnid[:, 0], np.arange(mj.nu))
    np.testing.assert_array_equal(mj.actuator_gear[:, 0], 1.0)
    np.testing.assert_array_equal(mj.actuator_ctrlrange, np.column_stack([-model.effortLimit, model.effortLimit]))
    assert mj.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_array_equal(mj.opt.gravity, [0, 0, -9.81])
    np.testing.assert_array_equal(mj.key("home").qpos, loaded.home)
    link = {mj.geom(g).id for g in loaded.link_geoms}
    assert link
    for g in range(mj.ngeom):
        bits = (mj.geom_contype[g], mj.geom_conaffinity[g])
        assert bits == ((0, 1) if g in link else (0, 0)), mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_GEOM, g)
    # the tool site sits at the model's tool frame
    data, md = model.createData(), mujoco.MjData(mj)
    md.qpos[:] = loaded.home
    mujoco.mj_kinematics(mj, md)
    pin.framesForwardKinematics(model, data, loaded.home)
    tool = data.oMf[model.getFrameId(loaded.tool_frame)]
    np.testing.assert_allclose(md.site("tool").xpos, tool.translation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(md.site("tool").xmat.reshape(3, 3), tool.rotation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(md.body("payload").xpos, tool.translation, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ALL, ids=lambda n: Path(n).stem)
def test_payload_body_is_pinocchio_s_point_mass_at_the_tool(name):
    loaded = _loaded(name)
    model = loaded.model
    mj = loaded.plant_spec().compile()
    assert mj.body("payload").mass[0] == 0.0
    mj.body("payload").mass[0] = PAYLOAD
    frame = model.frames[model.getFrameId(loaded.tool_frame)]
    model.inertias[frame.parentJoint] += pin.Inertia(PAYLOAD, frame.placement.translation, np.zeros((3, 3)))
    data, md = model.createData(), mujoco.MjData(mj)
    M = np.zeros((mj.nv, mj.nv))
    for q in np.random.default_rng(5).uniform(model.lowerPositionLimit.clip(-3), model.upperPositionLimit.clip(max=3),
                                              (5, model.nq)):
        md.qpos[:] = q
        mujoco.mj_forward(mj, md)
        mujoco.mj_fullM(mj, md, M)
        Mp = pin.crba(model, data, q)
        np.testing.assert_allclose(M, np.triu(Mp) + np.triu(Mp, 1).T, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(md.qfrc_bias, pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv)),
                                   rtol=1e-10, atol=1e-10)


def test_plant_spec_is_fresh_and_an_obstacle_touches_the_arm_only():
    loaded = _loaded(str(ARM4))
    first, second = loaded.plant_spec(), loaded.plant_spec()
    assert first is not second
    first.worldbody.add_geom(name="obstacle", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0],
                             pos=[2.0, 0.0, 0.0], contype=1, conaffinity=0)
    assert second.geom("obstacle") is None
    mj = first.compile()
    md = mujoco.MjData(mj)
    md.qpos[:] = loaded.home
    mujoco.mj_forward(mj, md)
    assert md.ncon == 0  # out of reach: no contact, and the links never touch each other
    mj.geom("obstacle").pos = md.geom("forearm").xpos
    mujoco.mj_forward(mj, md)
    assert md.ncon >= 1
    hit = {int(md.contact.geom1[i]) for i in range(md.ncon)} | {int(md.contact.geom2[i]) for i in range(md.ncon)}
    assert mj.geom("obstacle").id in hit and mj.geom("forearm").id in hit


def test_planar_plant_spec_simulates_exactly_as_today_s_plant():
    """Same torques for 2 s from home: the spec's plant and the committed MJCF (obstacle
    parked) give bit-identical states, so the planar baselines cannot move."""
    loaded = _loaded("puma560_planar")
    committed = mujoco.MjSpec.from_file(str(MODELS_DIR / "puma560_planar.xml"))
    committed.geom("obstacle").contype = committed.geom("obstacle").conaffinity = 0
    ours, ref = loaded.plant_spec().compile(), committed.compile()
    do, dr = mujoco.MjData(ours), mujoco.MjData(ref)
    for m, d in ((ours, do), (ref, dr)):
        d.qpos[:] = loaded.home
        mujoco.mj_forward(m, d)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        do.ctrl[:] = dr.ctrl[:] = dr.qfrc_bias + rng.uniform(-0.3, 0.3, 3) * np.array(P.EFFORT_LIMIT)
        mujoco.mj_step(ours, do)
        mujoco.mj_step(ref, dr)
    assert np.array_equal(do.qpos, dr.qpos) and np.array_equal(do.qvel, dr.qvel)
    assert np.abs(dr.qpos - loaded.home).max() > 0.1  # it did move


def test_planar_plant_has_no_obstacle_of_its_own():
    spec = _loaded("puma560_planar").plant_spec()
    assert spec.geom("obstacle") is None and spec.geom("pedestal") is not None


def test_loading_writes_nothing_into_the_repository():
    before = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout
    for name in ("ur5", "puma560_planar"):
        desc = replace(ROBOTS.get(name)(), summary="a fresh description: not in load()'s cache")
        desc.load().plant_spec().compile()
    robot_description(str(ARM4), tool_frame="hand").load().plant_spec().compile()
    after = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout
    assert after == before


# -- registry and bad input ------------------------------------------------------------------

def test_register_robot_refuses_a_taken_name_unless_replaced():
    desc = ROBOTS.get("ur5")()
    assert register_robot(desc) is desc  # the same description again
    other = replace(desc, summary="another")
    with pytest.raises(ValueError, match="already registered"):
        register_robot(other)
    try:
        register_robot(other, replace=True)
        assert ROBOTS.get("ur5")() == other
    finally:
        register_robot(desc, replace=True)


def _one_line(excinfo) -> str:
    msg = str(excinfo.value)
    assert "\n" not in msg
    return msg


def test_unknown_robot_lists_the_registered_ones():
    with pytest.raises(UnknownName) as e:
        robot_description("puma999")
    assert all(n in _one_line(e) for n in REGISTERED) and ".urdf" in _one_line(e)


@pytest.mark.parametrize("content, suffix, match", [
    (None, ".urdf", "does not exist"),
    ("<robot/>", ".txt", "unknown extension"),
    ('<robot name="r"><link name="a"/></robot>', ".xml", "needs <mujoco>"),
    ("<mujoco/>", ".urdf", "needs <robot>"),
    ("<mujoco><worldbody>", ".xml", "not valid XML"),
])
def test_bad_robot_files(tmp_path, content, suffix, match):
    path = tmp_path / f"bad{suffix}"
    if content is not None:
        path.write_text(content)
    with pytest.raises(InvalidParameter, match=match) as e:
        robot_description(str(path))
    _one_line(e)


def test_missing_tool_frame_lists_valid_frames():
    with pytest.raises(InvalidParameter, match="no frame 'nowhere'") as e:
        robot_description("ur5", tool_frame="nowhere")
    assert "tool0" in _one_line(e)


def test_unlocked_prismatic_joint_is_refused():
    panda = replace(ROBOTS.get("panda")(), locked=())
    with pytest.raises(InvalidParameter, match="panda_finger_joint1.*not revolute") as e:
        panda.load()
    _one_line(e)


def test_mjcf_without_velocity_limits_is_refused(tmp_path):
    path = tmp_path / "arm4_no_speed.xml"
    path.write_text(ARM4.read_text().replace('<numeric name="velocity_limit"', '<numeric name="other"'))
    with pytest.raises(InvalidParameter, match="velocity_limit") as e:
        robot_description(str(path))
    _one_line(e)


def test_a_plant_that_is_another_robot_is_refused(tmp_path):
    """The planar URDF with a plant whose forearm is 10 % heavier: the check names the quantity."""
    xml = (MODELS_DIR / "puma560_planar.xml").read_text()
    assert xml.count('mass="4.8"') == 1
    plant = tmp_path / "heavier.xml"
    plant.write_text(xml.replace('mass="4.8"', 'mass="5.28"'))
    desc = replace(ROBOTS.get("puma560_planar")(), name="heavier", plant=str(plant))
    with pytest.raises(InvalidParameter, match="disagree on (mass_matrix|bias)") as e:
        desc.load()
    _one_line(e)


def test_a_description_is_a_value():
    a = RobotDescription(name="x", source="x.urdf", tool_frame="tool")
    assert a == RobotDescription(name="x", source="x.urdf", tool_frame="tool") and hash(a)
