"""The generic linear algebra of numerics/linalg.py against independent references
(numpy's SVD-based pinv, lstsq, a KKT solve, matrices built from chosen singular values),
on the task shapes of the planar PUMA (2×3), the Panda (3×7) and a 6-D task on 7 joints."""

import numpy as np
import pytest

from puma_redundancy.numerics.linalg import (
    closest_solution,
    null_component,
    null_component_norm,
    null_projector,
    pinv_full_row_rank,
    truncated_pinv,
    truncated_solve,
    weighted_min_norm,
)

RNG = np.random.default_rng(7)
SHAPES = [(2, 3), (3, 7), (6, 7)]
#: Random matrices per shape.
K = 100


def _jacobians(shape, k=K):
    """Random full-row-rank matrices of ``shape``."""
    for _ in range(k):
        yield RNG.normal(size=shape)


def _with_singular_values(shape, s):
    """(J = U diag(s) Vᵀ, U, V) with random orthonormal U (m, m) and V (n, m)."""
    m, n = shape
    U = np.linalg.qr(RNG.normal(size=(m, m)))[0]
    V = np.linalg.qr(RNG.normal(size=(n, m)))[0]
    return (U * s) @ V.T, U, V


def _rank_deficient(shape):
    """A random (m, n) matrix of rank m − 1."""
    m, n = shape
    return RNG.normal(size=(m, m - 1)) @ RNG.normal(size=(m - 1, n))


@pytest.mark.parametrize("shape", SHAPES)
def test_pinv_and_projector_match_lapack(shape):
    for J in _jacobians(shape):
        Jp = pinv_full_row_rank(J)
        tol = 1e-13 * np.linalg.cond(J) ** 2
        np.testing.assert_allclose(Jp, np.linalg.pinv(J), rtol=0, atol=tol * np.abs(Jp).max())
        P = null_projector(J, Jp)
        np.testing.assert_allclose(J @ P, 0.0, atol=1e-12 * np.linalg.cond(J))
        np.testing.assert_allclose(P @ P, P, atol=1e-12 * np.linalg.cond(J))
        np.testing.assert_allclose(P, P.T, atol=1e-12 * np.linalg.cond(J))
        assert np.trace(P) == pytest.approx(shape[1] - shape[0])  # the null space's dimension
    with pytest.raises(np.linalg.LinAlgError):
        pinv_full_row_rank(np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]]))


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("sigma_min", [1e-3, 1e-2, 0.3])
def test_truncated_pinv_drops_the_small_singular_values(shape, sigma_min):
    """Against the inverse built from the chosen singular values: those ≤ sigma_min give 0."""
    m, _ = shape
    for _ in range(K):
        s = np.sort(10 ** RNG.uniform(-4, 0.5, m))[::-1]
        J, U, V = _with_singular_values(shape, s)
        kept = s > sigma_min * (1 + 1e-9)
        if np.any(np.abs(s - sigma_min) < 1e-9 * sigma_min):
            continue  # on the threshold itself round-off decides
        ref = (V[:, kept] / s[kept]) @ U[:, kept].T
        scale = max(1.0, np.abs(ref).max())
        np.testing.assert_allclose(truncated_pinv(J, sigma_min), ref, rtol=0, atol=1e-10 * scale)
        b = RNG.normal(size=m)
        np.testing.assert_allclose(truncated_solve(J, sigma_min, b), ref @ b, rtol=0,
                                   atol=1e-10 * scale * np.abs(b).max())
    np.testing.assert_array_equal(truncated_pinv(np.zeros(shape), sigma_min), np.zeros(shape[::-1]))
    J = RNG.normal(size=shape)  # σ well above the thresholds' 1e-3: the Moore–Penrose inverse
    if np.linalg.svd(J, compute_uv=False).min() > 10 * sigma_min:
        np.testing.assert_allclose(truncated_pinv(J, sigma_min), np.linalg.pinv(J), atol=1e-10)


@pytest.mark.parametrize("shape", SHAPES)
def test_truncated_solve_is_the_minimum_norm_least_squares_solution(shape):
    """Below every singular value the truncation keeps them all: numpy's lstsq."""
    for J in _jacobians(shape, 30):
        b = RNG.normal(size=shape[0])
        ref = np.linalg.lstsq(J, b, rcond=None)[0]
        np.testing.assert_allclose(truncated_solve(J, 1e-12, b), ref, rtol=0,
                                   atol=1e-12 * np.linalg.cond(J) * np.abs(ref).max())
    rank_deficient = _rank_deficient(shape)  # rank m − 1: the lstsq solution of the kept part
    b = RNG.normal(size=shape[0])
    np.testing.assert_allclose(truncated_solve(rank_deficient, 1e-8, b),
                               np.linalg.lstsq(rank_deficient, b, rcond=1e-10)[0], atol=1e-9)


