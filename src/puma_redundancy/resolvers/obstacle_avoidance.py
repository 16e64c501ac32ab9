r"""Chapter V: obstacle avoidance by self-motion (digest §6).

Three families, each told where the disc obstacle is by its ``obstacle`` parameter
({"center": [x, z] m, "radius": m}, or None for no obstacle; the scenario layer passes
the scenario's obstacle, see :func:`..scenarios.core.resolve_params`):

* **gradient projection** (Liégeois 1977) of the anti-collision function
  h = h0 + Σ ρᵢ P(Dᵢ) (:mod:`..criteria.obstacle`), h0 = ½ q̇ᵀq̇:

      q̈ = J⁺(w − J̇q̇) + (I − J⁺J)(−k_h ∇_q Σ ρᵢ P(Dᵢ) − k_d q̇),

  the −k_d q̇ being the gradient of h0 in q̇ (it damps the self-motion);
* **extended Jacobian** (Baillieul 1985, :mod:`.extended_jacobian`) of
  h = ½ k_0 |q − q_p|² + Σ ρᵢ P(Dᵢ): the extended Jacobian needs a criterion of q
  whose optimality condition Nᵀ∇h = 0 exists everywhere, which a penalty that vanishes
  away from the obstacle cannot give alone; the posture term (q_p the run's start
  configuration by default) makes the arm, away from the obstacle, stay at the point of
  each self-motion fibre nearest the start posture;
* **task priority** (Nakamura, Hanafusa & Yoshikawa 1987) with the escape velocity of
  the critical point (Maciejewski & Klein 1985). The thesis's velocity-level law

      q̇ = J⁺ẋ + α_h (J_o P)⁺ (ẋ_o − J_o J⁺ẋ),   P = I − J⁺J,

  is realised in the computed-torque loop at the acceleration level, the secondary task
  being the critical point's clearance d tracking the escape velocity ẋ_o:

      q̈₁ = J⁺(w − J̇q̇) − k_d P q̇,
      q̈  = q̈₁ + α_h (J_o P)⁺ (d̈_cmd − J̇_o q̇ − J_o q̈₁),   d̈_cmd = k_o (ẋ_o − ḋ),

  J_o = ∇d = n̂ᵀ J_c the rate of the clearance (n̂ from the obstacle centre to the
  critical point, J_c its Jacobian), J̇_o q̇ = q̇ᵀ Hess d q̇, ẋ_o = k_e (d_a − d), d the
  MuJoCo-equivalent clearance, α_h a C¹ activation, 1 below the safety distance d_s and
  0 above the activation distance d_a. With α_h = 1 the clearance obeys
  d̈ + k_o ḋ + k_o k_e (d − d_a) = 0 whatever the task does; in between,
  d̈ = (1 − α_h) d̈_task + α_h d̈_cmd. Version 1 takes the critical point among the joints
  the self-motion moves (elbow, wrist), version 2 anywhere on the links (λ*). (J_o P)⁺ is the damped
  inverse (J_o P)ᵀ/(|J_o P|² + μ²) (Nakamura's singularity-robust inverse), finite where
  the self-motion cannot change the clearance. Why not the velocity-level law itself,
  embedded as q̈ = (q̇⁺ − q̇)/Δt (:class:`.base.VelocityResolver`): when the critical
  point jumps from one link to another, J_o jumps and so does q̇⁺, which that embedding
  turns into a one-step acceleration impulse. Measured on the obstacle_pinv circle with the
  same escape law (k_e = 5 1/s): version 2 commands 334 / 241 / 120 N m and saturates on
  14 steps (tracking 0.21 mm); version 1 tracks to 0.045 mm. At the acceleration level a
  jump of J_o only steps q̈ (0.010 and 0.008 mm, no saturation).

What each does when the obstacle cannot be avoided without leaving the path (it sits
on the circle): all three keep the task (the self-motion never moves the tool), so the
link meets the cylinder and the plant's contact forces push the tool off the path; the
metrics report contact steps and the tracking error. Only the QP of
:mod:`.obstacle_qp` gives the task up to keep the clearance.
"""

