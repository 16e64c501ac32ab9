r"""What the tool must do: the task's coordinates x(q) ∈ Rᵐ and how they follow from the
tool frame's world position p and orientation R.

Four kinds, each a true function of q (so its Jacobian J = ∂x/∂q is integrable, and the
extended Jacobian, the integrable inverse and the cyclicity tests apply unchanged):

* ``planar``: two world axes of p (x and z for the planar PUMA), m = 2;
* ``position``: p, m = 3;
* ``pose``: p and the orientation coordinates o = ½ Σⱼ ρⱼ × rⱼ, m = 6, where rⱼ = R eⱼ
  and ρⱼ = R_ref eⱼ are the columns of R and of the reference (desired, held) orientation
  R_ref. o is the vee of the skew part of R R_refᵀ, i.e. sin θ · û for the rotation
  (θ, û) from R_ref to R expressed in the world frame: o = 0 at the reference, and
  ∂o/∂q = J_ω there (the angular Jacobian), so the orientation gains act on angles. It is a
  chart of SO(3) for θ < 90°, far beyond the errors a tracking run tolerates; the
  orientation error itself is reported as θ = asin |o| (:func:`orientation_error`);
* ``position_axis``: p and the tilt t = Uᵀ (a_ref × a) of one tool axis a = R e_k away from
  its reference direction a_ref (U: two unit vectors normal to a_ref), m = 5: the rotation
  about the axis is free, as for a drill or a spray nozzle. t ≈ the tilt angles about U.

Every orientation coordinate is a linear map of tool-fixed unit vectors rⱼ (x = S p ⊕
Σⱼ Cⱼ rⱼ), and a tool-fixed vector turns with every joint, ∂rⱼ/∂q_i = ω_i × rⱼ, like the tool
point moves (∂p/∂q_i = ω_i × (p − o_i)): the kinematic derivatives of every kind come from
the same nested cross products (:mod:`..numerics.kinematic_derivatives`).
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidParameter

#: The task kinds and their extra (orientation) coordinates.
ORIENTATION_DIMS = {"planar": 0, "position": 0, "pose": 3, "position_axis": 2}
TASK_KINDS = tuple(ORIENTATION_DIMS)
#: The world plane of a planar task: x and z (the planar PUMA moves in the x-z plane).
PLANAR_AXES = (0, 2)
_AXIS_NAMES = {"x": 0, "y": 1, "z": 2}
_EYE3 = np.eye(3)


def skew(v: np.ndarray) -> np.ndarray:
    """[v]× (3, 3), the matrix of the cross product: [v]× u = v × u."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def orientation_angle(x: np.ndarray, xd: np.ndarray, position_dims: int) -> np.ndarray:
    """Angle [rad] between measured and desired orientation per row of task coordinates
    x, xd (…, m) whose first ``position_dims`` are positions: asin of the norm of the
    orientation coordinates' difference (sin θ of the rotation between them when the
    desired one is the task's reference); zeros for a task without orientation."""
    d = np.asarray(x)[..., position_dims:] - np.asarray(xd)[..., position_dims:]
    return np.arcsin(np.minimum(np.linalg.norm(d, axis=-1), 1.0))


def normal_basis(a: np.ndarray) -> np.ndarray:
    """Two orthonormal vectors (2, 3) normal to the unit vector ``a``, with u1 × u2 = a: u1
    is the world axis least aligned with a, projected onto the plane normal to a."""
    a = np.asarray(a, dtype=float)
    e = np.eye(3)[int(np.argmin(np.abs(a)))]
    u1 = e - a * (a @ e)
    u1 /= np.linalg.norm(u1)
    return np.array([u1, np.cross(a, u1)])