@pytest.mark.parametrize("shape", SHAPES)
def test_closest_solution_and_null_component_match_the_pseudo_inverse(shape):
    m, n = shape
    for J in _jacobians(shape):
        y, v = RNG.normal(size=m), RNG.normal(size=n)
        Jp = np.linalg.pinv(J)
        tol = 1e-13 * np.linalg.cond(J) ** 2
        np.testing.assert_allclose(closest_solution(J, y), Jp @ y, atol=tol)
        np.testing.assert_allclose(closest_solution(J, y, v), Jp @ y + v - Jp @ (J @ v), atol=tol)
        z = null_component(J, v)
        np.testing.assert_allclose(z, v - Jp @ (J @ v), atol=tol)
        assert null_component_norm(J, v) == pytest.approx(np.linalg.norm(v - Jp @ (J @ v)), rel=1e-10)
    for f, arg in ((closest_solution, np.ones(m)), (null_component, np.ones(n))):
        with pytest.raises(np.linalg.LinAlgError):
            f(np.zeros(shape), arg)


@pytest.mark.parametrize("shape", SHAPES)
def test_closest_solution_is_the_nearest_solution(shape):
    """v + J⁺(y − Jv) solves J x = y and no other solution x + N t is closer to v."""
    m, n = shape
    for J in _jacobians(shape, 30):
        y, v = RNG.normal(size=m), RNG.normal(size=n)
        x = closest_solution(J, y, v)
        np.testing.assert_allclose(J @ x, y, atol=1e-12 * np.linalg.cond(J) * max(1.0, np.abs(y).max()))
        N = np.linalg.svd(J)[2][m:].T
        np.testing.assert_allclose(N.T @ (x - v), 0.0, atol=1e-12 * np.linalg.cond(J))


@pytest.mark.parametrize("shape", SHAPES)
def test_weighted_min_norm_solves_the_weighted_problem(shape):
    """B Jᵀ(J B Jᵀ)⁻¹ r against the KKT system of min ½ xᵀB⁻¹x subject to J x = r."""
    m, n = shape
    for J in _jacobians(shape, 50):
        L = RNG.normal(size=(n, n))
        B = L @ L.T + 0.1 * np.eye(n)
        r = RNG.normal(size=m)
        kkt = np.block([[np.linalg.inv(B), J.T], [J, np.zeros((m, m))]])
        ref = np.linalg.solve(kkt, np.concatenate([np.zeros(n), r]))[:n]
        x = weighted_min_norm(J, B, r)
        cond = np.linalg.cond(kkt)
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-14 * cond * max(1.0, np.abs(ref).max()))
        np.testing.assert_allclose(J @ x, r, atol=1e-10 * max(1.0, np.abs(r).max()))
    with pytest.raises(np.linalg.LinAlgError):
        weighted_min_norm(np.zeros(shape), np.eye(n), np.ones(m))


def _cofactor_adjugate(M):
    """adj(M) by its definition: adj[j, i] = (−1)^(i+j) det(M without row i and column j)."""
    k = len(M)
    adj = np.empty((k, k))
    for i in range(k):
        for j in range(k):
            minor = np.delete(np.delete(M, i, axis=0), j, axis=1)
            adj[j, i] = (-1) ** (i + j) * (np.linalg.det(minor) if k > 1 else 1.0)
    return adj


@pytest.mark.parametrize("k", [1, 2, 3, 5, 6])
def test_adjugate_by_its_definition(k):
    """adjugate (LU with partial pivoting, division-free triangular adjugate) against the
    cofactors by numpy's det, on a random M, on M of rank k − 1 (adj of rank 1, det 0) and
    of rank k − 2 (adj = 0); and the triangular helper on a lower and an upper triangle
    with a zero pivot."""
    from puma_redundancy.numerics.linalg import adjugate, triangular_adjugate_times

    rng = np.random.default_rng(k)
    for rank in (k, k - 1, k - 2):
        if rank < 0:
            continue
        M = rng.normal(size=(k, rank)) @ rng.normal(size=(rank, k)) if rank < k else rng.normal(size=(k, k))
        out = np.empty((k, k))
        det = adjugate(M, out, np.empty((k + 4, k)))
        np.testing.assert_allclose(out, _cofactor_adjugate(M), rtol=0, atol=1e-12 * max(1.0, np.abs(M).max()) ** k)
        assert det == pytest.approx(np.linalg.det(M), abs=1e-12 * max(1.0, np.abs(M).max()) ** k)
    for T in (np.tril(rng.normal(size=(k, k))), np.triu(rng.normal(size=(k, k)))):
        T[k // 2, k // 2] = 0.0
        x, y = rng.normal(size=k), np.empty(k)
        triangular_adjugate_times(T, bool(np.allclose(T, np.tril(T))), x, y, np.empty(k))
        np.testing.assert_allclose(y, _cofactor_adjugate(T) @ x, rtol=0, atol=1e-12)
