"""The closed-form fast paths of linalg.py (and the damped least squares' 2×3 path)
agree with LAPACK: random matrices, near-singular and exactly rank-deficient ones."""

import numpy as np
import pytest

from puma_redundancy.numerics.linalg import (
    closest_solution,
    null_component,
    null_projector,
    pinv_full_row_rank,
    singular_2row,
    small_inverse,
    truncated_pinv,
    truncated_solve,
)
from puma_redundancy.resolvers.damped_least_squares import DampedLeastSquares

RNG = np.random.default_rng(7)


def _jacobians(k=300):
    """Random 2×3 matrices: generic, and rank one plus a perturbation of 1e-9 .. 1e-1."""
    for i in range(k):
        if i % 2:
            yield RNG.normal(size=(2, 3))
        else:
            yield (np.outer(RNG.normal(size=2), RNG.normal(size=3))
                   + 10 ** RNG.uniform(-9, -1) * RNG.normal(size=(2, 3)))


def _svd_truncated(J, sigma_min):
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    return (Vt.T * np.where(s > sigma_min, 1.0 / np.where(s > 0, s, 1.0), 0.0)) @ U.T


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_small_inverse_matches_lapack(n):
    for _ in range(200):
        A = RNG.normal(size=(n, n)) + n * np.eye(n)
        np.testing.assert_allclose(small_inverse(A), np.linalg.inv(A), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_small_inverse_refuses_a_singular_matrix(n):
    with pytest.raises(np.linalg.LinAlgError):
        small_inverse(np.ones((n, n)) if n > 1 else np.zeros((1, 1)))


def test_pinv_and_projector_match_lapack():
    for _ in range(300):
        J = RNG.normal(size=(2, 3))
        Jp = pinv_full_row_rank(J)
        np.testing.assert_allclose(Jp, np.linalg.pinv(J), rtol=1e-9, atol=1e-12)
        P = null_projector(J, Jp)
        np.testing.assert_allclose(J @ P, 0.0, atol=1e-12)
        np.testing.assert_allclose(P @ P, P, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        pinv_full_row_rank(np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]]))


def test_singular_values_match_lapack():
    for J in _jacobians():
        (s1, s2), (u1, u2) = singular_2row(J)
        U, s, _ = np.linalg.svd(J)
        np.testing.assert_allclose([s1, s2], s, rtol=1e-8, atol=1e-14)
        assert abs(abs(np.dot(u1, U[:, 0])) - 1.0) < 1e-9
        assert abs(np.dot(u1, u2)) < 1e-15


@pytest.mark.parametrize("sigma_min", [1e-3, 1e-2, 0.3])
def test_truncated_pinv_matches_lapack(sigma_min):
    for J in _jacobians():
        np.testing.assert_allclose(truncated_pinv(J, sigma_min), _svd_truncated(J, sigma_min), atol=1e-8)
    np.testing.assert_array_equal(truncated_pinv(np.zeros((2, 3)), sigma_min), np.zeros((3, 2)))
    rank_one = np.outer([1.0, 2.0], [0.5, -1.0, 2.0])
    np.testing.assert_allclose(truncated_pinv(rank_one, sigma_min), np.linalg.pinv(rank_one), atol=1e-12)


def test_damped_least_squares_closed_form_matches_its_svd_path():
    class SvdOnly(DampedLeastSquares):
        def _inverse_2x3(self, J):
            return None

    fast, ref = DampedLeastSquares(), SvdOnly()
    for J in _jacobians():
        J = 0.3 * J  # σ around ε = 0.04 for the near-singular ones: damped and undamped
        # the null direction itself is only defined to ≈ eps σ₁/σ₂ (both paths alike)
        cond = np.linalg.cond(J)
        for a, b in zip(fast.inverse(J), ref.inverse(J)):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 + 1e-15 * cond)
    # rank < 2: the closed form steps aside, the SVD path picks the null-space basis
    for a, b in zip(fast.inverse(np.zeros((2, 3))), ref.inverse(np.zeros((2, 3)))):
        np.testing.assert_allclose(a, b)


