r"""Obstacle avoidance by self-motion of an anti-collision function (the thesis, ch. V).

Both resolvers are told where the obstacle is by their ``obstacle`` parameter
({"center": task coordinates [m], "radius": m}, or None for no obstacle; the scenario
layer passes the scenario's obstacle, see :func:`..app.scenarios.core.resolve_params`).
Without ``robot`` the obstacle is a ball measured by the capsule model of the arm (the
planar arm's cylinder, exactly); told the ``robot`` (the scenario layer does for a 3-D
obstacle), a 3-D obstacle of any shape ("shape", "size", "quat") is measured on the
robot's plant geoms by the collision model (:func:`..criteria.obstacle_penalty.obstacle_criterion`),
which gives first-order quantities only: gradient projection works on it, the extended
Jacobian (which needs the criterion's Hessian) refuses it.

* **gradient projection** (Liégeois 1977) of the anti-collision function
  h = h0 + Σ ρᵢ P(Dᵢ) (:mod:`..criteria.obstacle_penalty`), h0 = ½ q̇ᵀq̇:

      q̈ = J⁺(w − J̇q̇) + (I − J⁺J)(−k_h ∇_q Σ ρᵢ P(Dᵢ) − k_d q̇),

  the −k_d q̇ being the gradient of h0 in q̇ (it damps the self-motion);
* **extended Jacobian** (Baillieul 1985, :mod:`.extended_jacobian`) of
  h = ½ k_0 |q − q_p|² + Σ ρᵢ P(Dᵢ): the extended Jacobian needs a criterion of q
  whose optimality condition Nᵀ∇h = 0 exists everywhere, which a penalty that vanishes
  away from the obstacle cannot give alone; the posture term (:mod:`..criteria.posture`,
  q_p the run's start configuration by default) makes the arm, away from the obstacle,
  stay at the point of each self-motion fibre nearest the start posture.

The task-priority method with the critical point's escape velocity is
:mod:`.task_priority`. What each does when the obstacle cannot be avoided without
leaving the path (it sits on the circle): both keep the task (the self-motion never
moves the tool), so the link meets the cylinder and the plant's contact forces push the
tool off the path; the metrics report contact steps and the tracking error. Only the QP
of :mod:`.obstacle_damper_qp` gives the task up to keep the clearance.
"""

from __future__ import annotations

import numba
import numpy as np

from ..criteria.criterion_sum import CriterionSum
from ..criteria.obstacle_penalty import (BAND, DEFAULT_OBSTACLE, SAFETY_DISTANCE, ObstacleAvoidance,
                                         capsule_penalty, check_gain, check_penalty_params, obstacle_criterion,
                                         parse_obstacle)
from ..criteria.posture import Posture, add_posture
from ..errors import InvalidParameter
from ..numerics.distance import smallest
from ..numerics.kinematic_derivatives import chain_inputs
from ..robot import puma560 as P
from .resolver import Resolver, ResolverOutput, register_resolver
from .extended_jacobian import COND_MAX, GUARD_BAND, ExtendedJacobian, extended_kernel
from .singularity_gradient_projection import damped_acceleration

#: Gradient-projection gains k_h [1/s²] on ∇Σρ P (ρ = 1, D normalised) and k_d [1/s] on
#: q̇. Along the self-motion the bounded penalty is a spring of stiffness
#: K = k_h P″ (N̂ᵀ∇D)², N̂ the unit null vector; on the obstacle_pinv circle the forearm's
#: and last link's |N̂ᵀ∇D| ≈ 1–2.6 rad⁻¹ near the approach, so K ≈ 120–810 s⁻²
#: (ωn ≈ 11–28 rad/s, at most the task's 20 rad/s give or take, far below the 1 kHz loop)
#: and k_d = 40 1/s damps it at ζ ≈ 0.7–1.8. Measured: the links enter at most 40 % of the
#: 40 mm band (minimum clearance 58.9 mm). A stiffer k_h (≥ 100) makes the wrist exceed
#: its 2 rad/s on some placements, a softer one (≤ 30) lets links below d_s on others.
GP_GAIN = 60.0
GP_DAMPING = 40.0

#: Extended-Jacobian posture weight k_0 (h0 = ½ k_0 |q − q_p|², [1/rad²] for a
#: dimensionless h): 0.1 gives h0 = 0.05 at 1 rad from the posture, the internal
#: penalty's value at D = −20 (d ≈ 4.6 D_s, far from the obstacle), while near the
#: obstacle (d ≤ 1.4 D_s) the penalty is ≥ 1: the penalty decides near the obstacle,
#: the posture elsewhere.
EJ_POSTURE_WEIGHT = 0.1


