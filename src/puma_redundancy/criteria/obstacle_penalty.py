r"""Anti-collision criteria h(q) = Σᵢ ρᵢ P(Dᵢ(q)) for a ball obstacle (the thesis, ch. V).

The thesis's anti-collision function is h = h0 + Σᵢ ρᵢ P(Dᵢ) with h0 = ½ q̇ᵀq̇; h0 is a
criterion of q̇ (``joint_velocity_norm`` is 2 h0), so a criterion here is the penalty
part, of q, and the resolvers of :mod:`..resolvers.obstacle_avoidance` add h0's gradient
as the damping of the self-motion.

Constraint per link i (thesis eq. 5.1, normalised):

    Dᵢ(q) = 1 − dᵢ(q)² / D_s,ᵢ² ≤ 0,   D_s,ᵢ = r + rᵢ + d_s,

with dᵢ the distance from the obstacle centre to link i's segment
(:mod:`..numerics.distance`), r the obstacle's radius, rᵢ the link's capsule radius and
d_s the safety distance [m]: with the segment distance Dᵢ ≤ 0 exactly when the capsule
keeps d_s from the obstacle, i.e. MuJoCo's clearance ≥ d_s on the planar PUMA. The
thesis's D = D_s² − d² is divided by D_s² so that D is dimensionless and one weight ρ
fits every link (the zero set and the sign are the thesis's). The distance dᵢ
(``distance``):

* ``euclidean``: the thesis's Euclidean distance (ch. V, eqs. 5.2–5.5), to the link's
  supporting *line*, d₁² = |X_o|² − (X_o·û)² (:func:`..numerics.distance.line_distance`).
  Where the foot of the perpendicular falls beyond a joint the line passes nearer the
  obstacle than the link does, so the constraint acts on links that are far from it
  (a link pointing at the obstacle has d₁ = 0, D = 1) and the self-motion is pushed by
  obstacles the link cannot hit;
* ``euclidean_segment``: the exact point-to-segment distance, λ* clamped to the link;
* ``pseudo``: dᵢ² from the pseudo-distance of the obstacle's disc grown by the link
  radius, S*ᵢ = dᵢ² − (r + rᵢ)², and the margin d_m² = D_s,ᵢ² − (r + rᵢ)²:
  D = (d_m² − S*ᵢ)/D_s² is then the segment distance's function (module doc of
  :mod:`..numerics.distance`), so for a disc ``pseudo`` and ``euclidean_segment`` give the
  same safety circle r + d_s around the obstacle's surface and the same criterion.

The clearances the criterion reports are the capsules' (segment distance) whatever
``distance`` is.

Penalties P(D) (``penalty``):

* ``external``: P = D² Heav(D), zero while the constraint holds (acts only once the
  safety circle is entered);
* ``internal``: P = −1/D, repulsive everywhere outside the safety circle (it shrinks the
  workspace). −1/D has no value for D ≥ 0; beyond ``INTERNAL_SWITCH`` it is continued by
  the quadratic extended interior penalty of Haftka & Starnes (1976), C², finite and
  still growing, so a state inside the safety circle gets a finite repulsive gradient;
* ``bounded_external``: P = (D − D_b)² Heav(D − D_b), the external penalty of the band
  constraint D ≤ D_b, D_b the value of D at ``band`` [m] beyond the safety circle:
  zero far from the obstacle like the external one, acting before the safety circle is
  reached like the internal one, finite everywhere.

The penalties are C¹ (external, bounded) or C² (internal); the criterion's Hessian
also jumps where a link's nearest point moves onto a joint (a distance to a segment is
C¹). By the chain rule, with c₁ᵢ = −ρᵢP′ᵢ/D_s,ᵢ², c₂ᵢ = ρᵢP″ᵢ/D_s,ᵢ⁴ and fᵢ = dᵢ² (or S*ᵢ):

    ∇h = Σ c₁ᵢ ∇fᵢ,   Hess h = Σ (c₂ᵢ ∇fᵢ∇fᵢᵀ + c₁ᵢ Hess fᵢ),

and its rate along v (what the extended Jacobian's (d/dt ∂g/∂q) q̇ needs) differentiates
every factor, ḟᵢ = ∇fᵢ·v, ċ₁ᵢ = c₂ᵢ ḟᵢ, ċ₂ᵢ = c₃ᵢ ḟᵢ with c₃ᵢ = −ρᵢP‴ᵢ/D_s,ᵢ⁶, and the
exact rates of ∇fᵢ and Hess fᵢ:

    Σ (c₃ᵢ ḟᵢ ∇fᵢ∇fᵢᵀ + c₂ᵢ (Hess fᵢ v ∇fᵢᵀ + ∇fᵢ vᵀ Hess fᵢ + ḟᵢ Hess fᵢ) + c₁ᵢ d/ds Hess fᵢ).
**Any robot, a 3-D obstacle.** Told the robot (``robot``), the criterion measures a 3-D
obstacle (sphere, capsule, cylinder or box of :class:`..robot.plant.Obstacle`) by the
collision model
(:class:`..numerics.collision.CollisionDistance`: the plant's own link geoms, coal), whose
clearance cᵢ comes with ∇cᵢ but no Hessian: :class:`ClearancePenalty` applies the same
penalties to Dᵢ = 1 − ((cᵢ + s)/(d_s + s))², s the distance's offset (the obstacle's
radius: cᵢ + s is the distance from the obstacle's centre or axis to the link's
surface), the ``euclidean_segment`` constraint of the planar arm written on the
clearance (there s = r + rᵢ and cᵢ + s = dᵢ). It is a first-order criterion: enough for
gradient projection, not for the extended Jacobian (which needs Hessians).
:func:`obstacle_distance` picks the capsule model (without ``robot``: the planar arm's
exact distance, or a ball among an arm's joint-to-joint capsules) or the collision
distance, for the resolvers that read clearances.

Registered as ``obstacle_external``, ``obstacle_internal`` and
``obstacle_bounded_external``; built with defaults they use :data:`DEFAULT_OBSTACLE`,
the ``obstacle_pinv`` scenario's cylinder, so that the generic finite-difference test
of ``tests/test_criteria.py`` checks them where links really cross it.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..checks import number
from ..errors import InvalidParameter
from ..numerics.collision import CollisionDistance
from ..numerics.distance import ArmLinks, CapsuleDistance, LinkDistance, Quadric, below, link_minima
from ..robot import puma560 as P
from ..robot.description import robot_description
from ..robot.plant import SHAPE_KEYS, Obstacle
from ..robot.model import RobotModel
from .criterion import Criterion, register_criterion

#: The obstacle a criterion or resolver built without one uses: the ``obstacle_pinv``
#: scenario's cylinder (centre [m], radius [m]).
DEFAULT_OBSTACLE = {"center": [0.35, -0.10], "radius": 0.08}

#: Safety distance d_s [m] between a link's capsule and the cylinder. 40 mm: well above
#: what the controller can miss by (tracking ≤ 0.1 mm, the capsules are MuJoCo's), of the
#: order of the links' radii (30–60 mm), and small enough to leave the nominal circle
#: feasible: the circle passes 114.5 mm from the obstacle_pinv cylinder, and the last
#: link's 30 mm capsule around the tool then leaves it 84.5 mm, twice d_s.
SAFETY_DISTANCE = 0.04

#: Width [m] beyond the safety circle where the bounded external penalty acts: 40 mm,
#: the safety distance again, so the push starts one d_s before the safety circle.
BAND = 0.04

#: D at which the internal penalty −1/D hands over to its quadratic extension:
#: D = −0.1 is d = √1.1 D_s ≈ 1.05 D_s, i.e. 7–9 mm outside the safety circle for the
#: PUMA's D_s = 0.15–0.18 m with the default obstacle; −1/D = 10 there.
INTERNAL_SWITCH = -0.1

DISTANCES = ("euclidean", "euclidean_segment", "pseudo")
PENALTIES = ("external", "internal", "bounded_external")


class ObstacleDerivatives(NamedTuple):
    """:class:`~.criterion.Derivatives`' fields of an anti-collision criterion, then each
    link's clearance d − rᵢ − r [m] (n,) at the same q (+inf without an obstacle)."""

    value: float
    gradient: np.ndarray
    hessian: np.ndarray | None = None
    hessian_rate: np.ndarray | None = None
    clearance: np.ndarray | None = None


