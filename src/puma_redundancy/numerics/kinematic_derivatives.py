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

from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin


_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class JacobianDerivatives(NamedTuple):
    """J(q) = ∂x/∂q of the task coordinates and its derivatives.

    Attributes:
        J: (m, n) [m/rad; 1/rad for orientation rows].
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
def _turn(X, c, w, a, u0, u1, u2):
    """X[c:c + 3] = ω_a × u, ω_a the column a of w (3, n); X a 1-D view of one index tuple."""
    X[c] = w[1, a] * u2 - w[2, a] * u1
    X[c + 1] = w[2, a] * u0 - w[0, a] * u2
    X[c + 2] = w[0, a] * u1 - w[1, a] * u0


@numba.njit(cache=True)
def _symmetric3(X, r, a, b, c, value):
    """X[r] at every ordering of the indices (a, b, c): a tensor symmetric in its last three."""
    X[r, a, b, c] = X[r, a, c, b] = X[r, b, a, c] = value
    X[r, b, c, a] = X[r, c, a, b] = X[r, c, b, a] = value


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
def _mapped(C, nz, count, X, r):
    """Row r of C applied to the stacked three-vectors X (S,): Σ over C's nonzeros."""
    s = 0.0
    for t in range(count[r]):
        s += C[r, nz[r, t]] * X[nz[r, t]]
    return s


@numba.njit(cache=True)
def _nonzeros(C):
    """(nz, count): the nonzero columns of each row of C (m, S), in nz[r, :count[r]]."""
    m, S = C.shape
    nz = np.zeros((m, S), dtype=np.int64)
    count = np.zeros(m, dtype=np.int64)
    for r in range(m):
        for c in range(S):
            if C[r, c] != 0.0:
                nz[r, count[r]] = c
                count[r] += 1
    return nz, count


@numba.njit(cache=True)
def stacked_columns(J6, R, axes):
    """The stacked first derivatives (n, 3 + 3k): row i the tool point's J_i, then ω_i × rⱼ
    for each task tool axis rⱼ (the columns ``axes`` of R)."""
    n, w = J6.shape[1], J6[3:]
    X = np.empty((n, 3 + 3 * axes.shape[0]))
    for i in range(n):
        for c in range(3):
            X[i, c] = J6[c, i]
        for j in range(axes.shape[0]):
            _turn(X[i], 3 + 3 * j, w, i, R[0, axes[j]], R[1, axes[j]], R[2, axes[j]])
    return X


