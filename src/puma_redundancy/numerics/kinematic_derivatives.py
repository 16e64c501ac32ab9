r"""The task Jacobian and its derivatives in q, for criteria built on J.

Singularity criteria are functions of J(q) (manipulability, minors, trace of (JJᵀ)⁻¹):
their gradients need ∂J/∂q, their Hessians ∂²J/∂q² and the Hessians' rates along a
joint direction (the extended Jacobian's) one derivative more. For a chain of revolute
joints with world axes ω_i through points o_i and the tool point p,

    J_i = ω_i × (p − o_i),   ∂ω_a/∂q_l = ω_l × ω_a (l < a), else 0,

since the tool point moves with every joint and the axis of joint a only with the joints
before it. So a vector u of the chain beyond joint a (an axis ω_b with b ≥ a, or J_c with
c ≥ a) turns with joint a, ∂u/∂q_a = ω_a × u, and so does a cross product of such
vectors (ω × (u × w) = (ω × u) × w + u × (ω × w), the Jacobi identity). Every derivative
of the tool position x(q) is therefore a nested cross product, with its joint indices
sorted a ≤ b ≤ c ≤ d:

    ∂x/∂q_a = J_a,   ∂²x/∂q_a∂q_b = ω_a × J_b,   ∂³x/∂q_a∂q_b∂q_c = ω_a × (ω_b × J_c),
    ∂⁴x/∂q_a∂q_b∂q_c∂q_d = ω_a × (ω_b × (ω_c × J_d))

(the second is :meth:`RobotModel.jacobian_hessian`'s formula). All come from one
Pinocchio frame Jacobian; nothing is differentiated numerically.
"""

from __future__ import annotations

import weakref
from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class JacobianDerivatives(NamedTuple):
    """J(q) and its derivatives, restricted to the task axes.

    Attributes:
        J: (m, n) [m/rad].
        H: H[:, i, k] = ∂J_i/∂q_k (m, n, n) [m/rad²].
        T: T[:, i, k, l] = ∂²J_i/∂q_k∂q_l (m, n, n, n) [m/rad³], or None (not asked for).
        T_rate: Σ_p ∂³J_i/∂q_k∂q_l∂q_p v_p along a joint direction v, as T_rate[:, i, k, l]
            (m, n, n, n) [m/rad⁴ per unit of v; with v = q̇ the time rate of T], or None.
    """

    J: np.ndarray
    H: np.ndarray
    T: np.ndarray | None = None
    T_rate: np.ndarray | None = None




@numba.njit(cache=True)
def _turn(out, w, a, u0, u1, u2):
    """out[:] = ω_a × u, ω_a the column a of w (3, n)."""
    out[0] = w[1, a] * u2 - w[2, a] * u1
    out[1] = w[2, a] * u0 - w[0, a] * u2
    out[2] = w[0, a] * u1 - w[1, a] * u0


@numba.njit(cache=True)
def _sorted3(i, k, l):
    a, b, c = min(i, k), max(i, k), l
    if c < a:
        return c, a, b
    if c < b:
        return a, c, b
    return a, b, c


@numba.njit(cache=True)
def _sorted4(i, k, l, p):
    a, b, c = _sorted3(i, k, l)
    if p < a:
        return p, a, b, c
    if p < b:
        return a, p, b, c
    if p < c:
        return a, b, p, c
    return a, b, c, p


@numba.njit(cache=True)
def chain_derivatives(w, Jv, rows, order, along):
    """(J, H, T, T_rate) of a revolute chain from its world axes w (3, n) and linear
    Jacobian Jv (3, n), restricted to the task ``rows`` (module doc): the nested cross
    products X_k of sorted joint indices are formed once each and indexed by the sorted
    tuple. T (m, n, n, n) is formed for order ≥ 2, T_rate (along a joint direction, the
    same shape) for ``along`` of length n; either is an empty (m, 0, 0, 0) array when not
    asked for. The one compiled kernel of this module: numpy's broadcasting over the
    n⁴ index grid costs more in call overhead than the arithmetic for an arm's few joints."""
    n = w.shape[1]
    m = rows.shape[0]
    X2 = np.zeros((3, n, n))  # ω_a × J_b, a ≤ b
    for a in range(n):
        for b in range(a, n):
            _turn(X2[:, a, b], w, a, Jv[0, b], Jv[1, b], Jv[2, b])
    J = np.empty((m, n))
    H = np.empty((m, n, n))
    for r in range(m):
        for i in range(n):
            J[r, i] = Jv[rows[r], i]
            for k in range(n):
                H[r, i, k] = X2[rows[r], min(i, k), max(i, k)]
    with_rate = along.shape[0] == n
    if order < 2 and not with_rate:
        return J, H, np.zeros((m, 0, 0, 0)), np.zeros((m, 0, 0, 0))
    X3 = np.zeros((3, n, n, n))  # ω_a × (ω_b × J_c), a ≤ b ≤ c
    for a in range(n):
        for b in range(a, n):
            for c in range(b, n):
                _turn(X3[:, a, b, c], w, a, X2[0, b, c], X2[1, b, c], X2[2, b, c])
    T = np.empty((m, n, n, n))
    for r in range(m):
        for i in range(n):
            for k in range(n):
                for l in range(n):
                    a, b, c = _sorted3(i, k, l)
                    T[r, i, k, l] = X3[rows[r], a, b, c]
    if not with_rate:
        return J, H, T, np.zeros((m, 0, 0, 0))
    X4 = np.zeros((3, n, n, n, n))  # ω_a × (ω_b × (ω_c × J_d)), a ≤ b ≤ c ≤ d
    for a in range(n):
        for b in range(a, n):
            for c in range(b, n):
                for d in range(c, n):
                    _turn(X4[:, a, b, c, d], w, a, X3[0, b, c, d], X3[1, b, c, d], X3[2, b, c, d])
    rate = np.zeros((m, n, n, n))
    for r in range(m):
        for i in range(n):
            for k in range(n):
                for l in range(n):
                    s = 0.0
                    for p in range(n):
                        a, b, c, d = _sorted4(i, k, l, p)
                        s += X4[rows[r], a, b, c, d] * along[p]
                    rate[r, i, k, l] = s
    return J, H, T, rate


