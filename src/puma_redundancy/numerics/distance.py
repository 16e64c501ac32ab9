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
axis: points (links, m), gradients (links, n), Hessians (links, n, n)). The points'
derivatives and the chain rule below are one compiled kernel, :func:`link_minima`, from
the arm's pose (joint origins and axes) to each link's minimum and its derivatives.

**Minimum of a quadric along a link** (:func:`pseudo_distance`): a quadric
S(X) = (X − c)ᵀ A (X − c) + k (A symmetric positive definite) minimised along the segment
X(λ) = M1 + λ e, e = M2 − M1, λ ∈ [0, 1]: the critical point
λ* = clip(−∇S(M1)·e / (2 eᵀ A e), 0, 1) and the value S* = S(X(λ*)). It is the thesis's
pseudo-distance (ref. [PER]) of the obstacle written S(X) = Xᵀ H X + ϑᵀ X + σ
(A = H, c = −½ H⁻¹ ϑ, k = σ − cᵀ H c; a disc: H = I, ϑ = −2 X_o, σ = |X_o|² − r²). For a
ball (A = I, c = X_o) S* = d² + k exactly and λ* is the Euclidean nearest point: the
**Euclidean distance** (:func:`euclidean`) is d = √S* of the ball with k = 0. Only a
non-spherical quadric (an ellipse, A ≠ I) makes the pseudo-distance's critical point
differ from the nearest point. Left unclamped, λ* is the foot of the perpendicular on
the link's supporting line, and S* of the ball of radius 0 is the squared distance to
that line (:func:`line_distance`), the thesis's Euclidean distance (ch. V, eq. 5.5).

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

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin

from ..errors import InvalidParameter
from ..robot import puma560 as P

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Floor of eᵀ A e (the curvature of S along a link) in the divisions by it: a link of
#: zero length (two joint origins at one point, e.g. the Panda's shoulder) has e = 0, so
#: λ* = 0 and the interior-point term vanishes instead of 0/0.
CURVATURE_FLOOR = 1e-300


class ArmPose(NamedTuple):
    """The joint origins and the tool point (n + 1, 3) [m], and the joint axes as columns
    (3, n) (the angular rows of the tool frame's world-aligned Jacobian), in world
    coordinates at one configuration."""

    points: np.ndarray
    axes: np.ndarray


class Points(NamedTuple):
    """Points of the arm in task coordinates: positions (k, m) [m]."""

    x: np.ndarray


class Links(NamedTuple):
    """Segments of an arm at one pose, from point ``start`` to point ``end`` of the pose
    (indices (L,) into its joint origins and tool point; start = end: a ball around a
    point), a capsule of ``radius`` [m] each; their derivatives are taken along the joint
    rates ``along`` (n,) where given."""

    arm: "ArmLinks"
    pose: ArmPose
    start: np.ndarray
    end: np.ndarray
    radius: np.ndarray
    along: np.ndarray | None = None

    @property
    def a(self) -> Points:
        """The segments' first endpoints in task coordinates (L, m) [m]."""
        return Points(self.pose.points[self.start][:, self.arm.rows])

    @property
    def b(self) -> Points:
        """The segments' second endpoints in task coordinates (L, m) [m]."""
        return Points(self.pose.points[self.end][:, self.arm.rows])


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
        lam: λ* ∈ [0, 1] (L,) (clamped);
        point: the critical points X(λ*) [m] (L, m).
        gradient: ∂value/∂q (L, n); hessian: ∂²value/∂q² (L, n, n);
        curvature: vᵀ (∂²value/∂q²) v (L,) for the joint rates v of the links;
        hessian_rate: the Hessian's rate along v (L, n, n) (:func:`pseudo_distance` only);
        None where not asked for.
    """

    value: np.ndarray
    lam: np.ndarray
    point: np.ndarray
    gradient: np.ndarray | None = None
    hessian: np.ndarray | None = None
    curvature: np.ndarray | None = None
    hessian_rate: np.ndarray | None = None


@numba.njit(cache=True)
def _cross(out, a, b):
    """out[:] = a × b (3-vectors)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True)
