r"""Link–obstacle distances of the controller, with their derivatives in q (digest §6).

**Link model.** Each link is the segment between two consecutive joint origins of the
Pinocchio model (the last one ends at the tool point), swept by a ball of radius
``LINK_RADIUS[i]`` (:mod:`..robot.puma560`): a capsule. These are exactly MuJoCo's
``capsule`` geoms of ``models/puma560_planar.xml`` (``fromto`` joint to joint, same
radii). The obstacle is MuJoCo's cylinder of radius r whose axis is normal to the x-z
plane (half-length 0.3 m). The links lie in the plane y = 0, inside the cylinder's
length, so the closest points of a capsule and the cylinder lie in that plane and

    clearance_i = d_i − r_i − r,   d_i = |X_o − segment_i| (point-to-segment, in the plane),

which is what ``mj_geomDistance`` returns (checked against :meth:`Plant.clearances` in
``tests/test_distance.py``: to 1e-9 m apart, and to ≈ 1e-6 m under penetration, where
MuJoCo's convex solver returns the penetration depth to its own tolerance). The links'
radii make the obstacle, for link i's axis, a disc of radius r + rᵢ.

Every function works on all the links at once (arrays with the links along the first
axis).

**Euclidean distance** (:func:`euclidean`): the exact point-to-segment distance from the
obstacle centre X_o to the segment X(λ) = M1 + λ (M2 − M1), λ ∈ [0, 1], the nearest point
λ* = clip((X_o − M1)·e / e·e, 0, 1), e = M2 − M1.

**Pseudo-distance** (:func:`pseudo`, ref. [PER] of the thesis): the obstacle as a quadric
S(X) = Xᵀ H X + ϑᵀ X + σ (a disc: H = I, ϑ = −2 X_o, σ = |X_o|² − R²), minimised along
the segment: λ* = −∇S(M1)·e / (2 eᵀ H e) clamped to [0, 1] (the critical point), value
S* = S(X(λ*)). For a disc S* = d² − R² exactly: the pseudo-distance is the squared
Euclidean distance less R², its critical point the Euclidean nearest point. Only a
non-circular quadric (an ellipse, H ≠ I) makes the two differ.

**Derivatives.** The endpoints move with the joints before them: for joint k with axis
s_k ŷ (s_k = ±1), ∂p/∂q_k = s_k R (p − o_k), R (x, z) = (z, −x), and
∂²p/∂q_k∂q_l = −s_k s_l (p − o_max(k,l)). With f(q, λ) the function minimised along the
segment, the minimum's gradient is f_q at λ* (envelope theorem, also when λ* is clamped),
and its Hessian f_qq − f_qλ f_λqᵀ / f_λλ when λ* is interior, f_qq when it is clamped: the
distance is C¹, its Hessian jumps where the nearest point moves onto a joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..robot import puma560 as P


@dataclass(frozen=True)
class Links:
    """The n links at one configuration, as arrays over the links.

    Attributes:
        a, b: endpoints M1, M2 (x, z) [m] (n, 2); Ja, Jb: their Jacobians (n, 2, nq)
        [m/rad]; Ha, Hb: their Hessians (n, 2, nq, nq) [m/rad²] (None when not asked for);
        radius: capsule radii [m] (n,).
    """

    a: np.ndarray
    b: np.ndarray
    Ja: np.ndarray
    Jb: np.ndarray
    Ha: np.ndarray | None
    Hb: np.ndarray | None
    radius: np.ndarray

    def point(self, lam) -> np.ndarray:
        """X(λ) = M1 + λ (M2 − M1) [m] for each link's λ (n, 2)."""
        return self.a + np.asarray(lam)[:, None] * (self.b - self.a)

    def point_jacobian(self, lam) -> np.ndarray:
        """∂X(λ)/∂q at fixed λ (n, 2, nq) [m/rad]: the Jacobian of each link's point at λ."""
        w = np.asarray(lam)[:, None, None]
        return (1.0 - w) * self.Ja + w * self.Jb


