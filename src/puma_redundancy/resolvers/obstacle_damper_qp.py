r"""Beyond the thesis: a velocity damper on the link–obstacle distances, as inequality rows
of chapter III's acceleration QP (:class:`~.qp.AccelerationQP`), so that one QP handles
the joint limits, the torque limits and the obstacle together.

**Velocity damper** (Faverjon & Tournassoud 1987), in the form of mink's
``CollisionAvoidanceLimit`` (−n̂ᵀJ Δq ≤ gain (d − d_min) per step of dt, i.e. a rate
bound ξ = gain/dt; mink 1.3, ``mink/limits/collision_avoidance_limit.py``): for each link i
whose clearance dᵢ (the link distance of :func:`..criteria.obstacle_penalty.obstacle_distance`:
without ``robot`` the capsule model, on the planar arm MuJoCo's capsule–cylinder distance,
:func:`..numerics.distance.euclidean` minus the radii, exact with its Hessian; told the
``robot``, the collision model's distance of its plant link geoms, :mod:`..numerics.collision`) is below the influence distance d_inf (default d_s + 40 mm),

    ḋᵢ ≥ −ξ (dᵢ − d_s),    ḋᵢ = n̂ᵢᵀ J_w,ᵢ q̇ = ∇dᵢ · q̇,

n̂ᵢ the normal from the obstacle to the witness point on the link (on the planar arm:
from the centre to the critical point λ* of the link's axis) and J_w,ᵢ that point's Jacobian: the link may approach the obstacle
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
(:class:`~..numerics.qp_backend.TaskRelaxingQP`), so the arm keeps its clearance and gives the
task up (diagnostic ``relaxed`` = 1, the tracking error grows) instead of colliding.
Only if the relaxed QP is infeasible too does the QP's fallback drop the damper rows
(``fallback`` = 2).
"""

from __future__ import annotations

import numpy as np

from ..criteria.obstacle_penalty import (DEFAULT_OBSTACLE, SAFETY_DISTANCE, check_distances, check_gain,
                                         obstacle_distance, parse_obstacle)
from ..numerics.distance import below
from ..numerics.qp_backend import SLACK_WEIGHT
from ..robot import puma560 as P
from .resolver import register_resolver
from .qp import POSTURE_DAMPING, POSTURE_STIFFNESS, AccelerationQP


