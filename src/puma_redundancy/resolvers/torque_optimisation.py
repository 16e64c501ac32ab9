r"""Chapter III, torque limits: instantaneous torque optimisation (digest §4).

With the computed-torque law τ = M q̈ + nle, every q̈ that realises the task,
J q̈ = b (b = w − J̇q̇), gives a torque; both resolvers pick the one closest to the
middle of the torque range τ_mid = (τ_max + τ_min)/2 (0 for this arm's symmetric
limits) in a weighted norm ‖τ − τ_mid‖²_W.

* :class:`TorqueSelfMotion` (Hollerbach & Suh, "Redundancy resolution of manipulators
  through torque optimization", IEEE J. Robotics and Automation 1987): the
  pseudo-inverse solution plus a self-motion, q̈ = J⁺b + N y, N an orthonormal basis of
  the null space of J, with y minimising ‖τ − τ_mid‖²_W:

      y = −(Nᵀ M W M N)⁻¹ Nᵀ M W (τ_p − τ_mid),   τ_p = M J⁺b + nle,

  (the thesis's z = −(W^½ M (I − J⁺J))⁺ W^½ (τ_p − τ_mid), written without the rank-
  deficient pseudo-inverse). ``weighted=False`` takes W = I (the thesis's first form),
  ``weighted=True`` W = diag(1/(τ_max,i − τ_min,i)²).
* :class:`WeightedInverseTorque` (the thesis's reference [DEG], weighted inverse plus
  self-motion at the acceleration level): minimise ½(τ − τ_mid)ᵀW(τ − τ_mid) subject to
  J q̈ = b, by a Lagrange multiplier. With A = M W M and the free acceleration
  q̈_f = M⁻¹(τ_mid − nle) (the q̈ that gives τ = τ_mid):

      q̈ = q̈_f + A⁻¹Jᵀ (J A⁻¹ Jᵀ)⁻¹ (b − J q̈_f),

  an A-weighted inverse of the task plus the self-motion towards q̈_f.

Both minimise the same strictly convex function over the same affine set
{q̈ : J q̈ = b}, so :class:`TorqueSelfMotion` with ``weighted=True`` and
:class:`WeightedInverseTorque` give the *same* q̈ (tested); the thesis's two rows differ
because its self-motion form is the unweighted one. Both are instantaneous: nothing
stops the self-motion they accumulate, which is why local torque optimisation is known
to go unstable over long motions (Hollerbach & Suh; Maciejewski, "Kinetic limitations on
the use of redundancy in robotic manipulators", IEEE Trans. Robotics and Automation 1991).
On this project's payload circle both do (scenarios ``torque_*_payload``); a null-space
damping −k_d q̇ added to either does not rescue them (measured over four revolutions with
k_d = 2, 8, 20 1/s: the torques still saturate, the tool leaves the path by ≥ 29 mm and
q̇ leaves its limits).
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidParameter
from ..numerics.linalg import closest_solution, inverse_3x3, min_norm_2x3, small_inverse, weighted_min_norm_2x3
from .base import Resolver, ResolverOutput, register_resolver


def torque_weights(model) -> np.ndarray:
    """W = diag(1/(τ_max,i − τ_min,i)²) [1/(N m)²] for the model's symmetric limits."""
    span = 2 * np.asarray(model.tau_max, dtype=float)
    if not np.all(span > 0):
        raise InvalidParameter(f"torque weights need torque limits > 0, got {model.tau_max.tolist()}")
    return 1.0 / span**2


def orthonormal_null_basis(J: np.ndarray) -> np.ndarray:
    """N (n, n − m) with orthonormal columns spanning the null space of a full-row-rank J
    (the SVD's; the general path only: the planar one works along r₀ × r₁)."""
    return np.linalg.svd(J)[2][J.shape[0]:].T