from __future__ import annotations

import math

import numpy as np

from ..criteria.base import Criterion
from ..criteria.obstacle_penalty import (BAND, DEFAULT_OBSTACLE, SAFETY_DISTANCE, Evaluation, ObstacleAvoidance,
                                 check_obstacle, check_penalty_params)
from ..numerics.distance import (PlanarLinks, PlanarQuadratic, distance_from_squared_along, euclidean,
                        point_distance)
from ..checks import number
from ..errors import InvalidParameter
from ..numerics.linalg import min_norm_2x3, null_projector, pinv_full_row_rank
from .singularity_gradient_projection import damped_acceleration
from .base import Resolver, ResolverOutput, register_resolver
from .extended_jacobian import ExtendedJacobian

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


def _gain(name, v, positive=False):
    return number(name, v, minimum=0.0, strict=positive)


def _distances(safety_distance, name, outer):
    """(d_s, the outer distance ``name``) [m], both > 0: the outer one where a method
    switches on (default d_s + :data:`BAND`) must be above d_s."""
    ds = _gain("safety_distance", safety_distance, positive=True)
    d = _gain(name, ds + BAND if outer is None else outer, positive=True)
    if not d > ds:
        raise InvalidParameter(f"{name} must be > safety_distance = {ds:g} m, got {d:g}")
    return ds, d


class _Sum(Criterion):
    """h = posture + penalty (both of q). The extended Jacobian always needs ∇h and Hess h
    together, so the penalty is evaluated once per (q, q̇) with its Hessian and the Hessian's
    closed-form rate in one pass (its memo shares it; the posture's Hessian is constant).
    Measured on obstacle_pseudo_ej, the solve per control step: ≈ 126 µs with the per-link
    penalty and a central difference of the Hessian (three evaluations), ≈ 47 µs with the
    rate as a second pass over stored per-link terms, ≈ 42 µs with one pass."""

    variable = "q"

    def __init__(self, posture, penalty):
        self.posture, self.penalty = posture, penalty

    def value(self, q, dq=None):
        return self.posture.value(q) + self.penalty.evaluate(q, True).value

    def gradient(self, q, dq=None):
        return self.posture.gradient(q) + self.penalty.evaluate(q, True).gradient

    def hessian(self, q, dq=None):
        return self.posture.hessian(q) + self.penalty.evaluate(q, True).hessian

    def hessian_rate(self, q, dq, v):
        """The penalty's (closed form); the posture's Hessian is constant."""
        return self.penalty.hessian_rate(q, dq, v)

    def float_derivatives(self, q, dq, v):
        """(h, ∇h, Hess h, Hess h's rate along v) as a float and lists, what the planar
        extended Jacobian asks once per control step: one penalty evaluation with its rate
        (memoised) and the posture term in floats."""
        ev = self.penalty.evaluate(q, True, along=v)
        k, e = self.posture.weight, [a - b for a, b in zip(q.tolist(), self.posture.posture_list)]
        hess = ev.hessian.tolist()
        for i, row in enumerate(hess):
            row[i] += k
        grad = [k * x + g for x, g in zip(e, ev.gradient.tolist())]
        return 0.5 * k * sum(x * x for x in e) + ev.value, grad, hess, ev.rate


class Posture(Criterion):
    """h0 = ½ k_0 |q − q_p|² (q_p [rad], k_0 ≥ 0)."""

    variable = "q"

    def __init__(self, posture, weight: float):
        self.posture = np.asarray(posture, dtype=float)
        self.posture_list = self.posture.tolist()
        self.weight = float(weight)
        self._hessian = self.weight * np.eye(len(self.posture))  # constant: built once (np.eye ≈ 1 µs)
        self._hessian.flags.writeable = False

    def value(self, q, dq=None):
        e = np.asarray(q) - self.posture
        return 0.5 * self.weight * float(e @ e)

    def gradient(self, q, dq=None):
        return self.weight * (np.asarray(q, dtype=float) - self.posture)

    def hessian(self, q, dq=None):
        return self._hessian


