"""Dense linear algebra of the resolvers, for any task size m and joint count n.

Every function takes a full-row-rank task Jacobian J (m, n) unless it says otherwise and
avoids forming what it only multiplies by (J⁺, the null-space projector): the Gram
system J Jᵀ λ = r is solved instead. LinAlgError is raised where J Jᵀ is exactly
singular, as numpy's solve does.
"""

from __future__ import annotations

import math

import numba
import numpy as np


def pinv_full_row_rank(J: np.ndarray) -> np.ndarray:
    r"""J⁺ = Jᵀ (J Jᵀ)⁻¹ (n, m) for a full-row-rank J (m, n), by a linear solve, not an SVD."""
    return np.linalg.solve(J @ J.T, J).T


def truncated_pinv(J: np.ndarray, sigma_min: float) -> np.ndarray:
    r"""J⁺ = V Σ⁺ Uᵀ (n, m) with the singular values ≤ ``sigma_min`` treated as zero."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    s_inv = np.where(s > sigma_min, 1.0 / np.where(s > 0, s, 1.0), 0.0)
    return (Vt.T * s_inv) @ U.T


def truncated_solve(J: np.ndarray, sigma_min: float, b: np.ndarray) -> np.ndarray:
    """:func:`truncated_pinv` (J, sigma_min) @ b (n,)."""
    return truncated_pinv(J, sigma_min) @ b


@numba.njit(cache=True)
def _closest(J, y, v):
    """v + Jᵀλ with (J Jᵀ) λ = y − J v solved by Gaussian elimination with partial
    pivoting (LAPACK's gesv method); LinAlgError where a pivot is exactly zero."""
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
    for c in range(m):
        p = c
        for i in range(c + 1, m):
            if abs(A[i, c]) > abs(A[p, c]):
                p = i
        if not A[p, c] != 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        if p != c:
            for k in range(c, m + 1):
                A[c, k], A[p, k] = A[p, k], A[c, k]
        for i in range(c + 1, m):
            f = A[i, c] / A[c, c]
            for k in range(c, m + 1):
                A[i, k] -= f * A[c, k]
    lam = np.empty(m)
    for i in range(m - 1, -1, -1):
        s = A[i, m]
        for k in range(i + 1, m):
            s -= A[i, k] * lam[k]
        lam[i] = s / A[i, i]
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
    x keeps v's null-space part exactly. The one compiled kernel of this module (every
    resolver calls it each control step, where numpy's call overhead on a 2×2 or 3×3 Gram
    system outweighs the arithmetic); tests/test_linalg.py checks it against numpy."""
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


# -- TRANSITIONAL: float helpers of the 2×3 paths, deleted once no resolver calls them --
def small_inverse(A: np.ndarray) -> np.ndarray:
    r"""A⁻¹ of a square matrix; 1×1, 2×2 and 3×3 by the adjugate over the determinant (fast
    path), others by LAPACK. Raises LinAlgError where A is singular (det = 0, or NaN)."""
    n = A.shape[0]
    if n == 1:
        (a,), = A.tolist()
        if not a != 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        return np.array([[1.0 / a]])
    if n == 2:
        (a, b), (c, d) = A.tolist()
        det = a * d - b * c
        if not det != 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        return np.array([[d / det, -b / det], [-c / det, a / det]])
    if n == 3:
        return np.array(inverse_3x3(A.tolist()))
    return np.linalg.inv(A)


def inverse_3x3(A: list) -> list:
    """A⁻¹ of a 3×3 matrix given and returned as nested lists of floats (rows), by the
    adjugate over the determinant; raises LinAlgError where A is singular (det = 0, or NaN)."""
    ((a, b, c), (d, e, f), (g, h, i)), det = adjugate_3x3(A)
    if not det != 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    return [[a / det, b / det, c / det], [d / det, e / det, f / det], [g / det, h / det, i / det]]


def adjugate_3x3(A: list) -> tuple[list, float]:
    """(adj(A), det(A)) of a 3×3 matrix given as nested lists of floats (rows): A⁻¹ =
    adj(A)/det(A)."""
    (a, b, c), (d, e, f), (g, h, i) = A
    c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g  # cofactors of row 0
    adj = [[c00, c * h - b * i, b * f - c * e],
           [c01, a * i - c * g, c * d - a * f],
           [c02, b * g - a * h, a * e - b * d]]
    return adj, a * c00 + b * c01 + c * c02


def _gram2(r0: list, r1: list) -> tuple[float, float, float]:
    """Entries a = r0·r0, b = r0·r1, c = r1·r1 of J Jᵀ for the rows r0, r1 of a 2-row J."""
    a = b = c = 0.0
    for x, y in zip(r0, r1):
        a += x * x
        b += x * y
        c += y * y
    return a, b, c


def _pinv2(r0: list, r1: list, a: float, b: float, c: float) -> np.ndarray:
    """Jᵀ (J Jᵀ)⁻¹ for the rows r0, r1 of a 2-row J and J Jᵀ = [[a, b], [b, c]]."""
    det = a * c - b * b
    if not det != 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    i00, i01, i11 = c / det, -b / det, a / det
    return np.array([[x * i00 + y * i01, x * i01 + y * i11] for x, y in zip(r0, r1)])


def gain_inverse_2row(J: np.ndarray, U, h) -> np.ndarray:
    r"""Jᵀ (Σ_i h_i u_i u_iᵀ) (n, 2) for a 2-row J, its left singular vectors U = (u₁, u₂) and
    gains h_i: Σ_i v_i (h_i σ_i) u_iᵀ, since v_i = Jᵀ u_i / σ_i. With h_i = 1/σ_i² it is J⁺;
    a generalised inverse with singular-value gains g_i (Σ v_i g_i u_iᵀ) has h_i = g_i/σ_i."""
    (a0, a1), (b0, b1) = U
    h1, h2 = h
    k00, k01, k11 = h1 * a0 * a0 + h2 * b0 * b0, h1 * a0 * a1 + h2 * b0 * b1, h1 * a1 * a1 + h2 * b1 * b1
    r0, r1 = J.tolist()
    return np.array([[x * k00 + y * k01, x * k01 + y * k11] for x, y in zip(r0, r1)])


def gain_solve_2row(J: np.ndarray, U, h, b: np.ndarray) -> np.ndarray:
    r"""Jᵀ (Σ_i h_i u_i u_iᵀ) b (n,): :func:`gain_inverse_2row` applied to b without
    forming the inverse (≈ 1.5 µs less per control step)."""
    (a0, a1), (c0, c1) = U
    h1, h2 = h
    b0, b1 = b.tolist()
    p1, p2 = h1 * (a0 * b0 + a1 * b1), h2 * (c0 * b0 + c1 * b1)
    k0, k1 = p1 * a0 + p2 * c0, p1 * a1 + p2 * c1
    r0, r1 = J.tolist()
    return np.array([x * k0 + y * k1 for x, y in zip(r0, r1)])


def _truncated_gains(sig, sigma_min):
    """h_i = 1/σ_i² for the kept singular values, 0 for those ≤ sigma_min."""
    return [1.0 / s**2 if s > sigma_min and s > 0 else 0.0 for s in sig]


def singular_2row(J: np.ndarray) -> tuple[tuple[float, float], tuple[tuple, tuple]]:
    r"""Singular values (σ₁ ≥ σ₂ ≥ 0) and left singular vectors (u₁, u₂) of a 2-row J, in
    closed form from J Jᵀ = U Σ² Uᵀ (as :func:`truncated_pinv`; σ₂² = det(J Jᵀ)/σ₁² by
    Cauchy–Binet). The right singular vectors of the nonzero σ are v_i = Jᵀ u_i / σ_i."""
    r0, r1 = J.tolist()
    n = len(r0)
    a, b, c = _gram2(r0, r1)
    det = 0.0
    for i in range(n):
        for k in range(i + 1, n):
            det += (r0[i] * r1[k] - r0[k] * r1[i]) ** 2
    lam1 = 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)
    lam2 = min(det / lam1, lam1) if lam1 > 0 else 0.0
    # u₁ orthogonal to a row of J Jᵀ − σ₁² I (the longer candidate); any unit vector if J Jᵀ ∝ I
    u = (b, lam1 - a) if math.hypot(b, lam1 - a) >= math.hypot(lam1 - c, b) else (lam1 - c, b)
    norm = math.hypot(*u)
    u0, u1 = (u[0] / norm, u[1] / norm) if norm > 0 else (1.0, 0.0)
    return (math.sqrt(lam1), math.sqrt(lam2)), ((u0, u1), (-u1, u0))


def closest_solution_2x3(r0: list, r1: list, y, v) -> list:
    """v + J⁺(y − J v) as a list, for J 2×3 given by its rows and y (2 floats), v (3 floats):
    the solution of J x = y nearest to v, in floats. The step J⁺(y − J v) is orthogonal to
    the null space, so x keeps v's null-space part exactly and its round-off stays
    relative to |v|."""
    (a0, a1, a2), (b0, b1, b2), (v0, v1, v2), (y0, y1) = r0, r1, v, y
    e = y0 - (a0 * v0 + a1 * v1 + a2 * v2), y1 - (b0 * v0 + b1 * v1 + b2 * v2)  # y − J v
    (d0, d1, d2), _, _ = min_norm_2x3(r0, r1, e)
    return [v0 + d0, v1 + d1, v2 + d2]


def min_norm_2x3(r0: list, r1: list, y) -> tuple[list, tuple, float]:
    """(J⁺y as a list, n = r₀ × r₁, ‖n‖²) for J 2×3 given by its rows (lists of floats) and
    y (2 floats), J⁺ = [r₁ × n, n × r₀]/‖n‖² (both columns are orthogonal to n, and
    r_a·(r_b × n) = ±‖n‖² = det(J Jᵀ)): for callers that go on in floats. A NaN in J gives NaN; an exactly
    rank-deficient J raises LinAlgError."""
    (a0, a1, a2), (b0, b1, b2) = r0, r1
    # the three cross products written out: this runs in every planar resolver's step
    nx, ny, nz = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0  # r₀ × r₁
    nn = nx * nx + ny * ny + nz * nz
    if nn == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    y0, y1 = y
    u0, u1, u2 = (y0 * (b1 * nz - b2 * ny) + y1 * (ny * a2 - nz * a1),  # y0 r₁ × n + y1 n × r₀
                  y0 * (b2 * nx - b0 * nz) + y1 * (nz * a0 - nx * a2),
                  y0 * (b0 * ny - b1 * nx) + y1 * (nx * a1 - ny * a0))
    return [u0 / nn, u1 / nn, u2 / nn], (nx, ny, nz), nn


def weighted_min_norm_2x3(J: list, C, r) -> tuple[list, tuple[float, float]]:
    """(C λ as a list, λ) with λ = (J C)⁻¹ r, for J 2×3 (nested rows) and C = B Jᵀ (rows
    (C_i0, C_i1)) of a symmetric positive-definite weight inverse B (3×3): C λ is the
    solution of J x = r of least xᵀB⁻¹x, B Jᵀ(J B Jᵀ)⁻¹ r, in floats (the 2×2 J C by
    Cramer's rule). The inertia-weighted inverse (B = M⁻¹) and the weighted torque
    optimisation (B = M⁻¹W⁻¹M⁻¹) form their C and share this. Raises LinAlgError where
    J C is singular."""
    (x0, x1, x2), (z0, z1, z2) = J
    (a0, c0), (a1, c1), (a2, c2) = C
    k00, k01 = x0 * a0 + x1 * a1 + x2 * a2, x0 * c0 + x1 * c1 + x2 * c2
    k10, k11 = z0 * a0 + z1 * a1 + z2 * a2, z0 * c0 + z1 * c1 + z2 * c2
    det = k00 * k11 - k01 * k10
    if not det != 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    r0, r1 = r
    l0, l1 = (k11 * r0 - k01 * r1) / det, (k00 * r1 - k10 * r0) / det
    return [a0 * l0 + c0 * l1, a1 * l0 + c1 * l1, a2 * l0 + c2 * l1], (l0, l1)


def null_vector_2x3(J: np.ndarray) -> tuple[float, float, float]:
    """r₀ × r₁ for the rows of a 2×3 J: spans its null space where J has rank 2 (zero
    otherwise), with ‖r₀ × r₁‖ = √det(J Jᵀ)."""
    return cross3(*J.tolist())


def cross3(a, b) -> tuple[float, float, float]:
    """a × b of two 3-vectors given as sequences of floats."""
    (a0, a1, a2), (b0, b1, b2) = a, b
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


