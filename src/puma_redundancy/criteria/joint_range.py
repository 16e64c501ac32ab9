r"""Joint-limit criteria of chapter III (digest §4): h1, h2, h3, all functions of q.

Each is a sum of one term per joint, so its Hessian is diagonal. Descending them (α < 0
in the gradient projection q̇ = J⁺ẋ + α (I − J⁺J) ∇h) moves the joints away from their
limits.

* :class:`MidRange` (h1, Liégeois 1977): h1 = Σ ((q_i − q̄_i)/Δq_i)², q̄ the middle of
  the range, Δq its width. Smooth everywhere.
* :class:`RangeBarrier` (h2, Chan & Dubey 1995, the standard form of the thesis's
  reference): h2 = Σ Δq_i² / (4 (q_max,i − q_i)(q_i − q_min,i)); 1 per joint at the
  middle, +∞ at the limits. Defined inside the range only: outside it the value is +∞
  and the gradient NaN, so a run that leaves the range stops with a clear status
  instead of being pushed further out by the formula's sign change.
* :class:`VelocityRoom` (h3): the thesis's velocity-aware criterion. The joint
  velocity bounds are tightened near the position limits,

      η_max,i = min(q̇_max,i,  χ_i β_i (q_max,i − q_i)),
      η_min,i = max(−q̇_max,i, χ_i β_i (q_min,i − q_i)),

  (χ scales, β [1/s] are the deceleration coefficients), and h3 is "a velocity function
  h3(q) analogous to h1" (the thesis's formula is lost in the text). Our reading: where
  the resting arm sits in its admissible velocity interval, as h1 says where q sits in
  its range,

      h3 = Σ (η̄_i / Δη_i)²,   η̄ = (η_max + η_min)/2,   Δη = η_max − η_min:

  0 where both directions keep their full speed, rising to ¼ per joint at a limit
  (only motion away from it is admissible). The min/max are replaced by the smooth
  minimum smin(a, b) = (a + b − √((a − b)² + ε²))/2 (:data:`SMOOTHING`), so h3 has the
  continuous Hessian the extended Jacobian needs.
"""

from __future__ import annotations

import math
from abc import abstractmethod

import numpy as np

from ..robot import puma560 as P
from ..errors import InvalidParameter
from .base import FloatGradientCriterion, diagonal_rows, register_criterion

#: Deceleration coefficients β [1/s] and scale χ of the thesis's h3 run (digest §4; β at
#: the middle of its interval, χ = 0.5), for the planar PUMA's three joints.
THESIS_BETA = (1.06, 2.12, 2.12)
THESIS_CHI = 0.5
#: ε [rad/s] of the smooth minimum in h3: 10 % of the 2 rad/s velocity limit, so the
#: smoothed bound differs from the sharp one by at most ε/2 = 0.1 rad/s, and the Hessian
#: stays below (χβ)²/ε ≈ 5.6 per joint (the sharp form jumps there). Measured on
#: joint_limits_pinv: with ε = 0.05 the Hessian's peak at the wrist's corner (q3 ≈ ±8°)
#: folds the extended Jacobian's optimality manifold at t ≈ 1.0 s (torques saturate,
#: 2.9 mm error); from ε = 0.2 on the run is clean (0.008 mm).
SMOOTHING = 0.2


def _limits(model):
    if model is None:
        return np.array(P.Q_MIN), np.array(P.Q_MAX), np.array(P.QDOT_MAX)
    return (np.asarray(model.q_min, dtype=float), np.asarray(model.q_max, dtype=float),
            np.asarray(model.qdot_max, dtype=float))


@register_criterion("joint_limits_h1")
class MidRange(FloatGradientCriterion):
    r"""h1 = Σ ((q_i − q̄_i)/Δq_i)² (Liégeois 1977; module doc), dimensionless."""

    variable = "q"

    def __init__(self, model=None):
        lo, hi, _ = _limits(model)
        self.mid, self.width = (lo + hi) / 2, hi - lo
        self._slope = 2.0 / self.width  # ∇h1 = (2/Δq) ⊙ u with u = (q − q̄)/Δq
        self._mid, self._width, self._slopes = self.mid.tolist(), self.width.tolist(), self._slope.tolist()
        # the constant Hessian and its zero rate as rows, built once (shared: read-only)
        self._hessian_rows = tuple(map(tuple, diagonal_rows((2.0 / self.width**2).tolist())))
        self._zero_rows = tuple(map(tuple, diagonal_rows([0.0] * len(self._mid))))

    def value(self, q, dq):
        u = (np.asarray(q, dtype=float) - self.mid) / self.width
        return float(u @ u)

    def gradient(self, q, dq):
        return 2.0 * (np.asarray(q, dtype=float) - self.mid) / self.width**2

    def _value_and_gradient_floats(self, q):
        """(h1, ∇h1 as a list) per joint in floats: ≈ 0.8 µs against ≈ 1.5 µs for the three
        numpy operations."""
        h, grad = 0.0, []
        for x, m, w, s in zip(np.asarray(q, dtype=float).tolist(), self._mid, self._width, self._slopes):
            u = (x - m) / w
            h += u * u
            grad.append(s * u)
        return h, grad

    def hessian(self, q, dq):
        return np.diag(2.0 / self.width**2)

    def hessian_rate(self, q, dq, v):
        return np.zeros((len(self.width), len(self.width)))  # constant Hessian

    def float_derivatives(self, q, dq, v):
        return (*self._value_and_gradient_floats(q), self._hessian_rows, self._zero_rows)