def _square_root(value, gradient, hessian, curvature, along, order, with_curvature):
    """f → d = √f in place, with ∇d = ∇f/(2d), Hess d = (Hess f − 2∇d∇dᵀ)/(2d) and
    vᵀ Hess d v = (vᵀ Hess f v − 2 (∇d·v)²)/(2d) (∇d = 0 where d = 0)."""
    L, n = value.shape[0], gradient.shape[1]
    for i in range(L):
        d = np.sqrt(max(value[i], 0.0))
        half = 0.5 / d if d > 0.0 else 0.0  # 1/(2d)
        value[i] = d
        if order < 1:
            continue
        s = 0.0
        for k in range(n):
            gradient[i, k] *= half
            if with_curvature:
                s += gradient[i, k] * along[k]
        if with_curvature:
            curvature[i] = (curvature[i] - 2.0 * s * s) * half
        if order >= 2:
            for k in range(n):
                for l in range(n):
                    hessian[i, k, l] = (hessian[i, k, l] - 2.0 * gradient[i, k] * gradient[i, l]) * half


@numba.njit(cache=True)
def _zero_derivatives(gradient, hessian, curvature, rate):
    """Every output derivative array (the empty ones too) set to zero."""
    gradient[:] = 0.0
    hessian[:] = 0.0
    curvature[:] = 0.0
    rate[:] = 0.0