@numba.njit(cache=True)
def chain_derivatives(J6, R, axes, C, order, along):
    """(J, H, T, T_rate) of the task coordinates x = C [p ; r₁ ; … ; r_k] of a revolute
    chain (module doc), from the tool frame's world-aligned Jacobian J6 (6, n) (linear rows
    first), the tool frame's orientation R (3, 3) whose columns ``axes`` (k,) are the
    task's tool-fixed unit vectors rⱼ, and the task's map C (m, 3 + 3k).

    The derivative columns of the point (J_i) and of each vector (ω_i × rⱼ) are stacked as
    S = 3 + 3k rows; their nested cross products X of sorted joint indices are formed once
    each for the whole stack, mapped by C's nonzeros, and indexed by the sorted tuple. T
    (m, n, n, n) is formed for order ≥ 2, T_rate (along a joint direction, the same shape)
    for ``along`` of length n; either is an empty (m, 0, 0, 0) array when not asked for.
    Compiled: numpy's broadcasting over the n⁴ index grid
    costs more in call overhead than the arithmetic for an arm's few joints."""
    n = J6.shape[1]
    S = 3 + 3 * axes.shape[0]
    m = C.shape[0]
    w = J6[3:]
    nz, count = _nonzeros(C)
    X1 = stacked_columns(J6, R, axes)
    J = np.empty((m, n))
    for r in range(m):
        for i in range(n):
            J[r, i] = _mapped(C, nz, count, X1[i], r)
    X2 = np.empty((n, n, S))  # ω_a × X1_b, a ≤ b
    for a in range(n):
        for b in range(a, n):
            for c in range(0, S, 3):
                _turn(X2[a, b], c, w, a, X1[b, c], X1[b, c + 1], X1[b, c + 2])
    Y2 = np.empty((m, n, n))
    for a in range(n):
        for b in range(a, n):
            for r in range(m):
                Y2[r, a, b] = _mapped(C, nz, count, X2[a, b], r)
    H = np.empty((m, n, n))
    for r in range(m):
        for i in range(n):
            for k in range(n):
                H[r, i, k] = Y2[r, min(i, k), max(i, k)]
    with_rate = along.shape[0] == n
    if order < 2 and not with_rate:
        return J, H, np.zeros((m, 0, 0, 0)), np.zeros((m, 0, 0, 0))
    X3 = np.empty((n, n, n, S))  # ω_a × X2_bc, a ≤ b ≤ c
    Y3 = np.empty((m, n, n, n))
    for a in range(n):
        for b in range(a, n):
            for d in range(b, n):
                for c in range(0, S, 3):
                    _turn(X3[a, b, d], c, w, a, X2[b, d, c], X2[b, d, c + 1], X2[b, d, c + 2])
                for r in range(m):
                    Y3[r, a, b, d] = _mapped(C, nz, count, X3[a, b, d], r)
    T = np.empty((m, n, n, n))
    for a in range(n):
        for b in range(a, n):
            for c in range(b, n):
                for r in range(m):
                    _symmetric3(T, r, a, b, c, Y3[r, a, b, c])
    if not with_rate:
        return J, H, T, np.zeros((m, 0, 0, 0))
    Y4 = np.empty((m, n, n, n, n))  # C (ω_a × X3_bcd), a ≤ b ≤ c ≤ d
    X4 = np.empty(S)
    for a in range(n):
        for b in range(a, n):
            for c in range(b, n):
                for d in range(c, n):
                    for e in range(0, S, 3):
                        _turn(X4, e, w, a, X3[b, c, d, e], X3[b, c, d, e + 1], X3[b, c, d, e + 2])
                    for r in range(m):
                        Y4[r, a, b, c, d] = _mapped(C, nz, count, X4, r)
    rate = np.empty((m, n, n, n))
    for i in range(n):
        for k in range(i, n):
            for l in range(k, n):
                for r in range(m):
                    s = 0.0
                    for p in range(n):
                        a, b, c, d = _sorted4(i, k, l, p)
                        s += Y4[r, a, b, c, d] * along[p]
                    _symmetric3(rate, r, i, k, l, s)
    return J, H, T, rate


@numba.njit(cache=True)
def chain_accelerations(J6, R, axes, C, v):
    r"""(J̇, J̈) = (∂J[v], ∂²J[v, v]) (m, n) of the task coordinates of :func:`chain_derivatives`
    (same arguments) along the joint direction v (n,): the first and second time derivatives
    of J along q(t) = q + t v, without forming ∂²J/∂q² (O(n S) instead of O(n³ S)).

    With Ωᵢ = Σ_{k≤i} v_k ω_k, Pᵢ = Σ_{k>i} v_k X_k (X_k the stacked derivative column of
    joint k) and ω̇ᵢ = Ω_{i−1} × ωᵢ, the rule ∂u/∂q_a = ω_a × u of the module doc gives,
    each cross product taken on every three-vector of the stack,

        Ẋᵢ = Ωᵢ × Xᵢ + ωᵢ × Pᵢ,   Ẍᵢ = Ω̇ᵢ × Xᵢ + Ωᵢ × Ẋᵢ + ω̇ᵢ × Pᵢ + ωᵢ × Ṗᵢ,

    Ω̇ᵢ = Σ_{k≤i} v_k ω̇_k, Ṗᵢ = Σ_{k>i} v_k Ẋ_k; J̇ and J̈ are C applied to them."""
    return stack_accelerations(stacked_columns(J6, R, axes), J6[3:], C, v)


