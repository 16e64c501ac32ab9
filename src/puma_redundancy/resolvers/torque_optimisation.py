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

import numpy as np

from ..errors import InvalidParameter
from .base import Resolver, ResolverOutput, register_resolver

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
        self._W_col = self.W[:, None]  # W as a column, for products with matrices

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
        """One SVD of J gives both J⁺b = V₁ Σ⁻¹ U₁ᵀ b and the null basis N = V₂. A J of
        numerical rank < m (σ_m ≤ n ε σ₁, numpy's matrix_rank) has no null basis of
        dimension n − m: LinAlgError."""
        U, s, Vt = np.linalg.svd(kin.J)
        m = len(s)
        if not s[-1] > s[0] * Vt.shape[0] * EPS:  # (NaN too)
            raise np.linalg.LinAlgError("Singular matrix")
        ddq_p = Vt[:m].T @ ((U.T @ (task.w - kin.dJdq)) / s)  # J⁺b
        N = Vt[m:].T
        e_p = kin.M @ ddq_p + kin.nle - self.tau_mid  # τ_p − τ_mid
        MN = kin.M @ N
        WMN = self._W_col * MN
        y = -np.linalg.solve(MN.T @ WMN, WMN.T @ e_p)
        return self._out(ddq_p + N @ y, e_p + MN @ y)


class WeightedInverseTorque(_TorqueResolver):
    r"""Closed-form minimum of ½(τ − τ_mid)ᵀW(τ − τ_mid) under J q̈ = b (module doc),
    W = diag(1/(τ_max − τ_min)²).

    With Y = M⁻¹Jᵀ and f = τ_mid − nle (q̈_f = M⁻¹f): J A⁻¹ Jᵀ = Yᵀ W⁻¹ Y,
    J q̈_f = Yᵀ f, τ − τ_mid = W⁻¹ Y λ and q̈ = M⁻¹ (f + τ − τ_mid); three solves with M
    or the m × m system, no inverse formed."""

    weighted = True

    def solve(self, kin, task):
        f = self.tau_mid - kin.nle
        Y = np.linalg.solve(kin.M, kin.J.T)  # M⁻¹ Jᵀ
        Z = Y / self._W_col  # W⁻¹ M⁻¹ Jᵀ
        lam = np.linalg.solve(Y.T @ Z, task.w - kin.dJdq - Y.T @ f)
        e = Z @ lam  # τ − τ_mid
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
