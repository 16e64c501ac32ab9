"""Dense linear algebra of the resolvers, for any task size m and joint count n.

Every function takes a full-row-rank task Jacobian J (m, n) unless it says otherwise and
avoids forming what it only multiplies by (J⁺, the null-space projector): the Gram
system J Jᵀ λ = r is solved instead. LinAlgError is raised where J Jᵀ is exactly
singular, as numpy's solve does.
"""

from __future__ import annotations

import numba
import numpy as np


def pinv_full_row_rank(J: np.ndarray) -> np.ndarray:
    r"""J⁺ = Jᵀ (J Jᵀ)⁻¹ (n, m) for a full-row-rank J (m, n), by a linear solve, not an SVD."""
    return np.linalg.solve(J @ J.T, J).T


@numba.njit(cache=True)
def orthogonalize_rows(C, ncols):
    """Rotate the rows of C (r, ncols + k) in place, in pairs, until the rows of its first
    ``ncols`` columns are orthogonal: the one-sided Jacobi SVD (Hestenes 1958) of
    A = C[:, :ncols], after which row j of A is σ_j v_jᵀ and the rest of row j is u_jᵀ
    applied to the other columns (A = U Σ Vᵀ, neither U nor V formed), the rows in any
    order. The rows are first ordered by decreasing norm (on the extended Jacobian's
    systems this saves a fifth of the sweeps and rotations, as on graded random ones); a
    pair is rotated while its inner product γ exceeds ncols ε of its norms' product
    (tested on the squares, γ² > (ncols ε)² |a_p|² |a_q|², without a square root); returns
    whether a sweep rotated none (convergence is quadratic: a few sweeps; at most 60 are
    made).

    The rotation is Rutishauser's: ζ = (|a_q|² − |a_p|²)/(2γ), t = sign ζ/(|ζ| + √(1 + ζ²)),
    c = 1/√(1 + t²), s = c t, with √(1 + ζ²) taken as |ζ| from |ζ| = 1e150 on (where 1 + ζ²
    rounds to ζ², before ζ² overflows): the square roots and divisions of a rotation lie on
    the sweep's critical path, a libm hypot would lengthen it."""
    rows = C.shape[0]
    tol = ncols * 2.220446049250313e-16  # rows orthogonal to round-off
    tol2 = tol * tol
    norms = np.empty(rows)  # the squared row norms: from C at each sweep, updated by its rotations
    for j in range(rows):
        s = 0.0
        for i in range(ncols):
            s += C[j, i] * C[j, i]
        norms[j] = s
    for j in range(1, rows):  # insertion sort of the rows, decreasing norms
        k = j
        while k > 0 and norms[k - 1] < norms[k]:
            norms[k - 1], norms[k] = norms[k], norms[k - 1]
            for i in range(C.shape[1]):
                C[k - 1, i], C[k, i] = C[k, i], C[k - 1, i]
            k -= 1
    for _ in range(60):
        for j in range(rows):
            s = 0.0
            for i in range(ncols):
                s += C[j, i] * C[j, i]
            norms[j] = s
        rotated = False
        for p in range(rows - 1):
            for q in range(p + 1, rows):
                gamma = 0.0
                for i in range(ncols):
                    gamma += C[p, i] * C[q, i]
                if not gamma * gamma > tol2 * (norms[p] * norms[q]):
                    continue
                rotated = True
                zeta = (norms[q] - norms[p]) / (2.0 * gamma)
                az = abs(zeta)
                root = np.sqrt(1.0 + az * az) if az < 1e150 else az
                t = (1.0 if zeta >= 0.0 else -1.0) / (az + root)
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = c * t
                norms[p] -= t * gamma
                norms[q] += t * gamma
                for i in range(C.shape[1]):
                    x, y = C[p, i], C[q, i]
                    C[p, i], C[q, i] = c * x - s * y, s * x + c * y
        if not rotated:
            return True
    return False


@numba.njit(cache=True)
def _truncated(J, sigma_min, B):
    """V Σ⁺ Uᵀ B (n, k) for J (m, n) and B (m, k), the singular values ≤ ``sigma_min``
    dropped: the rows of [J | B] orthogonalized (:func:`orthogonalize_rows`), then
    Σ_j v_j (u_jᵀ B) / σ_j = Σ_j r_j ⊗ (u_jᵀ B) / σ_j² over the kept rows r_j = σ_j v_jᵀ."""
    m, n = J.shape
    k = B.shape[1]
    C = np.empty((m, n + k))
    C[:, :n] = J
    C[:, n:] = B
    orthogonalize_rows(C, n)
    X = np.zeros((n, k))
    for j in range(m):
        s2 = 0.0
        for i in range(n):
            s2 += C[j, i] * C[j, i]
        if not np.sqrt(s2) > sigma_min or s2 == 0.0:
            continue
        for i in range(n):
            for c in range(k):
                X[i, c] += C[j, i] * C[j, n + c] / s2
    return X