#: The penalties' scalar laws (:func:`penalty_law`): the quadratic exterior one
#: (D − e)² Heav(D − e) of an edge e, and the extended interior one of a switch D0.
EXTERIOR, INTERIOR = 0, 1


@numba.njit(cache=True)
def penalty_law(kind, D, parameter):
    """(P, P′, P″, P‴) at one constraint value D of the law ``kind``:

    * EXTERIOR, edge e = ``parameter``: P = (D − e)² Heav(D − e) (P‴ = 0);
    * INTERIOR, switch D0 = ``parameter`` < 0: P = −1/D for D ≤ D0, beyond it the
      second-order Taylor expansion P(b) + P′(b) t + ½ P″(b) t² of −1/D at b = min(D, D0),
      t = D − b (Haftka & Starnes 1976), which matches value, slope and curvature at D0.

    NaN in gives NaN out (P and P′; every piece of the interior law)."""
    if kind == INTERIOR:
        b = parameter if D > parameter else D
        inv = 1.0 / b
        t = D - b  # 0 in the barrier
        inv2 = inv * inv
        inv3 = inv2 * inv
        u = inv3 * t
        return (inv2 - u) * t - inv, inv2 - 2.0 * u, -2.0 * inv3, 6.0 * inv2 * inv2 * (1.0 if t == 0.0 else 0.0)
    u = D - parameter
    if u < 0.0:
        u = 0.0
    return u * u, 2.0 * u, 2.0 if u > 0.0 else 0.0, 0.0


@numba.njit(cache=True)
def penalty_values(kind, parameter, D, out):
    """(P, P′, P″, P‴) of :func:`penalty_law` at each D (k,) with its ``parameter`` (k,),
    into the rows of ``out`` (4, k)."""
    for i in range(D.shape[0]):
        out[0, i], out[1, i], out[2, i], out[3, i] = penalty_law(kind, D[i], parameter[i])


