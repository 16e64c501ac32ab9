r"""Chapter III of the thesis, torque limits: instantaneous torque optimisation.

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

import numba
import numpy as np

from ..errors import InvalidParameter
from ..numerics.linalg import closest_solution, eliminate
from .resolver import Resolver, ResolverOutput, register_resolver

EPS = np.finfo(float).eps


def torque_weights(model) -> np.ndarray:
    """W = diag(1/(τ_max,i − τ_min,i)²) [1/(N m)²] for the model's symmetric limits."""
    span = 2 * np.asarray(model.tau_max, dtype=float)
    if not np.all(span > 0):
        raise InvalidParameter(f"torque weights need torque limits > 0, got {model.tau_max.tolist()}")
    return 1.0 / span**2


def orthonormal_null_basis(J: np.ndarray) -> np.ndarray:
    """N (n, n − m) with orthonormal columns spanning the null space of a full-row-rank J
    (the right singular vectors beyond the m-th)."""
    return np.linalg.svd(J)[2][J.shape[0]:].T


class _TorqueResolver(Resolver):
    def reset(self, model, q0):
        super().reset(model, q0)
        self.tau_mid = np.zeros(model.nq)  # (τ_max + τ_min)/2 with τ_min = −τ_max
        self.W = torque_weights(model) if self.weighted else np.ones(model.nq)
        self.tau_max = np.asarray(model.tau_max, dtype=float)

    def diagnostic_names(self):
        return ("torque_cost",)

    def _out(self, ddq, e):
        """The output with the torque cost Σ ((τ − τ_mid)/τ_max)², e = τ − τ_mid."""
        r = e / self.tau_max
        return ResolverOutput(ddq, {"torque_cost": float(r @ r)})


class TorqueSelfMotion(_TorqueResolver):
    """Hollerbach & Suh's torque-optimising self-motion (module doc).

    Args:
        weighted: W = diag(1/(τ_max − τ_min)²); False: W = I.
    """

    def __init__(self, weighted: bool = False):
        if not isinstance(weighted, bool):
            raise InvalidParameter(f"torque self-motion weighted must be true or false, got {weighted!r}")
        self.weighted = weighted

    def solve(self, kin, task):
        """One SVD of J gives both J⁺b = V₁ Σ⁻¹ U₁ᵀ b and the null basis N = V₂
        (:func:`_self_motion_torque`). A J of numerical rank < m (σ_m ≤ n ε σ₁, numpy's
        matrix_rank) has no null basis of dimension n − m: LinAlgError."""
        U, s, Vt = np.linalg.svd(kin.J)
        if not s[-1] > s[0] * Vt.shape[0] * EPS:  # (NaN too)
            raise np.linalg.LinAlgError("Singular matrix")
        ddq, e = _self_motion_torque(U, s, Vt, kin.M, kin.nle - self.tau_mid, self.W, task.w - kin.dJdq)
        return self._out(ddq, e)


@numba.njit(cache=True)
def _self_motion_torque(U, s, Vt, M, c, W, b):
    r"""(q̈, τ − τ_mid) of Hollerbach & Suh's scheme (module doc) from the SVD J = U Σ Vᵀ
    (U (m, m), σ (m,), Vᵀ (n, n)), M (n, n), c = nle − τ_mid (n,), the weights W (n,) and
    b (m,): q̈_p = V₁ Σ⁻¹ U₁ᵀ b, e_p = M q̈_p + c, y solving (Nᵀ M W M N) y = −(W M N)ᵀ e_p
    (N = V₂) by Gaussian elimination with partial pivoting (LAPACK's gesv method;
    LinAlgError where a pivot is exactly zero), q̈ = q̈_p + N y and e = e_p + M N y.
    Compiled: a dozen small products and an r × r solve (r = n − m) at every control step,
    where numpy's per-call overhead outweighs the arithmetic; tests/test_torque.py checks
    it against its numpy form."""
    m, n = U.shape[0], Vt.shape[0]
    r = n - m
    ddq = np.zeros(n)
    for i in range(m):
        ub = 0.0
        for a in range(m):
            ub += U[a, i] * b[a]
        ub /= s[i]
        for j in range(n):
            ddq[j] += Vt[i, j] * ub
    e = c.copy()
    for j in range(n):
        for k in range(n):
            e[j] += M[j, k] * ddq[k]
    MN = np.zeros((n, r))  # M N, N = V₂ = Vt[m:].T
    for j in range(n):
        for t in range(r):
            acc = 0.0
            for k in range(n):
                acc += M[j, k] * Vt[m + t, k]
            MN[j, t] = acc
    A = np.empty((r, r + 1))  # [Nᵀ M W M N | −(W M N)ᵀ e_p]
    for t in range(r):
        for u in range(t, r):
            acc = 0.0
            for j in range(n):
                acc += MN[j, t] * W[j] * MN[j, u]
            A[t, u] = acc
            A[u, t] = acc
        acc = 0.0
        for j in range(n):
            acc += W[j] * MN[j, t] * e[j]
        A[t, r] = -acc
    y = eliminate(A, r)[:, 0]
    for j in range(n):
        for t in range(r):
            ddq[j] += Vt[m + t, j] * y[t]
            e[j] += MN[j, t] * y[t]
    return ddq, e


class WeightedInverseTorque(_TorqueResolver):
    r"""Closed-form minimum of ½(τ − τ_mid)ᵀW(τ − τ_mid) under J q̈ = b (module doc),
    W = diag(1/(τ_max − τ_min)²).

    With Y = M⁻¹Jᵀ, f = τ_mid − nle (q̈_f = M⁻¹f) and B = W^−½ Y: J A⁻¹ Jᵀ = BᵀB, so
    τ − τ_mid = W⁻¹ Y λ = W^−½ B (BᵀB)⁻¹ (b − J q̈_f), W^−½ times the minimum-norm
    solution of Bᵀ x = b − J q̈_f (:func:`~..numerics.linalg.closest_solution`, one Gram
    solve), and q̈ = M⁻¹ (f + τ − τ_mid). Y and q̈_f come from one solve with M,
    q̈ from a second; no inverse formed."""

    weighted = True

    def reset(self, model, q0):
        super().reset(model, q0)
        self._inv_sqrt_W = 1.0 / np.sqrt(self.W)
        self._rhs = np.empty((model.nq, model.m + 1))  # [Jᵀ | f] of the first solve with M

    def solve(self, kin, task):
        f = self.tau_mid - kin.nle
        m, rhs = len(kin.J), self._rhs
        rhs[:, :m] = kin.J.T
        rhs[:, m] = f
        X = np.linalg.solve(kin.M, rhs)  # [M⁻¹Jᵀ | q̈_f]
        B = X[:, :m] * self._inv_sqrt_W[:, None]
        e = self._inv_sqrt_W * closest_solution(B.T, task.w - kin.dJdq - kin.J @ X[:, m])  # τ − τ_mid
        return self._out(np.linalg.solve(kin.M, f + e), e)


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
    """Weighted inverse + self-motion at the acceleration level, closed form (the thesis's
    reference [DEG])."""
    return WeightedInverseTorque()
