r"""Chapter III by gradient projection: joint-limit criteria in the null space (digest §4).

Both resolvers are the thesis's velocity-level laws, embedded in the torque loop as the
contract documents (:class:`~.base.VelocityResolver`, q̈ = (q̇⁺ − q̇)/Δt):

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

import numpy as np

from ..criteria import CRITERIA, make_criterion
from ..checks import number
from ..errors import InvalidParameter
from ..numerics.joint_bounds import VELOCITY_MARGIN
from ..numerics.linalg import closest_solution, min_norm_2x3, null_component
from .base import VelocityResolver, register_resolver

#: The thesis's gains (digest §4): h1 α = −0.5, h2 α = −0.1, h3 α = −0.05; dynamic α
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


def _q_criterion(name):
    factory = CRITERIA.get(name)  # UnknownName lists the valid ones
    if getattr(factory, "variable", "q") != "q":
        raise InvalidParameter(
            f"gradient projection needs a criterion of q, {name!r} is of {factory.variable}")
    return name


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
        criterion: a registered criterion of q.
        alpha: gain α [rad²/s] (h is dimensionless, so α∇h is a joint velocity); < 0
            descends h. Default: the thesis's for h1, h2, h3 (:data:`THESIS_ALPHA`), else −0.5.
        ramp_time: [s] the gain rises from 0 over the run's start (:data:`RAMP_TIME`).
    """

    def __init__(self, criterion: str = "joint_limits_h1", alpha: float | None = None,
                 ramp_time: float = RAMP_TIME):
        self.criterion_name = _q_criterion(criterion)
        self.alpha = _number("gradient projection alpha",
                             THESIS_ALPHA.get(criterion, -0.5) if alpha is None else alpha)
        self.ramp_time = _ramp(ramp_time)

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criterion = make_criterion(self.criterion_name, model)

    def diagnostic_names(self):
        return ("h",)

    def solve_velocity(self, kin, task, dx_cmd):
        h, grad = self.criterion.value_and_gradient_at(kin)
        alpha = self.alpha * start_ramp(task.t, self.ramp_time)
        return closest_solution(kin.J, dx_cmd, alpha * grad), {"h": h}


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
                f"dynamic alpha criteria must be a non-empty list of names, got {criteria!r}")
        self.criteria_names = [_q_criterion(c) for c in criteria]
        a0 = np.atleast_1d(np.asarray(alpha0, dtype=float))
        if a0.shape != (len(self.criteria_names),):
            raise InvalidParameter(f"dynamic alpha alpha0 needs one value per criterion "
                                   f"({len(self.criteria_names)}), got {list(np.atleast_1d(alpha0))}")
        if not np.all((a0 >= -1) & (a0 < 0)) or np.sum(-a0) > 1 + 1e-12:
            raise InvalidParameter(f"dynamic alpha alpha0 must each be in [-1, 0) with sum |alpha0| <= 1 "
                                   f"(so the velocity limits hold), got {a0.tolist()}")
        self.alpha0 = a0

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criteria = [make_criterion(c, model) for c in self.criteria_names]
        self.vmax = np.asarray(model.qdot_max, dtype=float) - VELOCITY_MARGIN
        self.m_max = [0.0] * len(self.criteria)  # M_j, the largest m_j so far
        self._vmax, self._alpha0 = self.vmax.tolist(), self.alpha0.tolist()
        self._keys = [(f"alpha_{j + 1}", f"h_{j + 1}") for j in range(len(self.criteria))]

    def diagnostic_names(self):
        k = len(self.criteria_names)
        return tuple(f"alpha_{j + 1}" for j in range(k)) + tuple(f"h_{j + 1}" for j in range(k))

    @staticmethod
    def admissible_gain(dq_p, z, vmax) -> float:
        """Largest a ≥ 0 with |dq_p − a z| ≤ vmax component-wise (0 if dq_p is outside, or
        z is not finite)."""
        return _admissible_gain(*(np.asarray(v, dtype=float).tolist() for v in (dq_p, z, vmax)))

    def solve_velocity(self, kin, task, dx_cmd):
        # per joint with Python floats (the numpy form of this loop, np.errstate and
        # np.where included, cost ≈ 170 µs per control step with h1 + h3)
        ramp = start_ramp(task.t, self.ramp_time)
        if kin.J.shape == (2, 3):
            return self._solve_one_dof(kin, dx_cmd, ramp)
        return self._solve_general(kin, closest_solution(kin.J, dx_cmd).tolist(), ramp)  # q̇_p = J⁺ẋ⁺

    def _gain(self, j: int, g_p: float, g_z: float, a_bar: float, ramp: float) -> float:
        """α_j from ∇h_j·q̇_p, ∇h_jᵀz_j and ᾱ_j (module doc); updates M_j."""
        # max() as comparisons (max()'s results; ≈ 0.1 µs each per step)
        m = a_bar * g_z - g_p  # −γ_j, then max(−γ_j, 0)
        if not m > 0.0:
            m = 0.0 if m == m else m  # (a NaN stays NaN, as max() keeps it)
        m_max = self.m_max[j]
        if m > m_max:
            m_max = self.m_max[j] = m
        scale = 1.0 - math.exp(-RATE_FACTOR * m / m_max) if m_max > 0 else 0.0
        return self._alpha0[j] * scale * a_bar * ramp

    def _solve_general(self, kin, p: list, ramp: float):
        """Any J: z_j = (I − J⁺J)∇h_j by :func:`null_component`, ᾱ_j per criterion."""
        dq, diag = list(p), {}
        for j, (crit, keys) in enumerate(zip(self.criteria, self._keys)):
            h, grad = crit.value_and_gradient_at(kin)
            z = null_component(kin.J, grad).tolist()
            g_p = g_z = 0.0
            for gi, pi, zi in zip(grad.tolist(), p, z):
                g_p += gi * pi
                g_z += gi * zi
            alpha = self._gain(j, g_p, g_z, _admissible_gain(p, z, self._vmax), ramp)
            dq = [d + alpha * zi for d, zi in zip(dq, z)]
            diag[keys[0]], diag[keys[1]] = alpha, h
        return np.array(dq), diag

    def _solve_one_dof(self, kin, dx_cmd, ramp: float):
        """J 2×3, one degree of redundancy: every z_j = s_j n along the null vector
        n = r₀ × r₁ (s_j = n·∇h_j/‖n‖²), so the admissible gains come from the interval
        [t₋, t₊] of the t with |q̇_p + t n| ≤ q̇_max, found once: ᾱ_j = −t₋/s_j for s_j > 0,
        t₊/|s_j| for s_j < 0. The same law as :meth:`_solve_general` (to round-off), ≈ 4 µs
        less per control step; q̇_p = J⁺ẋ⁺ and n from one pass (:func:`~..linalg.min_norm_2x3`)."""
        p, n, nn = min_norm_2x3(*kin.J.tolist(), dx_cmd.tolist())
        if not nn > 0:  # (NaN)
            raise np.linalg.LinAlgError("Singular matrix")
        p0, p1, p2 = p
        nx, ny, nz = n
        t_lo, t_hi = _null_interval(p, n, self._vmax)
        t, diag = 0.0, {}
        for j, (crit, keys) in enumerate(zip(self.criteria, self._keys)):
            h, (g0, g1, g2) = crit.value_and_gradient_list(kin)
            gn = nx * g0 + ny * g1 + nz * g2
            sj = gn / nn  # z_j = sj n
            a_bar = -t_lo / sj if sj > 0 else (t_hi / -sj if sj < 0 else 0.0)
            alpha = self._gain(j, g0 * p0 + g1 * p1 + g2 * p2, sj * gn, a_bar, ramp)
            t += alpha * sj
            diag[keys[0]], diag[keys[1]] = alpha, h
        return np.array([p0 + t * nx, p1 + t * ny, p2 + t * nz]), diag