class Penalty:
    """P(D) with P′ and P″ (:meth:`__call__`), and with P‴ too (:meth:`derivatives`),
    element-wise on an array of constraint values: its scalar law (:func:`penalty_law`).

    Attributes:
        kind: EXTERIOR or INTERIOR, the law; parameter: the law's edge or switch (one, or
            one per element).
        flat_below: the constraint value (one, or one per element) at and below which P and
            its derivatives are zero (−inf: nowhere).
    """

    kind: int
    parameter: float | np.ndarray
    flat_below = -np.inf

    def __call__(self, D: np.ndarray):
        """(P, P′, P″)."""
        return self.derivatives(D)[:3]

    def derivatives(self, D: np.ndarray):
        """(P, P′, P″, P‴), each of the shape D and the law's parameter broadcast to."""
        D, parameter = np.broadcast_arrays(np.asarray(D, dtype=float), np.asarray(self.parameter, dtype=float))
        out = np.empty((4,) + D.shape)
        penalty_values(self.kind, parameter.ravel(), D.ravel(), out.reshape(4, -1))
        return out[0], out[1], out[2], out[3]

    def third(self, D: np.ndarray) -> np.ndarray:
        """P‴."""
        return self.derivatives(D)[3]


class ExternalPenalty(Penalty):
    """P = D² Heav(D) (zero while D ≤ 0): the exterior law of edge 0."""

    kind, parameter, flat_below = EXTERIOR, 0.0, 0.0


class InternalPenalty(Penalty):
    """P = −1/D for D ≤ D0 < 0, then −(1/D0)((D/D0)² − 3 D/D0 + 3) (Haftka & Starnes 1976):
    the interior law of switch D0 (:func:`penalty_law`)."""

    kind = INTERIOR

    def __init__(self, switch: float = INTERNAL_SWITCH):
        if not switch < 0:
            raise InvalidParameter(f"internal penalty switch must be < 0, got {switch}")
        self.D0 = self.parameter = float(switch)


class BoundedExternalPenalty(Penalty):
    """P = (D − D_b)² Heav(D − D_b), D_b < 0 the band's outer edge (one per link): the
    exterior law of edge D_b."""

    kind = EXTERIOR

    def __init__(self, D_b):
        self.D_b = self.flat_below = self.parameter = np.asarray(D_b, dtype=float)


def _positive(name, v):
    return number(name, v, minimum=0.0, strict=True)


def check_gain(name: str, value, positive: bool = False) -> float:
    """A gain or distance ≥ 0 (> 0 with ``positive``) as a float, else InvalidParameter."""
    return number(name, value, minimum=0.0, strict=positive)


def check_distances(safety_distance, name: str, outer) -> tuple[float, float]:
    """(d_s, the outer distance ``name``) [m], both > 0: the outer one, where a method
    switches on (default d_s + :data:`BAND`), must be above d_s."""
    ds = check_gain("safety_distance", safety_distance, positive=True)
    d = check_gain(name, ds + BAND if outer is None else outer, positive=True)
    if not d > ds:
        raise InvalidParameter(f"{name} must be > safety_distance = {ds:g} m, got {d:g}")
    return ds, d


def check_penalty_params(penalty, distance, safety_distance, band, weight) -> dict:
    """The criterion's parameters checked (InvalidParameter naming the valid values)."""
    if penalty not in PENALTIES:
        raise InvalidParameter(f"unknown penalty {penalty!r}; valid: {', '.join(PENALTIES)}")
    if distance not in DISTANCES:
        raise InvalidParameter(f"unknown distance {distance!r}; valid: {', '.join(DISTANCES)}")
    try:
        w = np.asarray(weight, dtype=float)
    except (TypeError, ValueError):
        w = np.array(np.nan)
    if w.ndim > 1 or not np.all(np.isfinite(w) & (w >= 0)):
        raise InvalidParameter(f"weight must be >= 0 (one number or one per link), got {weight!r}")
    return dict(penalty=penalty, distance=distance, band=_positive("band", band), weight=weight,
                safety_distance=_positive("safety_distance", safety_distance))


def check_obstacle(obstacle) -> tuple[np.ndarray, float]:
    """(centre [m], radius [m]) of an obstacle given as {"center": [x, z], "radius": r}
    (a centre of 2 or 3 task coordinates; a 3-D one may add "shape", "size", "quat",
    checked by :class:`..robot.plant.Obstacle`)."""
    if not (isinstance(obstacle, dict) and {"center", "radius"} <= set(obstacle) <= {"center", "radius",
                                                                                    *SHAPE_KEYS}):
        raise InvalidParameter(f'obstacle must be {{"center": [x, z], "radius": r}} (a 3-D one may add '
                               f'{", ".join(SHAPE_KEYS)}), got {obstacle!r}')
    try:
        c = np.asarray(obstacle["center"], dtype=float)
    except (TypeError, ValueError):
        c = np.array(np.nan)
    if c.shape not in ((2,), (3,)) or not np.all(np.isfinite(c)):
        raise InvalidParameter(f"obstacle center must be 2 or 3 finite numbers [m] (one per task axis), "
                               f"got {obstacle['center']!r}")
    radius = _positive("obstacle radius", obstacle["radius"]) if obstacle.get("shape") != "box" else \
        number("obstacle radius", obstacle["radius"], minimum=0.0)
    Obstacle.from_params({**obstacle, "center": c.tolist(), "radius": radius})  # the shape's own checks
    return c, radius


