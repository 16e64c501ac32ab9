r"""Obstacle avoidance by task priority (Nakamura, Hanafusa & Yoshikawa 1987) with the
escape velocity of the critical point (Maciejewski & Klein 1985; the thesis, ch. V).

The thesis's velocity-level law

    q̇ = J⁺ẋ + α_h (J_o P)⁺ (ẋ_o − J_o J⁺ẋ),   P = I − J⁺J,

is realised in the computed-torque loop at the acceleration level, the secondary task
being the critical point's clearance d tracking the escape velocity ẋ_o:

    q̈₁ = J⁺(w − J̇q̇) − k_d P q̇,
    q̈  = q̈₁ + α α_h (J_o P)⁺ (d̈_cmd − J̇_o q̇ − J_o q̈₁),   d̈_cmd = k_o (ẋ_o − ḋ),

J_o = ∇d = n̂ᵀ J_c the rate of the clearance (n̂ from the obstacle to the critical
point, J_c its Jacobian), J̇_o q̇ = q̇ᵀ Hess d q̇, ẋ_o = k_e (d_a − d), d the
MuJoCo-equivalent clearance (:func:`..criteria.obstacle_penalty.obstacle_distance`: the
capsule model, exact on the planar arm, or, told the ``robot``, the collision model's
distance of its plant link geoms, :mod:`..numerics.collision`), α_h a C¹ activation, 1 below
the safety distance d_s and 0 above the activation distance d_a, and α the thesis's gain
on the secondary term (its eq. 5.14; ``alpha``, default 1: the secondary task realised
exactly where it is fully active, the thesis gives no value). With α_h = 1 the
clearance obeys d̈ + k_o ḋ + k_o k_e (d − d_a) = 0 whatever the task does; in between,
d̈ = (1 − α_h) d̈_task + α_h d̈_cmd. Version 1 takes the critical point among the joints
the self-motion moves (every joint origin after the first link's start: elbow and wrist
on the planar PUMA; the capsule model only), version 2 anywhere on the links (λ*, or the
link geoms' witness points). (J_o P)⁺ is the damped
inverse (J_o P)ᵀ/(|J_o P|² + μ²) (Nakamura's singularity-robust inverse), finite where
the self-motion cannot change the clearance; (J_o P)ᵀ = P J_o is J_o's null-space part.

Why not the velocity-level law itself, embedded as q̈ = (q̇⁺ − q̇)/Δt
(:class:`.resolver.VelocityResolver`): when the critical point jumps from one link to
another, J_o jumps and so does q̇⁺, which that embedding turns into a one-step
acceleration impulse. Measured on the obstacle_pinv circle with the same escape law
(k_e = 5 1/s): version 2 commands 334 / 241 / 120 N m and saturates on 14 steps (tracking
0.21 mm); version 1 tracks to 0.045 mm. At the acceleration level a jump of J_o only
steps q̈ (0.010 and 0.008 mm, no saturation).

When the obstacle cannot be avoided without leaving the path (it sits on the circle)
the task is kept (the self-motion never moves the tool), so the link meets the cylinder;
the metrics report contact steps and the tracking error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..criteria.obstacle_penalty import (DEFAULT_OBSTACLE, SAFETY_DISTANCE, check_distances, check_gain,
                                         obstacle_distance, parse_obstacle)
from ..errors import InvalidParameter
from ..numerics.distance import nearest_element, smallest
from ..numerics.linalg import null_component
from ..robot import puma560 as P
from .resolver import Resolver, ResolverOutput, register_resolver
from .obstacle_avoidance import GP_DAMPING
from .singularity_gradient_projection import damped_acceleration

#: Task-priority escape law: the critical point's clearance d is driven by the escape
#: velocity ẋ_o = k_e (d_a − d) through d̈ = k_o (ẋ_o − ḋ), i.e. d̈ + k_o ḋ + k_o k_e (d − d_a)
#: = 0 while active: k_e = 5 1/s and k_o = 20 1/s make it critically damped at 10 rad/s,
#: half the task's bandwidth (a stiffer escape, k_e = 10 and k_o = 40, whips the wrist
#: past 2 rad/s when the critical point jumps between links). d_a = d_s + 40 mm (the
#: penalties' band). μ = 0.02 m/rad in (J_o P)⁺ = (J_o P)ᵀ/(|J_o P|² + μ²): while the escape
#: is active on the obstacle_pinv circle |J_o P| = 0.014–0.13 m/rad (median 0.055) for the
#: links, 0.12–0.13 for the joints; μ leaves the median case within 12 % of the exact
#: inverse and caps the gain at 1/(2μ) = 25 rad/m where the self-motion can hardly move
#: the critical point (|J_o P| → 0), which would otherwise whip the wrist.
TP_ESCAPE_GAIN = 5.0
TP_ESCAPE_DAMPING = 20.0
TP_SR_DAMPING = 0.02
#: The thesis's gain α on the secondary term (eq. 5.14; no value given there): 1, the
#: secondary task's acceleration realised in full where the escape is fully active.
TP_ALPHA = 1.0

CRITICAL_POINTS = ("joints", "links")


def smoothstep(d: float, full: float, zero: float) -> float:
    """1 for d ≤ full, 0 for d ≥ zero, the C¹ cubic 3s² − 2s³ between (s = (zero − d)/(zero − full))."""
    if d <= full:
        return 1.0
    if d >= zero:
        return 0.0
    s = (zero - d) / (zero - full)
    return s * s * (3.0 - 2.0 * s)


@dataclass(frozen=True)
class CriticalPoint:
    """The critical point at one state.

    Attributes:
        clearance: d [m]; index: its link (version 2) or joint (version 1, 0 = the first
            joint the self-motion moves); link_clearances: every link's clearance [m] (n,);
        gradient: ∇d (n,) [m/rad]; curvature: q̇ᵀ Hess d q̇ [m/s²] (None where not asked).
    """

    clearance: float
    index: int
    link_clearances: np.ndarray
    gradient: np.ndarray | None = None
    curvature: float | None = None


class ObstacleTaskPriority(Resolver):
    """Task priority with the critical point's escape velocity, at the acceleration level:
    q̈ = q̈₁ + α_h (J_o P)⁺ (d̈_cmd − J̇_o q̇ − J_o q̈₁) (module doc).

    Args:
        critical: "joints" (version 1: the joints the self-motion moves) or "links" (version 2).
        obstacle: {"center", "radius"} or None; safety_distance: d_s [m] (α_h = 1 below it);
        activation_distance: d_a [m] (α_h = 0 above it; default d_s + 40 mm);
        escape_gain: k_e [1/s] (None: the task's kp/kv); escape_damping: k_o [1/s] (None:
        the task's kv); damping: k_d [1/s] of the self-motion; sr_damping: μ [m/rad];
        link_radius: capsule radius per link [m] (the capsule model);
        alpha: α ≥ 0, the thesis's gain on the secondary term (eq. 5.14) [1];
        robot: the robot whose plant geoms the collision model measures (a registered
        name or a robot file; None: the capsule model).
    """

    def __init__(self, critical="links", obstacle=DEFAULT_OBSTACLE, safety_distance=SAFETY_DISTANCE,
                 activation_distance=None, escape_gain=TP_ESCAPE_GAIN, escape_damping=TP_ESCAPE_DAMPING,
                 damping=GP_DAMPING, sr_damping=TP_SR_DAMPING, link_radius=P.LINK_RADIUS, alpha=TP_ALPHA,
                 robot=None):
        if critical not in CRITICAL_POINTS:
            raise InvalidParameter(f"unknown critical-point version {critical!r}; "
                                   f"valid: {', '.join(CRITICAL_POINTS)}")
        self.critical = critical
        self.obstacle = None if obstacle is None else parse_obstacle(obstacle)
        self.safety_distance, self.activation_distance = check_distances(
            safety_distance, "activation_distance", activation_distance)
        self.escape_gain = None if escape_gain is None else check_gain("escape_gain", escape_gain)
        self.escape_damping = None if escape_damping is None else check_gain("escape_damping", escape_damping)
        self.damping, self.sr_damping = check_gain("damping", damping), check_gain("sr_damping", sr_damping)
        self.link_radius = link_radius
        self.alpha = check_gain("alpha", alpha)
        self.robot = robot
        self.distance = None

    def reset(self, model, q0):
        super().reset(model, q0)
        self._no_gradient = np.zeros(model.nq)
        if self.obstacle is not None:
            #: the elements measured each step: the links, then (version 1) the joint origins
            #: the self-motion moves as points (after the first, without the tool point, which
            #: is the task); the critical candidates are the rows from ``_first`` on
            self.distance = obstacle_distance(model, self.obstacle, self.robot, self.link_radius,
                                              joints=self.critical == "joints")
            self._first = 0 if self.critical == "links" else self.distance.links

    def diagnostic_names(self):
        """clearance: the smallest link clearance [m]; critical_index: the critical point's
        link (version 2) or joint (version 1, 0 = the elbow on the planar PUMA); activation: α_h."""
        return ("clearance", "critical_index", "activation")

    def _critical(self, q, dq=None, within=np.inf):
        """(the elements' :class:`..numerics.distance.Clearances`, with their gradients and
        q̇ᵀ Hess q̇ where the joint rates ``dq`` are given and the critical point is nearer
        than ``within`` [m], d [m], the critical point's row in them, its index among the
        candidates, every link's clearance [m]). The critical point is found once: by the
        distance's ``rates_for`` call where it makes one, else from the clearances."""
        first, found = self._first, []

        def rows(values) -> list:  # the critical point's row where it is below within (NaN: not)
            found.append(nearest_element(values[first:]))
            i, d = found[0]
            return [first + i] if d < within else []

        m = self.distance(q, dq, 0 if dq is None else 1, rates_for=rows)
        i, d = found[0] if found else nearest_element(m.value[first:].tolist())
        return m, d, first + i, i, m.value[:self.distance.links]

    def critical_point(self, q, dq=None) -> CriticalPoint:
        """The critical point at (q, q̇): the point of the links (version 2) or the joint
        (version 1) nearest the obstacle's surface, with ∇d and q̇ᵀ Hess d q̇ where q̇ is given."""
        dq = None if dq is None else np.asarray(dq, dtype=float)
        m, d, row, i, clear = self._critical(q, dq)
        if dq is None:
            return CriticalPoint(d, i, clear)
        return CriticalPoint(d, i, clear, m.gradient[row], float(m.curvature[row]))

    def solve(self, kin, task):
        ddq = damped_acceleration(kin, task, self._no_gradient, 0.0, self.damping)  # q̈₁
        if self.obstacle is None:
            return ResolverOutput(ddq, {"clearance": np.inf, "critical_index": np.nan, "activation": 0.0})
        # the critical point's ∇d and q̇ᵀ Hess d q̇ only where the escape can act (d below the
        # activation distance, where a > 0)
        m, d, row, i, clear = self._critical(kin.q, kin.dq, self.activation_distance)
        a = smoothstep(d, self.safety_distance, self.activation_distance)
        if a > 0.0:  # the escape acts
            Jo, curv = m.gradient[row], m.curvature[row]
            ke = task.kp_velocity if self.escape_gain is None else self.escape_gain
            ko = task.kv if self.escape_damping is None else self.escape_damping
            escape = ke * (self.activation_distance - d)  # ẋ_o, the escape velocity [m/s]
            dd_cmd = ko * (escape - Jo @ kin.dq)  # d̈ that realises it
            A = null_component(kin.J, Jo)  # (J_o P)ᵀ
            ddq = ddq + (self.alpha * a * (dd_cmd - curv - Jo @ ddq) / (Jo @ A + self.sr_damping**2)) * A
        return ResolverOutput(ddq, {"clearance": smallest(clear.tolist()), "critical_index": float(i),
                                    "activation": a})


@register_resolver("obstacle_task_priority")
def obstacle_task_priority(critical="links", obstacle=DEFAULT_OBSTACLE, safety_distance=SAFETY_DISTANCE,
                           activation_distance=None, escape_gain=TP_ESCAPE_GAIN,
                           escape_damping=TP_ESCAPE_DAMPING, damping=GP_DAMPING, sr_damping=TP_SR_DAMPING,
                           link_radius=P.LINK_RADIUS, alpha=TP_ALPHA, robot=None):
    """Task priority with the critical point's escape velocity (Nakamura; Maciejewski & Klein)."""
    return ObstacleTaskPriority(critical, obstacle, safety_distance, activation_distance, escape_gain,
                                escape_damping, damping, sr_damping, link_radius, alpha, robot)