_NO_DIRECTION = np.zeros(0)


def jacobian_derivatives(model, q: np.ndarray, order: int = 2, along: np.ndarray | None = None
                         ) -> JacobianDerivatives:
    """J and ∂J/∂q of ``model`` (a :class:`~puma_redundancy.robot.model.RobotModel`, revolute
    joints) at ``q`` [rad]; with ``order=2`` also ∂²J/∂q²; with ``along`` = v also the rate
    of ∂²J/∂q² along v (module doc). Exact, from one frame Jacobian."""
    q = np.asarray(q, dtype=float)
    J6 = pin.computeFrameJacobian(model.model, model.data, q, model.frame_id, _LWA)
    v = _NO_DIRECTION if along is None else np.asarray(along, dtype=float)
    J, H, T, rate = chain_derivatives(J6[3:], J6[:3], model._axes_idx, order, v)
    return JacobianDerivatives(J, H, T if T.shape[1] else None, rate if rate.shape[1] else None)


# TRANSITIONAL: used by the extended Jacobian / integrable inverse until their rewrite
def planar_axis_signs(model) -> tuple[float, ...] | None:
    """Signs s_k of the joint axes s_k ŷ when ``model`` (a RobotModel) is a planar arm in the
    x-z plane with the task (x, z), else None. Rotations about ±y keep every later axis
    along ±y, so the check at the neutral configuration holds at every q."""
    if tuple(model.task_axes) != (0, 2):
        return None
    J6 = pin.computeFrameJacobian(model.model, model.model.createData(), pin.neutral(model.model),
                                  model.frame_id, _LWA)
    axes = J6[3:]
    if not (np.allclose(axes[[0, 2]], 0.0, atol=1e-12) and np.allclose(np.abs(axes[1]), 1.0)):
        return None
    return tuple(float(s) for s in np.sign(axes[1]))


_SIGNS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


# TRANSITIONAL: used by the extended Jacobian / integrable inverse until their rewrite
def planar_signs(model) -> tuple[float, ...] | None:
    """:func:`planar_axis_signs` for a planar arm of 3 joints with the task (x, z), else
    None: the test of whether a resolver takes its planar closed forms. Cached per model, weakly (the check builds a Pinocchio
    Data; a model that is no longer used is not kept alive by the cache)."""
    try:
        return _SIGNS[model]
    except KeyError:
        signs = planar_axis_signs(model) if model.nq == 3 else None
        _SIGNS[model] = signs
        return signs


# TRANSITIONAL: used by the extended Jacobian / integrable inverse until their rewrite
def planar_task_hessian(J, signs):
    r"""H[a][i][k] = ∂J_ai/∂q_k [m/rad²] (nested lists, 2×3×3) of a planar arm (axes s_k ŷ,
    task (x, z); :func:`planar_axis_signs`) from its task Jacobian J (nested 2×3 list) alone:
    ∂J_i/∂q_k = s_a R J_b, a = min(i, k), b = max(i, k), R (x, z) = (z, −x) the quarter
    turn ŷ × (·). Equal to :meth:`RobotModel.jacobian_hessian` to round-off (tested).
    Symmetric in (i, k): each off-diagonal product is formed once."""
    (x0, x1, x2), (z0, z1, z2) = J
    s0, s1, s2 = signs
    z01, z02, z12 = s0 * z1, s0 * z2, s1 * z2
    x01, x02, x12 = -s0 * x1, -s0 * x2, -s1 * x2
    return ([[s0 * z0, z01, z02], [z01, s1 * z1, z12], [z02, z12, s2 * z2]],
            [[-s0 * x0, x01, x02], [x01, -s1 * x1, x12], [x02, x12, -s2 * x2]])