def parse_obstacle(obstacle) -> dict:
    """An obstacle checked (:func:`check_obstacle`), as {"center": list, "radius": float}
    with the shape keys it gives."""
    c, r = check_obstacle(obstacle)
    return {"center": c.tolist(), "radius": r, **{k: obstacle[k] for k in SHAPE_KEYS if k in obstacle}}


def obstacle_distance(model, obstacle: dict, robot=None, link_radius=P.LINK_RADIUS, joints=False) -> LinkDistance:
    """The link distance of the obstacle-aware resolvers (:class:`..numerics.distance.LinkDistance`).

    Without ``robot``: the capsule model of the controller's arm, exact for a ball
    (:class:`..numerics.distance.CapsuleDistance`: the segments between joint origins,
    capsules of ``link_radius`` [m], the ball in task coordinates; the planar arm's
    cylinder, or a sphere; with ``joints`` the moving joints after the first too, as balls
    of the larger adjacent link's radius). With ``robot`` (a registered name or a robot
    file, whose controlled joints are ``model``'s) and a 3-D obstacle of any shape: the
    collision distance of the robot's plant geoms
    (:class:`..numerics.collision.CollisionDistance`), what the plant measures."""
    if robot is None:
        if obstacle.get("shape", "sphere") != "sphere":
            raise InvalidParameter(f"a {obstacle['shape']} obstacle is measured by the collision model of the robot's "
                                   "plant geoms; valid: resolver_params.robot = a registered robot name or a robot file")
        center = check_center(obstacle["center"], model)
        arm = ArmLinks(model, link_radius)
        if not joints:
            return CapsuleDistance(arm, center, obstacle["radius"])
        r, n = arm.radii, model.nq
        points = np.arange(1, n)
        return CapsuleDistance(arm, center, obstacle["radius"], np.concatenate([arm.start, points]),
                               np.concatenate([arm.end, points]), np.concatenate([r, np.maximum(r[:-1], r[1:])]))
    if joints:
        raise InvalidParameter("critical points at the joints need the capsule model's joint points; valid with "
                               "the collision model: critical=links (the witness points of the link geoms)")
    loaded = robot_description(robot).load()
    pm = model.model
    names = tuple(pm.names[j] for j in range(1, pm.njoints))
    if names != loaded.joint_names:
        raise InvalidParameter(f"robot {robot!r} has the joints {list(loaded.joint_names)}, the controller's model "
                               f"{list(names)}; valid: the robot of the run")
    return CollisionDistance(pm, loaded, Obstacle.from_params(obstacle))


def check_center(center, model) -> np.ndarray:
    """The obstacle centre [m] in the position coordinates of ``model``'s task (a
    RobotModel): one per world axis of the task's position part."""
    c = np.asarray(center, dtype=float)
    dims = len(model.task_axes)
    if c.shape != (dims,):
        raise InvalidParameter(f"obstacle center must have {dims} coordinates (the task's position axes "
                               f"{list(model.task_axes)}), got {c.tolist()}")
    return c


@numba.njit(cache=True)
def chain_rule(c1, c2, c3, G, Hf, Rf, v, hess, rate):
    r"""Hess h = Σᵢ (c₂ᵢ ∇fᵢ∇fᵢᵀ + c₁ᵢ Hess fᵢ) into ``hess`` (n, n) and, where ``rate`` is
    (n, n), its rate along v,
    Σᵢ (c₃ᵢ ḟᵢ ∇fᵢ∇fᵢᵀ + c₂ᵢ (Hess fᵢ v ∇fᵢᵀ + ∇fᵢ vᵀ Hess fᵢ + ḟᵢ Hess fᵢ) + c₁ᵢ d/ds Hess fᵢ),
    ḟᵢ = ∇fᵢ·v (module doc), from the coefficients c₁, c₂, c₃ (L,), the links' gradients
    G (L, n), Hessians Hf (L, n, n) and their rates Rf (L, n, n) along v (n,). Hf and Rf
    are symmetric, and so are the sums: they are formed for k ≤ l and mirrored.

    Compiled (and called by :func:`penalty_sum`): the sums over links of outer products are
    some twenty small array calls in numpy, whose overhead exceeds the arithmetic for an
    arm's few links; the numpy form is the reference of tests/test_obstacle.py."""
    L, n = G.shape
    with_rate = rate.shape[0] == n
    Hv = np.empty(n)
    hess[:, :] = 0.0
    if with_rate:
        rate[:, :] = 0.0
    for i in range(L):
        if c1[i] == 0.0 and c2[i] == 0.0 and (not with_rate or c3[i] == 0.0):
            continue  # a flat link adds exactly zero: its rows are not read
        f_dot = 0.0
        if with_rate:
            for k in range(n):
                f_dot += G[i, k] * v[k]
                t = 0.0
                for l in range(n):
                    t += Hf[i, k, l] * v[l]
                Hv[k] = t
        for k in range(n):
            for l in range(k, n):
                gg = G[i, k] * G[i, l]
                hess[k, l] += c2[i] * gg + c1[i] * Hf[i, k, l]
                if with_rate:
                    rate[k, l] += (c3[i] * f_dot * gg
                                   + c2[i] * (Hv[k] * G[i, l] + G[i, k] * Hv[l] + f_dot * Hf[i, k, l])
                                   + c1[i] * Rf[i, k, l])
    for k in range(n):
        for l in range(k + 1, n):
            hess[l, k] = hess[k, l]
            if with_rate:
                rate[l, k] = rate[k, l]