@numba.njit(cache=True)
def stack_accelerations(X, w, C, v):
    """:func:`chain_accelerations` from the stacked derivative columns X (n, S)
    (:func:`stacked_columns`) and the joint axes w (3, n): for a compiled caller that forms
    X once for this and :func:`stack_contraction`."""
    n, S = X.shape
    m = C.shape[0]
    turns = np.zeros((3, 3, n))
    Om, dOm, dw = turns[0], turns[1], turns[2]  # Ωᵢ, Ω̇ᵢ, ω̇ᵢ as columns
    before = np.zeros((3, 1))  # Ω_{i−1}
    for i in range(n):
        _turn(dw[:, i], 0, before, 0, w[0, i], w[1, i], w[2, i])
        for c in range(3):
            before[c, 0] += v[i] * w[c, i]
            Om[c, i] = before[c, 0]
            dOm[c, i] = (dOm[c, i - 1] if i else 0.0) + v[i] * dw[c, i]
    sums, rates = np.zeros((2, n, S)), np.empty((2, n, S))
    P, dP, Xd, Xdd = sums[0], sums[1], rates[0], rates[1]
    t = np.empty(S)
    for i in range(n - 2, -1, -1):  # Pᵢ = P_{i+1} + v_{i+1} X_{i+1}
        for c in range(S):
            P[i, c] = P[i + 1, c] + v[i + 1] * X[i + 1, c]
    for i in range(n):
        for c in range(0, S, 3):
            _turn(Xd[i], c, Om, i, X[i, c], X[i, c + 1], X[i, c + 2])
            _turn(t, c, w, i, P[i, c], P[i, c + 1], P[i, c + 2])
        for c in range(S):
            Xd[i, c] += t[c]
    for i in range(n - 2, -1, -1):
        for c in range(S):
            dP[i, c] = dP[i + 1, c] + v[i + 1] * Xd[i + 1, c]
    for i in range(n):
        for c in range(0, S, 3):
            _turn(Xdd[i], c, dOm, i, X[i, c], X[i, c + 1], X[i, c + 2])
            for source, vec in ((Om, Xd), (dw, P), (w, dP)):
                _turn(t, c, source, i, vec[i, c], vec[i, c + 1], vec[i, c + 2])
                for e in range(c, c + 3):
                    Xdd[i, e] += t[e]
    nz, count = _nonzeros(C)
    both = np.empty((2, m, n))
    Jd, Jdd = both[0], both[1]
    for r in range(m):
        for i in range(n):
            Jd[r, i] = _mapped(C, nz, count, Xd[i], r)
            Jdd[r, i] = _mapped(C, nz, count, Xdd[i], r)
    return Jd, Jdd


@numba.njit(cache=True)
def chain_contraction(J6, R, axes, C, G):
    r"""c (r, n), c[a, k] = Σ_{ρ,i} G[a, ρ, i] ∂J_ρi/∂q_k = ∂⟨G_a, J⟩/∂q_k at G_a held, for
    the task coordinates of :func:`chain_derivatives` (same first arguments) and matrices
    G (r, m, n): ∂J/∂q contracted without forming it, O(n S) instead of O(n² S).

    With X_i the stacked derivative column of joint i, Ψ_i = Cᵀ G_a[:, i] (S,) and
    ∂X_i/∂q_k = ω_min(i,k) × X_max(i,k) (module doc), the scalar triple product on each
    three-vector b of the stack gives

        c_k = ω_k · Σ_{i≥k} Σ_b X_i,b × Ψ_i,b  +  Σ_b X_k,b · Σ_{i<k} Ψ_i,b × ω_i,

    a suffix and a prefix sum over the chain. The extended Jacobian's ∇hᵀ ∂N/∂q is this
    contraction of the basis's adjoint (:func:`..numerics.nullspace.minors_bases`)."""
    return stack_contraction(stacked_columns(J6, R, axes), J6[3:], C, G)