# TRANSITIONAL: used by the extended Jacobian / integrable inverse until their rewrite
def planar_task_rates(J, signs, u):
    r"""Rates of J and H along a joint direction u (3 floats) for the planar arm of
    :func:`planar_task_hessian`: dJ = ∂J u [m/rad per rad of u] (2×3) and dH[a][i][k] =
    Σ_l ∂²J_ai/∂q_k∂q_l u_l (2×3×3), both nested lists.

    The axes are parallel (∂ω = 0) and J_i ⊥ ŷ, so with P_b = Σ_l s_min(b,l) u_l J_max(b,l)
    (2-vectors): dJ_b = R P_b and dH_ik = s_a R dJ_b = −s_a P_b (R² = −1). Exact: the third
    derivatives of x(q) that a central difference of H would stand in for."""
    (x0, x1, x2), (z0, z1, z2) = J
    s0, s1, s2 = signs
    u0, u1, u2 = u
    a0, a1, a2 = s0 * u0, s0 * u1, s0 * u2  # b = 0: min(0, l) = 0, max(0, l) = l
    c1, e1 = a0 + s1 * u1, s1 * u2  # b = 1: J_1 for l = 0, 1; s1 u2 J_2 for l = 2
    c2 = c1 + s2 * u2  # b = 2: max(2, l) = 2 for every l
    p0x, p0z = a0 * x0 + a1 * x1 + a2 * x2, a0 * z0 + a1 * z1 + a2 * z2
    p1x, p1z = c1 * x1 + e1 * x2, c1 * z1 + e1 * z2
    p2x, p2z = c2 * x2, c2 * z2
    dJ = [[p0z, p1z, p2z], [-p0x, -p1x, -p2x]]
    x01, x02, x12 = -s0 * p1x, -s0 * p2x, -s1 * p2x  # symmetric in (i, k): formed once
    z01, z02, z12 = -s0 * p1z, -s0 * p2z, -s1 * p2z
    return dJ, ([[-s0 * p0x, x01, x02], [x01, -s1 * p1x, x12], [x02, x12, -s2 * p2x]],
                [[-s0 * p0z, z01, z02], [z01, -s1 * p1z, z12], [z02, z12, -s2 * p2z]])


# TRANSITIONAL: used by the extended Jacobian / integrable inverse until their rewrite
def hessian_contract(H, x, y):
    """Σ_i (H[0][i][k] x_i + H[1][i][k] y_i) for k = 0, 1, 2 (a 3-list): the contraction of
    the planar kinematic Hessian (:func:`planar_task_hessian`, symmetric in i, k) with a
    pair of joint vectors, Σ_a x_aᵀ H_a, written out: the one primitive of the planar
    null-space closed forms (:mod:`.nullspace`) and of the integrable inverse's."""
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = H[0]
    (d0, d1, d2), (e0, e1, e2), (f0, f1, f2) = H[1]
    x0, x1, x2 = x
    y0, y1, y2 = y
    return [a0 * x0 + b0 * x1 + c0 * x2 + d0 * y0 + e0 * y1 + f0 * y2,
            a1 * x0 + b1 * x1 + c1 * x2 + d1 * y0 + e1 * y1 + f1 * y2,
            a2 * x0 + b2 * x1 + c2 * x2 + d2 * y0 + e2 * y1 + f2 * y2]


# TRANSITIONAL: used by the extended Jacobian / integrable inverse until their rewrite
def hessian_contract_rate(H, x, y, D, p, r):
    """(hessian_contract(H, p, r), hessian_contract(H, x, y) + hessian_contract(D, p, r)) in one pass: the
    contraction and its rate by the product rule, with D the rate of H and (x, y) that of
    (p, r)."""
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = H[0]
    (d0, d1, d2), (e0, e1, e2), (f0, f1, f2) = H[1]
    (g0, g1, g2), (h0, h1, h2), (i0, i1, i2) = D[0]
    (j0, j1, j2), (k0, k1, k2), (l0, l1, l2) = D[1]
    x0, x1, x2 = x
    y0, y1, y2 = y
    p0, p1, p2 = p
    r0, r1, r2 = r
    return ([a0 * p0 + b0 * p1 + c0 * p2 + d0 * r0 + e0 * r1 + f0 * r2,
             a1 * p0 + b1 * p1 + c1 * p2 + d1 * r0 + e1 * r1 + f1 * r2,
             a2 * p0 + b2 * p1 + c2 * p2 + d2 * r0 + e2 * r1 + f2 * r2],
            [a0 * x0 + b0 * x1 + c0 * x2 + d0 * y0 + e0 * y1 + f0 * y2
             + g0 * p0 + h0 * p1 + i0 * p2 + j0 * r0 + k0 * r1 + l0 * r2,
             a1 * x0 + b1 * x1 + c1 * x2 + d1 * y0 + e1 * y1 + f1 * y2
             + g1 * p0 + h1 * p1 + i1 * p2 + j1 * r0 + k1 * r1 + l1 * r2,
             a2 * x0 + b2 * x1 + c2 * x2 + d2 * y0 + e2 * y1 + f2 * y2
             + g2 * p0 + h2 * p1 + i2 * p2 + j2 * r0 + k2 * r1 + l2 * r2])
