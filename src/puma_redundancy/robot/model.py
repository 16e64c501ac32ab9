r"""Controller side: the robot as Pinocchio sees it.

:class:`RobotModel` wraps a Pinocchio model and gives, for a state (q, q̇), the task
quantities a resolver needs in one :class:`Kinematics` value: tool position x(q) [m],
task Jacobian J (m×n) [m/rad], J̇q̇ [m/s²], mass matrix M (CRBA, armature included)
[kg m²] and non-linear effects (RNEA: Coriolis, centrifugal, gravity) [N m].

The task (:class:`~.task.Task`) maps the tool frame's pose to its coordinates: two
position axes for the planar PUMA (m = 2), the 3-D position, the 6-D pose or the 5-D
position and tool axis, on any fixed-base revolute chain.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InvalidParameter
from . import puma560 as P
from .task import Task

#: The robot files shipped with the package (package data; the repository's top-level
#: ``models/`` is a link to this folder, for tools that open the files directly).
MODELS_DIR = Path(str(resources.files("puma_redundancy") / "models"))
URDF_PATH = MODELS_DIR / "puma560_planar.urdf"
MJCF_PATH = MODELS_DIR / "puma560_planar.xml"

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Deceleration coefficient β [1/s] of every joint of an arm whose description gives none
#: (the velocity-aware joint-limit criterion h3, :class:`..criteria.joint_range.VelocityRoom`):
#: the thesis's 2.12 1/s of the planar PUMA's elbow and wrist (its shoulder's 1.06 1/s is
#: for the heaviest joint of its arm, :data:`.puma560.DECELERATION`).
DEFAULT_DECELERATION = 2.12


@dataclass(frozen=True)
class Kinematics:
    """Model quantities at one state; everything a resolver may use.

    Attributes:
        q, dq: joint positions [rad] and velocities [rad/s] (n,).
        x: task coordinates (m,): position [m], then orientation coordinates (the task's).
        J: task Jacobian ∂x/∂q (m, n) [m/rad; 1/rad for orientation rows].
        dJdq: J̇ q̇ (m,) [m/s²; 1/s²].
        M: joint-space inertia matrix [kg m²] (n, n), symmetric.
        nle: Coriolis + centrifugal + gravity torques [N m] (n,).
        axes: joint axes in world (3, n), used for kinematic Hessians.
        frame_jacobian: the tool frame's world-aligned Jacobian (6, n) [m/rad; 1/rad], linear
            rows first (None for a state not built by :meth:`RobotModel.compute`).
        frame_rotation: the tool frame's orientation in world (3, 3) (None likewise).
    """

    q: np.ndarray
    dq: np.ndarray
    x: np.ndarray
    J: np.ndarray
    dJdq: np.ndarray
    M: np.ndarray
    nle: np.ndarray
    axes: np.ndarray
    frame_jacobian: np.ndarray | None = None
    frame_rotation: np.ndarray | None = None

    @property
    def dx(self) -> np.ndarray:
        """Task velocity J q̇ [m/s]."""
        return self.J @ self.dq


class RobotModel:
    """Pinocchio model of a fixed-base revolute arm with a task at ``tool_frame``.

    Args:
        model: a Pinocchio model whose joints are all revolute (nq = nv).
        tool_frame: name of the frame whose pose the task controls.
        task: a :class:`~.task.Task`, or the world axes (0 = x, 1 = y, 2 = z) of a position
            task (two axes: ``planar``, three: ``position``).
        tau_max: torque limits [N m]; defaults to the model's effort limits.
        qdot_max: velocity limits [rad/s]; defaults to the model's velocity limits.
        deceleration: deceleration coefficients β [1/s] per joint, > 0 (the rate at which a
            joint's admissible speed falls to zero at its position limit); defaults to
            :data:`DEFAULT_DECELERATION` on every joint.
    """

    def __init__(self, model: pin.Model, tool_frame: str = "tool", task=(0, 2), tau_max=None,
                 qdot_max=None, deceleration=None):
        if model.nq != model.nv:
            raise ValueError(f"only fixed-base revolute arms are supported (nq={model.nq}, nv={model.nv})")
        if not model.existFrame(tool_frame):
            raise ValueError(f"no frame {tool_frame!r} in the model")
        self.model = model
        self.data = model.createData()
        self.tool_frame = tool_frame
        self.frame_id = model.getFrameId(tool_frame)
        if not isinstance(task, Task):
            axes = tuple(int(a) for a in task)
            task = Task("position" if len(axes) == 3 else "planar", rows=axes)
        self.task = task
        self.q_min = np.array(model.lowerPositionLimit, dtype=float)
        self.q_max = np.array(model.upperPositionLimit, dtype=float)
        self.qdot_max = np.array(model.velocityLimit if qdot_max is None else qdot_max, dtype=float)
        self.tau_max = np.array(model.effortLimit if tau_max is None else tau_max, dtype=float)
        beta = np.array(np.full(model.nv, DEFAULT_DECELERATION) if deceleration is None else deceleration,
                        dtype=float)
        if beta.shape != (model.nv,) or not np.all(beta > 0):
            raise InvalidParameter(f"deceleration must be {model.nv} values > 0 [1/s], got {deceleration!r}")
        self.deceleration = beta
        self._base_inertias = [pin.Inertia(model.inertias[i]) for i in range(model.njoints)]
        self.payload_mass = 0.0
        self.payload_offset = np.zeros(3)
        self._zero = np.zeros(model.nv)
        self._lower = np.tril_indices(model.nv, -1)

    # -- construction ---------------------------------------------------------------
    @classmethod
    def planar_puma(cls, urdf_path: str | Path = URDF_PATH) -> "RobotModel":
        """The planar PUMA 560 of :data:`MODELS_DIR`, with the reflected motor inertias as
        ``model.armature`` (the URDF format has no field for them)."""
        model = pin.buildModelFromUrdf(str(urdf_path))
        model.armature = np.array(P.ARMATURE)
        return cls(model, "tool", (0, 2), deceleration=P.DECELERATION)

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def m(self) -> int:
        return self.task.m

    @property
    def task_axes(self) -> tuple[int, ...]:
        """The world axes of the task's position coordinates (x, z for the planar PUMA)."""
        return tuple(int(r) for r in self.task.rows)

    def with_task(self, task: Task) -> "RobotModel":
        """The same robot (its own data and payload state) with another task."""
        return RobotModel(pin.Model(self.model), self.tool_frame, task, self.tau_max, self.qdot_max,
                          self.deceleration)

    # -- payload ----------------------------------------------------------------------
    def set_payload(self, mass: float, offset=None) -> None:
        """Carry a point mass [kg] (0 removes it) at ``offset`` [m] (3,) from the tool point in
        the tool frame; ``None`` keeps the offset set last (initially 0: at the tool point).
        The thesis's test adds 27 kg at t = 2 s and updates the controller's inertia matrix
        accordingly; its ΔA terms put the mass 2.9 mm from the wrist centre, an offset of
        (0, 0, 0.0029 − L) on the planar PUMA (puma560.THESIS_PAYLOAD_R6)."""
        if mass < 0:
            raise ValueError(f"payload mass must be >= 0 kg, got {mass}")
        if offset is not None:
            offset = np.asarray(offset, dtype=float)
            if offset.shape != (3,) or not np.all(np.isfinite(offset)):
                raise ValueError(f"payload offset must be 3 finite numbers [m], got {offset.tolist()}")
            self.payload_offset = offset.copy()
        frame = self.model.frames[self.frame_id]
        jid = frame.parentJoint
        lever = frame.placement.act(self.payload_offset)  # the mass in the parent joint's frame
        point = pin.Inertia(float(mass), lever, np.zeros((3, 3)))
        self.model.inertias[jid] = self._base_inertias[jid] + point
        self.payload_mass = float(mass)

    # -- kinematics and dynamics --------------------------------------------------
    def compute(self, q: np.ndarray, dq: np.ndarray) -> Kinematics:
        """All task and dynamic quantities at (q, q̇), from one pass of Pinocchio."""
        model, data, fid = self.model, self.data, self.frame_id
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        pin.forwardKinematics(model, data, q, dq, self._zero)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        J6 = pin.getFrameJacobian(model, data, fid, _LWA)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, _LWA)
        M = pin.crba(model, data, q).copy()
        M[self._lower] = M.T[self._lower]  # CRBA fills the upper triangle
        nle = pin.nonLinearEffects(model, data, q, dq)
        task, pose = self.task, data.oMf[fid]
        R = pose.rotation
        # J6 and acc are fresh arrays (returned by value); the frame's pose is a view into
        # data, and the task's row selections copy it.
        J, dJdq = task.jacobian_and_bias(J6, acc.linear, acc.angular, J6[3:, :] @ dq, R)
        return Kinematics(q=q.copy(), dq=dq.copy(), x=task.coordinates(pose.translation, R),
                          J=J, dJdq=dJdq, M=M, nle=nle.copy(), axes=J6[3:, :], frame_jacobian=J6,
                          frame_rotation=R.copy())

    def frame_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tool frame's world position p [m] (3,) and orientation R (3, 3) at q."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        pose = self.data.oMf[self.frame_id]
        return pose.translation.copy(), pose.rotation.copy()

    def task_coordinates(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates x(q) (m,): the tool position on the task's axes [m], then the
        task's orientation coordinates."""
        return self.task.coordinates(*self.frame_pose(q))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian J(q) = ∂x/∂q (m, n)."""
        J6 = pin.computeFrameJacobian(self.model, self.data, np.asarray(q, dtype=float), self.frame_id, _LWA)
        return self.task.jacobian(J6, self.data.oMf[self.frame_id].rotation).copy()

    def within_limits(self, q: np.ndarray) -> bool:
        q = np.asarray(q)
        return bool(np.all(q >= self.q_min) and np.all(q <= self.q_max))