@dataclass(frozen=True)
class Quadric:
    r"""S(X) = Xᵀ H X + ϑᵀ X + σ in the x-z plane; S < 0 inside, S = 0 on the boundary."""

    H: np.ndarray
    theta: np.ndarray
    sigma: float

    @classmethod
    def disc(cls, center, radius: float) -> "Quadric":
        """The disc |X − X_o| ≤ radius: H = I, ϑ = −2 X_o, σ = |X_o|² − radius²."""
        c = np.asarray(center, dtype=float)
        return cls(np.eye(2), -2.0 * c, float(c @ c - radius**2))

    def value(self, X: np.ndarray) -> np.ndarray:
        """S at each row of X (k, 2)."""
        return np.einsum("kc,cd,kd->k", X, self.H, X) + X @ self.theta + self.sigma

    def gradient(self, X: np.ndarray) -> np.ndarray:
        """∇S = 2 H X + ϑ at each row of X (k, 2)."""
        return 2.0 * X @ self.H.T + self.theta


@dataclass(frozen=True)
class LinkMinimum:
    """A function of the point minimised along each link.

    Attributes:
        value: the minima (n,) (d [m] for :func:`euclidean`, d² [m²] for
            :func:`squared_distance`, S* [m²] for :func:`pseudo`).
        lam: λ* ∈ [0, 1] (n,); point: the critical points X(λ*) [m] (n, 2).
        gradient: ∂value/∂q (n, nq); hessian: ∂²value/∂q² (n, nq, nq), or None.
    """

    value: np.ndarray
    lam: np.ndarray
    point: np.ndarray
    gradient: np.ndarray
    hessian: np.ndarray | None