class _PerJointCriterion(FloatGradientCriterion):
    """A sum of per-joint terms (its Hessian is diagonal) whose subclass gives
    :meth:`_second_order`: (h, ∇h, Hess h's diagonal, its rate along v) as floats and lists;
    the array Hessian, its rate and :meth:`float_derivatives` come from it."""

    @abstractmethod
    def _second_order(self, q, v=None) -> tuple[float, list, list, list]: ...

    def hessian(self, q, dq):
        return np.diag(self._second_order(q)[2])

    def hessian_rate(self, q, dq, v):
        return np.diag(self._second_order(q, v)[3])

    def float_derivatives(self, q, dq, v):
        h, grad, hess, rate = self._second_order(q, v)
        return h, grad, diagonal_rows(hess), diagonal_rows(rate)


@register_criterion("joint_limits_h2")
class RangeBarrier(_PerJointCriterion):
    r"""h2 = Σ Δq_i² / (4 (q_max,i − q_i)(q_i − q_min,i)) (Chan & Dubey 1995; module doc),
    dimensionless, ≥ n, +∞ outside the range."""

    variable = "q"

    def __init__(self, model=None):
        self.lo, self.hi, _ = _limits(model)
        self.c = (self.hi - self.lo) ** 2 / 4
        self._joints = tuple(zip(self.hi.tolist(), self.lo.tolist(), self.c.tolist()))

    def _second_order(self, q, v=None, second=True):
        """(h2, ∇h2, Hess h2's diagonal, its rate along v) per joint in Python floats (≈ 3×
        faster than numpy for a few joints; the resolvers ask every control step), the last
        two only with ``second`` (else None): with D = (q_max − q)(q − q_min) (> 0 inside the
        range), D′ = q_max + q_min − 2q and D″ = −2, each term c/D has the derivatives
        −c D′/D², c (2D′² + 2D)/D³ and −6 c D′ (2D + D′²)/D⁴ (times v_i: the Hessian is
        diagonal). Outside the range h = ∞ and that joint's derivatives are NaN."""
        qs = np.asarray(q, dtype=float).tolist()
        vs = [0.0] * len(qs) if v is None else np.asarray(v, dtype=float).tolist()
        h, grad = 0.0, []
        hess, rate = ([], []) if second else (None, None)
        for qi, vi, (hi, lo, c) in zip(qs, vs, self._joints):
            D, dD = (hi - qi) * (qi - lo), hi + lo - 2 * qi
            if not D > 0:
                h = math.inf
                grad.append(math.nan)
                if second:
                    hess.append(math.nan)
                    rate.append(math.nan)
                continue
            h += c / D
            grad.append(-c * dD / D**2)
            if second:
                hess.append(c * (2 * dD * dD + 2 * D) / D**3)
                rate.append(-6 * c * dD * (2 * D + dD * dD) / D**4 * vi)
        return h, grad, hess, rate

    def _value_and_gradient_floats(self, q):
        return self._second_order(q, second=False)[:2]

    def value(self, q, dq):
        return self._second_order(q, second=False)[0]

    def gradient(self, q, dq):
        return np.array(self._second_order(q, second=False)[1])


def _smin(a: float, b: float, eps2: float) -> tuple[float, float, float, float]:
    """Smooth minimum (a + b − √((a − b)² + ε²))/2 of two floats and its first three
    derivatives with respect to b (eps2 = ε²)."""
    d = a - b
    s = math.sqrt(d * d + eps2)
    s3 = s**3
    return (a + b - s) / 2, (1 + d / s) / 2, -eps2 / (2 * s3), -3 * eps2 * d / (2 * s3 * s * s)