class Task:
    """The task's coordinates of the tool frame.

    Args:
        kind: one of :data:`TASK_KINDS`.
        reference: R_ref, the desired (held) orientation of the tool frame in the world
            (3, 3); used by ``pose`` and ``position_axis``.
        axis: the tool axis of ``position_axis``: "x", "y" or "z" of the tool frame.
        rows: the world axes of the position part; default x, z for ``planar`` and all
            three otherwise.
    """

    def __init__(self, kind: str = "planar", reference=None, axis: str = "z", rows=None):
        if kind not in ORIENTATION_DIMS:
            raise InvalidParameter(f"task.kind must be one of {', '.join(TASK_KINDS)}, got {kind!r}")
        if axis not in _AXIS_NAMES:
            raise InvalidParameter(f"task.axis must be x, y or z (a tool-frame axis), got {axis!r}")
        self.kind = kind
        self.axis = axis
        self.rows = np.array(PLANAR_AXES if rows is None and kind == "planar" else
                             (0, 1, 2) if rows is None else rows, dtype=np.int64)
        R = np.eye(3) if reference is None else np.asarray(reference, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
            raise InvalidParameter("task reference orientation must be a 3x3 rotation matrix")
        self.reference = R
        k = _AXIS_NAMES[axis]
        #: (tool axes j, Cⱼ): the orientation coordinates are Σⱼ Cⱼ rⱼ (module doc).
        if kind == "pose":
            self.terms = tuple((j, 0.5 * skew(R[:, j])) for j in range(3))
        elif kind == "position_axis":
            self.terms = ((k, normal_basis(R[:, k]) @ skew(R[:, k])),)
        else:
            self.terms = ()
        self.m = len(self.rows) + ORIENTATION_DIMS[kind]
        #: The tool axes j of the terms, and the map C (m, 3 + 3k) of x = C [p ; r_j₁ ; …]:
        #: the position rows select p's axes, the orientation rows stack the Cⱼ.
        self.tool_axes = np.array([j for j, _ in self.terms], dtype=np.int64)
        self.row_map = np.zeros((self.m, 3 + 3 * len(self.terms)))
        self.row_map[np.arange(len(self.rows)), self.rows] = 1.0
        for t, (_, C) in enumerate(self.terms):
            self.row_map[len(self.rows):, 3 + 3 * t:6 + 3 * t] = C
        #: The orientation rows' map of the stacked rⱼ (k', 3k), and the turning matrix's
        #: basis: A = Σⱼ Cⱼ [rⱼ]× is linear in the rⱼ, A = Σ_{j,e} (Cⱼ [e_e]×) r_je, held as
        #: (3k, 3k') for one product with the stacked rⱼ.
        self._orientation_map = self.row_map[len(self.rows):, 3:]
        k, mo = len(self.terms), self._orientation_map.shape[0]
        self._turning_basis = np.array([
            (self._orientation_map[:, 3 * t:3 * t + 3] @ skew(e)).ravel()
            for t in range(k) for e in np.eye(3)]).reshape(3 * k, 3 * mo)

    @property
    def position_dims(self) -> int:
        """Number of position coordinates (the first ones of x)."""
        return len(self.rows)

    def __repr__(self) -> str:
        return f"Task({self.kind!r}, m={self.m})"

    def __eq__(self, other) -> bool:
        return (isinstance(other, Task) and self.kind == other.kind and self.axis == other.axis
                and np.array_equal(self.rows, other.rows) and np.array_equal(self.reference, other.reference))

    __hash__ = None

    # -- coordinates and their derivatives from a frame's world quantities -----------------
    def coordinates(self, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        """x [m, then dimensionless orientation coordinates] of a tool frame at world
        position p (3,) and orientation R (3, 3)."""
        x = p[self.rows]
        if not self.terms:
            return x
        return np.concatenate([x, self._orientation_map @ R[:, self.tool_axes].T.ravel()])

    def turning(self, R: np.ndarray) -> np.ndarray:
        """A = Σⱼ Cⱼ [rⱼ]× (k, 3) for the orientation coordinates at orientation R: a
        rotation δθ (world) moves them by −A δθ, since δrⱼ = δθ × rⱼ = −[rⱼ]× δθ."""
        return self._turning_of(R[:, self.tool_axes].T)

    def _turning_of(self, Rk: np.ndarray) -> np.ndarray:
        """A from the stacked tool vectors Rk (k, 3), rows rⱼᵀ: one product with the basis."""
        return (Rk.ravel() @ self._turning_basis).reshape(-1, 3)

    def jacobian(self, J6: np.ndarray, R: np.ndarray) -> np.ndarray:
        """J (m, n) from the frame's world-aligned Jacobian J6 (6, n) (linear rows first)."""
        J = J6[self.rows, :]
        if not self.terms:
            return J
        return np.vstack([J, -self.turning(R) @ J6[3:, :]])

    def jacobian_and_bias(self, J6: np.ndarray, linear: np.ndarray, angular: np.ndarray, omega: np.ndarray,
                          R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """J (m, n) and J̇q̇ (m,) at once (one turning matrix), from the frame's
        world-aligned Jacobian J6 (6, n), its classical acceleration at q̈ = 0 (linear,
        angular) and its angular velocity ω: r̈ⱼ = α × rⱼ + ω × (ω × rⱼ) for a tool-fixed
        vector, with ω × (ω × r) = (ω ωᵀ − |ω|² I) r (symmetric, so the rows of Rₖ W are the
        (W rⱼ)ᵀ for the stacked rⱼᵀ = Rₖ)."""
        J, a = J6[self.rows, :], linear[self.rows]
        if not self.terms:
            return J, a
        Rk = R[:, self.tool_axes].T
        A = self._turning_of(Rk)
        W = np.outer(omega, omega) - (omega @ omega) * _EYE3
        bias = self._orientation_map @ (Rk @ W).ravel() - A @ angular
        return np.vstack([J, -A @ J6[3:, :]]), np.concatenate([a, bias])

    def orientation_error(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """Angle [rad] between measured and desired orientation, per row of x (…, m): asin of
        the norm of the orientation coordinates' difference (exact when the desired
        orientation is the reference, the held orientation of every path here); zeros for a
        task without orientation."""
        return orientation_angle(x, xd, self.position_dims)

    def describe(self) -> str:
        """One line: the kind, m and what the coordinates are."""
        what = {"planar": f"tool position on world axes {[int(r) for r in self.rows]}",
                "position": "tool position (x, y, z)",
                "pose": "tool position and orientation (SO(3) chart about the held orientation)",
                "position_axis": f"tool position and the direction of its {self.axis} axis"}[self.kind]
        return f"{self.kind} (m = {self.m}): {what}"