def test_damped_least_squares_step_without_forming_the_inverse_matches_it():
    dls = DampedLeastSquares()
    for J in _jacobians():
        J = 0.3 * J
        b, dq = RNG.normal(size=2), RNG.normal(size=3)
        Jsharp, P, sigma_min, lam = dls.inverse(J)
        ddq, s_min, lam2 = dls._solve_2x3(J, b, dq)
        cond = np.linalg.cond(J)
        np.testing.assert_allclose(ddq, Jsharp @ b - dls.damping * (P @ dq), rtol=1e-9, atol=1e-9 + 1e-15 * cond)
        assert (s_min, lam2) == (sigma_min, lam)
    assert dls._solve_2x3(np.zeros((2, 3)), np.ones(2), np.ones(3)) is None  # rank < 2: SVD path


@pytest.mark.parametrize("shape", [(2, 3), (3, 7)])
def test_closest_solution_and_null_component_match_the_pseudo_inverse(shape):
    m, n = shape
    for _ in range(200):
        J, y, v = RNG.normal(size=shape), RNG.normal(size=m), RNG.normal(size=n)
        Jp = np.linalg.pinv(J)
        scale = np.linalg.cond(J)
        np.testing.assert_allclose(closest_solution(J, y), Jp @ y, atol=1e-13 * scale)
        np.testing.assert_allclose(closest_solution(J, y, v), Jp @ y + v - Jp @ (J @ v), atol=1e-13 * scale)
        np.testing.assert_allclose(null_component(J, v), v - Jp @ (J @ v), atol=1e-13 * scale)
    rank_one = np.outer([1.0, 2.0], [0.5, -1.0, 2.0])
    if m == 2:
        with pytest.raises(np.linalg.LinAlgError):
            closest_solution(rank_one, np.ones(2))
        with pytest.raises(np.linalg.LinAlgError):
            null_component(rank_one, np.ones(3))


@pytest.mark.parametrize("sigma_min", [1e-3, 0.3])
def test_truncated_solve_is_the_truncated_inverse_applied(sigma_min):
    for J in _jacobians(100):
        b = RNG.normal(size=2)
        np.testing.assert_allclose(truncated_solve(J, sigma_min, b), truncated_pinv(J, sigma_min) @ b,
                                   rtol=1e-12, atol=1e-12 * np.abs(truncated_pinv(J, sigma_min)).max())
    J7, b3 = RNG.normal(size=(3, 7)), RNG.normal(size=3)  # the LAPACK path
    np.testing.assert_allclose(truncated_solve(J7, sigma_min, b3), _svd_truncated(J7, sigma_min) @ b3)


def test_weighted_min_norm_2x3_is_the_weighted_inverse():
    """B Jᵀ(J B Jᵀ)⁻¹ r and λ against numpy for random J 2×3 and SPD B; it solves J x = r,
    and a singular J B Jᵀ raises."""
    from puma_redundancy.numerics.linalg import weighted_min_norm_2x3

    for _ in range(50):
        J, L = RNG.normal(size=(2, 3)), RNG.normal(size=(3, 3))
        B = L @ L.T + 0.1 * np.eye(3)
        r = RNG.normal(size=2)
        C = B @ J.T
        lam = np.linalg.solve(J @ C, r)
        x, got_lam = weighted_min_norm_2x3(J.tolist(), C.tolist(), r.tolist())
        np.testing.assert_allclose(got_lam, lam, rtol=1e-10, atol=1e-12 * np.abs(lam).max())
        np.testing.assert_allclose(x, C @ lam, rtol=1e-10, atol=1e-12 * np.abs(C @ lam).max())
        np.testing.assert_allclose(J @ np.array(x), r, atol=1e-10 * max(1.0, np.abs(r).max()))
    with pytest.raises(np.linalg.LinAlgError):
        weighted_min_norm_2x3([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0]], [[1.0, 2.0], [2.0, 4.0], [0.0, 0.0]], [1.0, 1.0])