@register_criterion("joint_limits_h3")
class VelocityRoom(_PerJointCriterion):
    r"""h3 = Σ (η̄_i/Δη_i)², the velocity-aware joint-limit criterion (module doc),
    dimensionless, in [0, ¼] per joint inside the range.

    Args:
        model: gives q_min, q_max [rad] and q̇_max [rad/s].
        chi: scale χ (scalar or per joint), > 0.
        beta: deceleration coefficients β [1/s] per joint, > 0 (default: the thesis's
            for a 3-joint arm).
        smoothing: ε [rad/s] of the smooth minimum, > 0.
    """

    variable = "q"

    def __init__(self, model=None, chi=THESIS_CHI, beta=None, smoothing: float = SMOOTHING):
        self.lo, self.hi, self.vmax = _limits(model)
        n = len(self.lo)
        if beta is None:
            if n != len(THESIS_BETA):
                raise InvalidParameter(f"h3 needs beta (one per joint, [1/s]) for a {n}-joint arm")
            beta = THESIS_BETA
        try:
            c = np.broadcast_to(np.asarray(chi, dtype=float), (n,)) * np.broadcast_to(
                np.asarray(beta, dtype=float), (n,))
        except (TypeError, ValueError):
            c = np.full(n, np.nan)
        if not np.all(np.isfinite(c) & (c > 0)):
            raise InvalidParameter(
                f"h3 chi and beta must be > 0 with one beta per joint ({n}), got chi = {chi!r}, "
                f"beta = {beta!r}")
        if not (np.isfinite(smoothing) and smoothing > 0):
            raise InvalidParameter(f"h3 smoothing must be > 0 [rad/s], got {smoothing!r}")
        self.c, self.eps = c, float(smoothing)
        self._c, self._vmax, self._hi, self._lo = c.tolist(), self.vmax.tolist(), self.hi.tolist(), self.lo.tolist()
        self._joints = tuple(zip(self._c, self._vmax, self._hi, self._lo))

    def _ratio(self, q) -> list[tuple[float, float, float, float]]:
        """(r, r′, r″, r‴) per joint: r = η̄/Δη and its first three derivatives in q_i.

        Per joint with Python floats: the same formulas on numpy arrays cost 37–62 µs per
        call on 3 joints (≈ 30 small array operations), these ≈ 6 µs."""
        eps2 = self.eps**2
        out = []
        for qi, c, V, hi, lo in zip(np.asarray(q, dtype=float).tolist(), self._c, self._vmax, self._hi,
                                    self._lo):
            A, dA, ddA, dddA = _smin(V, c * (hi - qi), eps2)  # η_max; d/dq of the argument is −c
            B, dB, ddB, dddB = _smin(V, c * (qi - lo), eps2)  # −η_min; argument derivative +c
            A1, A2, A3 = -c * dA, c * c * ddA, -c * c * c * dddA
            B1, B2, B3 = c * dB, c * c * ddB, c * c * c * dddB
            N, N1, N2, N3 = A - B, A1 - B1, A2 - B2, A3 - B3
            D, D1, D2, D3 = A + B, A1 + B1, A2 + B2, A3 + B3
            f = N / D
            f1 = (N1 * D - N * D1) / D**2
            f2 = (N2 * D - N * D2) / D**2 - 2 * D1 * f1 / D
            f3 = (N3 - 3 * f2 * D1 - 3 * f1 * D2 - f * D3) / D  # third derivative of f D = N
            out.append((f / 2, f1 / 2, f2 / 2, f3 / 2))
        return out

    def value(self, q, dq):
        return float(sum(r * r for r, _, _, _ in self._ratio(q)))

    def gradient(self, q, dq):
        return np.array([2 * r * r1 for r, r1, _, _ in self._ratio(q)])

    def _value_and_gradient_floats(self, q):
        """(h3, ∇h3 as a list) in first order only (what the gradient-projection and dynamic-α
        resolvers ask every control step):
        r = N/D with N = A − B, D = A + B (A = η_max, B = −η_min, smooth minima) and
        r′ = (N′D − ND′)/D² = 2 (A′B − AB′)/D², ≈ 2 µs against ≈ 6 µs for :meth:`_ratio`."""
        eps2 = self.eps**2
        h, grad = 0.0, []
        for qi, (c, V, hi, lo) in zip(np.asarray(q, dtype=float).tolist(), self._joints):
            a, b = c * (hi - qi), c * (qi - lo)  # the position-limited speeds
            da, db = V - a, V - b
            sa, sb = math.sqrt(da * da + eps2), math.sqrt(db * db + eps2)
            A, B = V + a - sa, V + b - sb  # 2 η_max, −2 η_min
            A1, B1 = -c * (1 + da / sa), c * (1 + db / sb)  # their q-derivatives
            D = A + B
            r = (A - B) / D / 2
            h += r * r
            grad.append(2 * r * (A1 * B - A * B1) / (D * D))
        return h, grad

    def _second_order(self, q, v=None):
        """(h3, ∇h3, Hess h3's diagonal, its rate along v (zero for None)) as float lists
        from :meth:`_ratio`: h = Σ r², ∇ = 2 r r′, Hess = 2 (r′² + r r″) and its q_i-derivative
        2 (3 r′ r″ + r r‴) times v_i (the Hessian is diagonal)."""
        terms = self._ratio(q)
        vs = [0.0] * len(terms) if v is None else np.asarray(v, dtype=float).tolist()
        return (sum(r * r for r, _, _, _ in terms), [2 * r * r1 for r, r1, _, _ in terms],
                [2 * (r1 * r1 + r * r2) for r, r1, r2, _ in terms],
                [2 * (3 * r1 * r2 + r * r3) * vi for (r, r1, r2, r3), vi in zip(terms, vs)])