class _TorqueResolver(Resolver):
    def reset(self, model, q0):
        super().reset(model, q0)
        self.tau_mid = np.zeros(model.nq)  # (τ_max + τ_min)/2 with τ_min = −τ_max
        self.W = torque_weights(model) if self.weighted else np.ones(model.nq)
        self.tau_max = np.asarray(model.tau_max, dtype=float)
        self._W_col = self.W[:, None]  # W as a column, indexed once per run
        self._W, self._tau_mid, self._tau_max = self.W.tolist(), self.tau_mid.tolist(), self.tau_max.tolist()

    def diagnostic_names(self):
        return ("torque_cost",)

    def _out(self, kin, ddq, e=None):
        """The output with the torque cost of τ − τ_mid = ``e`` (computed from q̈ if None)."""
        if e is None:
            e = kin.M @ ddq + kin.nle - self.tau_mid
        r = e / self.tau_max
        return ResolverOutput(ddq, {"torque_cost": float(r @ r)})

    def _out_floats(self, ddq, e: list):
        """:meth:`_out` with τ − τ_mid = ``e`` given as floats."""
        cost = 0.0
        for x, t in zip(e, self._tau_max):
            cost += (x / t) ** 2
        return ResolverOutput(ddq, {"torque_cost": cost})


class TorqueSelfMotion(_TorqueResolver):
    """Hollerbach & Suh's torque-optimising self-motion (module doc).

    Args:
        weighted: W = diag(1/(τ_max − τ_min)²) instead of I.
    """

    def __init__(self, weighted: bool = False):
        if not isinstance(weighted, bool):
            raise InvalidParameter(f"torque self-motion weighted must be true or false, got {weighted!r}")
        self.weighted = weighted

    def solve(self, kin, task):
        return self._solve_one_dof(kin, task) if kin.J.shape == (2, 3) else self._solve_general(kin, task)

    def _solve_one_dof(self, kin, task):
        """J 2×3 with Python floats: y along the null vector n = r₀ × r₁ (the law is the
        same for any length of n, so it is not normalised), e = τ_p − τ_mid updated by
        −s M n rather than recomputed. The same q̈ as :meth:`_solve_general` to round-off
        (tested); ≈ 5 µs against ≈ 13 µs for its numpy products on 3-vectors."""
        (p0, p1, p2), (n0, n1, n2), _ = min_norm_2x3(*kin.J.tolist(), (task.w - kin.dJdq).tolist())  # J⁺b, r₀ × r₁
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = kin.M.tolist()
        h0, h1, h2 = kin.nle.tolist()
        t0, t1, t2 = self._tau_mid
        e0 = a0 * p0 + a1 * p1 + a2 * p2 + h0 - t0  # τ_p − τ_mid
        e1 = b0 * p0 + b1 * p1 + b2 * p2 + h1 - t1
        e2 = c0 * p0 + c1 * p1 + c2 * p2 + h2 - t2
        u0, u1, u2 = a0 * n0 + a1 * n1 + a2 * n2, b0 * n0 + b1 * n1 + b2 * n2, c0 * n0 + c1 * n1 + c2 * n2  # M n
        w0, w1, w2 = self._W
        v0, v1, v2 = w0 * u0, w1 * u1, w2 * u2  # W M n
        s = (v0 * e0 + v1 * e1 + v2 * e2) / (u0 * v0 + u1 * v1 + u2 * v2)
        ddq = np.array([p0 - s * n0, p1 - s * n1, p2 - s * n2])
        return self._out_floats(ddq, (e0 - s * u0, e1 - s * u1, e2 - s * u2))

    def _solve_general(self, kin, task):
        """Any size, with numpy (the reference of :meth:`_solve_one_dof`)."""
        b = task.w - kin.dJdq
        ddq_p = closest_solution(kin.J, b)  # J⁺b
        tau_p = kin.M @ ddq_p + kin.nle
        N = orthonormal_null_basis(kin.J)
        MN = kin.M @ N
        WMN = self._W_col * MN
        y = -small_inverse(MN.T @ WMN) @ (WMN.T @ (tau_p - self.tau_mid))
        return self._out(kin, ddq_p + N @ y)