class _NoObstacle(Criterion):
    """h = 0, for a resolver run without an obstacle."""

    variable = "q"

    def value(self, q, dq=None):
        return 0.0

    def gradient(self, q, dq=None):
        return np.zeros(len(q))

    def hessian(self, q, dq=None):
        return np.zeros((len(q), len(q)))

    def evaluate_at(self, kin):
        return self.evaluate(kin.q)

    def evaluate(self, q, hessian=False, kin=None, along=None):
        n = len(q)
        if not hessian:
            return Evaluation(0.0, np.zeros(n), None, np.full(3, np.inf))
        return Evaluation(0.0, np.zeros(n), np.zeros((n, n)), np.full(3, np.inf), [[0.0] * n for _ in range(n)])

    def hessian_rate(self, q, dq, v):
        return np.zeros((len(q), len(q)))


def _penalty(model, obstacle, params):
    return _NoObstacle() if obstacle is None else ObstacleAvoidance(model, obstacle, **params)


def _as_obstacle(obstacle) -> dict:
    c, r = check_obstacle(obstacle)
    return {"center": c.tolist(), "radius": r}


class ObstacleGradientProjection(Resolver):
    """q̈ = J⁺(w − J̇q̇) + (I − J⁺J)(−k_h ∇Σρ P(D) − k_d q̇) (module doc).

    Args:
        obstacle: {"center", "radius"} or None; distance: "pseudo" or "euclidean";
        penalty: "external", "internal" or "bounded_external"; safety_distance: d_s [m];
        band: [m] (bounded penalty); weight: ρ; gain: k_h [1/s²]; damping: k_d [1/s].
    """

    def __init__(self, obstacle=DEFAULT_OBSTACLE, distance="pseudo", penalty="bounded_external",
                 safety_distance=SAFETY_DISTANCE, band=BAND, weight=1.0, gain=GP_GAIN, damping=GP_DAMPING):
        self.obstacle = None if obstacle is None else _as_obstacle(obstacle)
        self.criterion_params = check_penalty_params(penalty, distance, safety_distance, band, weight)
        self.gain, self.damping = _gain("gain", gain), _gain("damping", damping)
        self.criterion = None

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criterion = _penalty(model, self.obstacle, self.criterion_params)

    def diagnostic_names(self):
        return ("h", "clearance")

    def solve(self, kin, task):
        ev = self.criterion.evaluate_at(kin)
        ddq = damped_acceleration(kin, task, ev.gradient, -self.gain, self.damping)
        return ResolverOutput(ddq, {"h": ev.value, "clearance": min(ev.clearance.tolist())})


class ObstacleExtendedJacobian(ExtendedJacobian):
    """Extended Jacobian of h = ½ k_0 |q − q_p|² + Σ ρ P(D) (module doc).

    Args: as :class:`ObstacleGradientProjection`, plus method ("minors" or "split"),
    posture q_p [deg] (None: the run's start configuration), posture_weight k_0, and the
    g-row gains kp_g, kv_g of :class:`ExtendedJacobian`.
    """

    def __init__(self, obstacle=DEFAULT_OBSTACLE, distance="pseudo", penalty="internal",
                 safety_distance=SAFETY_DISTANCE, band=BAND, weight=1.0, method="minors", posture=None,
                 posture_weight=EJ_POSTURE_WEIGHT, kp_g=None, kv_g=None):
        super().__init__(method, "joint_position_norm", kp_g, kv_g)
        self.obstacle = None if obstacle is None else _as_obstacle(obstacle)
        self.criterion_params = check_penalty_params(penalty, distance, safety_distance, band, weight)
        if posture is not None:
            given = posture
            posture = np.deg2rad(np.asarray(posture, dtype=float))
            if posture.shape != (3,) or not np.all(np.isfinite(posture)):
                raise InvalidParameter(f"posture must be 3 finite joint angles [deg] or null, got {given!r}")
        self.posture = posture
        self.posture_weight = _gain("posture_weight", posture_weight, positive=True)

    def _criterion(self, model, q):
        """posture + penalty, the posture q_p the run's start q unless given."""
        posture = q if self.posture is None else self.posture
        penalty = _penalty(model, self.obstacle, self.criterion_params)
        return _Sum(Posture(posture, self.posture_weight), penalty)

    def diagnostic_names(self):
        return (*super().diagnostic_names(), "clearance")

    def solve(self, kin, task):
        # evaluated first with kin's link points (no kinematics call); the extended Jacobian's
        # own call at (kin.q, kin.dq) then hits the penalty's memo
        clear = min(self.criterion.penalty.evaluate(kin.q, True, kin=kin, along=kin.dq).clearance.tolist())
        out = super().solve(kin, task)
        return ResolverOutput(out.ddq, {**out.diagnostics, "clearance": clear})