def truncated_pinv(J: np.ndarray, sigma_min: float) -> np.ndarray:
    r"""J⁺ = V Σ⁺ Uᵀ (n, m) with the singular values ≤ ``sigma_min`` treated as zero, by
    the one-sided Jacobi SVD (:func:`orthogonalize_rows`). Compiled: at every control step
    numpy's SVD wrapper costs more than LAPACK's arithmetic on a 2×3 to 6×7 J."""
    J = np.asarray(J, dtype=float)
    return _truncated(J, float(sigma_min), np.eye(len(J)))


def truncated_solve(J: np.ndarray, sigma_min: float, b: np.ndarray) -> np.ndarray:
    """:func:`truncated_pinv` (J, sigma_min) @ b (n,) = V (Σ⁺ Uᵀb), the inverse not formed."""
    J = np.asarray(J, dtype=float)
    return _truncated(J, float(sigma_min), np.asarray(b, dtype=float).reshape(-1, 1))[:, 0]


@numba.njit(cache=True)
def eliminate(A, size):
    """X (size, width) solving A[:size, :size] X = A[:size, size:] for the augmented
    matrix A (size, size + width), by Gaussian elimination with partial pivoting (LAPACK's
    gesv method), overwriting A; LinAlgError where a pivot is exactly zero. The one
    small dense solve of the compiled kernels."""
    cols = A.shape[1]
    for c in range(size):
        p = c
        for i in range(c + 1, size):
            if abs(A[i, c]) > abs(A[p, c]):
                p = i
        if not A[p, c] != 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        if p != c:
            for k in range(c, cols):
                A[c, k], A[p, k] = A[p, k], A[c, k]
        for i in range(c + 1, size):
            f = A[i, c] / A[c, c]
            for k in range(c, cols):
                A[i, k] -= f * A[c, k]
    X = np.empty((size, cols - size))
    for j in range(cols - size):
        for i in range(size - 1, -1, -1):
            s = A[i, size + j]
            for k in range(i + 1, size):
                s -= A[i, k] * X[k, j]
            X[i, j] = s / A[i, i]
    return X


@numba.njit(cache=True)
def triangular_adjugate_times(T, lower, x, y, u):
    """y[:] = adj(T) x for a triangular T (k, k), lower or upper (``lower``), without a
    division: substitution scaled by the pivots d, u_i = Π_{j<i} d_j x_i − Σ_{j<i} T_ij
    (Π_{j<l<i} d_l) u_j and (adj T x)_i = Π_{j>i} d_j u_i (indices in the order of the
    substitution; for invertible T, u_i = Π_{j≤i} d_j (T⁻¹x)_i). Exact where T is singular
    as well: the adjugate is a polynomial in T. Only T's triangle and diagonal are read;
    u (k,) is scratch."""
    k = T.shape[0]
    before = 1.0
    for s in range(k):
        i = s if lower else k - 1 - s
        t = before * x[i]
        between = 1.0
        for s2 in range(s - 1, -1, -1):
            j = s2 if lower else k - 1 - s2
            t -= T[i, j] * between * u[j]
            between *= T[j, j]
        u[i] = t
        before *= T[i, i]
    after = 1.0
    for s in range(k - 1, -1, -1):
        i = s if lower else k - 1 - s
        y[i] = after * u[i]
        after *= T[i, i]


@numba.njit(cache=True)
def lu_in_place(A, size, perm):
    """P A = L U of A[:size, :size] in place by Gaussian elimination with partial pivoting
    (L's multipliers below the diagonal, U on and above; a zero pivot leaves a zero column
    of multipliers, so a singular A factors too), the row order in ``perm``; returns det P."""
    for i in range(size):
        perm[i] = i
    sign = 1.0
    for c in range(size):
        p = c
        for i in range(c + 1, size):
            if abs(A[i, c]) > abs(A[p, c]):
                p = i
        if p != c:
            sign = -sign
            perm[c], perm[p] = perm[p], perm[c]
            for j in range(size):
                A[c, j], A[p, j] = A[p, j], A[c, j]
        for i in range(c + 1, size):
            f = A[i, c] / A[c, c] if A[c, c] != 0.0 else 0.0
            A[i, c] = f
            for j in range(c + 1, size):
                A[i, j] -= f * A[c, j]
    return sign