class ObstacleDamper:
    """Velocity-damper rows G q̈ ≤ h for :class:`~.qp.AccelerationQP` (module doc).

    Args:
        obstacle: {"center": task coordinates [m], "radius": m}, or None (no rows).
        safety_distance: d_s [m]; influence_distance: d_inf [m] (rows only below it;
            default d_s + 40 mm, the penalties' band); rate: ξ [1/s] (None: the task's
            Kp/Kv); damping: k_v [1/s] (None: the task's Kv); link_radius: capsule radius
            per link [m] (the capsule model); robot: the robot whose plant geoms the
            collision model measures (a registered name or a robot file; None: the
            capsule model).
    """

    def __init__(self, obstacle=DEFAULT_OBSTACLE, safety_distance=SAFETY_DISTANCE, influence_distance=None,
                 rate=None, damping=None, link_radius=P.LINK_RADIUS, robot=None):
        self.obstacle = None if obstacle is None else parse_obstacle(obstacle)
        self.robot = robot
        self.safety_distance, self.influence_distance = check_distances(safety_distance, "influence_distance",
                                                                        influence_distance)
        self.rate = None if rate is None else check_gain("rate", rate, positive=True)
        self.damping = None if damping is None else check_gain("damping", damping, positive=True)
        self.link_radius = link_radius
        self.distance = None
        self._last = None

    def reset(self, model, q0):
        n = model.nq
        self._no_rows = (np.zeros((0, n)), np.zeros(0))  # read-only, shared by the steps without a row
        for a in self._no_rows:
            a.flags.writeable = False
        #: (kin, every link's clearance [m], or None where no link is within the influence
        #: distance, the smallest clearance [m]) of the last :meth:`rows` call: the clearance
        #: diagnostic of the same step
        self._last = None
        if self.obstacle is not None:
            self.distance = obstacle_distance(model, self.obstacle, self.robot, self.link_radius)
            self._influence = [self.influence_distance] * self.distance.links

    def _minima(self, q, dq=None):
        """(the links' :class:`..numerics.distance.Clearances`, with their gradients and
        q̇ᵀ Hess q̇ where the joint rates ``dq`` are given, every clearance dᵢ [m])."""
        m = self.distance(q, dq, 0 if dq is None else 1, rates_for=self._within_influence)
        return m, m.value

    def _within_influence(self, values) -> list:
        """The links whose clearance in ``values`` (a list [m]) is below the influence
        distance, or NaN (:func:`..numerics.distance.below`): the rows of the QP."""
        return below(values, self._influence)

    def clearances(self, kin) -> np.ndarray:
        """Every link's clearance dᵢ [m] at the state of ``kin`` (the ones :meth:`rows`
        computed for this ``kin`` when it has)."""
        if self._last is not None and self._last[0] is kin and self._last[1] is not None:
            return self._last[1]
        return self._minima(kin.q)[1]

    def smallest_clearance(self, kin) -> float:
        """The smallest link clearance [m] at the state of ``kin`` (the one :meth:`rows`
        found for this ``kin`` when it has)."""
        if self._last is not None and self._last[0] is kin:
            return self._last[2]
        return self.distance.nearest(kin.q)[1]

    def rows(self, kin, task):
        """(G, h): one row per link within the influence distance, G = −∇dᵢᵀ and
        h = q̇ᵀ Hess dᵢ q̇ + k_v (ḋᵢ + ξ (dᵢ − d_s)) (module doc)."""
        if self.obstacle is None:
            return self._no_rows
        dq = kin.dq
        _, nearest = self.distance.nearest(kin.q)
        if not nearest < self.influence_distance:  # no row: the other links' distances not read
            self._last = (kin, None, nearest)
            return self._no_rows
        m, clear = self._minima(kin.q, dq)
        self._last = (kin, clear, nearest)
        active = self._within_influence(clear.tolist()) if m.rows is None else m.rows
        if not active:
            return self._no_rows
        xi = task.kp_velocity if self.rate is None else self.rate
        kv = task.kv if self.damping is None else self.damping
        grad = m.gradient[active]
        curvature = m.curvature[active]  # q̇ᵀ Hess dᵢ q̇, J̇_w q̇ along the normal
        return -grad, curvature + kv * (grad @ dq + xi * (clear[active] - self.safety_distance))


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
        # the QP's diagnostics are a fresh dict of this call (AccelerationQP._diag): completed in place
        damper = self.damper
        out.diagnostics["clearance"] = (np.inf if damper.obstacle is None
                                        else damper.smallest_clearance(kin))
        return out


@register_resolver("obstacle_damper_qp")
def obstacle_damper_qp(obstacle=DEFAULT_OBSTACLE, safety_distance=SAFETY_DISTANCE, influence_distance=None,
                       rate=None, damping=None, ddq_max=None, posture_stiffness=POSTURE_STIFFNESS,
                       posture_damping=POSTURE_DAMPING, torque_limits=True, slack_weight=SLACK_WEIGHT,
                       backend="proxsuite", link_radius=P.LINK_RADIUS, robot=None):
    """Acceleration QP (task, joint bounds, torque limits) + obstacle velocity damper."""
    damper = ObstacleDamper(obstacle, safety_distance, influence_distance, rate, damping, link_radius, robot)
    return ObstacleDamperQP(damper, ddq_max=ddq_max, posture_stiffness=posture_stiffness,
                            damping=posture_damping, torque_limits=torque_limits, slack_weight=slack_weight,
                            backend=backend)