def smoothstep(d: float, full: float, zero: float) -> float:
    """1 for d ≤ full, 0 for d ≥ zero, the C¹ cubic 3s² − 2s³ between (s = (zero − d)/(zero − full))."""
    if d <= full:
        return 1.0
    if d >= zero:
        return 0.0
    s = (zero - d) / (zero - full)
    return s * s * (3.0 - 2.0 * s)


class ObstacleTaskPriority(Resolver):
    """Task priority with the critical point's escape velocity, at the acceleration level:
    q̈ = q̈₁ + α_h (J_o P)⁺ (d̈_cmd − J̇_o q̇ − J_o q̈₁) (module doc).

    Args:
        critical: "joints" (version 1: elbow and wrist) or "links" (version 2).
        obstacle: {"center", "radius"} or None; safety_distance: d_s [m] (α_h = 1 below it);
        activation_distance: d_a [m] (α_h = 0 above it; default d_s + 40 mm);
        escape_gain: k_e [1/s] (None: the task's kp/kv); escape_damping: k_o [1/s] (None:
        the task's kv); damping: k_d [1/s] of the self-motion; sr_damping: μ [m/rad].
    """

    def __init__(self, critical="links", obstacle=DEFAULT_OBSTACLE, safety_distance=SAFETY_DISTANCE,
                 activation_distance=None, escape_gain=TP_ESCAPE_GAIN, escape_damping=TP_ESCAPE_DAMPING,
                 damping=GP_DAMPING, sr_damping=TP_SR_DAMPING):
        if critical not in ("joints", "links"):
            raise InvalidParameter(f"unknown critical-point version {critical!r}; valid: joints, links")
        self.critical = critical
        self.obstacle = None if obstacle is None else _as_obstacle(obstacle)
        self.safety_distance, self.activation_distance = _distances(safety_distance, "activation_distance",
                                                                    activation_distance)
        self.escape_gain = None if escape_gain is None else _gain("escape_gain", escape_gain)
        self.escape_damping = None if escape_damping is None else _gain("escape_damping", escape_damping)
        self.damping, self.sr_damping = _gain("damping", damping), _gain("sr_damping", sr_damping)

    def reset(self, model, q0):
        super().reset(model, q0)
        self.links = PlanarLinks(model)
        r = self.links.radii
        #: capsule radius at each moving joint (elbow, wrist): the larger adjacent link's
        self.joint_radius = np.maximum(r[:-1], r[1:])
        if self.obstacle is not None:
            R = self.obstacle["radius"]
            self._sq = PlanarQuadratic.squared_distance(self.obstacle["center"])
            self._link_surface = (r + R).tolist()  # clearance = d − rᵢ − R
            self._joint_surface = (self.joint_radius + R).tolist()

    def diagnostic_names(self):
        """clearance: the smallest link clearance [m]; critical_index: the critical point's
        link (version 2) or joint (version 1, 0 = elbow); activation: α_h."""
        return ("clearance", "critical_index", "activation")

    def critical_point(self, q):
        """(clearance d [m], ∇d (n,), Hess d (n, n), index, every link's clearance (n,)) of
        the critical point: the point of the links (version 2; index = link) or the joint
        (version 1; index 0 = elbow, 1 = wrist) nearest the obstacle's surface. Version 1
        leaves the tool point out: it is the task, the self-motion cannot move it."""
        c, r = np.asarray(self.obstacle["center"]), self.obstacle["radius"]
        links = self.links.at(q, hessians=True)
        if self.critical == "links":
            m = euclidean(links, c, hessian=True)
            clear = m.value - links.radius - r
            i = int(np.argmin(clear))
            return clear[i], m.gradient[i], m.hessian[i], i, clear
        clear = euclidean(links, c).value - links.radius - r
        # the joints the self-motion moves: elbow and wrist (the tool point is the task)
        m = point_distance(links.b[:-1], links.Jb[:-1], links.Hb[:-1], c, hessian=True)
        ends = m.value - self.joint_radius - r
        i = int(np.argmin(ends))
        return ends[i], m.gradient[i], m.hessian[i], i, clear

    def critical_point_along(self, kin):
        """:meth:`critical_point` at the state of ``kin`` in Python floats, with the clearance's
        second derivative along q̇ in place of its Hessian: (d, ∇d (list), q̇ᵀ Hess d q̇,
        index, every link's clearance (list)). The array form with the Hessian cost
        ≈ 100 µs per control step, this one ≈ 7 µs (:class:`..distance.PlanarQuadratic`)."""
        points = self.links.points_at(kin.q, kin)
        d, i, clear = self._critical_clearance(points)
        return (d, *self._critical_derivatives(points, i, kin.dq.tolist()), i, clear)

    def _critical_clearance(self, points):
        """(d [m], index, every link's clearance (list)) of the critical point (floats)."""
        clear = self._sq.link_clearances(points, self._link_surface)
        if self.critical == "links":
            i = clear.index(min(clear))
            return clear[i], i, clear
        # the joints the self-motion moves: elbow and wrist (the tool point is the task)
        ends = [math.sqrt(self._sq.value(*p)) - s for p, s in zip(points[1:-1], self._joint_surface)]
        i = ends.index(min(ends))
        return ends[i], i, clear

    def _critical_derivatives(self, points, i, dq):
        """(∇d (list), q̇ᵀ Hess d q̇) of critical point ``i`` for joint rates q̇ (list)."""
        sq, signs = self._sq, self.links.sign_list
        if self.critical == "links":
            return sq.link_distance_along(points, signs, i, dq)
        # joint i + 1 (elbow, wrist) moves with the joints up to i
        f, grad, curv = sq.at_point_along(points, signs, i, *points[i + 1], dq)
        _, grad, curv = distance_from_squared_along(f, grad, curv, dq)
        return grad, curv

    def solve(self, kin, task):
        if kin.J.shape == (2, 3) and self.obstacle is not None:
            return self._solve_planar(kin, task)
        return self._solve_arrays(kin, task)

    def _solve_arrays(self, kin, task):
        """:meth:`solve` with numpy, any n (and the reference of the planar path's test)."""
        Jp = pinv_full_row_rank(kin.J)
        Pn = null_projector(kin.J, Jp)
        ddq = Jp @ (task.w - kin.dJdq) - self.damping * (Pn @ kin.dq)
        if self.obstacle is None:
            return ResolverOutput(ddq, {"clearance": np.inf, "critical_index": np.nan, "activation": 0.0})
        d, Jo, Ho, i, links = self.critical_point(kin.q)
        a = smoothstep(d, self.safety_distance, self.activation_distance)
        if a > 0.0:
            ke = task.kp_velocity if self.escape_gain is None else self.escape_gain
            ko = task.kv if self.escape_damping is None else self.escape_damping
            escape = ke * (self.activation_distance - d)  # ẋ_o, the escape velocity [m/s]
            dd_cmd = ko * (escape - Jo @ kin.dq)  # d̈ that realises it
            A = Pn @ Jo  # (J_o P)ᵀ (P symmetric)
            ddq = ddq + a * A * (dd_cmd - kin.dq @ Ho @ kin.dq - Jo @ ddq) / (Jo @ A + self.sr_damping**2)
        diag = {"clearance": float(links.min()), "critical_index": float(i), "activation": a}
        return ResolverOutput(ddq, diag)

    def _solve_planar(self, kin, task):
        """:meth:`solve` for J (2, 3) in Python floats: P = n̂n̂ᵀ with n = r₀ × r₁ (one degree of
        redundancy), so P v = n (n·v)/|n|² and (J_o P)ᵀ = n (n·J_o)/|n|². The array form cost
        ≈ 120 µs per control step, this one ≈ 8 µs; the critical point's derivatives are only
        computed where the escape acts (α_h > 0)."""
        (w0, w1), (f0, f1) = task.w.tolist(), kin.dJdq.tolist()
        (p0, p1, p2), (n0, n1, n2), nn = min_norm_2x3(*kin.J.tolist(), (w0 - f0, w1 - f1))  # J⁺(w − J̇q̇)
        if not nn > 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        dq = kin.dq.tolist()
        k = self.damping * (n0 * dq[0] + n1 * dq[1] + n2 * dq[2]) / nn  # q̈₁ = J⁺(w − J̇q̇) − k_d P q̇
        ddq = [p0 - k * n0, p1 - k * n1, p2 - k * n2]
        points = self.links.points_at(kin.q, kin)
        d, i, links = self._critical_clearance(points)
        act = smoothstep(d, self.safety_distance, self.activation_distance)
        if act > 0.0:  # the escape acts: the critical point's ∇d and q̇ᵀ Hess d q̇
            Jo, curv = self._critical_derivatives(points, i, dq)
            ke = task.kp_velocity if self.escape_gain is None else self.escape_gain
            ko = task.kv if self.escape_damping is None else self.escape_damping
            escape = ke * (self.activation_distance - d)  # ẋ_o, the escape velocity [m/s]
            dd_cmd = ko * (escape - (Jo[0] * dq[0] + Jo[1] * dq[1] + Jo[2] * dq[2]))  # d̈ that realises it
            nJ = (n0 * Jo[0] + n1 * Jo[1] + n2 * Jo[2]) / nn  # (J_o P)ᵀ = n nJ
            gain = act * nJ * (dd_cmd - curv - (Jo[0] * ddq[0] + Jo[1] * ddq[1] + Jo[2] * ddq[2])) / (
                nJ * nJ * nn + self.sr_damping**2)
            ddq = [ddq[0] + gain * n0, ddq[1] + gain * n1, ddq[2] + gain * n2]
        diag = {"clearance": min(links), "critical_index": float(i), "activation": act}
        return ResolverOutput(np.array(ddq), diag)


