r"""Anti-collision criteria h(q) = Σᵢ ρᵢ P(Dᵢ(q)) for a disc obstacle (digest §6).

The thesis's anti-collision function is h = h0 + Σᵢ ρᵢ P(Dᵢ) with h0 = ½ q̇ᵀq̇; h0 is a
criterion of q̇ (``joint_velocity_norm`` is 2 h0), so a criterion here is the penalty
part, of q, and the resolvers of :mod:`..resolvers.obstacle` add h0's gradient as the
damping of the self-motion.

Constraint per link i (thesis eq. 5.1, normalised):

    Dᵢ(q) = 1 − dᵢ(q)² / D_s,ᵢ² ≤ 0,   D_s,ᵢ = r + rᵢ + d_s,

with dᵢ the distance from the obstacle centre to link i's segment (:mod:`..distance`),
r the obstacle's radius, rᵢ the link's capsule radius and d_s the safety distance
[m]: Dᵢ ≤ 0 exactly when the capsule keeps d_s from the cylinder, i.e. MuJoCo's
clearance ≥ d_s. The thesis's D = D_s² − d² is divided by D_s² so that D is
dimensionless and one weight ρ fits every link (the zero set and the sign are the
thesis's). With ``distance="pseudo"`` dᵢ² comes from the pseudo-distance of the disc
grown by the link radius, S* = dᵢ² − (r + rᵢ)², and the margin d_m² = D_s,ᵢ² − (r + rᵢ)²:
D = (d_m² − S*)/D_s² is then the same function (module doc of :mod:`..distance`), so both
distances give the same safety circle r + d_s around the obstacle's surface.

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
C¹). Registered as ``obstacle_external``, ``obstacle_internal`` and
``obstacle_bounded_external``; built with defaults they use :data:`DEFAULT_OBSTACLE`,
the ``obstacle_pinv`` scenario's cylinder, so that the generic finite-difference test
of ``tests/test_criteria.py`` checks them where links really cross it.

The criterion is evaluated one link at a time in Python floats
(:class:`..distance.PlanarQuadratic`; ≈ 10 µs against ≈ 60 µs for the array functions
of :mod:`..distance`, which stay the reference: :meth:`ObstacleAvoidance._evaluate_arrays`,
``arrays=True``, tested equal to round-off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import puma560_params as P
from ..distance import PlanarLinks, PlanarQuadratic, Quadric, pseudo, squared_distance
from ..checks import number
from ..errors import InvalidParameter
from .base import Criterion, register_criterion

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

DISTANCES = ("euclidean", "pseudo")

#: Evaluations kept by :meth:`ObstacleAvoidance.evaluate` (q and q ± δ of one step).
MEMO_SIZE = 3


@dataclass(frozen=True)
class Evaluation:
    """h, ∇h, Hess h (or None) and each link's clearance d − rᵢ − r [m] at one q."""

    value: float
    gradient: np.ndarray
    hessian: np.ndarray | None
    clearance: np.ndarray