def _null_interval(p: list, n, vmax: list) -> tuple[float, float]:
    """[t₋, t₊] ∋ 0, the t with |p + t n| ≤ vmax component-wise ((0, 0) if p is outside)."""
    lo, hi = -math.inf, math.inf
    for pi, ni, v in zip(p, n, vmax):
        if abs(pi) > v:
            return 0.0, 0.0
        if ni > 0:
            a, b = (-v - pi) / ni, (v - pi) / ni
        elif ni < 0:
            a, b = (v - pi) / ni, (-v - pi) / ni
        else:
            continue
        if a > lo:  # max() and min() as comparisons (≈ 0.1 µs each)
            lo = a
        if b < hi:
            hi = b
    return lo, hi


def _admissible_gain(p: list, z: list, vmax: list) -> float:
    """:meth:`DynamicAlpha.admissible_gain` on lists of floats."""
    a = math.inf
    for pi, zi, v in zip(p, z, vmax):
        if abs(pi) > v or zi != zi:
            return 0.0
        if zi > 0:
            a = min(a, (pi + v) / zi)
        elif zi < 0:
            a = min(a, (pi - v) / zi)
    return a if a < math.inf else 0.0


@register_resolver("gradient_projection")
def gradient_projection(criterion: str = "joint_limits_h1", alpha: float | None = None,
                        ramp_time: float = RAMP_TIME):
    """Velocity-level gradient projection of a criterion of q (default h1, thesis α)."""
    return GradientProjection(criterion, alpha, ramp_time)


@register_resolver("dynamic_alpha")
def dynamic_alpha(criteria=("joint_limits_h1", "joint_limits_h3"), alpha0=THESIS_DYNAMIC_ALPHA0,
                  ramp_time: float = RAMP_TIME):
    """Gradient projection of Σ h_j with on-line gains (default h1 + h3, thesis α_j0)."""
    return DynamicAlpha(criteria, alpha0, ramp_time)
