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

The criterion is evaluated in Python floats (:meth:`ObstacleAvoidance._evaluate`: value,
gradient and Hessian in one pass over the links, shared by all three through a memo on q;
≈ 4–11 µs against ≈ 60–120 µs for the array functions of :mod:`..distance`, which stay the
reference: :meth:`ObstacleAvoidance._evaluate_arrays`, tested equal to round-off); with the
Hessian the same pass gives its rate along the motion, which the extended Jacobian needs,
in closed form (tested against finite differences).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..robot import puma560 as P
from ..numerics.distance import PlanarLinks, Quadric, pseudo, squared_distance
from ..checks import number
from ..errors import InvalidParameter
from .base import Criterion, QMemo, register_criterion
from ..robot.model import RobotModel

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


class Evaluation(NamedTuple):
    """h, ∇h, Hess h (or None) and each link's clearance d − rᵢ − r [m] at one q.

    A NamedTuple, built at every control step of the obstacle resolvers: ≈ 0.3 µs against
    ≈ 1 µs for the frozen dataclass it was."""

    value: float
    gradient: np.ndarray
    hessian: np.ndarray | None
    clearance: np.ndarray
    #: with the Hessian, of the float path: the rate of Hess h along the evaluation's joint
    #: rates (nested rows; :meth:`ObstacleAvoidance.hessian_rate`), else None
    rate: list | None = None