@numba.njit(cache=True)
def link_minima(points, axes, rows, start, end, A2, center, offset, along, root, line, below, value, lam, point,
                gradient, hessian, curvature, rate):
    """The minimum of S(X) = ½ (X − c)ᵀ A2 (X − c) + k along each segment of an arm's
    points, with its derivatives in q (module doc), written into the output arrays.

    Args: the joint origins and tool point (N, 3) [m] and the joint axes as columns (3, n)
    in world coordinates (point j moves with the joints k < j); the task ``rows`` (m,); the
    segments' endpoint indices ``start``, ``end`` (L,); A2 = 2A (m, m), c (m,), k; the
    joint rates v = ``along`` (n,), or an empty array (none); ``root``: the outputs are
    those of d = √S* (the Euclidean distance of a ball with k = 0), without Hessian rate;
    ``line``: λ* is not clamped to [0, 1], the minimum is taken along each link's
    supporting line (:func:`line_distance`); ``below`` (L,) [m²], or an empty array (every
    link): the derivatives are formed only for the links whose minimum S* is below it (or
    NaN), the others' are zero (a criterion flat beyond a distance needs none of them there).

    Outputs: the minima ``value`` (L,), λ* (L,), X(λ*) (L, m), and where they have L rows
    (an empty array: not asked for) the ``gradient`` (L, n), the ``hessian`` (L, n, n),
    vᵀ Hess v (L,) and the Hessian's rate along v (L, n, n) (both need v; the Hessian's
    rate needs the Hessian).

    Compiled: the points' Jacobians, Hessians and their rates and the segments' chain
    rule are a few hundred multiply-adds over an arm's links and joints, which numpy
    spreads over some hundred array calls whose overhead dominates the control step. Its
    numpy form is the reference of tests/test_distance.py."""
    N, n, m, L = points.shape[0], axes.shape[1], rows.shape[0], start.shape[0]
    order = 2 if hessian.shape[0] == L > 0 else 1 if gradient.shape[0] == L > 0 else 0
    with_rate = along.shape[0] == n
    with_curvature = with_rate and curvature.shape[0] == L > 0
    with_hessian_rate = with_rate and order == 2 and rate.shape[0] == L > 0
    x = np.empty((N, m))
    for j in range(N):
        for r in range(m):
            x[j, r] = points[j, rows[r]]
    per_link = np.empty((2, L))
    raw, f_ll = per_link[0], per_link[1]
    per_row = np.empty((3, L, m))
    g, e, Ae = per_row[0], per_row[1], per_row[2]
    u = np.empty(m)
    for i in range(L):
        a, b = start[i], end[i]
        for r in range(m):
            e[i, r] = x[b, r] - x[a, r]
        s_ee, s_eu = 0.0, 0.0
        for c in range(m):
            t = 0.0
            for r in range(m):
                t += e[i, r] * A2[r, c]
            Ae[i, c] = t
            s_ee += t * e[i, c]
            s_eu += t * (x[a, c] - center[c])
        f_ll[i] = max(s_ee, CURVATURE_FLOOR)  # eᵀ 2A e
        raw[i] = s_eu / -f_ll[i]
        lam[i] = raw[i] if line else min(max(raw[i], 0.0), 1.0)
        for r in range(m):
            point[i, r] = x[a, r] + lam[i] * e[i, r]
            u[r] = x[a, r] - center[r] + lam[i] * e[i, r]
        s = 0.0
        for c in range(m):
            t = 0.0
            for r in range(m):
                t += u[r] * A2[r, c]
            g[i, c] = t
            s += u[c] * t
        value[i] = 0.5 * s + offset
    wanted = np.ones(L, dtype=np.bool_)
    if below.shape[0] == L:
        for i in range(L):
            wanted[i] = not value[i] >= below[i]  # (a NaN is wanted: its NaN reaches the outputs)
    if order < 1 or not wanted.any():
        _zero_derivatives(gradient, hessian, curvature, rate)
        if root:
            _square_root(value, gradient, hessian, curvature, along, order, with_curvature)
        return
    # the points' derivatives (module doc), in world coordinates: the Jacobians of every point
    # (the rates ṗ need them), their rates and Hessians of the wanted links' endpoints only
    needed = np.zeros(N, dtype=np.bool_)
    for i in range(L):
        if wanted[i]:
            needed[start[i]] = needed[end[i]] = True
    J3 = np.zeros((N, 3, n))
    rel = np.empty((N, n, 3))  # p_j − o_k
    for j in range(N):
        for k in range(min(j, n)):
            for c in range(3):
                rel[j, k, c] = points[j, c] - points[k, c]
            _cross(J3[j, :, k], axes[:, k], rel[j, k])
    rates = with_curvature or with_hessian_rate
    dJ3 = np.zeros((N if rates else 0, 3, n))
    w_dot = np.zeros((n, 3))
    vectors = np.empty((3, 3))
    t1, t2, rel_dot = vectors[0], vectors[1], vectors[2]
    if rates:
        omega = np.zeros(3)  # Ω_{k−1}, the angular velocity of joint k's parent body
        for k in range(n):
            _cross(w_dot[k], omega, axes[:, k])  # ω̇_k = Ω_{k−1} × ω_k
            for c in range(3):
                omega[c] += along[k] * axes[c, k]
        p_dot = np.zeros((N, 3))
        for j in range(N):
            for k in range(n):
                for c in range(3):
                    p_dot[j, c] += J3[j, c, k] * along[k]
        for j in range(N):
            if not needed[j]:
                continue
            for k in range(min(j, n)):
                for c in range(3):
                    rel_dot[c] = p_dot[j, c] - p_dot[k, c]
                _cross(t1, w_dot[k], rel[j, k])
                _cross(t2, axes[:, k], rel_dot)
                for c in range(3):
                    dJ3[j, c, k] = t1[c] + t2[c]
    H3 = np.zeros((N if order >= 2 else 0, 3, n, n))
    dH3 = np.zeros((N if with_hessian_rate else 0, 3, n, n))
    if order >= 2:
        for j in range(N):
            if not needed[j]:
                continue
            for k in range(min(j, n)):  # k ≤ l < j (J_j[:, l] = 0 from l = j on), then mirrored
                for l in range(k, min(j, n)):
                    _cross(H3[j, :, k, l], axes[:, k], J3[j, :, l])
                    for c in range(3):
                        H3[j, c, l, k] = H3[j, c, k, l]
                    if with_hessian_rate:
                        _cross(t1, w_dot[k], J3[j, :, l])
                        _cross(t2, axes[:, k], dJ3[j, :, l])
                        for c in range(3):
                            dH3[j, c, k, l] = dH3[j, c, l, k] = t1[c] + t2[c]
    # the segments' chain rule
    grad, hess = gradient, hessian
    rows_n = np.empty((6, m, n))  # one link's scratch, one allocation a shape
    JX, Je, dJX, dJe, B, dJXt = rows_n[0], rows_n[1], rows_n[2], rows_n[3], rows_n[4], rows_n[5]
    rows_1 = np.empty((5, m))
    X0, e_dot, dJXv, g_dot, Ae_dot = rows_1[0], rows_1[1], rows_1[2], rows_1[3], rows_1[4]
    joints_1 = np.empty((2, n))
    f_ql, d_fql = joints_1[0], joints_1[1]
    rows_nn = np.empty((2, m, n, n))
    HX, He = rows_nn[0], rows_nn[1]
    M = np.empty((n, n))
    for i in range(L):
        _zero_derivatives(gradient[i:i + 1], hessian[i:i + 1], curvature[i:i + 1], rate[i:i + 1])
        if not wanted[i]:
            continue
        a, b, w = start[i], end[i], lam[i]
        nk = min(max(a, b), n)  # joints 0 … nk − 1 move the link's endpoints: its columns from nk on are zero
        for r in range(m):
            R = rows[r]
            for k in range(nk):
                Je[r, k] = J3[b, R, k] - J3[a, R, k]
                JX[r, k] = J3[a, R, k] + w * Je[r, k]
                if rates:
                    dJe[r, k] = dJ3[b, R, k] - dJ3[a, R, k]
                    dJX[r, k] = dJ3[a, R, k] + w * dJe[r, k]
        for k in range(nk):
            t = 0.0
            for r in range(m):
                t += g[i, r] * JX[r, k]
            grad[i, k] = t
        # interior: λ* inside the link, or anywhere on the line of a link of non-zero length
        interior = 1.0 if (line and f_ll[i] > CURVATURE_FLOOR) or 0.0 < raw[i] < 1.0 else 0.0
        cut = interior / f_ll[i]  # 1/f_λλ where λ* is interior, else 0
        f_lv = 0.0
        if rates:
            for r in range(m):
                s0, s1, s2 = 0.0, 0.0, 0.0
                for k in range(nk):
                    s0 += JX[r, k] * along[k]
                    s1 += Je[r, k] * along[k]
                    s2 += dJX[r, k] * along[k]
                X0[r], e_dot[r], dJXv[r] = s0, s1, s2  # Ẋ at fixed λ, ė, J_X's rate times v
            s = 0.0
            for r in range(m):
                f_lv += Ae[i, r] * X0[r] + g[i, r] * e_dot[r]  # f_qλ·v
                s += g[i, r] * dJXv[r]
                for c in range(m):
                    s += X0[r] * A2[r, c] * X0[c]
            if with_curvature:
                curvature[i] = s - cut * f_lv * f_lv
        if order < 2:
            continue
        for k in range(nk):
            t = 0.0
            for r in range(m):
                t += Ae[i, r] * JX[r, k] + g[i, r] * Je[r, k]
            f_ql[k] = t  # ∂²f/∂q∂λ
        for r in range(m):
            R = rows[r]
            for k in range(nk):
                t = 0.0
                for c in range(m):
                    t += A2[r, c] * JX[c, k]
                B[r, k] = t
                for l in range(k, nk):  # the Hessians are symmetric: their upper triangles, k ≤ l
                    He[r, k, l] = H3[b, R, k, l] - H3[a, R, k, l]
                    HX[r, k, l] = H3[a, R, k, l] + w * He[r, k, l]
        for k in range(nk):
            for l in range(k, nk):
                t = 0.0
                for r in range(m):
                    t += JX[r, k] * B[r, l] + g[i, r] * HX[r, k, l]
                hess[i, k, l] = hess[i, l, k] = t - cut * f_ql[k] * f_ql[l]
        if not with_hessian_rate:
            continue
        lam_dot = -cut * f_lv  # λ̇*
        for c in range(m):
            s0, s1 = 0.0, 0.0
            for r in range(m):
                s0 += (X0[r] + lam_dot * e[i, r]) * A2[r, c]
                s1 += e_dot[r] * A2[r, c]
            g_dot[c], Ae_dot[c] = s0, s1
        d_fll = 0.0
        for r in range(m):
            d_fll += 2.0 * Ae[i, r] * e_dot[r]
        for r in range(m):
            for k in range(nk):
                dJXt[r, k] = dJX[r, k] + lam_dot * Je[r, k]  # J_X's total rate
        for k in range(nk):
            t = 0.0
            for r in range(m):
                t += (Ae[i, r] * dJXt[r, k] + Ae_dot[r] * JX[r, k] + g[i, r] * dJe[r, k]
                      + g_dot[r] * Je[r, k])
            d_fql[k] = t
        for k in range(nk):
            for l in range(nk):
                t = 0.0
                for r in range(m):
                    t += dJXt[r, k] * B[r, l]
                M[k, l] = t
        for k in range(nk):
            for l in range(k, nk):
                t = M[k, l] + M[l, k]
                for r in range(m):
                    R = rows[r]
                    dHX = dH3[a, R, k, l] + w * (dH3[b, R, k, l] - dH3[a, R, k, l]) + lam_dot * He[r, k, l]
                    t += g_dot[r] * HX[r, k, l] + g[i, r] * dHX
                rate[i, k, l] = rate[i, l, k] = (t - cut * (d_fql[k] * f_ql[l] + f_ql[k] * d_fql[l])
                                                 + cut * cut * d_fll * f_ql[k] * f_ql[l])
    if root:
        _square_root(value, gradient, hessian, curvature, along, order, with_curvature)