@numba.njit(cache=True)
def adjugate(M, out, work):
    """out[:] = adj(M) (k, k) of a square M, and returns det M: P M = L U
    (:func:`lu_in_place`), so M = Pᵀ L U and adj(M) = adj(U) adj(L) adj(Pᵀ) =
    det P · adj(U) L⁻¹ P, with adj(U) applied without division
    (:func:`triangular_adjugate_times`). O(k³), and backward stable where M is singular or
    nearly so, where det M · M⁻¹ is not. ``work`` (k + 4, k) is scratch (the factors, the
    permutation, two columns), so that a loop over many blocks allocates nothing."""
    k = M.shape[0]
    A, perm, col, y, u = work[:k], work[k], work[k + 1], work[k + 2], work[k + 3]
    for i in range(k):
        for j in range(k):
            A[i, j] = M[i, j]
    sign = lu_in_place(A, k, perm)
    det = sign
    for c in range(k):
        det *= A[c, c]
    for j in range(k):  # column j of det P · L⁻¹ P (P[i, perm[i]] = 1), then adj(U) of it
        for i in range(k):
            t = sign if perm[i] == j else 0.0
            for b in range(i):
                t -= A[i, b] * col[b]
            col[i] = t
        triangular_adjugate_times(A, False, col, y, u)
        for i in range(k):
            out[i, j] = y[i]
    return det


@numba.njit(cache=True)
def _closest(J, y, v):
    """v + Jᵀλ with (J Jᵀ) λ = y − J v solved by :func:`eliminate`."""
    m, n = J.shape
    A = np.empty((m, m + 1))  # [J Jᵀ | y − J v]
    for i in range(m):
        for k in range(i, m):
            s = 0.0
            for j in range(n):
                s += J[i, j] * J[k, j]
            A[i, k] = s
            A[k, i] = s
        r = y[i]
        for j in range(n):
            r -= J[i, j] * v[j]
        A[i, m] = r
    lam = eliminate(A, m)[:, 0]
    x = v.copy()
    for j in range(n):
        for i in range(m):
            x[j] += J[i, j] * lam[i]
    return x


def closest_solution(J: np.ndarray, y: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
    r"""v + J⁺(y − J v) = J⁺y + (I − J⁺J) v (n,): the solution of J x = y nearest to v (the
    minimum-norm one for v = None).

    The law of every gradient-projection resolver (J⁺ẋ + α(I − J⁺J)∇h with v = α∇h) in
    one Gram solve, J⁺ not formed; the step J⁺(y − J v) is orthogonal to the null space, so
    x keeps v's null-space part exactly. Compiled (every resolver calls it each control
    step, where numpy's call overhead on a 2×2 or 3×3 Gram system outweighs the
    arithmetic); tests/test_linalg.py checks it against numpy."""
    J = np.asarray(J, dtype=float)
    v = np.zeros(J.shape[1]) if v is None else np.asarray(v, dtype=float)
    return _closest(J, np.asarray(y, dtype=float), v)


def null_component(J: np.ndarray, v: np.ndarray) -> np.ndarray:
    r"""(I − J⁺J) v (n,), the part of v in the null space of J."""
    return closest_solution(J, np.zeros(len(J)), v)


def null_component_norm(J: np.ndarray, v: np.ndarray) -> float:
    """‖(I − J⁺J) v‖, the length of v's null-space part."""
    return float(np.linalg.norm(null_component(J, v)))


def null_projector(J: np.ndarray, J_pinv: np.ndarray) -> np.ndarray:
    """I − J⁺ J (n, n), the orthogonal projector onto the null space of J."""
    return np.eye(J.shape[1]) - J_pinv @ J


def weighted_min_norm(J: np.ndarray, B: np.ndarray, r: np.ndarray) -> np.ndarray:
    r"""B Jᵀ (J B Jᵀ)⁻¹ r (n,): the solution of J x = r of least xᵀ B⁻¹ x, for a symmetric
    positive-definite B (n, n) (the inertia-weighted inverse has B = M⁻¹)."""
    C = B @ J.T
    return C @ np.linalg.solve(J @ C, r)
