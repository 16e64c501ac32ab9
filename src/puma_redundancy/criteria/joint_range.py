r"""Joint-limit criteria of the thesis's chapter III: h1, h2, h3, all functions of q.

Each is a sum of one term per joint (:mod:`.separable`), so its Hessian is diagonal and
each is written once over the joints (h1 and h2 in numpy, h3's longer per-joint law as a
compiled loop, :func:`_velocity_room`). Descending them (α < 0
in the gradient projection q̇ = J⁺ẋ + α (I − J⁺J) ∇h) moves the joints away from their
limits.

* :class:`MidRange` (h1, Liégeois 1977): h1 = Σ ((q_i − q̄_i)/Δq_i)², q̄ the middle of
  the range, Δq its width. Smooth everywhere.
* :class:`RangeBarrier` (h2, Chan & Dubey 1995, the standard form of the thesis's
  reference): h2 = Σ Δq_i² / (4 (q_max,i − q_i)(q_i − q_min,i)); 1 per joint at the
  middle, +∞ at the limits. Defined inside the range only: outside it the value is +∞
  and the gradient NaN, so a run that leaves the range stops with a clear status; the
  formula's sign change outside would push it further out.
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

import numba
import numpy as np

from ..robot import puma560 as P
from ..errors import InvalidParameter
from .criterion import Criterion, register_criterion
from .separable import separable_derivatives

#: Scale χ of the thesis's h3 run (ch. III); its β are the robot's
#: (:attr:`..robot.model.RobotModel.deceleration`).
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
class MidRange(Criterion):
    r"""h1 = Σ ((q_i − q̄_i)/Δq_i)² (Liégeois 1977; module doc), dimensionless: per joint
    u² with u = (q − q̄)/Δq, derivatives (2/Δq) u, 2/Δq² and 0."""

    variable = "q"

    def __init__(self, model=None):
        lo, hi, _ = _limits(model)
        self.mid, self.width = (lo + hi) / 2, hi - lo
        self._slope = 2.0 / self.width
        self._curvature = 2.0 / self.width**2

    def evaluate(self, q, dq, order=1, along=None):
        u = (np.asarray(q, dtype=float) - self.mid) / self.width
        h = float(u.dot(u))
        if order < 2:
            return separable_derivatives(h, self._slope * u)
        return separable_derivatives(h, self._slope * u, self._curvature, None, along)


@register_criterion("joint_limits_h2")
class RangeBarrier(Criterion):
    r"""h2 = Σ Δq_i² / (4 (q_max,i − q_i)(q_i − q_min,i)) (Chan & Dubey 1995; module doc),
    dimensionless, ≥ n, +∞ outside the range.

    Per joint t = c/D with c = Δq²/4 and D = (q_max − q)(q − q_min) (> 0 inside the
    range); with u = −D′/D = (2q − q_max − q_min)/D its derivatives are t u,
    2 t (u² + 1/D) and 6 t u (u² + 2/D). Outside the range h = ∞ and that joint's
    derivatives are NaN."""

    variable = "q"

    def __init__(self, model=None):
        self.lo, self.hi, _ = _limits(model)
        self.c = (self.hi - self.lo) ** 2 / 4
        self._sum = self.hi + self.lo

    def evaluate(self, q, dq, order=1, along=None):
        q = np.asarray(q, dtype=float)
        D = (self.hi - q) * (q - self.lo)
        D = np.where(D > 0, D, np.nan)  # outside the range (or NaN): NaN derivatives
        t = self.c / D
        h = float(t.sum())
        if math.isnan(h):
            h = math.inf
        u = (2 * q - self._sum) / D
        grad = t * u
        if order < 2:
            return separable_derivatives(h, grad)
        inv_D, uu = 1 / D, u * u
        return separable_derivatives(h, grad, 2 * t * (uu + inv_D), 6 * grad * (uu + 2 * inv_D), along)


@register_criterion("joint_limits_h3")
class VelocityRoom(Criterion):
    r"""h3 = Σ (η̄_i/Δη_i)², the velocity-aware joint-limit criterion (module doc),
    dimensionless, in [0, ¼] per joint inside the range.

    Per joint h3's term is f²/4 with f = N/D, N = A − B, D = A + B, A = 2 η_max and
    B = −2 η_min (smooth minima of q̇_max and the position-limited speeds); the
    derivatives of f follow from f D = N differentiated up to three times.

    Args:
        model: gives q_min, q_max [rad], q̇_max [rad/s] and (for ``beta`` None) the
            deceleration coefficients β [1/s] (:class:`..robot.model.RobotModel`).
        chi: scale χ (scalar or per joint), > 0.
        beta: deceleration coefficients β [1/s] per joint, > 0 (default: the robot's,
            ``model.deceleration``; without a model the planar PUMA's, the thesis's).
        smoothing: ε [rad/s] of the smooth minimum, > 0.
    """

    variable = "q"

    def __init__(self, model=None, chi=THESIS_CHI, beta=None, smoothing: float = SMOOTHING):
        self.lo, self.hi, self.vmax = _limits(model)
        n = len(self.lo)
        if beta is None:
            beta = P.DECELERATION if model is None else model.deceleration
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
        # the position-limited speeds c (q_max − q) and c (q − q_min) as rows k ⊙ (q − bound),
        # k their q-derivatives
        self._k = np.stack([-c, c])
        self._bounds = np.stack([self.hi, self.lo])

    def evaluate(self, q, dq, order=1, along=None):
        h, d1, d2, d3 = _velocity_room(np.asarray(q, dtype=float), self._k, self._bounds, self.vmax,
                                       self.eps**2, order >= 2)
        if order < 2:
            return separable_derivatives(h, d1)
        return separable_derivatives(h, d1, d2, d3, along)


@numba.njit(cache=True)
def _velocity_room(q, k, bounds, V, eps2, second):
    r"""(h3, f′, f″, f‴) of :class:`VelocityRoom` per joint (f″, f‴ empty unless ``second``)
    from q (n,), the rows k (2, n) and bounds (2, n) of the position-limited speeds
    x = k (q − bound), the velocity limits V (n,) and ε².

    Both smooth minima 2 smin(V, x) = V + x − √((V − x)² + ε²) (rows A, B) with their
    q-derivatives k (1 + d/s), −k² ε²/s³ and −3 k³ ε² d/s⁵ (d = V − x, s the root); then
    per joint f = N/D, N = A − B, D = A + B, differentiated from f D = N: h3's term is f²/4,
    its derivatives ½ f f′, ½ (f′² + f f″) and ½ (3 f′ f″ + f f‴). Compiled: a few dozen
    operations on vectors of n entries, where numpy's per-call overhead outweighs the
    arithmetic at every control step; tests/test_joint_limits.py checks it against its
    numpy form."""
    n = q.shape[0]
    d1 = np.empty(n)
    d2 = np.empty(n if second else 0)
    d3 = np.empty(n if second else 0)
    Y = np.empty((4, 2))  # per row: the smooth minimum and its three derivatives
    total = 0.0
    for i in range(n):
        for r in range(2):
            kr = k[r, i]
            x = kr * (q[i] - bounds[r, i])
            d = V[i] - x
            s = np.sqrt(d * d + eps2)
            Y[0, r] = V[i] + x - s
            Y[1, r] = kr * (1 + d / s)
            if second:
                s2 = s * s
                Y[2, r] = -eps2 * kr * kr / (s2 * s)
                Y[3, r] = -3 * eps2 * kr * kr * kr * d / (s2 * s2 * s)
        N, D = Y[0, 0] - Y[0, 1], Y[0, 0] + Y[0, 1]
        N1, D1 = Y[1, 0] - Y[1, 1], Y[1, 0] + Y[1, 1]
        f = N / D
        f1 = (N1 - f * D1) / D
        total += f * f
        d1[i] = 0.5 * f * f1
        if second:
            N2, D2 = Y[2, 0] - Y[2, 1], Y[2, 0] + Y[2, 1]
            N3, D3 = Y[3, 0] - Y[3, 1], Y[3, 0] + Y[3, 1]
            f2 = (N2 - 2 * f1 * D1 - f * D2) / D
            f3 = (N3 - 3 * f2 * D1 - 3 * f1 * D2 - f * D3) / D
            d2[i] = 0.5 * (f1 * f1 + f * f2)
            d3[i] = 0.5 * (3 * f1 * f2 + f * f3)
    return 0.25 * total, d1, d2, d3