#: outputs not asked for (1, 2 and 3 axes), or no joint rates
_NONE, _NONE2, _NONE3 = np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0, 0))


def _rates(along):
    """Joint rates as a float array (None: none)."""
    return None if along is None else np.asarray(along, dtype=float)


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
        #: the task axes (m,), an index into world coordinates
        self.rows = np.array(model.task_axes, dtype=np.int64)
        #: the translations of the joints' and the tool frame's placements in ``data``: views
        #: of its memory, which every Pinocchio call below updates in place
        self._origins = tuple(self.data.oMi[j].translation for j in range(1, n + 1)) + (
            self.data.oMf[model.frame_id].translation,)
        #: the links' endpoints: joint origin k to k + 1, the last to the tool point
        self.start, self.end = np.arange(n), np.arange(1, n + 1)

    def origins(self, q) -> tuple:
        """The joint origins and the tool point at q [rad] (n + 1 arrays (3,) [m], world
        coordinates) by one forward-kinematics pass: views of this object's Pinocchio data,
        which its next pose overwrites (a compiled call reads them as they are, without
        the copy of :meth:`pose`)."""
        pin.forwardKinematics(self.pmodel, self.data, q)
        pin.updateFramePlacement(self.pmodel, self.data, self.model.frame_id)
        return self._origins

    def pose(self, q) -> ArmPose:
        """Joint origins, tool point and joint axes at q [rad]: one Pinocchio frame Jacobian
        (its angular rows are the axes)."""
        J6 = pin.computeFrameJacobian(self.pmodel, self.data, np.asarray(q, dtype=float), self.model.frame_id, _LWA)
        return ArmPose(np.array(self._origins), J6[3:])

    def points(self, pose: ArmPose) -> Points:
        """The joint origins and the tool point in task coordinates (n + 1 points)."""
        return Points(pose.points[:, self.rows])

    def links(self, pose: ArmPose, along=None) -> Links:
        """The n links: from each joint origin to the next, the last to the tool point."""
        return Links(self, pose, self.start, self.end, self.radii, _rates(along))

    def joints(self, pose: ArmPose, index, radius, along=None) -> Links:
        """The points ``index`` (indices into the joint origins and the tool point) as
        links of zero length (a = b), balls of ``radius`` [m]."""
        index = np.asarray(index, dtype=np.int64)
        return Links(self, pose, index, index, np.broadcast_to(np.asarray(radius, dtype=float), index.shape),
                     _rates(along))

    def at(self, q, along=None) -> Links:
        """The n links at q, their derivatives taken along ``along``."""
        return self.links(self.pose(q), along)


