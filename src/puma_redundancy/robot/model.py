r"""Controller side: the robot as Pinocchio sees it.

:class:`RobotModel` wraps a Pinocchio model and gives, for a state (q, q̇), the task
quantities a resolver needs in one :class:`Kinematics` value: tool position x(q) [m],
task Jacobian J (m×n) [m/rad], J̇q̇ [m/s²], mass matrix M (CRBA, armature included)
[kg m²] and non-linear effects (RNEA: Coriolis, centrifugal, gravity) [N m].

The task is the tool frame's position restricted to ``task_axes`` (x and z for the
planar PUMA: m = 2); any revolute chain and any subset of axes work (the tests drive a
Panda with a 3-D position task).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import puma560 as P

#: The robot files shipped with the package (package data; the repository's top-level
#: ``models/`` is a link to this folder, for tools that open the files directly).
MODELS_DIR = Path(str(resources.files("puma_redundancy") / "models"))
URDF_PATH = MODELS_DIR / "puma560_planar.urdf"
MJCF_PATH = MODELS_DIR / "puma560_planar.xml"

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Kinematics:
    """Model quantities at one state; everything a resolver may use.

    Attributes:
        q, dq: joint positions [rad] and velocities [rad/s] (n,).
        x: task position [m] (m,).
        J: task Jacobian [m/rad] (m, n).
        dJdq: J̇ q̇ [m/s²] (m,).
        M: joint-space inertia matrix [kg m²] (n, n), symmetric.
        nle: Coriolis + centrifugal + gravity torques [N m] (n,).
        axes: joint axes in world (3, n), used for kinematic Hessians.
    """

    q: np.ndarray
    dq: np.ndarray
    x: np.ndarray
    J: np.ndarray
    dJdq: np.ndarray
    M: np.ndarray
    nle: np.ndarray
    axes: np.ndarray

    @property
    def dx(self) -> np.ndarray:
        """Task velocity J q̇ [m/s]."""
        return self.J @ self.dq


class RobotModel:
    """Pinocchio model of a fixed-base revolute arm with a point task at ``tool_frame``.

    Args:
        model: a Pinocchio model whose joints are all revolute (nq = nv).
        tool_frame: name of the frame whose origin is the controlled point.
        task_axes: world axes (0 = x, 1 = y, 2 = z) that make the task.
        tau_max: torque limits [N m]; defaults to the model's effort limits.
        qdot_max: velocity limits [rad/s]; defaults to the model's velocity limits.
    """

    def __init__(self, model: pin.Model, tool_frame: str = "tool", task_axes=(0, 2), tau_max=None,
                 qdot_max=None):
        if model.nq != model.nv:
            raise ValueError(f"only fixed-base revolute arms are supported (nq={model.nq}, nv={model.nv})")
        if not model.existFrame(tool_frame):
            raise ValueError(f"no frame {tool_frame!r} in the model")
        self.model = model
        self.data = model.createData()
        self.tool_frame = tool_frame
        self.frame_id = model.getFrameId(tool_frame)
        self.task_axes = tuple(task_axes)
        self._axes_idx = np.array(self.task_axes)
        self.q_min = np.array(model.lowerPositionLimit, dtype=float)
        self.q_max = np.array(model.upperPositionLimit, dtype=float)
        self.qdot_max = np.array(model.velocityLimit if qdot_max is None else qdot_max, dtype=float)
        self.tau_max = np.array(model.effortLimit if tau_max is None else tau_max, dtype=float)
        self._base_inertias = [pin.Inertia(model.inertias[i]) for i in range(model.njoints)]
        self.payload_mass = 0.0
        self._zero = np.zeros(model.nv)
        self._lower = np.tril_indices(model.nv, -1)
        i, k = np.meshgrid(np.arange(model.nv), np.arange(model.nv), indexing="ij")
        self._hess_lo, self._hess_hi = np.minimum(i, k), np.maximum(i, k)

    # -- construction ---------------------------------------------------------------
    @classmethod
    def planar_puma(cls, urdf_path: str | Path = URDF_PATH) -> "RobotModel":
        """The planar PUMA 560 of :data:`MODELS_DIR`, with the reflected motor inertias as
        ``model.armature`` (the URDF format has no field for them)."""
        model = pin.buildModelFromUrdf(str(urdf_path))
        model.armature = np.array(P.ARMATURE)
        return cls(model, "tool", (0, 2))

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def m(self) -> int:
        return len(self.task_axes)

    # -- payload ----------------------------------------------------------------------
    def set_payload(self, mass: float) -> None:
        """Carry a point mass [kg] at the tool point (0 removes it). The thesis's test adds
        27 kg at t = 2 s and updates the controller's inertia matrix accordingly."""
        if mass < 0:
            raise ValueError(f"payload mass must be >= 0 kg, got {mass}")
        frame = self.model.frames[self.frame_id]
        jid = frame.parentJoint
        lever = frame.placement.translation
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
        acc = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear
        M = pin.crba(model, data, q).copy()
        M[self._lower] = M.T[self._lower]  # CRBA fills the upper triangle
        nle = pin.nonLinearEffects(model, data, q, dq)
        rows = self._axes_idx
        # J6 and acc are fresh arrays (returned by value); the frame's translation is a view
        # into data, hence its copy.
        return Kinematics(q=q.copy(), dq=dq.copy(), x=data.oMf[fid].translation[rows],
                          J=J6[rows, :],
                          dJdq=acc[rows], M=M, nle=nle.copy(), axes=J6[3:, :])

    def tool_position(self, q: np.ndarray) -> np.ndarray:
        """Task position x(q) [m]."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.frame_id].translation[self._axes_idx].copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian J(q) [m/rad] (m, n)."""
        J6, _ = self._frame_jacobian(q)
        return J6[self._axes_idx, :].copy()

    def _frame_jacobian(self, q):
        J6 = pin.computeFrameJacobian(self.model, self.data, np.asarray(q, dtype=float), self.frame_id, _LWA)
        return J6, J6[3:, :]

    def jacobian_hessian(self, q: np.ndarray) -> np.ndarray:
        r"""Second derivatives of the task position, H[:, i, k] = ∂J_i/∂q_k [m/rad²] (m, n, n).

        For revolute joints J_i = ω_i × (p − o_i), hence ∂J_i/∂q_k = ω_k × J_i for k ≤ i and
        ω_i × J_k for k > i (the tool point moves with every joint, the axis of joint i
        only with the joints before it).
        """
        J6, axes = self._frame_jacobian(q)
        return self._hessian_from(J6[:3, :], axes)

    def _hessian_from(self, Jv: np.ndarray, axes: np.ndarray) -> np.ndarray:
        lo, hi = self._hess_lo, self._hess_hi
        a, b = axes[:, lo], Jv[:, hi]  # (3, n, n) each
        H = np.empty_like(a)  # cross product of the axis columns, written out
        H[0] = a[1] * b[2] - a[2] * b[1]
        H[1] = a[2] * b[0] - a[0] * b[2]
        H[2] = a[0] * b[1] - a[1] * b[0]
        return H[self._axes_idx]

    def within_limits(self, q: np.ndarray) -> bool:
        q = np.asarray(q)
        return bool(np.all(q >= self.q_min) and np.all(q <= self.q_max))