class PlanarLinks:
    """The link segments of a planar revolute arm whose joint axes are all ±y (the
    planar PUMA), from its Pinocchio model.

    Args:
        model: a :class:`~puma_redundancy.robot.model.RobotModel`.
        radii: capsule radius of each link [m]; default ``LINK_RADIUS``.
    """

    def __init__(self, model, radii=P.LINK_RADIUS):
        self.model = model
        self.pmodel = model.model
        self.data = self.pmodel.createData()  # own data: never disturbs the model's
        n = self.pmodel.nq
        if len(radii) != n:
            raise ValueError(f"one capsule radius per link needed ({n}), got {len(radii)}")
        self.radii = np.array(radii, dtype=float)
        J6 = pin.computeFrameJacobian(self.pmodel, self.data, pin.neutral(self.pmodel), model.frame_id,
                                      pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        axes = J6[3:, :]
        if not (np.allclose(axes[[0, 2]], 0.0) and np.allclose(np.abs(axes[1]), 1.0)):
            raise ValueError("PlanarLinks needs every joint axis along ±y (a planar arm in x-z)")
        self.signs = np.sign(axes[1])
        self.sign_list = self.signs.tolist()
        #: the model's task is the (x, z) tool position, so kin.x and kin.J give the points
        self.task_is_xz = tuple(model.task_axes) == (0, 2)
        k = np.arange(n)
        self._moves = k[None, :] < np.arange(n + 1)[:, None]  # point j moves with joints k < j
        self._kl = np.maximum.outer(k, k)  # the later of joints k, l
        self._both = self._moves[:, :, None] & self._moves[:, None, :]
        self._ss = np.outer(self.signs, self.signs)

    def points(self, q) -> np.ndarray:
        """(x, z) [m] of the joint origins and the tool point, (n + 1, 2)."""
        data = self.data
        pin.forwardKinematics(self.pmodel, data, np.asarray(q, dtype=float))
        pin.updateFramePlacement(self.pmodel, data, self.model.frame_id)
        pts = [data.oMi[j].translation for j in range(1, self.pmodel.njoints)]
        return np.array([*pts, data.oMf[self.model.frame_id].translation])[:, ::2]

    def point_list(self, q) -> list[tuple[float, float]]:
        """:meth:`points` as a list of (x, z) float pairs, from one Pinocchio frame Jacobian
        (:meth:`points_from`; ≈ 3 µs against ≈ 6 µs for :meth:`points`)."""
        J6 = pin.computeFrameJacobian(self.pmodel, self.data, np.asarray(q, dtype=float), self.model.frame_id,
                                      pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        px, _, pz = self.data.oMf[self.model.frame_id].translation.tolist()
        return self.points_from((px, pz), J6[0:3:2])

    def points_from(self, x, J) -> list[tuple[float, float]]:
        """The joint origins and the tool point (x, z) [m] from the tool point x (x, z) and the
        (x, z) rows of the tool Jacobian J (2, n) at the same q: J_k = s_k R (p − o_k), so
        o_k = p − s_k R⁻¹ J_k = (p_x + s_k J_zk, p_z − s_k J_xk). With the measured state's
        kin.x and kin.J (task axes x, z) it needs no kinematics at all."""
        px, pz = x.tolist() if isinstance(x, np.ndarray) else x
        xs, zs = J.tolist()
        pts = [(px + s * jz, pz - s * jx) for s, jx, jz in zip(self.sign_list, xs, zs)]
        pts.append((px, pz))
        return pts

    def points_at(self, q, kin=None) -> list[tuple[float, float]]:
        """The joint origins and the tool point (x, z) [m] at q: from kin.x and kin.J (the
        Kinematics at this q, task axes x, z: :meth:`points_from`, no kinematics call) when
        given, else from one frame Jacobian (:meth:`point_list`)."""
        if kin is not None and self.task_is_xz:
            return self.points_from(kin.x, kin.J)
        return self.point_list(q)

    def at(self, q, hessians: bool = False) -> Links:
        """The n links at q, with endpoint Jacobians (and Hessians if asked)."""
        pts = self.points(q)
        n = len(pts) - 1
        rel = pts[:, None, :] - pts[None, :n, :]  # p_j − o_k (n + 1, n, 2)
        sm = self.signs * self._moves
        J = np.stack([sm * rel[:, :, 1], -sm * rel[:, :, 0]], axis=1)  # (n + 1, 2, n)
        H = None
        if hessians:  # ∂²p_j/∂q_k∂q_l = −s_k s_l (p_j − o_max(k,l)) for k, l < j
            H = -np.moveaxis(rel[:, self._kl, :], 3, 1) * (self._ss * self._both)[:, None]
        return Links(pts[:-1], pts[1:], J[:-1], J[1:], None if H is None else H[:-1],
                     None if H is None else H[1:], self.radii)


def _along(links: Links, lam, interior, grad_X, hess_X, hessian: bool):
    """Gradient (n, nq) and Hessian (n, nq, nq) in q of f(X(λ*, q)) on each link, for f
    with gradient ``grad_X`` (n, 2) and Hessian ``hess_X`` (2, 2) in X at the critical
    points (module doc)."""
    JX = links.point_jacobian(lam)
    grad = np.einsum("nc,ncq->nq", grad_X, JX)
    if not hessian:
        return grad, None
    w = lam[:, None, None, None]
    HX = (1.0 - w) * links.Ha + w * links.Hb
    H = np.swapaxes(JX, 1, 2) @ hess_X @ JX + np.einsum("nc,ncqr->nqr", grad_X, HX)
    if np.any(interior):
        e, Je = links.b - links.a, links.Jb - links.Ja
        f_lq = np.einsum("nc,ncq->nq", e @ hess_X, JX) + np.einsum("nc,ncq->nq", grad_X, Je)
        f_ll = np.einsum("nc,cd,nd->n", e, hess_X, e)
        H = H - (interior / f_ll)[:, None, None] * f_lq[:, :, None] * f_lq[:, None, :]
    return grad, 0.5 * (H + np.swapaxes(H, 1, 2))


def _nearest(links: Links, center):
    c = np.asarray(center, dtype=float)
    e = links.b - links.a
    raw = np.einsum("nc,nc->n", c - links.a, e) / np.einsum("nc,nc->n", e, e)
    lam = np.clip(raw, 0.0, 1.0)
    return c, lam, (raw > 0.0) & (raw < 1.0)


def squared_distance(links: Links, center, hessian: bool = False) -> LinkMinimum:
    """d² [m²] from ``center`` to each link's segment (its axis), smooth through d = 0."""
    c, lam, interior = _nearest(links, center)
    X = links.point(lam)
    grad, hess = _along(links, lam, interior, 2.0 * (X - c), 2.0 * np.eye(2), hessian)
    return LinkMinimum(np.einsum("nc,nc->n", X - c, X - c), lam, X, grad, hess)


def euclidean(links: Links, center, hessian: bool = False) -> LinkMinimum:
    """Exact distance d [m] from ``center`` to each link's segment (its axis, not the
    capsule surface), the nearest points, ∇d and Hess d (needs d > 0)."""
    sq = squared_distance(links, center, hessian)
    d = np.sqrt(sq.value)
    safe = np.where(d > 0, d, 1.0)
    grad = sq.gradient / (2.0 * safe)[:, None] * (d > 0)[:, None]
    hess = None
    if hessian:
        hess = (sq.hessian - 2.0 * grad[:, :, None] * grad[:, None, :]) / (2.0 * safe)[:, None, None]
    return LinkMinimum(d, sq.lam, sq.point, grad, hess)


def pseudo(links: Links, quadric: Quadric, hessian: bool = False) -> LinkMinimum:
    """Pseudo-distance S* = S(X(λ*)) [m²] of the quadric on each link, with
    λ* = −∇S(M1)·e / (2 eᵀ H e) clamped to [0, 1] (the critical point), ∇S* and Hess S*."""
    e = links.b - links.a
    eHe = np.einsum("nc,cd,nd->n", e, quadric.H, e)
    raw = -np.einsum("nc,nc->n", quadric.gradient(links.a), e) / (2.0 * eHe)
    lam = np.clip(raw, 0.0, 1.0)
    X = links.point(lam)
    grad, hess = _along(links, lam, (raw > 0.0) & (raw < 1.0), quadric.gradient(X), 2.0 * quadric.H, hessian)
    return LinkMinimum(quadric.value(X), lam, X, grad, hess)


def point_distance(p, Jp, Hp, center, hessian: bool = False) -> LinkMinimum:
    """Distance d [m] from ``center`` to points of the arm p (k, 2) with Jacobians
    Jp (k, 2, nq) and Hessians Hp (k, 2, nq, nq): ∇d = n̂ᵀ Jp,
    Hess d = Jpᵀ (I − n̂n̂ᵀ) Jp / d + Σ_c n̂_c Hp_c, n̂ = (p − center)/d (needs d > 0)."""
    v = np.asarray(p, dtype=float) - np.asarray(center, dtype=float)
    d = np.linalg.norm(v, axis=1)
    nhat = v / d[:, None]
    grad = np.einsum("kc,kcq->kq", nhat, Jp)
    hess = None
    if hessian:
        proj = np.eye(2) - nhat[:, :, None] * nhat[:, None, :]
        hess = (np.swapaxes(Jp, 1, 2) @ proj @ Jp) / d[:, None, None] + np.einsum("kc,kcqr->kqr", nhat, Hp)
    return LinkMinimum(d, np.zeros(len(d)), np.asarray(p, dtype=float), grad, hess)


def link_clearances(model, q, center, radius: float, links: PlanarLinks | None = None) -> np.ndarray:
    """MuJoCo-equivalent clearance d_i − r_i − r [m] of every link's capsule from the
    cylinder (center [m], radius [m]) at q (negative: they overlap)."""
    links = PlanarLinks(model) if links is None else links
    at = links.at(q)
    return euclidean(at, center).value - at.radius - radius


# --------------------------------------------------------------------------------------
# Planar fast path: one link at a time, in Python floats
# --------------------------------------------------------------------------------------
# The array functions above cost ≈ 60 µs (≈ 120 µs with Hessians) per control step for the
# PUMA's three links (links.at alone ≈ 16 µs), nearly all of it numpy's per-call overhead
# on (3, 2, 3) arrays; the task-priority and QP resolvers call these instead (≈ 0.5 µs per
# link for a value, ≈ 1 µs with the derivatives along q̇), checked against the arrays in
# tests/test_distance.py. The obstacle criterion's Hessian for the disc (A = I) is summed
# over the links without per-link Hessians (:meth:`..criteria.obstacle.ObstacleAvoidance._evaluate`).
#
# A point X rigidly attached to link i (it moves with joints 0..i, like every point of the
# link at a fixed λ) has, from the module doc's endpoint formulas with u_k = X − o_k,
#     ∂X/∂q_k = s_k R u_k,   ∂²X/∂q_k∂q_l = −s_k s_l u_max(k,l)   (k, l ≤ i; 0 otherwise).


class PlanarQuadratic:
    r"""f(X) = (X − c)ᵀ A (X − c) + k in the x-z plane (A symmetric 2×2, c [m], k [m²]),
    minimised along links of a planar arm: the squared distance to a point (A = I, k = 0)
    and the pseudo-distance of a disc quadric (A = H = I, c its centre, k = −R²).

    Args:
        A: ((a00, a01), (a01, a11)); center: (cx, cz) [m]; offset: k [m²].
    """

    def __init__(self, A, center, offset: float = 0.0):
        (self.a00, self.a01), (_, self.a11) = np.asarray(A, dtype=float).tolist()
        self.cx, self.cz = (float(v) for v in center)
        self.k = float(offset)

    @classmethod
    def squared_distance(cls, center) -> "PlanarQuadratic":
        """|X − center|² [m²]."""
        return cls(np.eye(2), center)

    @classmethod
    def from_quadric(cls, quadric: Quadric) -> "PlanarQuadratic":
        """S(X) = XᵀHX + ϑᵀX + σ in centred form: c = −½H⁻¹ϑ, k = σ − cᵀHc (H invertible)."""
        c = -0.5 * np.linalg.solve(quadric.H, quadric.theta)
        return cls(quadric.H, c, quadric.sigma - c @ quadric.H @ c)

    def value(self, x: float, z: float) -> float:
        """f at X = (x, z)."""
        ux, uz = x - self.cx, z - self.cz
        return ux * (self.a00 * ux + self.a01 * uz) + uz * (self.a01 * ux + self.a11 * uz) + self.k

    def gradient(self, x: float, z: float) -> tuple[float, float]:
        """g = ∇_X f = 2A(X − c) at X = (x, z)."""
        ux, uz = x - self.cx, z - self.cz
        return 2.0 * (self.a00 * ux + self.a01 * uz), 2.0 * (self.a01 * ux + self.a11 * uz)

    def nearest_on_link(self, points, i: int) -> tuple[float, float, float, bool]:
        """λ* minimising f along link i (points[i] to points[i + 1]), clamped to [0, 1]:
        (λ*, X(λ*) x, z, whether λ* is interior)."""
        (ax, az), (bx, bz) = points[i], points[i + 1]
        ex, ez = bx - ax, bz - az
        Aex, Aez = self.a00 * ex + self.a01 * ez, self.a01 * ex + self.a11 * ez
        raw = (Aex * (self.cx - ax) + Aez * (self.cz - az)) / (Aex * ex + Aez * ez)
        lam = 0.0 if raw < 0.0 else 1.0 if raw > 1.0 else raw
        return lam, ax + lam * ex, az + lam * ez, 0.0 < raw < 1.0

    def link_clearances(self, points, surface) -> list[float]:
        """√f* − sᵢ of every link, f* = f(X(λ*)) its minimum (:meth:`nearest_on_link` and
        :meth:`value`, the same floats) and sᵢ = ``surface[i]`` [m]: the clearances for a squared distance
        (f ≥ 0) and the radii sums sᵢ. A loop of its own that builds no tuples (it runs at
        every control step of the obstacle resolvers)."""
        a00, a01, a11, cx, cz, k = self.a00, self.a01, self.a11, self.cx, self.cz, self.k
        out = []
        ax, az = points[0]
        for (bx, bz), s in zip(points[1:], surface):
            ex, ez = bx - ax, bz - az
            Aex, Aez = a00 * ex + a01 * ez, a01 * ex + a11 * ez
            raw = (Aex * (cx - ax) + Aez * (cz - az)) / (Aex * ex + Aez * ez)
            lam = 0.0 if raw < 0.0 else 1.0 if raw > 1.0 else raw
            ux, uz = ax + lam * ex - cx, az + lam * ez - cz
            out.append(math.sqrt(ux * (a00 * ux + a01 * uz) + uz * (a01 * ux + a11 * uz) + k) - s)
            ax, az = bx, bz
        return out

    def at_point_along(self, points, signs, i: int, x: float, z: float, dq):
        """(f, ∇f (list), q̇ᵀ Hess f q̇) at the point X = (x, z) attached to link i, for joint
        rates q̇ (list): ∇f_k = g·∂X/∂q_k and the second derivative along q̇ without the
        Hessian, 2 Ẋᵀ A Ẋ + g·(q̇ᵀ ∂²X/∂q² q̇), g = 2A(X − c) (≈ 1 µs against ≈ 4 µs for the
        Hessian)."""
        gx, gz = self.gradient(x, z)
        grad, vx, vz, ax, az, _ = _rates_along(points, signs, i, x, z, gx, gz, dq)
        f = self.value(x, z)
        vAv = vx * (self.a00 * vx + self.a01 * vz) + vz * (self.a01 * vx + self.a11 * vz)
        return f, grad, 2.0 * vAv + gx * ax + gz * az

    def link_minimum_along(self, points, signs, i: int, dq):
        """(f*, ∇f*, q̇ᵀ Hess f* q̇, λ*) of the minimum of f along link i, for joint rates q̇
        (list): the minimum's Hessian (module doc: f_qq, less f_qλ f_λqᵀ / f_λλ where λ* is
        interior) applied twice to q̇, without forming it."""
        lam, x, z, interior = self.nearest_on_link(points, i)
        gx, gz = self.gradient(x, z)
        grad, vx, vz, ax, az, W = _rates_along(points, signs, i, x, z, gx, gz, dq)
        f = self.value(x, z)
        a00, a01, a11 = self.a00, self.a01, self.a11
        curv = 2.0 * (vx * (a00 * vx + a01 * vz) + vz * (a01 * vx + a11 * vz)) + gx * ax + gz * az
        if interior:  # − (f_λq·q̇)² / f_λλ, f_λq·q̇ = 2 (Ae)·Ẋ + W_i g·R e
            (px, pz), (bx, bz) = points[i], points[i + 1]
            ex, ez = bx - px, bz - pz
            Aex, Aez = a00 * ex + a01 * ez, a01 * ex + a11 * ez
            flq = 2.0 * (Aex * vx + Aez * vz) + W * (gx * ez - gz * ex)
            curv -= flq * flq / (2.0 * (Aex * ex + Aez * ez))
        return f, grad, curv, lam

    def link_distance_along(self, points, signs, i: int, dq) -> tuple[list, float]:
        """(∇d (list), q̇ᵀ Hess d q̇) of the distance d = √f* to link i (f* the minimum of
        :meth:`link_minimum_along`) for joint rates q̇ (list): what the task priority's escape
        law and the damper QP's rows need of a link."""
        f, grad, curv, _ = self.link_minimum_along(points, signs, i, dq)
        return distance_from_squared_along(f, grad, curv, dq)[1:]

def _rates_along(points, signs, i, x, z, gx, gz, dq):
    """For X = (x, z) attached to link i, g = ∇_X f = (gx, gz) and joint rates q̇ (list):
    ∇f (n-list; g·∂X/∂q_k = s_k g·R u_k), the velocity Ẋ = Σ ∂X/∂q_k q̇_k = R Σ ω_k u_k
    (ω_k = s_k q̇_k) and q̇ᵀ(∂²X/∂q²)q̇ = −Σ_m u_m (W_m² − W_{m−1}²), W_m = ω_0 + … + ω_m
    (the Hessian's entries −s_k s_l u_max(k,l) summed over k, l). Returns
    (∇f, Ẋ x, Ẋ z, that acceleration x, z, W_i)."""
    grad = []
    yx = yz = ax = az = W = 0.0
    for s, (ox, oz), v in zip(signs[:i + 1], points, dq):
        ux, uz = x - ox, z - oz
        grad.append(s * (gx * uz - gz * ux))
        om = s * v
        yx, yz = yx + om * ux, yz + om * uz
        dW2 = om * (om + 2.0 * W)  # W_m² − W_{m−1}²
        ax, az = ax - dW2 * ux, az - dW2 * uz
        W += om
    grad += [0.0] * (len(signs) - i - 1)
    return grad, yz, -yx, ax, az, W


def distance_from_squared_along(f: float, grad: list, curvature: float, dq):
    """d = √f [m], ∇d = ∇f/(2d) and the second derivative along q̇ (list),
    q̇ᵀ Hess d q̇ = (q̇ᵀ Hess f q̇ − 2 (∇d·q̇)²)/(2d), from a squared distance f, its gradient
    (list) and q̇ᵀ Hess f q̇ (∇d = 0 where d = 0, as :func:`euclidean`)."""
    d = math.sqrt(f)
    if not d > 0.0:
        return d, [0.0] * len(grad), 0.5 * curvature
    inv = 0.5 / d
    g = [v * inv for v in grad]
    rate = 0.0  # ∇d·q̇
    for a, b in zip(g, dq):
        rate += a * b
    return d, g, (curvature - 2.0 * rate * rate) * inv
