r"""Beyond the thesis: a velocity damper on the link–obstacle distances, as inequality rows
of chapter III's acceleration QP (:class:`~.qp.AccelerationQP`), so that one QP handles
the joint limits, the torque limits and the obstacle together.

**Velocity damper** (Faverjon & Tournassoud 1987), in the form of mink's
``CollisionAvoidanceLimit`` (−n̂ᵀJ Δq ≤ gain (d − d_min) per step of dt, i.e. a rate
bound ξ = gain/dt; mink 1.3, ``mink/limits/collision_avoidance_limit.py``): for each link i
whose clearance dᵢ (MuJoCo's capsule–cylinder distance, :func:`..distance.euclidean`
minus the radii) is below the influence distance d_inf (default d_s + 40 mm),

    ḋᵢ ≥ −ξ (dᵢ − d_s),    ḋᵢ = n̂ᵢᵀ J_w,ᵢ q̇ = ∇dᵢ · q̇,

n̂ᵢ the normal from the obstacle centre to the witness point on the link's axis (the
critical point λ*) and J_w,ᵢ that point's Jacobian: the link may approach the obstacle
only at a rate that vanishes at the safety distance d_s.

**At the acceleration level** the QP's variable is q̈, so the damper is imposed through
the rate it bounds, like the task's own first-order law (Kp/Kv): the distance
acceleration must drive ḋ back above the damper's bound at rate k_v,

    d̈ᵢ = ∇dᵢ · q̈ + q̇ᵀ Hess dᵢ q̇ ≥ k_v (−ξ (dᵢ − d_s) − ḋᵢ),

a second-order damper d̈ + k_v ḋ + k_v ξ (d − d_s) ≥ 0 on the distance (with the task's
k_v = 40 1/s and ξ = Kp/Kv = 10 1/s: ωn = 20 rad/s, critically damped), one row
G q̈ ≤ h per active link with G = −∇dᵢᵀ and h = q̇ᵀ Hess dᵢ q̇ + k_v (ḋᵢ + ξ (dᵢ − d_s)).

What it does when the obstacle cannot be avoided without leaving the path (it sits on
the circle): the damper rows are hard and the task equality is relaxed first
(:class:`~..qp_solver.TaskRelaxingQP`), so the arm keeps its clearance and gives the
task up (diagnostic ``relaxed`` = 1, the tracking error grows) instead of colliding.
Only if the relaxed QP is infeasible too does the QP's fallback drop the damper rows
(``fallback`` = 2).
"""

from __future__ import annotations

import numpy as np

from ..criteria.obstacle_penalty import DEFAULT_OBSTACLE, SAFETY_DISTANCE
from ..numerics.distance import PlanarLinks, PlanarQuadratic, euclidean
from ..numerics.qp_backend import SLACK_WEIGHT
from .base import register_resolver
from .obstacle_avoidance import _as_obstacle, _distances, _gain
from .qp import POSTURE_DAMPING, POSTURE_STIFFNESS, AccelerationQP


#: No damper rows on the planar arm: (G (0, 3), h (0,)), read-only, built once.
_NO_ROWS = (np.zeros((0, 3)), np.zeros(0))
for _a in _NO_ROWS:
    _a.flags.writeable = False