#: The name the drawing of the planar PUMA's runs (app/plots.py) uses.
PlanarLinks = ArmLinks


def _minimum(links: Links, quadric: Quadric, order: int, curvature: bool, root: bool,
             line: bool = False, below=None) -> LinkMinimum:
    """:func:`link_minima` on ``links``: S* (or d = √S* with ``root``; along the supporting
    lines with ``line``) and its derivatives (only where S* < ``below``, (L,) [m²], where given)."""
    pose, v, L = links.pose, links.along, len(links.start)
    n = pose.axes.shape[1]
    value, lam, point = np.empty(L), np.empty(L), np.empty((L, len(quadric.center)))
    grad = np.empty((L, n)) if order >= 1 else _NONE2
    hess = np.empty((L, n, n)) if order >= 2 else _NONE3
    curv = np.empty(L) if order >= 1 and curvature and v is not None else _NONE
    rate = np.empty((L, n, n)) if order >= 2 and v is not None and not root else _NONE3
    link_minima(pose.points, pose.axes, links.arm.rows, links.start, links.end, quadric.A2, quadric.center,
                quadric.offset, _NONE if v is None else v, root, line, _NONE if below is None else below, value,
                lam, point, grad, hess, curv, rate)
    return LinkMinimum(value, lam, point, grad if order >= 1 else None, hess if order >= 2 else None,
                       None if curv is _NONE else curv, None if rate is _NONE3 else rate)


