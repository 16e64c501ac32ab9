r"""Chapter II of the thesis: generalised-inverse resolvers at the acceleration level.

    q̈ = J#(q) (w − J̇q̇) + α (I − J⁺J) ∇h

``J#`` is one of :class:`PseudoInverse`, :class:`TruncatedSVD`, :class:`Transpose`,
:class:`InertiaWeightedInverse`; the optional self-motion term (gradient projection,
Liégeois 1977) uses a registered criterion, by default h = Σ q̇ᵢ², and a gain α
(α < 0 descends h; with h = Σ q̇ᵢ² it damps the internal motion at rate 2|α| [1/s]).
The projector is always I − J⁺J, so the self-motion never moves the tool. Every law is
written once for any task size m and joint count n (in numpy; the weighted inverse's
KKT system as one compiled elimination, :func:`_kkt_solve`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numba
import numpy as np

from ..criteria import criterion_builder
from ..errors import InvalidParameter
from ..numerics.linalg import (closest_solution, eliminate, null_component, pinv_full_row_rank, truncated_pinv,
                              truncated_solve)
from ..robot.model import Kinematics
from .resolver import ResolverOutput, TaskCommand, Resolver, register_resolver


class GeneralizedInverse(ABC):
    """A map J ↦ J# (n, m) with J J# = I for exact inverses."""

    exact = True

    @abstractmethod
    def __call__(self, kin: Kinematics) -> np.ndarray: ...

    def apply(self, kin: Kinematics, b: np.ndarray) -> np.ndarray:
        """J# b (n,); an inverse may compute it without forming J#."""
        return self(kin) @ b

    def apply_with_self_motion(self, kin: Kinematics, b: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J# b + (I − J⁺J) v (n,): the task term plus the self-motion v projected on the null
        space of J; an inverse may compute both in one pass."""
        return self.apply(kin, b) + null_component(kin.J, v)


class PseudoInverse(GeneralizedInverse):
    """Moore–Penrose J⁺ = Jᵀ(JJᵀ)⁻¹: minimum-norm joint acceleration (Whitney 1969)."""

    def __call__(self, kin):
        return pinv_full_row_rank(kin.J)

    def apply(self, kin, b):
        return closest_solution(kin.J, b)

    def apply_with_self_motion(self, kin, b, v):
        return closest_solution(kin.J, b, v)  # J⁺b + (I − J⁺J) v in one pass


class TruncatedSVD(GeneralizedInverse):
    """J⁺ = V Σ⁺ Uᵀ with singular values below ``sigma_min`` [m/rad] treated as zero
    (Golub & Kahan; Maciejewski & Klein 1989). Exact away from singularities."""

    def __init__(self, sigma_min: float = 1e-3):
        if sigma_min < 0:
            raise InvalidParameter(f"svd sigma_min must be >= 0, got {sigma_min}")
        self.sigma_min = sigma_min

    def __call__(self, kin):
        return truncated_pinv(kin.J, self.sigma_min)

    def apply(self, kin, b):
        return truncated_solve(kin.J, self.sigma_min, b)


class Transpose(GeneralizedInverse):
    """J# = k Jᵀ (Wolovich & Elliott 1984): no inversion, but J J# ≠ I, so the task
    acceleration is only approximated; ``gain`` k [rad²/m²] scales it."""

    exact = False

    def __init__(self, gain: float = 1.0):
        if not gain > 0:
            raise InvalidParameter(f"transpose gain must be > 0, got {gain}")
        self.gain = gain

    def __call__(self, kin):
        return self.gain * kin.J.T


class InertiaWeightedInverse(GeneralizedInverse):
    r"""J_W = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ with W = M(q): the dynamically consistent inverse, which
    minimises the kinetic-energy norm q̈ᵀMq̈ (Khatib 1987). J_W b is the q̈ of the
    optimality (KKT) system of min ½ q̈ᵀMq̈ s.t. J q̈ = b,

        [ M  −Jᵀ ] [ q̈ ]   [ 0 ]
        [ J   0  ] [ λ ] = [ b ],

    (q̈ = M⁻¹Jᵀλ, J M⁻¹ Jᵀ λ = b), solved by :func:`_kkt_solve`; no inverse is formed."""

    def __call__(self, kin):
        return self.apply(kin, np.eye(kin.J.shape[0]))

    def apply(self, kin, b):
        """M⁻¹Jᵀ (J M⁻¹ Jᵀ)⁻¹ b for b (m,) or (m, k)."""
        b = np.asarray(b, dtype=float)
        x = _kkt_solve(kin.M, kin.J, b.reshape(len(b), -1))
        return x.reshape((x.shape[0],) + b.shape[1:])


@numba.njit(cache=True)
def _kkt_solve(M, J, b):
    r"""q̈ (n, k) of the KKT system [M −Jᵀ; J 0] [q̈; λ] = [0; b] for M (n, n), J (m, n) and
    the k right-hand sides b (m, k), by Gaussian elimination with partial pivoting
    (LAPACK's gesv method; LinAlgError where a pivot is exactly zero, i.e. J without full
    row rank). Compiled: one (n + m) system at every control step, where numpy's two
    solves and products cost more in call overhead than in arithmetic;
    tests/test_resolvers.py checks it against the numpy form M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹b."""
    n, m, k = M.shape[0], J.shape[0], b.shape[1]
    s = n + m
    A = np.zeros((s, s + k))
    for i in range(n):
        for j in range(n):
            A[i, j] = M[i, j]
    for a in range(m):
        for j in range(n):
            A[j, n + a] = -J[a, j]
            A[n + a, j] = J[a, j]
        for c in range(k):
            A[n + a, s + c] = b[a, c]
    X = eliminate(A, s)
    return X[:n].copy()


class GeneralizedInverseResolver(Resolver):
    """q̈ = J#(w − J̇q̇) + α (I − J⁺J) ∇h.

    Args:
        inverse: the generalised inverse.
        alpha: self-motion gain α (0: no self-motion).
        criterion: the criterion h: a registered name (built with ``criterion_params``) or a
            :class:`~..criteria.Criterion` instance.
    """

    def __init__(self, inverse: GeneralizedInverse, alpha: float = 0.0, criterion="joint_velocity_norm",
                 criterion_params: dict | None = None):
        self._build_criterion = criterion_builder(criterion, criterion_params, who="self-motion")
        self.inverse = inverse
        self.alpha = float(alpha)
        self.criterion = None

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criterion = self._build_criterion(model) if self.alpha != 0.0 else None

    def diagnostic_names(self):
        return ("h",) if self.criterion is not None else ()

    def solve(self, kin: Kinematics, task: TaskCommand) -> ResolverOutput:
        b = task.w - kin.dJdq
        if self.criterion is None:
            return ResolverOutput(self.inverse.apply(kin, b))
        d = self.criterion.evaluate(kin.q, kin.dq)
        return ResolverOutput(self.inverse.apply_with_self_motion(kin, b, self.alpha * d.gradient), {"h": d.value})


#: Default self-motion gain of the "_self_motion" variants: α = −2 damps the internal
#: motion at 4 1/s (time constant 0.25 s), fast against the 4 s circle, slow against the
#: 1 kHz loop.
SELF_MOTION_ALPHA = -2.0
_H = "joint_velocity_norm"


@register_resolver("pinv")
def pinv(alpha: float = 0.0, criterion=_H, criterion_params=None):
    """Pseudo-inverse J⁺ (the thesis, ch. II)."""
    return GeneralizedInverseResolver(PseudoInverse(), alpha, criterion, criterion_params)


@register_resolver("pinv_self_motion")
def pinv_self_motion(alpha: float = SELF_MOTION_ALPHA, criterion=_H, criterion_params=None):
    """Pseudo-inverse + self-motion (gradient projection of h)."""
    return GeneralizedInverseResolver(PseudoInverse(), alpha, criterion, criterion_params)


@register_resolver("svd")
def svd(alpha: float = 0.0, criterion=_H, sigma_min: float = 1e-3, criterion_params=None):
    """Truncated-SVD inverse."""
    return GeneralizedInverseResolver(TruncatedSVD(sigma_min), alpha, criterion, criterion_params)


@register_resolver("svd_self_motion")
def svd_self_motion(alpha: float = SELF_MOTION_ALPHA, criterion=_H, sigma_min: float = 1e-3, criterion_params=None):
    """Truncated-SVD inverse + self-motion."""
    return GeneralizedInverseResolver(TruncatedSVD(sigma_min), alpha, criterion, criterion_params)


@register_resolver("transpose")
def transpose(alpha: float = 0.0, criterion=_H, gain: float = 1.0, criterion_params=None):
    """Jacobian transpose (not an exact inverse)."""
    return GeneralizedInverseResolver(Transpose(gain), alpha, criterion, criterion_params)


@register_resolver("transpose_self_motion")
def transpose_self_motion(alpha: float = SELF_MOTION_ALPHA, criterion=_H, gain: float = 1.0, criterion_params=None):
    """Jacobian transpose + self-motion."""
    return GeneralizedInverseResolver(Transpose(gain), alpha, criterion, criterion_params)


@register_resolver("weighted")
def weighted(alpha: float = 0.0, criterion=_H, criterion_params=None):
    """Inertia-weighted (dynamically consistent) inverse, W = M."""
    return GeneralizedInverseResolver(InertiaWeightedInverse(), alpha, criterion, criterion_params)


@register_resolver("weighted_self_motion")
def weighted_self_motion(alpha: float = SELF_MOTION_ALPHA, criterion=_H, criterion_params=None):
    """Inertia-weighted inverse + self-motion."""
    return GeneralizedInverseResolver(InertiaWeightedInverse(), alpha, criterion, criterion_params)