_NONE, _NONE2, _NONE3 = np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0, 0))


@numba.njit(cache=True, inline="always")
def penalty_sum(kind, parameter, D0, scale, weight, S, flat_from, G, Hf, Rf, v, grad, hess, rate):
    r"""h = Σᵢ ρᵢ P(Dᵢ), Dᵢ = D0ᵢ − sᵢ Sᵢ, of the links' minima S (L,) (returned), with
    ∇h = Σᵢ c₁ᵢ ∇Sᵢ into ``grad`` (n,) and, where ``hess`` is (n, n), Hess h and (where
    ``rate`` is (n, n)) its rate along v by :func:`chain_rule`, the coefficients
    c₁ = −ρ P′ s, c₂ = ρ P″ s², c₃ = −ρ P‴ s³ (module doc; s = 1/D_s²). P is the law
    ``kind`` of :func:`penalty_law` with its ``parameter`` (L,); G (L, n), Hf and Rf
    (L, n, n) are the minima's gradients, Hessians and their rates along v. A link whose
    Sᵢ ≥ ``flat_from``ᵢ (L,) is flat, its coefficients zero: the decision of
    :func:`..numerics.distance.link_minima`'s ``below``, so that the two agree at the
    penalty's edge, where rounding could otherwise put D on either side of it. A link whose
    coefficients are zero adds exactly zero and its rows of G, Hf, Rf are not read (a
    caller may leave a flat link's rows unformed, NaN). Where every link's P′ and P″ are
    zero the derivatives are exactly zero.

    One compiled pass: in numpy the constraint values, the penalty's pieces, the
    coefficients and the gradient are some twenty array calls on arrays of an arm's few
    links, whose overhead exceeds their arithmetic; the numpy form is the reference of
    tests/test_obstacle.py.

    Inlined into its compiled callers (:mod:`..numerics.compile_target`, "Inlining").
    """
    L, n = S.shape[0], grad.shape[0]
    c = np.empty((3, L))
    c1, c2, c3 = c[0], c[1], c[2]
    value = 0.0
    acting = False
    for i in range(L):
        p, p1, p2, p3 = penalty_law(kind, D0[i] - scale[i] * S[i], parameter[i])
        value += weight[i] * p
        if S[i] >= flat_from[i]:
            p1 = p2 = p3 = 0.0
        c1[i] = -weight[i] * scale[i] * p1
        c2[i] = weight[i] * scale[i] ** 2 * p2
        c3[i] = -weight[i] * scale[i] ** 3 * p3
        acting = acting or p1 != 0.0 or p2 != 0.0  # (a NaN acts)
    grad[:] = 0.0
    hess[:, :] = 0.0
    rate[:, :] = 0.0
    if not acting:
        return value
    for i in range(L):
        if c1[i] != 0.0:  # (a flat link's row is not read)
            for k in range(n):
                grad[k] += c1[i] * G[i, k]
    if hess.shape[0] == n:
        chain_rule(c1, c2, c3, G, Hf, Rf, v, hess, rate)
    return value


@numba.njit(cache=True)
def capsule_clearances(S, offset, surface, out):
    """Each link's clearance √(S − k) − (rᵢ + r) [m] into ``out`` (L,), from the minima S of
    the obstacle's quadric with its offset k (S − k = d², d from the centre to the link's
    segment; 0 where rounding makes it negative) and the capsule's surface rᵢ + r [m]."""
    for i in range(S.shape[0]):
        out[i] = np.sqrt(max(S[i] - offset, 0.0)) - surface[i]


#: The rows of :func:`capsule_penalty`'s ``per_link`` (6, L), one value per link: the
#: penalty law's parameter, D0 and the scale s [1/m²] of Dᵢ = D0ᵢ − sᵢ Sᵢ, the weight ρ,
#: the minimum S [m²] from which the penalty is flat, and the capsule's surface rᵢ + r [m]
#: (:func:`capsule_clearances`).
PER_LINK_ROWS = ("parameter", "D0", "scale", "weight", "flat_from", "surface")


@numba.njit(cache=True, inline="always")
def capsule_minima(points, axes, rows, start, end, A2, center, offset, line, surface, flat_from, v, value, G, Hf, Rf,
                   clearance):
    """The links' minima S of a ball's quadric into ``value`` (L,) [m²], with their
    gradients, Hessians and the Hessians' rates along v where ``G``, ``Hf``, ``Rf`` have L
    rows (formed only where S < ``flat_from`` (L,) [m²]), and each capsule's clearance
    [m] into ``clearance`` (L,): the arguments up to ``line`` and v are
    :func:`..numerics.distance.link_minima`'s, ``surface`` :func:`capsule_clearances`'.
    With ``line`` the minima are along the links' supporting lines and the clearances
    still the segments' (a second pass of the minima, without derivatives).

    Inlined into its compiled callers (:mod:`..numerics.compile_target`, "Inlining").
    """
    L, m = start.shape[0], rows.shape[0]
    lam, point = np.empty(L), np.empty((L, m))
    link_minima(points, axes, rows, start, end, A2, center, offset, v, False, line, flat_from, value, lam, point, G,
                Hf, np.empty(0), Rf)
    if line:
        segment = np.empty(L)
        link_minima(points, axes, rows, start, end, A2, center, offset, v, False, False, np.empty(0), segment,
                    lam, point, np.empty((0, 0)), np.empty((0, 0, 0)), np.empty(0), np.empty((0, 0, 0)))
        capsule_clearances(segment, offset, surface, clearance)
    else:
        capsule_clearances(value, offset, surface, clearance)


