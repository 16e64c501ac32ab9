"""Shared fixtures: the two robots, seeded random states, the project's start pose and
circle, and a central finite difference for derivative checks."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from puma_redundancy.criteria.check import random_state
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.robot.task import Task
from puma_redundancy.control.trajectory import TrapezoidalCircle

#: Start configuration of the runs [rad] (the scenarios' default): elbow
#: bent, tool well inside the workspace, far from singular J and from the joint limits.
Q0_DEG = (-30.0, 100.0, -30.0)

#: The Panda's "ready" pose [rad] (Franka's default): non-singular, inside the limits.
PANDA_Q0 = (0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4)


@pytest.fixture
def puma() -> RobotModel:
    """A fresh planar PUMA model (fresh per test: set_payload mutates it)."""
    return RobotModel.planar_puma()


@pytest.fixture(scope="session")
def _panda_arm_model() -> pin.Model:
    import example_robot_data

    robot = example_robot_data.load("panda")
    full = robot.model
    fingers = [full.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    return pin.buildReducedModel(full, fingers, pin.neutral(full))


@pytest.fixture
def panda(_panda_arm_model) -> RobotModel:
    """Franka Panda arm (7 joints, fingers locked) with a 3-D position task at the TCP."""
    return RobotModel(pin.Model(_panda_arm_model), "panda_hand_tcp", (0, 1, 2))


@pytest.fixture
def panda_pose(_panda_arm_model) -> RobotModel:
    """The Panda with a 6-D pose task at the TCP, its orientation held at the ready pose's:
    one degree of redundancy."""
    model = RobotModel(pin.Model(_panda_arm_model), "panda_hand_tcp", (0, 1, 2))
    return model.with_task(Task("pose", reference=model.frame_pose(np.array(PANDA_Q0))[1]))


#: A UR5 posture [rad]: elbow bent, wrist away from its singularities, inside the limits.
UR5_Q0 = (0.3, -1.2, 1.6, -1.8, -1.5, 0.4)


@pytest.fixture(scope="session")
def _ur5_model() -> pin.Model:
    import example_robot_data

    return example_robot_data.load("ur5").model


@pytest.fixture
def ur5_axis(_ur5_model) -> RobotModel:
    """The UR5 with a 5-D task (tool position and the direction of its z axis, held at
    UR5_Q0's): one degree of redundancy."""
    model = RobotModel(pin.Model(_ur5_model), "tool0", (0, 1, 2))
    return model.with_task(Task("position_axis", reference=model.frame_pose(np.array(UR5_Q0))[1]))


@pytest.fixture(params=["puma", "panda"])
def robot(request) -> RobotModel:
    """Each robot in turn: the planar PUMA (n = 3, m = 2) and the Panda (n = 7, m = 3)."""
    return request.getfixturevalue(request.param)


@pytest.fixture(params=["puma", "panda", "panda_pose", "ur5_axis"])
def task_robot(request) -> RobotModel:
    """Each task kind in turn: planar (PUMA), position (Panda, m = 3), pose (Panda, m = 6),
    position + tool axis (UR5, m = 5)."""
    return request.getfixturevalue(request.param)


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator (the same draws on every run)."""
    return np.random.default_rng(20240611)


@pytest.fixture
def sample_state():
    """``sample_state(model, rng)`` -> a random well-conditioned (q, q̇) (see random_state)."""
    return random_state


def central_difference(f, x: np.ndarray, h: float) -> np.ndarray:
    """Central difference of f at x: array of shape f(x).shape + (len(x),)."""
    x = np.asarray(x, dtype=float)
    cols = []
    for k in range(len(x)):
        e = np.zeros_like(x)
        e[k] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.fixture
def fd():
    """``fd(f, x, h)``: central difference (see central_difference)."""
    return central_difference


@pytest.fixture(scope="session")
def panda_q0() -> np.ndarray:
    """PANDA_Q0 as an array (copy it before changing it)."""
    return np.array(PANDA_Q0)


@pytest.fixture
def q0() -> np.ndarray:
    return np.deg2rad(Q0_DEG)


@pytest.fixture
def circle(puma, q0) -> TrapezoidalCircle:
    """The test circle: R = 0.1 m through the start tool point, 4 s per revolution,
    1 s acceleration."""
    x0 = puma.task_coordinates(q0)
    R = 0.1
    return TrapezoidalCircle(center=(x0[0] - R, x0[1]), radius=R, period=4.0, accel_time=1.0)


@pytest.fixture(scope="session")
def batch_docs():
    """Every registered scenario, full length, run once per session in parallel worker
    processes (the batch runner); name → the scenario's JSON document."""
    from puma_redundancy.app.batch import run_batch, select

    return run_batch(select(), progress=None)


@pytest.fixture(scope="session")
def build_models():
    """scripts/build_models.py as a module (the generator of the committed model files)."""
    path = Path(__file__).resolve().parents[1] / "scripts" / "build_models.py"
    spec = importlib.util.spec_from_file_location("build_models", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