@register_resolver("obstacle_gradient_projection")
def obstacle_gradient_projection(obstacle=DEFAULT_OBSTACLE, distance="pseudo", penalty="bounded_external",
                                 safety_distance=SAFETY_DISTANCE, band=BAND, weight=1.0, gain=GP_GAIN,
                                 damping=GP_DAMPING):
    """Gradient projection of the anti-collision function (digest §6)."""
    return ObstacleGradientProjection(obstacle, distance, penalty, safety_distance, band, weight, gain,
                                      damping)


@register_resolver("obstacle_extended_jacobian")
def obstacle_extended_jacobian(obstacle=DEFAULT_OBSTACLE, distance="pseudo", penalty="internal",
                               safety_distance=SAFETY_DISTANCE, band=BAND, weight=1.0, method="minors",
                               posture=None, posture_weight=EJ_POSTURE_WEIGHT, kp_g=None, kv_g=None):
    """Extended Jacobian of posture + anti-collision function (digest §6)."""
    return ObstacleExtendedJacobian(obstacle, distance, penalty, safety_distance, band, weight, method,
                                    posture, posture_weight, kp_g, kv_g)


@register_resolver("obstacle_task_priority")
def obstacle_task_priority(critical="links", obstacle=DEFAULT_OBSTACLE, safety_distance=SAFETY_DISTANCE,
                           activation_distance=None, escape_gain=TP_ESCAPE_GAIN,
                           escape_damping=TP_ESCAPE_DAMPING, damping=GP_DAMPING, sr_damping=TP_SR_DAMPING):
    """Task priority with the critical point's escape velocity (Nakamura; Maciejewski & Klein)."""
    return ObstacleTaskPriority(critical, obstacle, safety_distance, activation_distance, escape_gain,
                                escape_damping, damping, sr_damping)