class ObstacleDamper:
    """Velocity-damper rows G q̈ ≤ h for :class:`~.qp.AccelerationQP` (module doc).

    Args:
        obstacle: {"center": [x, z] m, "radius": m}, or None (no rows).
        safety_distance: d_s [m]; influence_distance: d_inf [m] (rows only below it;
            default d_s + 40 mm, the penalties' band); rate: ξ [1/s] (None: the task's
            Kp/Kv); damping: k_v [1/s] (None: the task's Kv).
    """

    def __init__(self, obstacle=DEFAULT_OBSTACLE, safety_distance=SAFETY_DISTANCE, influence_distance=None,
                 rate=None, damping=None):
        self.obstacle = None if obstacle is None else _as_obstacle(obstacle)
        self.safety_distance, self.influence_distance = _distances(safety_distance, "influence_distance",
                                                                   influence_distance)
        self.rate = None if rate is None else _gain("rate", rate, positive=True)
        self.damping = None if damping is None else _gain("damping", damping, positive=True)
        self.links = None
        self._last = None  # (kin, clearances) of the last rows() call

    def reset(self, model, q0):
        self.links = PlanarLinks(model)
        self._last = None  # (kin, clearances) of the last rows() call
        if self.obstacle is not None:
            self._sq = PlanarQuadratic.squared_distance(self.obstacle["center"])
            self._surface = (self.links.radii + self.obstacle["radius"]).tolist()  # clearance = d − rᵢ − r

    def distances(self, q, hessian: bool = False):
        """(clearance dᵢ [m] (n,), ∇dᵢ (n, nq), Hess dᵢ (n, nq, nq) or None) of every link."""
        at = self.links.at(q, hessian)
        m = euclidean(at, self.obstacle["center"], hessian)
        return m.value - at.radius - self.obstacle["radius"], m.gradient, m.hessian

    def clearances(self, kin) -> list[float]:
        """Every link's clearance dᵢ [m] at the state of ``kin`` (floats; the one :meth:`rows`
        computed for this ``kin`` when it has)."""
        if self._last is not None and self._last[0] is kin:
            return self._last[1]
        return self._sq.link_clearances(self.links.points_at(kin.q, kin), self._surface)

    def rows(self, kin, task):
        n = len(kin.q)
        if self.obstacle is None:
            return np.zeros((0, n)), np.zeros(0)
        if n == 3:
            return self._rows_planar(kin, task)
        d, grad, hess = self.distances(kin.q, hessian=True)
        active = d < self.influence_distance
        if not np.any(active):
            return np.zeros((0, n)), np.zeros(0)
        xi = task.kp_velocity if self.rate is None else self.rate
        kv = task.kv if self.damping is None else self.damping
        d, grad, hess = d[active], grad[active], hess[active]
        rate = grad @ kin.dq
        curvature = np.einsum("q,kqr,r->k", kin.dq, hess, kin.dq)  # J̇_w q̇ along the normal
        return -grad, curvature + kv * (rate + xi * (d - self.safety_distance))

    def _rows_planar(self, kin, task):
        """:meth:`rows` in Python floats, with q̇ᵀ Hess dᵢ q̇ from
        :meth:`..distance.PlanarQuadratic.link_minimum_along` (no Hessian formed; the array
        form cost ≈ 110 µs per control step, this one ≈ 6 µs)."""
        links, sq = self.links, self._sq
        points = links.points_at(kin.q, kin)
        clear = sq.link_clearances(points, self._surface)
        self._last = (kin, clear)
        if min(clear) >= self.influence_distance:  # the common case, no row (≈ 0.3 µs less)
            return _NO_ROWS
        active = [i for i, d in enumerate(clear) if d < self.influence_distance]
        if not active:
            return _NO_ROWS
        xi = task.kp_velocity if self.rate is None else self.rate
        kv = task.kv if self.damping is None else self.damping
        dq = kin.dq.tolist()
        G, h = [], []
        for i in active:
            grad, curv = sq.link_distance_along(points, links.sign_list, i, dq)
            rate = grad[0] * dq[0] + grad[1] * dq[1] + grad[2] * dq[2]
            G.append([-v for v in grad])
            h.append(curv + kv * (rate + xi * (clear[i] - self.safety_distance)))
        return np.array(G), np.array(h)


class ObstacleDamperQP(AccelerationQP):
    """Chapter III's acceleration QP with the obstacle damper rows; its diagnostics add the
    controller's smallest clearance [m]."""

    def __init__(self, damper: ObstacleDamper, **qp_params):
        super().__init__(extra_constraints=[damper], **qp_params)
        self.damper = damper

    def diagnostic_names(self):
        return (*super().diagnostic_names(), "clearance")

    def solve(self, kin, task):
        out = super().solve(kin, task)
        # the QP's diagnostics are a fresh dict of this call (AccelerationQP._diag): completed
        # in place, not copied into a second output (≈ 0.6 µs per step)
        damper = self.damper
        out.diagnostics["clearance"] = np.inf if damper.obstacle is None else min(damper.clearances(kin))
        return out


@register_resolver("obstacle_damper_qp")
def obstacle_damper_qp(obstacle=DEFAULT_OBSTACLE, safety_distance=SAFETY_DISTANCE, influence_distance=None,
                       rate=None, damping=None, ddq_max=None, posture_stiffness=POSTURE_STIFFNESS,
                       posture_damping=POSTURE_DAMPING, torque_limits=True, slack_weight=SLACK_WEIGHT,
                       backend="proxsuite"):
    """Acceleration QP (task, joint bounds, torque limits) + obstacle velocity damper."""
    damper = ObstacleDamper(obstacle, safety_distance, influence_distance, rate, damping)
    return ObstacleDamperQP(damper, ddq_max=ddq_max, posture_stiffness=posture_stiffness,
                            damping=posture_damping, torque_limits=torque_limits, slack_weight=slack_weight,
                            backend=backend)