@numba.njit(cache=True, inline="always")
def capsule_penalty(points, axes, capsules, clearance, v, grad, hess, rate):
    r"""h = Σᵢ ρᵢ P(Dᵢ) of the links' minima S of a ball's quadric (returned), with ∇h into
    ``grad`` (n,) and, where they are (n, n), Hess h and its rate along v into ``hess`` and
    ``rate``; each capsule's clearance [m] into ``clearance`` (L,). ``capsules`` is the
    tuple (rows, start, end, A2, center, offset, line, kind, per_link) of
    :attr:`ObstacleAvoidance.capsules`: the links and the quadric of :func:`capsule_minima`
    (its arguments from ``rows`` to ``line``, with the arm's ``points`` and ``axes``), the
    penalty law ``kind`` of :func:`penalty_sum` and the rows of ``per_link``
    (:data:`PER_LINK_ROWS`). The minima's derivatives are formed only where the penalty is
    not flat (S < flat_from, the one decision of :func:`penalty_sum`).

    One compiled call: from Python the minima, the clearances and the penalty's sum are
    three calls and a dozen small arrays a step, whose overhead exceeds their arithmetic
    (and a compiled call's every argument costs its own conversion: the constants travel
    as one tuple).

    Inlined into its compiled callers (:mod:`..numerics.compile_target`, "Inlining").
    """
    rows, start, end, A2, center, offset, line, kind, per_link = capsules
    L, n = start.shape[0], axes.shape[1]
    parameter, D0, scale, weight, flat_from, surface = (per_link[0], per_link[1], per_link[2], per_link[3],
                                                        per_link[4], per_link[5])
    value, G = np.empty(L), np.empty((L, n))
    Hf = np.empty((L, n, n)) if hess.shape[0] == n else np.empty((0, 0, 0))
    Rf = np.empty((L, n, n)) if rate.shape[0] == n else np.empty((0, 0, 0))
    capsule_minima(points, axes, rows, start, end, A2, center, offset, line, surface, flat_from, v, value, G, Hf, Rf,
                   clearance)
    return penalty_sum(kind, parameter, D0, scale, weight, value, flat_from, G, Hf, Rf, v, grad, hess, rate)


