r"""Link–obstacle distances of the controller, with their derivatives in q.

**Link model.** Each link is the segment between two consecutive joint origins of the
Pinocchio model (the last one ends at the tool point), swept by a ball of radius rᵢ: a
capsule. Points are taken in the task's coordinates (the world axes ``model.task_axes``:
(x, z) for the planar PUMA, (x, y, z) for a spatial arm) and the obstacle is a ball of
centre X_o and radius r in those coordinates. For the planar PUMA the capsules are
MuJoCo's ``capsule`` geoms of ``models/puma560_planar.xml`` (``fromto`` joint to joint,
radii ``LINK_RADIUS`` of :mod:`..robot.puma560`) and the ball is the section of MuJoCo's
cylinder, whose axis is normal to the x-z plane (half-length 0.3 m): the links lie in the
plane y = 0, inside the cylinder's length, so the closest points of a capsule and the
cylinder lie in that plane and

    clearance_i = d_i − r_i − r,   d_i = |X_o − segment_i| (point to segment),

which is what ``mj_geomDistance`` returns (checked against the plant's clearances in
``tests/test_distance.py``: to 1e-9 m apart, and to ≈ 1e-6 m under penetration, where
MuJoCo's convex solver returns the penetration depth to its own tolerance).

Every function works on all the links at once (arrays with the links along the first
axis: points (links, m), Jacobians (links, m, n), Hessians (links, m, n, n)).

**Minimum of a quadric along a link** (:func:`pseudo_distance`): a quadric
S(X) = (X − c)ᵀ A (X − c) + k (A symmetric positive definite) minimised along the segment
X(λ) = M1 + λ e, e = M2 − M1, λ ∈ [0, 1]: the critical point
λ* = clip(−∇S(M1)·e / (2 eᵀ A e), 0, 1) and the value S* = S(X(λ*)). It is the thesis's
pseudo-distance (ref. [PER]) of the obstacle written S(X) = Xᵀ H X + ϑᵀ X + σ
(A = H, c = −½ H⁻¹ ϑ, k = σ − cᵀ H c; a disc: H = I, ϑ = −2 X_o, σ = |X_o|² − r²). For a
ball (A = I, c = X_o) S* = d² + k exactly and λ* is the Euclidean nearest point: the
**Euclidean distance** (:func:`euclidean`) is d = √S* of the ball with k = 0. Only a
non-spherical quadric (an ellipse, A ≠ I) makes the pseudo-distance's critical point
differ from the nearest point.

**Derivatives in q.** A point p fixed to the body after joint j − 1 (joint j's origin,
or the tool point) moves with the revolute joints l < j, of world axes ω_l through o_l:

    ∂p/∂q_l = ω_l × (p − o_l),   ∂²p/∂q_k∂q_l = ω_a × ∂p/∂q_b   (a = min(k, l), b = max(k, l)).

Along joint rates v the axes turn, ω̇_l = Ω_{l−1} × ω_l with Ω_l = Σ_{i≤l} v_i ω_i the
angular velocity of body l, so the rates of those derivatives are exact too:

    d/ds ∂p/∂q_l = ω̇_l × (p − o_l) + ω_l × (ṗ − ȯ_l),
    d/ds ∂²p/∂q_k∂q_l = ω̇_a × ∂p/∂q_b + ω_a × d/ds ∂p/∂q_b,

(d/ds at s = 0 with q moved by s v; ṗ = (∂p/∂q) v). With f(q, λ) = S(X(λ, q)) the
function minimised along the segment, the minimum's gradient is f_q at λ* (envelope
theorem, also when λ* is clamped), its Hessian f_qq − f_qλ f_λqᵀ / f_λλ when λ* is
interior and f_qq when it is clamped: the distance is C¹, its Hessian jumps where the
nearest point moves onto a joint. The Hessian's product with v and its rate along v
differentiate the same expressions with λ̇* = −f_λq·v / f_λλ (interior; 0 clamped).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import InvalidParameter
from ..robot import puma560 as P

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Floor of eᵀ A e (the curvature of S along a link) in the divisions by it: a link of
#: zero length (two joint origins at one point, e.g. the Panda's shoulder) has e = 0, so
#: λ* = 0 and the interior-point term vanishes instead of 0/0.
CURVATURE_FLOOR = 1e-300

#: (ω @ SKEW).reshape(k, 3, 3) is K(ω) with K(ω) x = ω × x, for k axes ω at once.
SKEW = np.zeros((3, 3, 3))
SKEW[2, 1, 0] = SKEW[0, 2, 1] = SKEW[1, 0, 2] = 1.0
SKEW[1, 2, 0] = SKEW[2, 0, 1] = SKEW[0, 1, 2] = -1.0
SKEW = SKEW.reshape(3, 9)


def _skew(w: np.ndarray) -> np.ndarray:
    """K(ω) (k, 3, 3) of the rows of w (k, 3): K(ω) x = ω × x."""
    return (w @ SKEW).reshape(-1, 3, 3)


class ArmPose(NamedTuple):
    """The joint origins and the tool point (n + 1, 3) [m], and the joint axes (n, 3), in
    world coordinates at one configuration."""

    points: np.ndarray
    axes: np.ndarray


class Points(NamedTuple):
    """Points of the arm in task coordinates with their derivatives in q (None: not asked).

    Attributes:
        x: positions (k, m) [m]; J: ∂x/∂q (k, m, n) [m/rad]; H: ∂²x/∂q² (k, m, n, n)
        [m/rad²]; dJ, dH: the rates of J and H along the joint rates of
        :attr:`Links.along` (d/ds at q + s v: J's is H v).
    """

    x: np.ndarray
    J: np.ndarray | None = None
    H: np.ndarray | None = None
    dJ: np.ndarray | None = None
    dH: np.ndarray | None = None

    def take(self, index) -> "Points":
        """The points ``index`` (a slice or index array) with their derivatives."""
        return Points(*[None if a is None else a[index] for a in self])


class Links(NamedTuple):
    """Segments from the points ``a`` to the points ``b`` (a capsule of ``radius`` [m] each;
    a = b: a ball around a point), their derivatives taken along the joint rates ``along``
    (n,) where given."""

    a: Points
    b: Points
    radius: np.ndarray
    along: np.ndarray | None = None


@dataclass(frozen=True)
class Quadric:
    r"""S(X) = (X − c)ᵀ A (X − c) + k in task coordinates: A symmetric positive definite
    (m, m) [1], centre c (m,) [m], offset k [m²]; S < 0 inside, S = 0 on the boundary."""

    A: np.ndarray
    center: np.ndarray
    offset: float = 0.0
    #: ∇²S = 2A, derived
    A2: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "A", np.asarray(self.A, dtype=float))
        object.__setattr__(self, "center", np.asarray(self.center, dtype=float))
        object.__setattr__(self, "offset", float(self.offset))
        object.__setattr__(self, "A2", 2.0 * self.A)

    @classmethod
    def ball(cls, center, radius: float = 0.0) -> "Quadric":
        """|X − center|² − radius²: the disc (m = 2) or ball, the squared distance for radius 0."""
        c = np.asarray(center, dtype=float)
        return cls(np.eye(len(c)), c, -float(radius) ** 2)

    @classmethod
    def general(cls, H, theta, sigma: float) -> "Quadric":
        """XᵀHX + ϑᵀX + σ (the thesis's form) in centred form: c = −½H⁻¹ϑ, k = σ − cᵀHc."""
        H = np.asarray(H, dtype=float)
        c = -0.5 * np.linalg.solve(H, np.asarray(theta, dtype=float))
        return cls(H, c, float(sigma - c @ H @ c))

    def value(self, X: np.ndarray) -> np.ndarray:
        """S at each row of X (k, m)."""
        u = np.asarray(X, dtype=float) - self.center
        return np.einsum("kc,cd,kd->k", u, self.A, u) + self.offset


class LinkMinimum(NamedTuple):
    """A function of the point minimised along each link, with its derivatives in q.

    Attributes:
        value: the minima (L,) (S* [m²] for :func:`pseudo_distance`, d [m] for
            :func:`euclidean`).
        lam: λ* ∈ [0, 1] (L,) (clamped); raw: λ* before the clamp (L,);
        point: the critical points X(λ*) [m] (L, m).
        slope: ∇_X S at the critical points (L, m); edge: e = M2 − M1 (L, m);
            edge_slope: 2A e (L, m); edge_curvature: f_λλ = eᵀ 2A e (L,) (floored at
            :data:`CURVATURE_FLOOR`): the terms the derivatives reuse.
        gradient: ∂value/∂q (L, n); hessian: ∂²value/∂q² (L, n, n);
        curvature: vᵀ (∂²value/∂q²) v (L,) for the joint rates v of the links;
        hessian_rate: the Hessian's rate along v (L, n, n) (:func:`pseudo_distance` only);
        None where not asked for.
    """

    value: np.ndarray
    lam: np.ndarray
    raw: np.ndarray
    point: np.ndarray
    slope: np.ndarray
    edge: np.ndarray
    edge_slope: np.ndarray
    edge_curvature: np.ndarray
    gradient: np.ndarray | None = None
    hessian: np.ndarray | None = None
    curvature: np.ndarray | None = None
    hessian_rate: np.ndarray | None = None


class ArmLinks:
    """The link segments of a serial arm of revolute joints, from its Pinocchio model.

    Args:
        model: a :class:`~puma_redundancy.robot.model.RobotModel` (its task axes give the
            coordinates, its tool frame the last link's end).
        radii: capsule radius of each link [m] (one per joint); default ``LINK_RADIUS``
            (the planar PUMA's).
    """

    def __init__(self, model, radii=P.LINK_RADIUS):
        pm = model.model
        n = pm.nq
        serial = (pm.nv == n == pm.njoints - 1 and list(pm.parents)[1:] == list(range(n))
                  and pm.frames[model.frame_id].parentJoint == n)
        if not serial:
            raise InvalidParameter("link distances need a serial chain of 1-DoF joints with the tool on "
                                   "the last")
        self.model, self.pmodel = model, pm
        self.data = pm.createData()  # its own data: never disturbs the model's
        J6 = pin.computeFrameJacobian(pm, self.data, pin.neutral(pm), model.frame_id, _LWA)
        if not np.allclose(np.linalg.norm(J6[3:], axis=0), 1.0):
            raise InvalidParameter("link distances need revolute joints")
        try:
            self.radii = np.array(radii, dtype=float).reshape(n)
        except ValueError:
            raise InvalidParameter(f"link_radius must give one capsule radius per link ({n}), "
                                   f"got {radii!r}") from None
        if not np.all(np.isfinite(self.radii) & (self.radii >= 0)):
            raise InvalidParameter(f"link_radius must be finite and >= 0 [m], got {radii!r}")
        self.axes_index = list(model.task_axes)
        #: the translations of the joints' and the tool frame's placements in ``data``: views
        #: of its memory, which every Pinocchio call below updates in place
        self._origins = [self.data.oMi[j].translation for j in range(1, n + 1)] + [
            self.data.oMf[model.frame_id].translation]
        #: the task axes as an index: a slice (a view) where they are evenly spaced
        ax = self.axes_index
        steps = set(np.diff(ax).tolist())
        self._ax = slice(ax[0], ax[-1] + 1, steps.pop()) if len(steps) == 1 and ax[1] > ax[0] else ax
        k = np.arange(n)
        moves = k[None, :] < np.arange(n + 1)[:, None]  # point j moves with joints k < j
        #: (n + 1)·n × (n + 1): row (j, k) takes p_j − o_k where point j moves with joint k, else 0
        diff = np.zeros((n + 1, n, n + 1))
        j_idx, k_idx = np.nonzero(moves)
        diff[j_idx, k_idx, j_idx] += 1.0
        diff[j_idx, k_idx, k_idx] -= 1.0
        self._diff = diff.reshape((n + 1) * n, n + 1)
        self._lo, self._hi = np.minimum.outer(k, k), np.maximum.outer(k, k)

    def pose(self, q) -> ArmPose:
        """Joint origins, tool point and joint axes at q (one Pinocchio frame Jacobian)."""
        J6 = pin.computeFrameJacobian(self.pmodel, self.data, np.asarray(q, dtype=float), self.model.frame_id,
                                      _LWA)
        return ArmPose(np.array(self._origins), J6[3:].T)

    def points(self, pose: ArmPose, order: int = 1, along=None) -> Points:
        """The joint origins and the tool point in task coordinates (n + 1 points), with
        Jacobians (order ≥ 1), Hessians (order 2) and, along the joint rates ``along``,
        the rates of the Jacobians (and of the Hessians, order 2) (module doc)."""
        ax, (N, n) = self._ax, (len(pose.points), len(pose.axes))
        x = pose.points[:, ax]
        if order < 1:
            return Points(x)
        K = _skew(pose.axes)
        rel = (self._diff @ pose.points).reshape(N, n, 3)  # p_j − o_k (0 where p_j does not move with k)
        J3 = np.swapaxes((K @ rel[..., None])[..., 0], 1, 2)  # (n + 1, 3, n): ω_k × (p_j − o_k)
        H = dJ3 = dH = None
        if order >= 2:
            Kt, J3b = K[:, ax][self._lo], J3[:, :, self._hi]
            H = np.einsum("klcd,jdkl->jckl", Kt, J3b)
        if along is not None:
            v = np.asarray(along, dtype=float)
            wv = pose.axes * v[:, None]
            parent = np.cumsum(wv, axis=0) - wv  # Ω_{k−1}, the angular velocity of joint k's parent body
            K_dot = _skew(np.vecdot(_skew(parent), pose.axes[:, None, :]))  # K(ω̇_k), ω̇_k = Ω_{k−1} × ω_k
            rel_dot = (self._diff @ (J3 @ v)).reshape(N, n, 3)
            dJ3 = np.swapaxes((K_dot @ rel[..., None] + K @ rel_dot[..., None])[..., 0], 1, 2)
            if order >= 2:
                dH = (np.einsum("klcd,jdkl->jckl", K_dot[:, ax][self._lo], J3b)
                      + np.einsum("klcd,jdkl->jckl", Kt, dJ3[:, :, self._hi]))
        return Points(x, J3[:, ax], H, None if dJ3 is None else dJ3[:, ax], dH)

    def links(self, points: Points, along=None) -> Links:
        """The n links: from each joint origin to the next, the last to the tool point."""
        return Links(points.take(slice(None, -1)), points.take(slice(1, None)), self.radii, along)

    def at(self, q, order: int = 1, along=None) -> Links:
        """The n links at q with the derivatives of :meth:`points`."""
        return self.links(self.points(self.pose(q), order, along), along)


#: The name the drawing of the planar PUMA's runs (app/plots.py) uses.
PlanarLinks = ArmLinks


def nearest(a: np.ndarray, b: np.ndarray, quadric: Quadric) -> LinkMinimum:
    """S* and λ* of ``quadric`` on the segments from the points a to the points b (L, m)
    (a link's endpoints, :attr:`Points.x`), without derivatives (module doc)."""
    ua = a - quadric.center
    e = b - a
    Ae = e @ quadric.A2
    f_ll = np.maximum(np.vecdot(Ae, e), CURVATURE_FLOOR)  # eᵀ 2A e
    raw = np.vecdot(Ae, ua) / -f_ll
    lam = np.minimum(np.maximum(raw, 0.0), 1.0)
    step = lam[:, None] * e
    u = ua + step
    g = u @ quadric.A2
    return LinkMinimum(0.5 * np.vecdot(u, g) + quadric.offset, lam, raw, a + step, g, e, Ae, f_ll)


def minimum_derivatives(m: LinkMinimum, links: Links, quadric: Quadric, order: int = 1) -> LinkMinimum:
    """``m`` (:func:`nearest` on the endpoints of ``links``) with its gradient, its Hessian
    (order 2) and, where the links carry rates along v, vᵀ Hess v and (order 2) the
    Hessian's rate along v (module doc)."""
    a, b = links.a, links.b
    w = m.lam[:, None, None]
    g, e, Ae = m.slope, m.edge, m.edge_slope
    Je = b.J - a.J
    JX = a.J + w * Je
    grad = np.vecdot(g[:, :, None], JX, axis=1)
    v = links.along
    if order < 2 and v is None:
        return m._replace(gradient=grad)
    cut = ((m.raw > 0.0) & (m.raw < 1.0)) / m.edge_curvature  # 1/f_λλ where λ* is interior, else 0
    hess = curvature = hess_rate = None
    if v is not None:
        X0, e_dot = JX @ v, Je @ v  # Ẋ at fixed λ, ė
        f_lv = np.vecdot(Ae, X0) + np.vecdot(g, e_dot)  # f_qλ·v
        dJX = a.dJ + w * (b.dJ - a.dJ)  # J_X's rate at fixed λ
        curvature = np.vecdot(X0 @ quadric.A2, X0) + np.vecdot(g, dJX @ v) - cut * f_lv * f_lv
    if order >= 2:
        f_ql = np.vecdot(Ae[:, :, None], JX, axis=1) + np.vecdot(g[:, :, None], Je, axis=1)  # ∂²f/∂q∂λ
        He = b.H - a.H
        HX = a.H + w[..., None] * He
        B = quadric.A2 @ JX
        hess = (np.swapaxes(JX, 1, 2) @ B + np.vecdot(g[:, :, None, None], HX, axis=1)
                - cut[:, None, None] * f_ql[:, :, None] * f_ql[:, None, :])
        if v is not None:
            lam_dot = -cut * f_lv  # λ̇*
            lam_dot3 = lam_dot[:, None, None]
            dJe = b.dJ - a.dJ
            dJX_total = dJX + lam_dot3 * Je
            g_dot = (X0 + lam_dot[:, None] * e) @ quadric.A2
            M = np.swapaxes(dJX_total, 1, 2) @ B
            dHX_total = a.dH + w[..., None] * (b.dH - a.dH) + lam_dot3[..., None] * He
            d_fqq = (M + np.swapaxes(M, 1, 2) + np.vecdot(g_dot[:, :, None, None], HX, axis=1)
                     + np.vecdot(g[:, :, None, None], dHX_total, axis=1))
            d_fql = (np.vecdot(Ae[:, :, None], dJX_total, axis=1)
                     + np.vecdot((e_dot @ quadric.A2)[:, :, None], JX, axis=1)
                     + np.vecdot(g[:, :, None], dJe, axis=1) + np.vecdot(g_dot[:, :, None], Je, axis=1))
            d_fll = 2.0 * np.vecdot(Ae, e_dot)
            cross = d_fql[:, :, None] * f_ql[:, None, :]
            hess_rate = (d_fqq - cut[:, None, None] * (cross + np.swapaxes(cross, 1, 2))
                         + (cut * cut * d_fll)[:, None, None] * f_ql[:, :, None] * f_ql[:, None, :])
    return m._replace(gradient=grad, hessian=hess, curvature=curvature, hessian_rate=hess_rate)


def pseudo_distance(links: Links, quadric: Quadric, order: int = 1) -> LinkMinimum:
    """S* = S(X(λ*)) [m²] of ``quadric`` on each link and λ*, with the derivatives of
    :func:`minimum_derivatives` up to ``order`` (0: none)."""
    m = nearest(links.a.x, links.b.x, quadric)
    return m if order < 1 else minimum_derivatives(m, links, quadric, order)


def distance_from_squared(sq: LinkMinimum, along=None) -> LinkMinimum:
    """d = √f [m] from a squared distance f (:func:`pseudo_distance` of a ball with
    k = 0), with ∇d = ∇f/(2d), Hess d = (Hess f − 2∇d∇dᵀ)/(2d) and
    vᵀ Hess d v = (vᵀ Hess f v − 2 (∇d·v)²)/(2d) from those of f that are given, v = ``along``
    (∇d = 0 where d = 0; no Hessian rate)."""
    d = np.sqrt(np.maximum(sq.value, 0.0))
    half = np.divide(0.5, d, out=np.zeros_like(d), where=d > 0)  # 1/(2d)
    grad = hess = curvature = None
    if sq.gradient is not None:
        grad = sq.gradient * half[:, None]
    if sq.hessian is not None:
        hess = (sq.hessian - 2.0 * grad[:, :, None] * grad[:, None, :]) * half[:, None, None]
    if sq.curvature is not None:
        rate = grad @ along
        curvature = (sq.curvature - 2.0 * rate * rate) * half
    return sq._replace(value=d, gradient=grad, hessian=hess, curvature=curvature, hessian_rate=None)


def euclidean(links: Links, center, order: int = 1) -> LinkMinimum:
    """Exact distance d [m] from ``center`` to each link's segment (its axis, not the
    capsule surface), the nearest points, ∇d, Hess d (order 2) and vᵀ Hess d v where the
    links carry rates along v (needs d > 0)."""
    return distance_from_squared(pseudo_distance(links, Quadric.ball(center), order), links.along)


def link_clearances(model, q, center, radius: float, links: ArmLinks | None = None) -> np.ndarray:
    """MuJoCo-equivalent clearance d_i − r_i − r [m] of every link's capsule from the
    obstacle (center [m] in task coordinates, radius [m]) at q (negative: they overlap)."""
    links = ArmLinks(model) if links is None else links
    at = links.at(q, order=0)
    return euclidean(at, center, order=0).value - at.radius - radius
