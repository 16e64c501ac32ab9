r"""Chapter III of the thesis by gradient projection: joint-limit criteria in the null space.

Both resolvers are the thesis's velocity-level laws, embedded in the torque loop as the
contract documents (:class:`~.resolver.VelocityResolver`, q̈ = (q̇⁺ − q̇)/Δt):

* :class:`GradientProjection` (Liégeois 1977): q̇⁺ = J⁺ẋ⁺ + α (I − J⁺J) ∇h(q) with one
  criterion of q (h1, h2, h3 of :mod:`~puma_redundancy.criteria.joint_range`, or any
  other). α < 0 descends h; it is in the thesis's convention (q̇ = J⁺ẋ + α(I − J⁺J)∇h),
  which is also this project's, so the thesis's gains keep their sign.
* :class:`DynamicAlpha`: the same law with h = Σ_j h_j and one gain α_j per
  sub-criterion, rescaled on line so the joint velocities stay inside their limits.
  With q̇_p = J⁺ẋ⁺, z_j = (I − J⁺J)∇h_j and the criterion's rate
  ḣ_j = ∇h_j·q̇_p + α_j ∇h_jᵀ z_j:

  - ᾱ_j ≥ 0, the largest descent gain that keeps every joint inside its velocity
    limits, |q̇_p − ᾱ_j z_j| ≤ q̇_max (0 if q̇_p itself is outside);
  - γ_j = ∇h_j·q̇_p − ᾱ_j ∇h_jᵀz_j, the rate at that full gain; m_j = max(−γ_j, 0), how
    fast h_j can decrease; M_j its largest value so far (the thesis's "local maximum");
  - α_j = α_j0 (1 − exp(−2.3 m_j / M_j)) ᾱ_j: 90 % of α_j0 ᾱ_j when h_j can decrease as
    fast as it ever could, little self-motion when it cannot decrease.

  The factor 2.3 and the form are the thesis's (its formulas are partly garbled in the
  text; this is our reading of them); α_j0 ∈ [−1, 0) is the fraction of the admissible
  gain used (thesis: α10 = −0.0075 for h1, α30 = −0.005 for h3). With
  Σ_j |α_j0| ≤ 1 the sum q̇_p + Σ_j α_j z_j is a convex combination of admissible
  velocities, so the velocity limits hold whenever J⁺ẋ⁺ respects them.

Embedded this way the null-space velocity follows α(I − J⁺J)∇h within one step, so the
self-motion cannot build up as it does under the acceleration-level pseudo-inverse
(joint_limits_pinv); the gains are ramped in at the start (:data:`RAMP_TIME`).

The extended-Jacobian variants of the thesis's table need no code here: the foundation's
:class:`~.extended_jacobian.ExtendedJacobian` takes any criterion of q
(``extended_jacobian_split`` with ``criterion="joint_limits_h1"``, ...).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..criteria import criterion_builder
from ..checks import number
from ..errors import InvalidParameter
from ..numerics.joint_bounds import VELOCITY_MARGIN
from ..numerics.linalg import closest_solution
from .resolver import VelocityResolver, register_resolver

#: The thesis's gains (ch. III): h1 α = −0.5, h2 α = −0.1, h3 α = −0.05; dynamic α
#: with h1 + h3, α10 = −0.0075, α30 = −0.005.
THESIS_ALPHA = {"joint_limits_h1": -0.5, "joint_limits_h2": -0.1, "joint_limits_h3": -0.05}
THESIS_DYNAMIC_ALPHA0 = (-0.0075, -0.005)
#: The thesis's rate factor: 1 − e^(−2.3) ≈ 0.9 of the admissible gain at m = M.
RATE_FACTOR = 2.3
#: [s] the self-motion gains rise from 0 to their value over the run's first RAMP_TIME
#: (a C¹ cosine ramp). A velocity-level law asks the resting arm for its null-space
#: velocity α(I − J⁺J)∇h at once, a one-step jump of 0.1–0.3 rad/s, i.e. 100–300 rad/s²
#: for one step (measured on joint_limits_pinv: τ1 = 160 N m with h1, 244 N m with h2,
#: saturated). Over 0.25 s the same jump needs ≈ 1 rad/s², and 0.25 s is short against
#: the 4 s circle.
RAMP_TIME = 0.25


def start_ramp(t: float, ramp_time: float) -> float:
    """½(1 − cos(π t/T)) for t < T, then 1 (T = ramp_time [s]; T = 0: no ramp)."""
    if ramp_time <= 0 or t >= ramp_time:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * max(t, 0.0) / ramp_time))




def _ramp(value):
    v = _number("ramp_time", value)
    if v < 0:
        raise InvalidParameter(f"ramp_time must be >= 0 [s], got {value!r}")
    return v


def _number(name, value):
    return number(name, value)


class GradientProjection(VelocityResolver):
    r"""q̇⁺ = J⁺ẋ⁺ + α (I − J⁺J) ∇h(q) (Liégeois 1977; module doc).

    Args:
        criterion: a criterion of q: a registered name (built with ``criterion_params``) or a
            :class:`~..criteria.Criterion` instance.
        alpha: gain α [rad²/s] (h is dimensionless, so α∇h is a joint velocity); < 0
            descends h. Default: the thesis's for h1, h2, h3 (:data:`THESIS_ALPHA`), else −0.5.
        ramp_time: [s] the gain rises from 0 over the run's start (:data:`RAMP_TIME`).
    """

    def __init__(self, criterion="joint_limits_h1", alpha: float | None = None, ramp_time: float = RAMP_TIME,
                 criterion_params: dict | None = None):
        self._build_criterion = criterion_builder(criterion, criterion_params, "q", "gradient projection")
        default = THESIS_ALPHA.get(criterion, -0.5) if isinstance(criterion, str) else -0.5
        self.alpha = _number("gradient projection alpha", default if alpha is None else alpha)
        self.ramp_time = _ramp(ramp_time)

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criterion = self._build_criterion(model)

    def diagnostic_names(self):
        return ("h",)

    def solve_velocity(self, kin, task, dx_cmd):
        d = self.criterion.evaluate(kin.q, kin.dq)
        alpha = self.alpha * start_ramp(task.t, self.ramp_time)
        return closest_solution(kin.J, dx_cmd, alpha * d.gradient), {"h": d.value}


class DynamicAlpha(VelocityResolver):
    r"""q̇⁺ = J⁺ẋ⁺ + Σ_j α_j (I − J⁺J) ∇h_j with on-line gains α_j (module doc).

    Args:
        criteria: registered criteria of q, h_j.
        alpha0: α_j0 ∈ [−1, 0) per criterion, with Σ |α_j0| ≤ 1.
        ramp_time: [s] the gains rise from 0 over the run's start (:data:`RAMP_TIME`).
    """

    def __init__(self, criteria=("joint_limits_h1", "joint_limits_h3"), alpha0=THESIS_DYNAMIC_ALPHA0,
                 ramp_time: float = RAMP_TIME):
        self.ramp_time = _ramp(ramp_time)
        if isinstance(criteria, str) or not len(criteria):
            raise InvalidParameter(
                f"dynamic alpha criteria must be a non-empty list of names or Criterion instances, got {criteria!r}")
        self._builders = [criterion_builder(c, None, "q", "dynamic alpha") for c in criteria]
        a0 = np.atleast_1d(np.asarray(alpha0, dtype=float))
        if a0.shape != (len(self._builders),):
            raise InvalidParameter(f"dynamic alpha alpha0 needs one value per criterion "
                                   f"({len(self._builders)}), got {list(np.atleast_1d(alpha0))}")
        if not np.all((a0 >= -1) & (a0 < 0)) or np.sum(-a0) > 1 + 1e-12:
            raise InvalidParameter(f"dynamic alpha alpha0 must each be in [-1, 0) with sum |alpha0| <= 1 "
                                   f"(so the velocity limits hold), got {a0.tolist()}")
        self.alpha0 = a0

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criteria = [build(model) for build in self._builders]
        self.vmax = np.asarray(model.qdot_max, dtype=float) - VELOCITY_MARGIN
        k = len(self.criteria)
        # M_j, the largest m_j so far; from the smallest positive float, so m_j/M_j is 0
        # until h_j can first decrease
        self.m_max = np.full(k, np.finfo(float).tiny)
        self._G = np.empty((k, model.nq))  # ∇h_j as rows, filled every step
        self._Z = np.empty((model.nq, k))  # z_j = (I − J⁺J)∇h_j as columns, filled every step
        self._zero_task = np.zeros(model.m)
        self._alpha_keys = tuple(f"alpha_{j + 1}" for j in range(k))
        self._h_keys = tuple(f"h_{j + 1}" for j in range(k))

    def diagnostic_names(self):
        k = len(self._builders)
        return tuple(f"alpha_{j + 1}" for j in range(k)) + tuple(f"h_{j + 1}" for j in range(k))

    def solve_velocity(self, kin, task, dx_cmd):
        """q̇_p = J⁺ẋ⁺ and z_j = (I − J⁺J)∇h_j from Gram solves (J⁺ not formed), then the
        gains of all criteria and q̇⁺ = q̇_p + Σ_j α_j z_j at once (module doc)."""
        J, G, Z = kin.J, self._G, self._Z
        values = []
        for j, crit in enumerate(self.criteria):
            d = crit.evaluate(kin.q, kin.dq)
            G[j] = d.gradient
            Z[:, j] = closest_solution(J, self._zero_task, d.gradient)
            values.append(d.value)
        p = closest_solution(J, dx_cmd)
        dq, alpha, _ = _dynamic_gains(p, Z, G, self.vmax, self.m_max, self.alpha0,
                                      start_ramp(task.t, self.ramp_time))
        diag = dict(zip(self._alpha_keys, alpha))
        diag.update(zip(self._h_keys, values))
        return dq, diag


@numba.njit(cache=True, error_model="numpy")
def _dynamic_gains(p, Z, G, vmax, m_max, alpha0, ramp):
    r"""(q̇⁺ (n,), α (k,), ᾱ (k,)) of the dynamic-α law (module doc) from q̇_p = p (n,),
    the z_j as the columns of Z (n, k), the ∇h_j as the rows of G (k, n), the limits
    vmax (n,), the running maxima M_j (k,, updated in place), α_j0 (k,) and the ramp
    factor.

    ᾱ_j is the smallest bound (vmax_i + sign(z_ij) p_i)/|z_ij| over the joints (+∞ where
    z_ij = 0, IEEE division), set to 0 if p is outside the limits, for a column with a
    NaN and where no joint bounds it; ∇h_jᵀz_j = ‖z_j‖² (z_j is ∇h_j's orthogonal
    projection); m_j = max(−γ_j, 0) keeps a NaN, which leaves M_j alone. Compiled: the
    law is a few dozen operations on vectors of n entries, where numpy's per-call overhead
    outweighs the arithmetic at every control step; tests/test_joint_limits.py checks it
    against its numpy form."""
    n, k = Z.shape
    inside = True
    for i in range(n):
        if abs(p[i]) > vmax[i]:
            inside = False
    a_bar, alpha, dq = np.zeros(k), np.zeros(k), p.copy()
    for j in range(k):
        if inside:
            a = np.inf
            for i in range(n):
                z = Z[i, j]
                b = (vmax[i] + np.sign(z) * p[i]) / abs(z)
                if b != b:  # a NaN column
                    a = np.inf
                    break
                if b < a:
                    a = b
            if a < np.inf:
                a_bar[j] = a
        zz, gp = 0.0, 0.0
        for i in range(n):
            zz += Z[i, j] * Z[i, j]
            gp += G[j, i] * p[i]
        m = a_bar[j] * zz - gp
        if m < 0.0:
            m = 0.0
        if m > m_max[j]:
            m_max[j] = m
        scale = 1.0 - np.exp(-RATE_FACTOR * (m / m_max[j]))
        alpha[j] = alpha0[j] * scale * a_bar[j] * ramp
        for i in range(n):
            dq[i] += alpha[j] * Z[i, j]
    return dq, alpha, a_bar


def admissible_gains(p: np.ndarray, Z: np.ndarray, vmax: np.ndarray) -> np.ndarray:
    r"""ᾱ_j (k,): for each column z_j of Z (n, k) the largest a ≥ 0 with |p − a z_j| ≤ vmax
    component-wise: joint i bounds a by (vmax_i + sign(z_ij) p_i)/|z_ij| (no bound where
    z_ij = 0: the quotient is +∞). 0 for every j if p is outside the limits, for a column
    with a NaN, and where no joint bounds a (z_j = 0). (The ᾱ of :func:`_dynamic_gains`.)"""
    Z = np.asarray(Z, dtype=float)
    n, k = Z.shape
    return _dynamic_gains(np.asarray(p, dtype=float), Z, np.zeros((k, n)), np.asarray(vmax, dtype=float),
                          np.ones(k), np.zeros(k), 0.0)[2]


@register_resolver("gradient_projection")
def gradient_projection(criterion="joint_limits_h1", alpha: float | None = None, ramp_time: float = RAMP_TIME,
                        criterion_params=None):
    """Velocity-level gradient projection of a criterion of q (default h1, thesis α)."""
    return GradientProjection(criterion, alpha, ramp_time, criterion_params)


@register_resolver("dynamic_alpha")
def dynamic_alpha(criteria=("joint_limits_h1", "joint_limits_h3"), alpha0=THESIS_DYNAMIC_ALPHA0,
                  ramp_time: float = RAMP_TIME):
    """Gradient projection of Σ h_j with on-line gains (default h1 + h3, thesis α_j0)."""
    return DynamicAlpha(criteria, alpha0, ramp_time)