def pseudo_distance(links: Links, quadric: Quadric, order: int = 1, curvature: bool = True,
                    line: bool = False, below: np.ndarray | None = None) -> LinkMinimum:
    """S* = S(X(λ*)) [m²] of ``quadric`` on each link, λ* and X(λ*), with its gradient
    (order ≥ 1), its Hessian (order 2) and, where the links carry rates along v,
    vᵀ Hess v (order ≥ 1, unless ``curvature`` is False) and the Hessian's rate along v
    (order 2) (module doc; :func:`link_minima`). With ``line`` the minimum is taken along
    each link's supporting line (λ* not clamped; :func:`line_distance`). With ``below``
    (L,) [m²] the derivatives are those of the links whose S* is below it, zero elsewhere."""
    return _minimum(links, quadric, order, curvature, False, line, below)


def ball_distance(links: Links, ball: Quadric, order: int = 1) -> LinkMinimum:
    """Exact distance d = √S* [m] from the centre of ``ball`` (a :meth:`Quadric.ball` of
    radius 0) to each link's segment (its axis, not the capsule surface), the nearest
    points, ∇d = ∇S*/(2d), Hess d = (Hess S* − 2∇d∇dᵀ)/(2d) (order 2) and
    vᵀ Hess d v = (vᵀ Hess S* v − 2 (∇d·v)²)/(2d) where the links carry rates along v
    (∇d = 0 where d = 0; no Hessian rate)."""
    return _minimum(links, ball, order, True, True)


def euclidean(links: Links, center, order: int = 1) -> LinkMinimum:
    """:func:`ball_distance` from ``center`` [m] (task coordinates)."""
    return ball_distance(links, Quadric.ball(center), order)


def line_distance(links: Links, center, order: int = 2, curvature: bool = True) -> LinkMinimum:
    r"""The squared distance d₁² [m²] from ``center`` [m] to each link's supporting *line*,
    the thesis's Euclidean distance (ch. V, eqs. 5.2–5.5):

        d₁² = |X_o|² − (X_o·û)²,   X_o = center − M1,   û = (M2 − M1)/|M2 − M1|,

    the foot of the perpendicular X(λ*), λ* = X_o·û/|M2 − M1| (not clamped: it may lie
    beyond either joint), with its derivatives as :func:`pseudo_distance` (the
    interior-point Hessian f_qq − f_qλ f_λqᵀ/f_λλ everywhere, so d₁² is smooth in q where
    the link has a length). It is the segment distance wherever the foot falls on the
    link, and smaller where it does not: a link pointing at the obstacle from afar has
    d₁ = 0. A link of zero length has no line: its value is the point's (λ* = 0)."""
    return _minimum(links, Quadric.ball(center), order, curvature, False, True)


def link_clearances(model, q, center, radius: float, links: ArmLinks | None = None) -> np.ndarray:
    """MuJoCo-equivalent clearance d_i − r_i − r [m] of every link's capsule from the
    obstacle (center [m] in task coordinates, radius [m]) at q (negative: they overlap)."""
    links = ArmLinks(model) if links is None else links
    at = links.at(q)
    return euclidean(at, center, order=0).value - at.radius - radius


# -- the distance the obstacle-aware resolvers read -----------------------------------------

class Clearances(NamedTuple):
    """Each measured element's clearance to the obstacle at one state, with its rates.

    Attributes:
        value: signed clearance c [m] (L,) (negative: penetration).
        gradient: ∂c/∂q (L, n) [m/rad]; None at order 0.
        curvature: the velocity-product term of c̈ = ∇c·q̈ + κ, κ [m/s²] (L,), where joint
            rates were given (q̇ᵀ Hess c q̇ where it is exact); None otherwise.
        offset: s [m] (L,): c + s is the distance from the obstacle's core (its centre,
            axis or inner box) to the element's core (the planar capsules' axes), the
            length the penalties normalise (:class:`..criteria.obstacle_penalty.ClearancePenalty`).
        rows: the elements whose gradient and κ were computed (a list of indices, those
            ``rates_for`` named), the others' rows NaN; None: every element's.
    """

    value: np.ndarray
    gradient: np.ndarray | None
    curvature: np.ndarray | None
    offset: np.ndarray
    rows: list | None = None