class Penalty:
    """P(D) with P′ and P″, element-wise on an array of constraint values."""

    def __call__(self, D: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def one(self, D: float, link: int) -> tuple[float, float, float]:  # pragma: no cover
        """P, P′, P″ of one link's constraint value D (a float; np.where costs ≈ 1 µs a call)."""
        raise NotImplementedError

    def zero_below(self, link: int) -> float:
        """A D at or below which P = P′ = P″ = 0 for this link (−inf: none)."""
        return -math.inf


class ExternalPenalty(Penalty):
    """P = D² Heav(D) (zero while D ≤ 0)."""

    def __call__(self, D):
        on = D > 0
        return np.where(on, D * D, 0.0), np.where(on, 2.0 * D, 0.0), np.where(on, 2.0, 0.0)

    def one(self, D, link):
        return (D * D, 2.0 * D, 2.0) if D > 0 else (0.0, 0.0, 0.0)

    def zero_below(self, link):
        return 0.0


class InternalPenalty(Penalty):
    """P = −1/D for D ≤ D0 < 0, then −(1/D0)((D/D0)² − 3 D/D0 + 3) (Haftka & Starnes 1976),
    which matches value, slope and curvature at D0."""

    def __init__(self, switch: float = INTERNAL_SWITCH):
        if not switch < 0:
            raise InvalidParameter(f"internal penalty switch must be < 0, got {switch}")
        self.D0 = float(switch)

    def __call__(self, D):
        a = self.D0
        barrier = D <= a
        Db = np.where(barrier, D, a)  # no division by a D near 0 in the unused branch
        u = D / a
        return (np.where(barrier, -1.0 / Db, -(u * u - 3.0 * u + 3.0) / a),
                np.where(barrier, 1.0 / Db**2, -(2.0 * u - 3.0) / a**2),
                np.where(barrier, -2.0 / Db**3, -2.0 / a**3))

    def one(self, D, link):
        a = self.D0
        if D <= a:
            return -1.0 / D, 1.0 / D**2, -2.0 / D**3
        u = D / a
        return -(u * u - 3.0 * u + 3.0) / a, -(2.0 * u - 3.0) / a**2, -2.0 / a**3


class BoundedExternalPenalty(Penalty):
    """P = (D − D_b)² Heav(D − D_b), D_b < 0 the band's outer edge (one per link)."""

    def __init__(self, D_b):
        self.D_b = np.asarray(D_b, dtype=float)
        self._D_b = np.atleast_1d(self.D_b).tolist()

    def __call__(self, D):
        u = D - self.D_b
        on = u > 0
        return np.where(on, u * u, 0.0), np.where(on, 2.0 * u, 0.0), np.where(on, 2.0, 0.0)

    def one(self, D, link):
        u = D - self._D_b[link if len(self._D_b) > 1 else 0]
        return (u * u, 2.0 * u, 2.0) if u > 0 else (0.0, 0.0, 0.0)

    def zero_below(self, link):
        return self._D_b[link if len(self._D_b) > 1 else 0]


def _positive(name, v):
    return number(name, v, minimum=0.0, strict=True)


PENALTIES = ("external", "internal", "bounded_external")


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
    """(centre (2,) [m], radius [m]) of an obstacle given as {"center": [x, z], "radius": r}."""
    if not (isinstance(obstacle, dict) and set(obstacle) == {"center", "radius"}):
        raise InvalidParameter(f'obstacle must be {{"center": [x, z], "radius": r}}, got {obstacle!r}')
    c = np.asarray(obstacle["center"], dtype=float)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise InvalidParameter(f"obstacle center must be 2 finite numbers [m], got {obstacle['center']!r}")
    return c, _positive("obstacle radius", obstacle["radius"])


class ObstacleAvoidance(Criterion):
    r"""h(q) = Σᵢ ρᵢ P(Dᵢ(q)) (module doc); a criterion of q.

    Args:
        model: the RobotModel (its Pinocchio model gives the link segments).
        obstacle: {"center": [x, z] m, "radius": m}; default :data:`DEFAULT_OBSTACLE`.
        penalty: "external", "internal" or "bounded_external".
        distance: "euclidean" (point to segment) or "pseudo" (the disc as a quadric).
        safety_distance: d_s [m] between capsule surface and cylinder.
        weight: ρ, one number or one per link.
        band: [m] width of the bounded external penalty's band beyond the safety circle.
        link_radius: capsule radius per link [m].
        arrays: evaluate with the array functions of :mod:`..distance`
            (:meth:`_evaluate_arrays`) instead of the float path: the same values to
            round-off, and bit for bit those the committed baselines' start configurations
            were computed with (see ``ObstacleExtendedJacobian.start_configuration``).
    """

    variable = "q"

    def __init__(self, model, obstacle=None, penalty="bounded_external", distance="pseudo",
                 safety_distance=SAFETY_DISTANCE, weight=1.0, band=BAND, link_radius=P.LINK_RADIUS,
                 arrays: bool = False):
        if model is None:
            from ..model import RobotModel

            model = RobotModel.planar_puma()
        self.center, self.radius = check_obstacle(DEFAULT_OBSTACLE if obstacle is None else obstacle)
        check_penalty_params(penalty, distance, safety_distance, band, weight)
        self.distance = distance
        self.safety_distance = float(safety_distance)
        self.links = PlanarLinks(model, link_radius)
        n = len(self.links.radii)
        try:
            self.weight = np.broadcast_to(np.asarray(weight, dtype=float), (n,)).copy()
        except ValueError:
            raise InvalidParameter(
                f"weight must be one number or {n} (one per link), got {weight!r}") from None
        #: D_s,i = r + r_i + d_s [m]: the safety radius of each link's segment around the centre.
        self.safety_radius = self.radius + self.links.radii + self.safety_distance
        self.quadric = Quadric.disc(self.center, self.radius)
        r, ri, Ds = self.radius, self.links.radii, self.safety_radius
        #: the pseudo-distance's margin d_m² per link: D_s² − (r + rᵢ)² (module doc)
        self.margin_sq = Ds**2 - (r + ri) ** 2
        #: S* of the disc grown by rᵢ is S* of the obstacle's disc less 2 r rᵢ + rᵢ²
        self.grow = 2.0 * r * ri + ri**2
        self.penalty = penalty
        self.arrays = bool(arrays)
        self.penalty_function = self._penalty(penalty, Ds, band)
        self._memo: list = []  # (q.tobytes(), Evaluation), newest first
        # the float path's per-link constants and f: d² (Euclidean) or S* (pseudo) of link i's axis
        self._form = (PlanarQuadratic.squared_distance(self.center) if distance == "euclidean"
                      else PlanarQuadratic.from_quadric(self.quadric))
        # D_i = D0_i − f_i / D_s,i² and d_i² = f_i + d2_i, f = d² (Euclidean) or S* (pseudo)
        scale = 1.0 / Ds**2
        euclid = distance == "euclidean"
        D0 = np.ones_like(scale) if euclid else scale * (self.margin_sq + self.grow)
        d2 = np.zeros_like(scale) if euclid else np.full_like(scale, r * r)
        # per link: D0_i, 1/D_s,i², ρ_i, d2_i, r_i + r (clearance = d − r_i − r), and the D at or
        # below which the penalty is flat (zero)
        flat = [self.penalty_function.zero_below(i) for i in range(n)]
        self._per_link = list(zip(D0.tolist(), scale.tolist(), self.weight.tolist(), d2.tolist(),
                                  (ri + r).tolist(), flat))

    @staticmethod
    def _penalty(name, Ds, band):
        if name == "external":
            return ExternalPenalty()
        if name == "internal":
            return InternalPenalty()
        return BoundedExternalPenalty(1.0 - ((Ds + band) / Ds) ** 2)

    def constraints(self, q, hessian: bool = False):
        """(dᵢ² [m²] (n,), Dᵢ (n,), ∇Dᵢ (n, nq), Hess Dᵢ (n, nq, nq) or None), Dᵢ = 1 − dᵢ²/D_s,ᵢ²."""
        links = self.links.at(q, hessian)
        scale = 1.0 / self.safety_radius**2
        if self.distance == "euclidean":
            m = squared_distance(links, self.center, hessian)
            d2, D = m.value, 1.0 - scale * m.value
        else:  # the pseudo-distance of the grown disc, D = (d_m² − S*ᵢ)/D_s²
            m = pseudo(links, self.quadric, hessian)
            d2, D = m.value + self.radius**2, scale * (self.margin_sq - (m.value - self.grow))
        gD = -scale[:, None] * m.gradient  # both: ∂D/∂q = −(∂d²/∂q)/D_s²
        HD = None if m.hessian is None else -scale[:, None, None] * m.hessian
        return d2, D, gD, HD

    def evaluate_at(self, kin) -> Evaluation:
        """h, ∇h and the clearances at the state of ``kin`` (a Kinematics), not memoised: what
        a gradient projection asks once per control step (the memo of :meth:`evaluate` would
        cost ≈ 1 µs and never hit there)."""
        links = self.links
        if self.arrays or not links.task_is_xz:
            return self.evaluate(kin.q, kin=kin)
        return self._evaluate(links.points_from(kin.x, kin.J), False)

    def evaluate(self, q, hessian: bool = False, kin=None) -> Evaluation:
        """h, ∇h (and Hess h) and each link's clearance, from one pass over the links;
        ``kin``, the Kinematics at this q if the caller has it, gives the link points
        without a Pinocchio call (:meth:`PlanarLinks.points_from`).

        The last :data:`MEMO_SIZE` evaluations are memoised on the exact q (a pure function
        of q: the extended Jacobian asks for ∇h and Hess h at q and q ± δ in each step)."""
        key = np.asarray(q, dtype=float).tobytes()
        for k, hit in self._memo:  # newest first
            if k == key and (hit.hessian is not None or not hessian):
                return hit
        links = self.links
        if self.arrays:
            ev = self._evaluate_arrays(q, hessian)
        else:
            ev = self._evaluate(links.points_from(kin.x, kin.J) if kin is not None and links.task_is_xz
                                else links.point_list(q), hessian)
        self._memo.insert(0, (key, ev))
        del self._memo[MEMO_SIZE:]
        return ev

    def _evaluate(self, points, hessian):
        """:meth:`_evaluate_arrays` one link at a time in Python floats, from the link points
        (:meth:`PlanarLinks.point_list`): the array form cost ≈ 60 µs per evaluation (≈ 120 µs
        with the Hessian), nearly all numpy call overhead on (3, 2, 3) arrays; this one
        ≈ 8–12 µs (≈ 11–18 µs with the Hessian), link points included. A link whose penalty
        is flat there (P′ = P″ = 0) adds nothing to ∇h or Hess h: its derivatives are skipped."""
        form, signs, penalty = self._form, self.links.sign_list, self.penalty_function
        n = len(signs)
        value, grad, clearance = 0.0, [0.0] * n, []
        hess = [[0.0] * n for _ in range(n)] if hessian else None
        per_link = zip(form.link_minima(points), self._per_link)
        for i, ((f, x, z, interior), (D0, scale, w, d2, surface, flat)) in enumerate(per_link):
            d2 += f
            clearance.append((math.sqrt(d2) if d2 > 0.0 else 0.0) - surface)
            D = D0 - scale * f
            if D <= flat:  # P = P′ = P″ = 0: nothing to add
                continue
            p, dp, ddp = penalty.one(D, i)
            value += w * p
            if dp == 0.0 and not (hessian and ddp != 0.0):
                continue
            # ∇D = −∇f/D_s², so ∇h += w P′ ∇D and Hess h += w P″ ∇D∇Dᵀ + w P′ Hess D
            c = -w * dp * scale
            form.add_at(points, signs, i, x, z, interior, grad, hess, c, w * ddp * scale * scale, c)
        return Evaluation(value, np.array(grad), None if hess is None else np.array(hess),
                          np.array(clearance))

    def _evaluate_arrays(self, q, hessian):
        """:meth:`evaluate` with the array functions of :mod:`..distance` (the reference
        the float path is tested against)."""
        d2, D, gD, HD = self.constraints(q, hessian)
        p, dp, ddp = self.penalty_function(D)
        w = self.weight
        grad = (w * dp) @ gD
        hess = None
        if hessian:
            hess = np.einsum("n,nq,nr->qr", w * ddp, gD, gD) + np.einsum("n,nqr->qr", w * dp, HD)
        clearance = np.sqrt(np.maximum(d2, 0.0)) - self.links.radii - self.radius
        return Evaluation(float(w @ p), grad, hess, clearance)

    def value(self, q, dq=None):
        return self.evaluate(q).value

    def gradient(self, q, dq=None):
        return self.evaluate(q).gradient

    def hessian(self, q, dq=None):
        return self.evaluate(q, True).hessian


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