class Penalty:
    """P(D) with P′ and P″, element-wise on an array of constraint values."""

    def __call__(self, D: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def one(self, D: float, link: int) -> tuple[float, float, float]:  # pragma: no cover
        """P, P′, P″ of one link's constraint value D (a float; np.where costs ≈ 1 µs a call)."""
        raise NotImplementedError

    def third(self, D: float, link: int) -> float:
        """P‴ of one link's constraint value D (the Hessian's rate along the motion): zero for
        the quadratic pieces of every penalty here."""
        return 0.0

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

    def third(self, D, link):
        return 6.0 / D**4 if D <= self.D0 else 0.0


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
    """

    variable = "q"

    def __init__(self, model, obstacle=None, penalty="bounded_external", distance="pseudo",
                 safety_distance=SAFETY_DISTANCE, weight=1.0, band=BAND, link_radius=P.LINK_RADIUS):
        if model is None:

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
        self.penalty_function = self._penalty(penalty, Ds, band)
        self._memo = QMemo()  # Evaluations
        # the float path (:meth:`_evaluate`): D_i = D0_i − (d_i² + k)/D_s,i², with k = 0 and D0 = 1
        # (Euclidean) or k = S* − d² = −r² (the disc's offset) and D0 = (d_m² + grow)/D_s² (pseudo)
        scale = 1.0 / Ds**2
        if distance == "euclidean":
            self._offset, D0 = 0.0, np.ones_like(scale)
        else:
            self._offset, D0 = -r * r, scale * (self.margin_sq + self.grow)
        self._center = tuple(self.center.tolist())
        # per link: D0_i, 1/D_s,i², ρ_i, r_i + r (clearance = d − r_i − r), and the D at or
        # below which the penalty is flat (zero)
        flat = [self.penalty_function.zero_below(i) for i in range(n)]
        self._per_link = list(zip(D0.tolist(), scale.tolist(), self.weight.tolist(), (ri + r).tolist(), flat))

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
        return self._evaluate(self.links.points_at(kin.q, kin), False)

    def evaluate(self, q, hessian: bool = False, kin=None, along=None) -> Evaluation:
        """h, ∇h (and Hess h with its rate along the joint rates ``along``, zero if None) and
        each link's clearance, from one pass over the links; ``kin``, the Kinematics at this
        q if the caller has it, gives the link points without a Pinocchio call
        (:meth:`PlanarLinks.points_from`).

        The last :data:`~.base.MEMO_SIZE` evaluations are memoised on the exact q (and, with
        the Hessian, ``along``): a pure function of them, so value, gradient, Hessian and
        its rate share one evaluation, and a caller that differentiates numerically asks at
        q ± δ too."""
        key = QMemo.key(q) if along is None else QMemo.key(q) + QMemo.key(along)
        hit = self._memo.get(key)
        if hit is not None and (hit.hessian is not None or not hessian):
            return hit
        v = None if along is None else np.asarray(along, dtype=float).tolist()
        return self._memo.put(key, self._evaluate(self.links.points_at(q, kin), hessian, v))

    def _evaluate(self, points, hessian, v=None):
        r""":meth:`_evaluate_arrays` in Python floats from the link points
        (:meth:`PlanarLinks.point_list`), for the disc, and with the Hessian its rate along
        the joint rates v (a list; None: zero). Both distances minimise d² = |X − c|² along
        each link (:mod:`..distance`). With u_i = X_i(λ*) − c on link i, e_i its vector,
        v_k = c − o_k (o_k joint k's origin), a × b = a_x b_z − a_z b_x and b⊥ = (b_z, −b_x),
        for joints k ≤ l ≤ i (zero for a joint after the link):

            ½ ∂_k d_i² = s_k u_i × v_k,
            ½ ∂_k∂_l d_i² = s_k s_l (v_k·u_i + v_k·v_l − [λ* interior] (e_i × v_k)(e_i × v_l)/e_i·e_i)

        (the module doc of :mod:`..distance` with A = I: g·∂²X/∂q_k∂q_l + 2 ∂X_kᵀ∂X_l =
        2 s_k s_l v_k·(X − o_l), f_λq_k = 2 s_k e × v_k). The chain rule of h = Σ ρᵢ P(Dᵢ),
        Dᵢ = D0ᵢ − (dᵢ² + k)/D_s,ᵢ², with c1ᵢ = −2ρᵢP′ᵢ/D_s,ᵢ² and c2ᵢ = 4ρᵢP″ᵢ/D_s,ᵢ⁴, then
        sums over the links i ≥ l only three suffix sums, U_l = Σ c1ᵢ uᵢ, C_l = Σ c1ᵢ and
        M_l = Σ c2ᵢ uᵢuᵢᵀ − [interior] (c1ᵢ/eᵢ·eᵢ) eᵢeᵢᵀ:

            ∂_l h = s_l U_l × v_l,   ∂_k∂_l h = s_k s_l v_k·A_l,   A_l = U_l + C_l v_l + R M_l v_l⊥,

        R (a, b) = (−b, a), so no per-link Jacobian or Hessian is formed. The rate of
        Hess h along v, what the extended Jacobian's (d/dt ∂g/∂q) q̇ needs, differentiates
        the same sums in the same pass: the joint origins move as ȯ_{k+1} = ȯ_k + W_k K(o_{k+1} − o_k)
        (W_k = Σ_{j≤k} s_j v_j, K(x, z) = (z, −x)), the nearest point as u̇ = ȯ_i + W_i K(X − o_i)
        + λ̇ e (λ̇ = (ė·(c − o_i) − e·ȯ_i)/e·e where λ* is interior, ė = W_i K e), Ḋ = −2 u·u̇/D_s²,
        P‴ from :meth:`Penalty.third`, and (d/ds) ∂_k∂_l h = s_k s_l (−ȯ_k·A_l + v_k·Ȧ_l).

        Measured with the internal penalty (link points apart, ≈ 3 µs from a frame Jacobian):
        the array form ≈ 60 µs per evaluation (≈ 120 µs with the Hessian); this one ≈ 4 µs,
        ≈ 11 µs with the Hessian and its rate (≈ 16 µs as two passes, the rate's over stored
        per-link terms, ≈ 40 µs more as the central difference of two Hessians). A link whose
        penalty is flat (P′ = P″ = 0) adds nothing."""
        signs, penalty, k_off = self.links.sign_list, self.penalty_function, self._offset
        cx, cz = self._center
        n = len(signs)
        per_link = self._per_link
        value, grad, clearance = 0.0, [0.0] * n, [0.0] * n
        hess = rate = None
        if hessian:
            hess, rate = [[0.0] * n for _ in range(n)], [[0.0] * n for _ in range(n)]
            W, odot, Wk = [], [(0.0, 0.0)], 0.0  # W_k and the joint origins' velocities ȯ_k
            for k, s in enumerate(signs):
                Wk += 0.0 if v is None else s * v[k]
                W.append(Wk)
                (ox, oz), (px, pz), (dx, dz) = points[k], points[k + 1], odot[k]
                odot.append((dx + Wk * (pz - oz), dz - Wk * (px - ox)))
            # per joint k: s_k v_k and −s_k ȯ_k, the factors of Hess h_kl and of its rate
            sv = [(s * (cx - ox), s * (cz - oz), -s * dx, -s * dz)
                  for s, (ox, oz), (dx, dz) in zip(signs, points, odot)]
            dUx = dUz = dC = d00 = d01 = d11 = 0.0  # the rates of the suffix sums
        Ux = Uz = C = m00 = m01 = m11 = 0.0  # suffix sums over the links i ≥ l
        bx, bz = points[n]
        for i in range(n - 1, -1, -1):  # from the last link: the suffix sums grow with i ↓
            ax, az = points[i]
            D0, scale, w, surface, flat = per_link[i]
            ex, ez = bx - ax, bz - az
            vx, vz = cx - ax, cz - az  # v_i: points[i] is joint i's origin
            ee = ex * ex + ez * ez
            raw = (ex * vx + ez * vz) / ee
            lam = 0.0 if raw < 0.0 else 1.0 if raw > 1.0 else raw
            ux, uz = lam * ex - vx, lam * ez - vz
            sq = ux * ux + uz * uz  # d² [m²]
            clearance[i] = math.sqrt(sq) - surface
            D = D0 - scale * (sq + k_off)
            if D > flat:  # else P = P′ = P″ = 0: nothing to add
                p, dp, ddp = penalty.one(D, i)
                value += w * p
                c1 = -2.0 * w * dp * scale
                Ux, Uz, C = Ux + c1 * ux, Uz + c1 * uz, C + c1
                if hessian:
                    c2 = 4.0 * w * ddp * scale * scale
                    m00, m01, m11 = m00 + c2 * ux * ux, m01 + c2 * ux * uz, m11 + c2 * uz * uz
                    (ox, oz), Wi = odot[i], W[i]
                    fx, fz = ox + Wi * (uz + vz), oz - Wi * (ux + vx)  # Ẋ at fixed λ (X − o_i = u + v)
                    Dr = -2.0 * scale * (ux * fx + uz * fz)  # Ḋ
                    c1r = -2.0 * w * ddp * scale * Dr
                    c2r = 4.0 * w * penalty.third(D, i) * scale * scale * Dr
                    if 0.0 < raw < 1.0:  # λ* interior: its term and λ̇
                        ce, cer = c1 / ee, c1r / ee
                        m00, m01, m11 = m00 - ce * ex * ex, m01 - ce * ex * ez, m11 - ce * ez * ez
                        erx, erz = Wi * ez, -Wi * ex  # ė = W_i K e
                        lr = (erx * vx + erz * vz - ex * ox - ez * oz) / ee
                        fx, fz = fx + lr * ex, fz + lr * ez
                        d00 -= cer * ex * ex + 2.0 * ce * erx * ex
                        d01 -= cer * ex * ez + ce * (erx * ez + ex * erz)
                        d11 -= cer * ez * ez + 2.0 * ce * erz * ez
                    dUx, dUz, dC = dUx + c1r * ux + c1 * fx, dUz + c1r * uz + c1 * fz, dC + c1r
                    d00 += c2r * ux * ux + 2.0 * c2 * fx * ux
                    d01 += c2r * ux * uz + c2 * (fx * uz + ux * fz)
                    d11 += c2r * uz * uz + 2.0 * c2 * fz * uz
            # joint i: ∇h_i and the column i of Hess h and of its rate (rows k ≤ i) from the
            # sums over links ≥ i
            si = signs[i]
            grad[i] = si * (Ux * vz - Uz * vx)
            if hessian:
                Ax = si * (Ux + C * vx - (m01 * vz - m11 * vx))  # s_i A_i
                Az = si * (Uz + C * vz + (m00 * vz - m01 * vx))
                wx, wz = odot[i]  # v̇_i = −ȯ_i
                Bx = si * (dUx + dC * vx - C * wx - (d01 * vz - d11 * vx) + (m01 * wz - m11 * wx))  # s_i Ȧ_i
                Bz = si * (dUz + dC * vz - C * wz + (d00 * vz - d01 * vx) - (m00 * wz - m01 * wx))
                row, rrow = hess[i], rate[i]
                for k, (svx, svz, sox, soz) in enumerate(sv[:i + 1]):
                    row[k] = hess[k][i] = svx * Ax + svz * Az
                    rrow[k] = rate[k][i] = sox * Ax + soz * Az + svx * Bx + svz * Bz
            bx, bz = ax, az
        return Evaluation(value, np.array(grad), None if hess is None else np.array(hess),
                          np.array(clearance), rate)

    def hessian_rate(self, q, dq, v):
        """d/ds Hess h(q + s v) at s = 0 (n, n), in closed form (:meth:`_evaluate`)."""
        return np.array(self.evaluate(q, True, along=v).rate)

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