class ObstacleAvoidance(Criterion):
    r"""h(q) = Σᵢ ρᵢ P(Dᵢ(q)) (module doc); a criterion of q.

    Args:
        model: the RobotModel (its Pinocchio model gives the link segments).
        obstacle: {"center": task coordinates [m], "radius": m}; default :data:`DEFAULT_OBSTACLE`.
        penalty: "external", "internal" or "bounded_external".
        distance: "euclidean" (to each link's supporting line, the thesis's),
            "euclidean_segment" (point to segment) or "pseudo" (the disc as a quadric).
        safety_distance: d_s [m] between capsule surface and obstacle.
        weight: ρ, one number or one per link.
        band: [m] width of the bounded external penalty's band beyond the safety circle.
        link_radius: capsule radius per link [m].
    """

    variable = "q"

    def __init__(self, model, obstacle=None, penalty="bounded_external", distance="pseudo",
                 safety_distance=SAFETY_DISTANCE, weight=1.0, band=BAND, link_radius=P.LINK_RADIUS):
        if model is None:
            model = RobotModel.planar_puma()
        center, self.radius = check_obstacle(DEFAULT_OBSTACLE if obstacle is None else obstacle)
        check_penalty_params(penalty, distance, safety_distance, band, weight)
        self.center = check_center(center, model)
        self.distance, self.penalty = distance, penalty
        self.safety_distance = float(safety_distance)
        self.links = ArmLinks(model, link_radius)
        n = len(self.links.radii)
        try:
            weight = np.broadcast_to(np.asarray(weight, dtype=float), (n,))
        except ValueError:
            raise InvalidParameter(
                f"weight must be one number or {n} (one per link), got {weight!r}") from None
        r, ri = self.radius, self.links.radii
        #: D_s,i = r + r_i + d_s [m]: the safety radius of each link's segment around the centre.
        self.safety_radius = Ds = r + ri + self.safety_distance
        #: the pseudo-distance's margin d_m² per link: D_s² − (r + rᵢ)² (module doc)
        self.margin_sq = Ds**2 - (r + ri) ** 2
        #: S* of the disc grown by rᵢ is S* of the obstacle's disc less 2 r rᵢ + rᵢ²
        self.grow = 2.0 * r * ri + ri**2
        self.penalty_function = self._penalty(penalty, Ds, band)
        # D = D0 − scale S*: S* = d² and D0 = 1 (Euclidean), or S* the obstacle disc's
        # pseudo-distance d² − r² and D0 = (d_m² + grow)/D_s² (pseudo)
        self.quadric = Quadric.ball(self.center, r if distance == "pseudo" else 0.0)
        scale = 1.0 / Ds**2
        D0 = np.ones(n) if distance != "pseudo" else scale * (self.margin_sq + self.grow)
        #: the thesis's Euclidean distance: to the supporting lines (λ* not clamped)
        self._line = distance == "euclidean"
        #: :func:`capsule_penalty`'s per-link values (:data:`PER_LINK_ROWS`); the flat_from
        #: row is the S* from which a link's penalty is flat (D ≤ the penalty's flat_below;
        #: +inf for the internal one): its derivatives are not formed there
        self._per_link = np.array([np.broadcast_to(np.asarray(self.penalty_function.parameter, dtype=float), (n,)),
                                   D0, scale, weight, (D0 - self.penalty_function.flat_below) / scale, ri + r])
        self._parameter, self._D0, self._scale, _, self._flat_from, self._surface = self._per_link
        q_ = self.quadric
        #: the links and the quadric, as :func:`capsule_minima` takes them
        self._geometry = (self.links.rows, self.links.start, self.links.end, q_.A2, q_.center, q_.offset)
        #: the constants of :func:`capsule_penalty`: the links, the quadric, the distance
        #: (line or segment), the penalty law and the per-link values
        self.capsules = (*self._geometry, self._line, self.penalty_function.kind, self._per_link)

    @property
    def weight(self) -> np.ndarray:
        """ρ, one per link (L,): a row of the values :func:`capsule_penalty` reads."""
        return self._per_link[3]

    @weight.setter
    def weight(self, value) -> None:
        self._per_link[3] = value

    @staticmethod
    def _penalty(name, Ds, band):
        if name == "external":
            return ExternalPenalty()
        if name == "internal":
            return InternalPenalty()
        return BoundedExternalPenalty(1.0 - ((Ds + band) / Ds) ** 2)

    def _minima(self, q):
        """(the links' minima of the quadric (L,) [m²], the capsules' clearances (L,) [m]) at
        q, by :func:`capsule_minima` without derivatives."""
        pose, L = self.links.pose(q), len(self._D0)
        value, clearance = np.empty(L), np.empty(L)
        capsule_minima(pose.points, pose.axes, *self._geometry, self._line, self._surface, self._flat_from, _NONE,
                       value, _NONE2, _NONE3, _NONE3, clearance)
        return value, clearance

    def constraints(self, q) -> np.ndarray:
        """Dᵢ = 1 − dᵢ²/D_s,ᵢ² of every link (n,) at q (dᵢ of the criterion's ``distance``)."""
        return self._D0 - self._scale * self._minima(q)[0]

    def clearances(self, q) -> np.ndarray:
        """Every link's clearance d − rᵢ − r [m] (n,) at q."""
        return self._minima(q)[1]

    def evaluate(self, q, dq=None, order=1, along=None) -> ObstacleDerivatives:
        """h, ∇h, Hess h (order 2) and its exact rate along ``along`` (order 2), with the
        clearances (module doc), in one call of :func:`capsule_penalty`. Where every link's
        penalty is flat (P′ = P″ = 0) the derivatives are exactly zero."""
        v = None if along is None or order < 2 else np.asarray(along, dtype=float)
        n = len(q)
        grad = np.empty(n)
        hess = np.empty((n, n)) if order >= 2 else _NONE2
        rate = np.empty((n, n)) if v is not None else _NONE2
        pose, clearance = self.links.pose(q), np.empty(len(self._D0))
        value = capsule_penalty(pose.points, pose.axes, self.capsules, clearance, _NONE if v is None else v, grad,
                                hess, rate)
        if order < 2:
            return ObstacleDerivatives(value, grad, clearance=clearance)
        return ObstacleDerivatives(value, grad, hess, None if v is None else rate, clearance)


class NoObstacle(Criterion):
    """h = 0 with every derivative zero and infinite clearances: a resolver run without
    an obstacle."""

    variable = "q"

    def evaluate(self, q, dq=None, order=1, along=None) -> ObstacleDerivatives:
        n = len(q)
        zero = np.zeros((n, n)) if order >= 2 else None
        rate = None if along is None else zero
        return ObstacleDerivatives(0.0, np.zeros(n), zero, rate, self.clearances(q))

    def clearances(self, q) -> np.ndarray:
        return np.full(len(q), np.inf)