class ObstacleGradientProjection(Resolver):
    """q̈ = J⁺(w − J̇q̇) + (I − J⁺J)(−k_h ∇Σρ P(D) − k_d q̇) (module doc).

    Args:
        obstacle: {"center", "radius"} or None; distance: "pseudo", "euclidean" (to the
        links' supporting lines, the thesis's) or "euclidean_segment" (the only one of a
        3-D obstacle);
        penalty: "external", "internal" or "bounded_external"; safety_distance: d_s [m];
        band: [m] (bounded penalty); weight: ρ; gain: k_h [1/s²]; damping: k_d [1/s];
        link_radius: capsule radius per link [m] (the capsule model); robot: the robot whose
        plant geoms the collision model measures (a registered name or a robot file;
        None: the capsule model).
    """

    def __init__(self, obstacle=DEFAULT_OBSTACLE, distance="pseudo", penalty="bounded_external",
                 safety_distance=SAFETY_DISTANCE, band=BAND, weight=1.0, gain=GP_GAIN, damping=GP_DAMPING,
                 link_radius=P.LINK_RADIUS, robot=None):
        self.obstacle = None if obstacle is None else parse_obstacle(obstacle)
        self.robot = robot
        self.criterion_params = {**check_penalty_params(penalty, distance, safety_distance, band, weight),
                                 "link_radius": link_radius}
        self.gain, self.damping = check_gain("gain", gain), check_gain("damping", damping)
        self.criterion = None

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criterion = obstacle_criterion(model, self.obstacle, self.robot, **self.criterion_params)

    def diagnostic_names(self):
        return ("h", "clearance")

    def solve(self, kin, task):
        ev = self.criterion.evaluate(kin.q, kin.dq)
        ddq = damped_acceleration(kin, task, ev.gradient, -self.gain, self.damping)
        return ResolverOutput(ddq, {"h": ev.value, "clearance": smallest(ev.clearance.tolist())})


@numba.njit(cache=True)
def _obstacle_extended_kernel(chain, minors, J, dJdq, q, dq, w, kp, kv, posture, origins, capsules, clearance):
    """(h, out, cond, status, ‖g‖) of the extended Jacobian
    (``..extended_jacobian.extended_kernel``) of h = ½ k_0 |q − q_p|² + Σ ρ P(D) in one
    compiled call, ``chain`` the tuple (J6, R, axes, C) of
    :func:`..numerics.kinematic_derivatives.chain_inputs`: the penalty with its Hessian
    and the Hessian's rate along q̇ by :func:`..criteria.obstacle_penalty.capsule_penalty`
    on the arm's pose (the joint origins and the tool point ``origins`` of
    :meth:`..numerics.distance.ArmLinks.origins`, (3,) each, and the joint axes, J6's
    angular rows), its ``capsules`` constants, the clearances [m] into ``clearance``; the
    posture's value and gradient added by :func:`..criteria.posture.add_posture` and its
    constant Hessian (``posture`` is :attr:`..criteria.posture.Posture.kernel_arguments`,
    (q_p, k_0, Hess h0); its rate is zero), then the extended system. The criterion's laws
    are those of its criterion objects; from Python the two criteria, their sum and the
    extended system are some dozen calls and small arrays a step, whose overhead is as
    large as the arithmetic."""
    n = q.shape[0]
    J6, R, axes, C = chain
    q_p, k0, posture_hessian = posture
    points = np.empty((len(origins), 3))
    for j in range(len(origins)):
        for c in range(3):
            points[j, c] = origins[j][c]
    grad, hess, rate = np.empty(n), np.empty((n, n)), np.empty((n, n))
    h = capsule_penalty(points, J6[3:], capsules, clearance, dq, grad, hess, rate)
    h += add_posture(q, q_p, k0, grad)
    for i in range(n):
        for k in range(n):
            hess[i, k] += posture_hessian[i, k]
    out, cond, status, gnorm = extended_kernel(J6, R, axes, C, minors, J, dJdq, grad, hess, rate, dq, w, kp, kv,
                                                COND_MAX, GUARD_BAND)
    return h, out, cond, status, gnorm