def smallest(values: list) -> float:
    """The smallest of clearances ``values`` (a list [m]), NaN where one is NaN: Python's
    min keeps a NaN only where it comes first, and a sum of clearances (finite or +inf,
    never −inf) is NaN exactly where one of them is."""
    return math.nan if math.isnan(sum(values)) else min(values)


def nearest_element(values: list) -> tuple[int, float]:
    """(k, values[k]) of the smallest of clearances ``values`` (a list [m]), the first NaN
    where there is one (:func:`smallest`): the element nearest the obstacle."""
    d = smallest(values)
    return (values.index(d) if d == d else next(k for k, c in enumerate(values) if c != c)), d


def below(values: list, limits: list) -> list:
    """The indices k of ``values`` (a list of clearances [m]) below ``limits[k]`` [m], or
    NaN (a NaN reaches what the caller forms from those rows), for k < len(limits): the
    elements whose rates a resolver asks for (``rates_for``)."""
    return [k for k in range(len(limits)) if not values[k] >= limits[k]]


class LinkDistance:
    """The link–obstacle distance the obstacle-aware resolvers use: call it at (q, q̇)
    for :class:`Clearances` of its L elements (order 0: values only; order 1: with ∇c,
    and κ where q̇ is given). :attr:`links` of the elements are the arm's links (the
    smallest link clearance is the run's clearance); any after them are extra
    candidates of a critical point (the planar arm's joints). ``rates_for``, a function of
    the clearances (a list of L floats [m]) giving a list of indices, names the elements
    whose ∇c and κ the caller uses; an implementation may leave the others' rows NaN and
    then says which it computed (:attr:`Clearances.rows`; default: every element)."""

    #: how many of the elements are links (the first ones)
    links: int

    def __call__(self, q, dq=None, order: int = 1, rates_for=None) -> Clearances:  # pragma: no cover
        raise NotImplementedError

    def nearest(self, q) -> tuple[int, float]:
        """The element nearest the obstacle at q and its clearance [m]: the smallest of the
        clearances' values (an implementation may find it without reading them all)."""
        return nearest_element(self(q, order=0).value.tolist())


class CapsuleDistance(LinkDistance):
    """The planar arm's exact distance (module doc): segments of an :class:`ArmLinks`
    (capsules of radius rᵢ) to a ball of centre X_o and radius r in task coordinates,
    c = |X_o − segment| − rᵢ − r, with ∇c and κ = q̇ᵀ Hess c q̇ (:func:`ball_distance`).

    Args:
        arm: the arm's links; center: X_o [m] (task coordinates); radius: r [m];
        start, end, radii: the segments' endpoint indices and capsule radii (default
        the arm's links; more rows: points as zero-length segments, e.g. its joints).
    """

    def __init__(self, arm: ArmLinks, center, radius: float, start=None, end=None, radii=None):
        self.arm = arm
        self.start = arm.start if start is None else np.asarray(start, dtype=np.int64)
        self.end = arm.end if end is None else np.asarray(end, dtype=np.int64)
        self.radii = arm.radii if radii is None else np.asarray(radii, dtype=float)
        self.links = len(arm.radii)
        self.ball = Quadric.ball(center)
        self.radius = float(radius)
        self.surface = self.radii + self.radius  # c = d − rᵢ − r
        self.offset = self.surface

    def __call__(self, q, dq=None, order: int = 1, rates_for=None) -> Clearances:
        """Clearances with every element's rates (one compiled pass; ``rates_for`` is not
        needed to save work here)."""
        along = None if dq is None else np.asarray(dq, dtype=float)
        links = Links(self.arm, self.arm.pose(q), self.start, self.end, self.radii, along)
        m = ball_distance(links, self.ball, order)
        return Clearances(m.value - self.surface, m.gradient, m.curvature, self.offset)
