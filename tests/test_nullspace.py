"""Null-space bases (column split, signed minors) and their derivatives (digest §3)."""

import numpy as np
import pytest

from puma_redundancy.errors import InvalidParameter
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.numerics.nullspace import (
    NULL_SPACE_METHODS,
    PLANAR_NULL_SPACE_METHODS,
    PLANAR_NULL_SPACE_RATES,
    null_space_minors,
    null_space_minors_derivative,
    null_space_split,
    split_planar,
)

RNG_SEED = 7
#: Central-difference step [rad] for ∂N/∂q: error ~ step² (1e-12) + ε_mach/step (1e-10).
FD = 1e-6


@pytest.fixture(scope="module")
def puma():
    return RobotModel.planar_puma()


def puma_states(n_states=5):
    """Random configurations in the PUMA's working region (q0 = (−30°, 100°, −30°) ± 45°)."""
    rng = np.random.default_rng(RNG_SEED)
    return np.deg2rad([-30, 100, -30]) + rng.uniform(-np.pi / 4, np.pi / 4, size=(n_states, 3))


class AffineJacobian:
    """J(q) = A + Σ_k q_k B_k, a matrix family of any shape with the exact H[:, i, k] = B_k[:, i]."""

    def __init__(self, m, n, seed):
        rng = np.random.default_rng(seed)
        self.A, self.B = rng.normal(size=(m, n)), rng.normal(size=(n, m, n))

    def jacobian(self, q):
        return self.A + np.einsum("k,kmi->mi", q, self.B)

    def jacobian_hessian(self, q):
        return np.moveaxis(self.B, 0, 2)


def fd_derivative(basis, arm, q):
    def N(qq):
        return basis(arm.jacobian(qq))

    return np.stack([(N(q + FD * e) - N(q - FD * e)) / (2 * FD) for e in np.eye(len(q))], axis=-1)


def assert_null(J, N):
    assert N.shape == (J.shape[1], J.shape[1] - J.shape[0])
    assert np.linalg.matrix_rank(N) == N.shape[1]
    assert np.abs(J @ N).max() <= 1e-12 * np.linalg.norm(J) * np.linalg.norm(N)


@pytest.mark.parametrize("method", sorted(NULL_SPACE_METHODS))
def test_puma_null_space_and_derivative(puma, method):
    basis, dbasis = NULL_SPACE_METHODS[method]
    for q in puma_states():
        J = puma.jacobian(q)
        N = basis(J)
        assert_null(J, N)
        dN = dbasis(J, puma.jacobian_hessian(q))
        fd = fd_derivative(basis, puma, q)
        assert dN.shape == (3, 1, 3)
        np.testing.assert_allclose(dN, fd, atol=1e-7 * np.abs(fd).max())


@pytest.mark.parametrize("method, shape, seed", [
    ("split", (2, 3), 1), ("split", (3, 5), 1), ("split", (2, 6), 1),
    ("minors", (2, 3), 2), ("minors", (3, 4), 2), ("minors", (5, 6), 2)])
def test_null_spaces_on_random_matrices(method, shape, seed):
    """Both bases and their derivatives on affine test arms of other sizes (the minors need
    n = m + 1)."""
    basis, dbasis = NULL_SPACE_METHODS[method]
    m, n = shape
    arm = AffineJacobian(m, n, seed=m * 10 + n)
    q = np.random.default_rng(seed).normal(size=n)
    J = arm.jacobian(q)
    assert_null(J, basis(J))
    dN = dbasis(J, arm.jacobian_hessian(q))
    fd = fd_derivative(basis, arm, q)
    np.testing.assert_allclose(dN, fd, atol=1e-7 * np.abs(fd).max())


def test_minors_formula_for_m_2():
    """The explicit m = 2 cofactors Mn1, Mn2, Mn3 of the digest."""
    J = np.random.default_rng(3).normal(size=(2, 3))
    (J11, J12, J13), (J21, J22, J23) = J
    expected = [J12 * J23 - J13 * J22, J13 * J21 - J11 * J23, J11 * J22 - J12 * J21]
    np.testing.assert_allclose(null_space_minors(J)[:, 0], expected, rtol=1e-13)