class ClearancePenalty(Criterion):
    r"""h(q) = Σᵢ ρᵢ P(Dᵢ), Dᵢ = 1 − ((cᵢ + s)/(d_s + s))², on the clearances cᵢ of any
    :class:`..numerics.distance.LinkDistance` (module doc): a first-order criterion of q
    (value and gradient; no Hessian).

    Args: distance: the link distance; penalty, safety_distance d_s [m], weight ρ (one
    number or one per link), band [m]: as :class:`ObstacleAvoidance`.
    """

    variable = "q"

    def __init__(self, distance: LinkDistance, penalty="bounded_external", safety_distance=SAFETY_DISTANCE,
                 weight=1.0, band=BAND):
        self.distance = distance
        L = distance.links
        try:
            self.weight = np.broadcast_to(np.asarray(weight, dtype=float), (L,)).copy()
        except ValueError:
            raise InvalidParameter(f"weight must be one number or {L} (one per link), got {weight!r}") from None
        self.offset = np.asarray(distance.offset[:L], dtype=float)
        #: D_s,i = s + d_s [m], the safety radius about the obstacle's core
        self.safety_radius = Ds = self.offset + float(safety_distance)
        self.penalty_function = ObstacleAvoidance._penalty(penalty, Ds, band)
        #: the clearance [m] from which a link's penalty is zero with its slope (D ≤ the
        #: penalty's flat_below ⇔ c ≥ D_s √(1 − flat_below) − s; +inf for the internal one):
        #: where every link is this far, the penalty is not evaluated
        self.reach = Ds * np.sqrt(1.0 - self.penalty_function.flat_below) - self.offset
        self._reach = self.reach.tolist()
        #: D = 1 − (c + s)²/D_s²: :func:`penalty_sum`'s D0 − scale S with S = (c + s)²
        self._ones, self._scale = np.ones(L), 1.0 / Ds**2
        self._parameter = np.broadcast_to(np.asarray(self.penalty_function.parameter, dtype=float), (L,)).copy()

    def clearances(self, q) -> np.ndarray:
        """Every link's clearance [m] at q."""
        return self.distance(q, order=0).value[:self.distance.links]

    def evaluate(self, q, dq=None, order=1, along=None) -> ObstacleDerivatives:
        """h and ∇h = Σᵢ ρᵢ P′(Dᵢ) (−2 (cᵢ + s)/D_s,ᵢ²) ∇cᵢ by :func:`penalty_sum` of
        Sᵢ = (cᵢ + s)², the sum over the links within :attr:`reach` (the others are flat, their
        gradients not formed; h = 0, ∇h = 0 where there is none); order 2 is refused (no
        Hessian)."""
        if order >= 2:
            raise InvalidParameter("the collision distances give no Hessian; valid: a first-order method "
                                   "(gradient projection, task priority, the damper QP) on a 3-D obstacle")
        c = self.distance(q, order=1, rates_for=self._within_reach)
        clearance = c.value[:self.distance.links]
        rows = self._within_reach(clearance.tolist()) if c.rows is None else c.rows
        grad = np.zeros(len(q))
        if not rows:
            return ObstacleDerivatives(0.0, grad, clearance=clearance)
        r = clearance + self.offset  # the distance from the obstacle's core
        flat_from = np.full(len(r), -np.inf)  # the links beyond reach: flat, ∇c not formed
        flat_from[rows] = np.inf
        value = penalty_sum(self.penalty_function.kind, self._parameter, self._ones, self._scale, self.weight, r * r,
                            flat_from, 2.0 * r[:, None] * c.gradient[:len(r)], _NONE3, _NONE3, _NONE, grad, _NONE2,
                            _NONE2)
        return ObstacleDerivatives(value, grad, clearance=clearance)

    def _within_reach(self, values) -> list:
        """The links whose clearance in ``values`` (a list [m], the links first) is below
        :attr:`reach`, or NaN (:func:`..numerics.distance.below`): the only ones whose
        gradients :meth:`evaluate` sums."""
        return below(values, self._reach)


def obstacle_criterion(model, obstacle, robot=None, **params) -> Criterion:
    """:class:`NoObstacle` for ``obstacle`` None; without ``robot`` :class:`ObstacleAvoidance`
    (the capsule model, with Hessians); with ``robot`` :class:`ClearancePenalty` of its
    collision distance (:func:`obstacle_distance`; its ``distance`` must then be
    ``euclidean_segment``, the only one it has)."""
    if obstacle is None:
        return NoObstacle()
    if robot is None:
        if obstacle.get("shape", "sphere") != "sphere":
            obstacle_distance(model, obstacle)  # refuses the shape in one line
        return ObstacleAvoidance(model, obstacle, **params)
    if params.get("distance", "pseudo") != "euclidean_segment":
        raise InvalidParameter(f"distance {params.get('distance', 'pseudo')!r} is a quadric of the capsule model; valid "
                               "with the collision model (resolver_params.robot): euclidean_segment")
    distance = obstacle_distance(model, obstacle, robot)
    return ClearancePenalty(distance, params.get("penalty", "bounded_external"),
                            params.get("safety_distance", SAFETY_DISTANCE), params.get("weight", 1.0),
                            params.get("band", BAND))


@register_criterion("obstacle_external")
def obstacle_external(model=None, **params):
    """Anti-collision criterion with the external penalty P = D² Heav(D)."""
    return ObstacleAvoidance(model, penalty="external", **params)


@register_criterion("obstacle_internal")
def obstacle_internal(model=None, **params):
    """Anti-collision criterion with the internal penalty P = −1/D (extended beyond D0)."""
    return ObstacleAvoidance(model, penalty="internal", **params)


@register_criterion("obstacle_bounded_external")
def obstacle_bounded_external(model=None, **params):
    """Anti-collision criterion with the bounded external penalty (acts within a band)."""
    return ObstacleAvoidance(model, penalty="bounded_external", **params)