class ObstacleExtendedJacobian(ExtendedJacobian):
    """Extended Jacobian of h = ½ k_0 |q − q_p|² + Σ ρ P(D) (module doc): it provides the
    criterion (:meth:`_criterion`), takes its step in one compiled call
    (:func:`_obstacle_extended_kernel`, on the capsule model) and adds the smallest
    clearance to the diagnostics.

    Args: as :class:`ObstacleGradientProjection`, plus method ("minors" or "split"),
    posture q_p [deg] (None: the run's start configuration), posture_weight k_0, and the
    g-row gains kp_g, kv_g of :class:`ExtendedJacobian`.
    """

    def __init__(self, obstacle=DEFAULT_OBSTACLE, distance="pseudo", penalty="internal",
                 safety_distance=SAFETY_DISTANCE, band=BAND, weight=1.0, method="minors", posture=None,
                 posture_weight=EJ_POSTURE_WEIGHT, kp_g=None, kv_g=None, link_radius=P.LINK_RADIUS, robot=None):
        super().__init__(method, "joint_position_norm", kp_g, kv_g)
        self.obstacle = None if obstacle is None else parse_obstacle(obstacle)
        if self.obstacle is not None and robot is not None:
            raise InvalidParameter("obstacle_extended_jacobian needs the anti-collision criterion's Hessian, which "
                                   "the collision distances of a robot's geoms do not give; valid: robot null (the "
                                   "capsule model), or obstacle_gradient_projection, obstacle_task_priority, "
                                   "obstacle_damper_qp")
        self.criterion_params = {**check_penalty_params(penalty, distance, safety_distance, band, weight),
                                 "link_radius": link_radius}
        if posture is not None:
            given = posture
            posture = np.deg2rad(np.asarray(posture, dtype=float))
            if posture.ndim != 1 or not np.all(np.isfinite(posture)):
                raise InvalidParameter(f"posture must be finite joint angles [deg] (one per joint) or null, "
                                       f"got {given!r}")
        self.posture = posture
        self.posture_weight = check_gain("posture_weight", posture_weight, positive=True)
        self.penalty = None

    def _criterion(self, model, q):
        """posture + penalty, the posture q_p the run's start q unless given."""
        posture = q if self.posture is None else self.posture
        if len(posture) != model.nq:
            raise InvalidParameter(f"posture must have {model.nq} joint angles [deg], got {len(posture)}")
        return CriterionSum(Posture(posture, self.posture_weight),
                            obstacle_criterion(model, self.obstacle, **self.criterion_params))

    def reset(self, model, q0):
        super().reset(model, q0)
        #: the penalty term of the criterion
        self.penalty = self.criterion.terms[1]
        #: every link's clearance [m] at the last step's q (the compiled call fills it; +inf
        #: without an obstacle): the clearance diagnostic
        self.clearance = self.penalty.clearances(np.asarray(q0, dtype=float))

    def diagnostic_names(self):
        return (*super().diagnostic_names(), "clearance")

    def _extended(self, kin, w, kp, kv):
        """The step of :meth:`ExtendedJacobian._extended` in one compiled call on the capsule
        model (without an obstacle, the posture alone: the parent's)."""
        if not isinstance(self.penalty, ObstacleAvoidance):
            return super()._extended(kin, w, kp, kv)
        return _obstacle_extended_kernel(chain_inputs(self.model, kin.q, kin), self.method == "minors", kin.J,
                                         kin.dJdq, kin.q, kin.dq, w, float(kp), float(kv),
                                         self.criterion.terms[0].kernel_arguments, self.penalty.links.origins(kin.q),
                                         self.penalty.capsules, self.clearance)

    def _diagnostics(self, kin, h, gnorm, cond, fallback):
        out = super()._diagnostics(kin, h, gnorm, cond, fallback)
        out["clearance"] = smallest(self.clearance.tolist())
        return out


@register_resolver("obstacle_gradient_projection")
def obstacle_gradient_projection(obstacle=DEFAULT_OBSTACLE, distance="pseudo", penalty="bounded_external",
                                 safety_distance=SAFETY_DISTANCE, band=BAND, weight=1.0, gain=GP_GAIN,
                                 damping=GP_DAMPING, link_radius=P.LINK_RADIUS, robot=None):
    """Gradient projection of the anti-collision function (the thesis, ch. V)."""
    return ObstacleGradientProjection(obstacle, distance, penalty, safety_distance, band, weight, gain,
                                      damping, link_radius, robot)


@register_resolver("obstacle_extended_jacobian")
def obstacle_extended_jacobian(obstacle=DEFAULT_OBSTACLE, distance="pseudo", penalty="internal",
                               safety_distance=SAFETY_DISTANCE, band=BAND, weight=1.0, method="minors",
                               posture=None, posture_weight=EJ_POSTURE_WEIGHT, kp_g=None, kv_g=None,
                               link_radius=P.LINK_RADIUS, robot=None):
    """Extended Jacobian of posture + anti-collision function (the thesis, ch. V)."""
    return ObstacleExtendedJacobian(obstacle, distance, penalty, safety_distance, band, weight, method,
                                    posture, posture_weight, kp_g, kv_g, link_radius, robot)