@pytest.mark.parametrize("shape", [(2, 3), (3, 4)])
def test_split_and_minors_are_parallel(puma, shape):
    arm = AffineJacobian(*shape, seed=11)
    for J in [puma.jacobian(q) for q in puma_states()] + [arm.jacobian(np.ones(shape[1]))]:
        a, b = null_space_split(J)[:, 0], null_space_minors(J)[:, 0]
        cos = abs(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b))
        assert cos == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("shape", [(2, 4), (3, 5), (1, 3)])
def test_minors_need_one_degree_of_redundancy(shape):
    J = np.ones(shape)
    with pytest.raises(InvalidParameter, match=r"n = m \+ 1.*column split"):
        null_space_minors(J)
    with pytest.raises(InvalidParameter, match=r"n = m \+ 1"):
        null_space_minors_derivative(J, np.zeros(shape + (shape[1],)))


def test_no_null_space_for_square_matrix():
    with pytest.raises(InvalidParameter, match="more columns than rows"):
        null_space_split(np.eye(3))


@pytest.mark.parametrize("method", sorted(PLANAR_NULL_SPACE_METHODS))
def test_planar_fast_path_matches_general(puma, method):
    """The float N and vᵀ∂N/∂q for a 2×3 J equal the general numpy functions (N, and dN
    contracted with v) to round-off, on the PUMA and on random affine Jacobians."""
    basis, dbasis = NULL_SPACE_METHODS[method]
    arm = AffineJacobian(2, 3, seed=5)
    rng = np.random.default_rng(4)
    cases = [(puma.jacobian(q), puma.jacobian_hessian(q)) for q in puma_states()]
    cases += [(arm.jacobian(q), arm.jacobian_hessian(q)) for q in rng.normal(size=(5, 3))]
    for J, H in cases:
        v = rng.normal(size=3)
        N, vdN = PLANAR_NULL_SPACE_METHODS[method](J.tolist(), H.tolist(), v.tolist())
        np.testing.assert_allclose(N, basis(J)[:, 0], rtol=1e-12, atol=1e-14 * np.abs(N).max())
        ref = v @ dbasis(J, H)[:, 0, :]
        scale = np.abs(v).max() * np.abs(dbasis(J, H)).max()
        np.testing.assert_allclose(vdN, ref, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("method", sorted(PLANAR_NULL_SPACE_RATES))
def test_planar_rates_are_derivatives_of_the_planar_outputs(method):
    """(N, vᵀ∂N, dN, d(vᵀ∂N)) of the rate functions: the first two are the planar function's,
    the rates match a central difference of them along a path J(s), H(s), v(s) on random
    affine Jacobians (J linear in q, H its constant derivative plus a linear term)."""
    rng = np.random.default_rng(9)
    for _ in range(8):
        J0, dJ = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
        H0, dH = rng.normal(size=(2, 3, 3)), rng.normal(size=(2, 3, 3))
        v0, dv = rng.normal(size=3), rng.normal(size=3)

        def at(s):
            return PLANAR_NULL_SPACE_METHODS[method]((J0 + s * dJ).tolist(), (H0 + s * dH).tolist(),
                                                     (v0 + s * dv).tolist())

        N, vdN, dN, dvdN = PLANAR_NULL_SPACE_RATES[method](J0.tolist(), H0.tolist(), dJ.tolist(), dH.tolist(),
                                                            v0.tolist(), dv.tolist())
        assert (N, vdN) == at(0.0)
        (Np, vp), (Nm, vm) = at(FD), at(-FD)
        for rate, plus, minus in ((dN, Np, Nm), (dvdN, vp, vm)):
            numeric = (np.array(plus) - np.array(minus)) / (2 * FD)
            np.testing.assert_allclose(rate, numeric, rtol=0, atol=1e-7 * max(1.0, np.abs(numeric).max()))


def test_planar_split_raises_where_the_first_columns_are_singular():
    with pytest.raises(np.linalg.LinAlgError):
        split_planar([[1.0, 2.0, 0.5], [2.0, 4.0, 1.0]], np.zeros((2, 3, 3)).tolist(), [1.0, 0.0, 0.0])