class WeightedInverseTorque(_TorqueResolver):
    """Closed-form minimum of ½(τ − τ_mid)ᵀW(τ − τ_mid) under J q̈ = b (module doc),
    W = diag(1/(τ_max − τ_min)²)."""

    weighted = True

    def solve(self, kin, task):
        return self._solve_planar(kin, task) if kin.J.shape == (2, 3) else self._solve_general(kin, task)

    def _solve_planar(self, kin, task):
        """J 2×3, M 3×3 with Python floats: :meth:`_solve_general`'s products written out,
        the same q̈ to round-off (tested); ≈ 4.5 µs against ≈ 13 µs."""
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = inverse_3x3(kin.M.tolist())
        J = kin.J.tolist()
        (x0, x1, x2), (z0, z1, z2) = J  # the task rows (x, z)
        b0, b1 = (task.w - kin.dJdq).tolist()
        t0, t1, t2 = self._tau_mid
        h0, h1, h2 = kin.nle.tolist()
        f0, f1, f2 = t0 - h0, t1 - h1, t2 - h2
        d0, d1, d2 = (m00 * f0 + m01 * f1 + m02 * f2, m10 * f0 + m11 * f1 + m12 * f2,
                      m20 * f0 + m21 * f1 + m22 * f2)  # q̈_f = M⁻¹ (τ_mid − nle)
        w0, w1, w2 = self._W
        # Z = W⁻¹ M⁻¹ Jᵀ (rows (Z_i,x, Z_i,z)) and C = A⁻¹Jᵀ = M⁻¹ Z (A = M W M)
        p0, q0 = (m00 * x0 + m01 * x1 + m02 * x2) / w0, (m00 * z0 + m01 * z1 + m02 * z2) / w0
        p1, q1 = (m10 * x0 + m11 * x1 + m12 * x2) / w1, (m10 * z0 + m11 * z1 + m12 * z2) / w1
        p2, q2 = (m20 * x0 + m21 * x1 + m22 * x2) / w2, (m20 * z0 + m21 * z1 + m22 * z2) / w2
        C = [(m00 * p0 + m01 * p1 + m02 * p2, m00 * q0 + m01 * q1 + m02 * q2),
             (m10 * p0 + m11 * p1 + m12 * p2, m10 * q0 + m11 * q1 + m12 * q2),
             (m20 * p0 + m21 * p1 + m22 * p2, m20 * q0 + m21 * q1 + m22 * q2)]
        # λ = (J C)⁻¹ (b − J q̈_f), q̈ = q̈_f + C λ
        (y0, y1, y2), (l0, l1) = weighted_min_norm_2x3(
            J, C, (b0 - (x0 * d0 + x1 * d1 + x2 * d2), b1 - (z0 * d0 + z1 * d1 + z2 * d2)))
        ddq = np.array([d0 + y0, d1 + y1, d2 + y2])
        return self._out_floats(ddq, (p0 * l0 + q0 * l1, p1 * l0 + q1 * l1, p2 * l0 + q2 * l1))

    def _solve_general(self, kin, task):
        """Any size, with numpy (the reference of :meth:`_solve_planar`)."""
        b = task.w - kin.dJdq
        Minv = small_inverse(kin.M)  # closed form for 3×3 (numpy's solve: ≈ 5 µs a call)
        ddq_f = Minv @ (self.tau_mid - kin.nle)
        # A⁻¹ Jᵀ with A = M W M: M⁻¹ W⁻¹ M⁻¹ Jᵀ
        Z = (Minv @ kin.J.T) / self._W_col  # W⁻¹ M⁻¹ Jᵀ
        AinvJt = Minv @ Z
        lam = small_inverse(kin.J @ AinvJt) @ (b - kin.J @ ddq_f)
        # τ − τ_mid = M (q̈ − q̈_f) = M A⁻¹Jᵀλ = W⁻¹M⁻¹Jᵀλ = Z λ (no second M product)
        return self._out(kin, ddq_f + AinvJt @ lam, Z @ lam)


@register_resolver("torque_self_motion")
def torque_self_motion():
    """Hollerbach & Suh torque optimisation by self-motion, unweighted (W = I)."""
    return TorqueSelfMotion(weighted=False)


@register_resolver("torque_self_motion_weighted")
def torque_self_motion_weighted():
    """Hollerbach & Suh torque optimisation, W = diag(1/(τ_max − τ_min)²)."""
    return TorqueSelfMotion(weighted=True)


@register_resolver("torque_weighted_inverse")
def torque_weighted_inverse():
    """Weighted inverse + self-motion at the acceleration level, closed form (digest §4)."""
    return WeightedInverseTorque()