@numba.njit(cache=True)
def stack_contraction(X, w, C, G):
    """:func:`chain_contraction` from the stacked derivative columns X (n, S)
    (:func:`stacked_columns`) and the joint axes w (3, n), as :func:`stack_accelerations`."""
    n, S = X.shape
    m, r = C.shape[0], G.shape[0]
    out = np.empty((r, n))
    psi, A, B = np.empty((n, S)), np.zeros((n + 1, 3)), np.empty(S)
    for a in range(r):
        for i in range(n):
            for c in range(S):
                t = 0.0
                for row in range(m):
                    t += C[row, c] * G[a, row, i]
                psi[i, c] = t
        for i in range(n - 1, -1, -1):  # A_i = Σ_{i'≥i} Σ_b X_i',b × Ψ_i',b
            for e in range(3):
                A[i, e] = A[i + 1, e]
            for c in range(0, S, 3):
                A[i, 0] += X[i, c + 1] * psi[i, c + 2] - X[i, c + 2] * psi[i, c + 1]
                A[i, 1] += X[i, c + 2] * psi[i, c] - X[i, c] * psi[i, c + 2]
                A[i, 2] += X[i, c] * psi[i, c + 1] - X[i, c + 1] * psi[i, c]
        B[:] = 0.0  # Σ_{i<k} Ψ_i,b × ω_i
        for k in range(n):
            t = w[0, k] * A[k, 0] + w[1, k] * A[k, 1] + w[2, k] * A[k, 2]
            for c in range(S):
                t += X[k, c] * B[c]
            out[a, k] = t
            for c in range(0, S, 3):
                B[c] += psi[k, c + 1] * w[2, k] - psi[k, c + 2] * w[1, k]
                B[c + 1] += psi[k, c + 2] * w[0, k] - psi[k, c] * w[2, k]
                B[c + 2] += psi[k, c] * w[1, k] - psi[k, c + 1] * w[0, k]
    return out


_NO_DIRECTION = np.zeros(0)


def jacobian_derivatives(model, q: np.ndarray, order: int = 2, along: np.ndarray | None = None
                         ) -> JacobianDerivatives:
    """J and ∂J/∂q of ``model`` (a :class:`~puma_redundancy.robot.model.RobotModel`, revolute
    joints) at ``q`` [rad]; with ``order=2`` also ∂²J/∂q²; with ``along`` = v also the rate
    of ∂²J/∂q² along v (module doc). Exact, from one frame Jacobian and one call of
    :func:`chain_derivatives`.

    The task's coordinates are a linear map C of the tool point and of tool-fixed unit
    vectors rⱼ (:mod:`..robot.task`); a tool-fixed vector turns with every joint like the
    tool point moves, ∂rⱼ/∂q_i = ω_i × rⱼ, so the same nested cross products give its
    derivatives."""
    v = _NO_DIRECTION if along is None else np.asarray(along, dtype=float)
    J, H, T, rate = chain_derivatives(*chain_inputs(model, q), order, v)
    return JacobianDerivatives(J, H, T if T.shape[1] else None, rate if rate.shape[1] else None)


def chain_inputs(model, q: np.ndarray, kin=None) -> tuple:
    """The arguments (J6, R, axes, C) of :func:`chain_derivatives` for ``model``'s task at
    ``q`` [rad]: the tool frame's world-aligned Jacobian and orientation, the task's tool axes
    and the task's map. The first two come from ``kin`` (the model's
    :class:`~..robot.model.Kinematics` at this very q) where it carries them, else from one
    Pinocchio call (which updates the frame's placement)."""
    task = model.task
    if kin is not None and kin.frame_jacobian is not None:
        return kin.frame_jacobian, kin.frame_rotation, task.tool_axes, task.row_map
    J6 = pin.computeFrameJacobian(model.model, model.data, np.asarray(q, dtype=float), model.frame_id, _LWA)
    return J6, model.data.oMf[model.frame_id].rotation, task.tool_axes, task.row_map
