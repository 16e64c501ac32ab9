"""Null-space bases (column split, signed minors) and their derivatives (Baillieul 1985):
∂N/∂q, Ṅ and N̈ along a joint direction against finite differences of N itself, on the
PUMA, on a 4-joint Panda (n = m + 1 with a 3-D task), on the 7-joint Panda (split) and
on affine test Jacobians of other sizes."""

import numpy as np
import pinocchio as pin
import pytest

from puma_redundancy.errors import InvalidParameter
from puma_redundancy.numerics.kinematic_derivatives import jacobian_derivatives
from puma_redundancy.numerics.nullspace import (
    NULL_SPACE_METHODS,
    manipulability,
    null_space_minors,
    null_space_minors_derivative,
    null_space_split,
    null_space_split_derivative,
    signed_minors,
    split_null_space,
)
from puma_redundancy.robot.model import RobotModel

RNG_SEED = 7
#: Central-difference step [rad] for ∂N/∂q: error ~ step² (1e-12) + ε_mach/step (1e-10).
FD = 1e-6
#: The 4-joint Panda's active joints: a 3-D position task with one degree of redundancy
#: whose first three columns (the split's J_a) stay invertible (the shoulder's three
#: axes 1–3 meet at a point, so joints 1, 2, 3 would make J_a singular everywhere).
PANDA4_JOINTS = (1, 2, 4, 5)


def panda4_model(panda_arm_model, panda_q0) -> RobotModel:
    """The Panda arm with only PANDA4_JOINTS free (the others locked at ``panda_q0``)."""
    locked = [panda_arm_model.getJointId(f"panda_joint{i}") for i in range(1, 8) if i not in PANDA4_JOINTS]
    return RobotModel(pin.buildReducedModel(panda_arm_model, locked, panda_q0), "panda_hand_tcp", (0, 1, 2))


@pytest.fixture
def panda4(_panda_arm_model, panda_q0):
    return panda4_model(_panda_arm_model, panda_q0)


@pytest.fixture
def panda_xz(_panda_arm_model):
    """The 7-joint Panda with an x–z task (m = 2, r = 5): the split's J_a = first two columns."""
    return RobotModel(pin.Model(_panda_arm_model), "panda_hand_tcp", (0, 2))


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


def _basis(method):
    return lambda J: NULL_SPACE_METHODS[method](J).N


ROBOT_CASES = [("puma", "split"), ("puma", "minors"), ("panda4", "split"), ("panda4", "minors"),
               ("panda_xz", "split")]


@pytest.mark.parametrize("robot_name, method", ROBOT_CASES)
def test_null_space_and_derivatives_on_the_robots(request, rng, sample_state, robot_name, method):
    """N is a basis of the null space; ∂N/∂q, Ṅ and N̈ along a joint direction u (from
    H and T of jacobian_derivatives) match central differences of N(J(q)): ∂N/∂q and Ṅ
    at step 1e-6 (error ~ 1e-10 relative), N̈ by a second difference, Richardson-extrapolated
    from steps 1e-3 and 2e-3 (error ~ 1e-9)."""
    model = request.getfixturevalue(robot_name)
    method_fn = NULL_SPACE_METHODS[method]
    basis = _basis(method)

    def N_along(t, q, u):
        return basis(model.jacobian(q + t * u))

    for _ in range(5):
        q, u = sample_state(model, rng)
        kd = jacobian_derivatives(model, q)
        ns = method_fn(kd.J, kd.H, kd.H @ u, kd.T @ u @ u)
        assert_null(kd.J, ns.N)
        fd = fd_derivative(basis, model, q)
        np.testing.assert_allclose(ns.dN, fd, atol=1e-7 * np.abs(fd).max())
        d1 = (N_along(FD, q, u) - N_along(-FD, q, u)) / (2 * FD)
        np.testing.assert_allclose(ns.N_dot, d1, atol=1e-7 * np.abs(d1).max())

        def second(h):
            return (N_along(h, q, u) - 2 * N_along(0.0, q, u) + N_along(-h, q, u)) / h**2

        d2 = (4 * second(1e-3) - second(2e-3)) / 3
        np.testing.assert_allclose(ns.N_ddot, d2, atol=1e-6 * np.abs(d2).max())


@pytest.mark.parametrize("method, shape, seed", [
    ("split", (2, 3), 1), ("split", (3, 5), 1), ("split", (2, 6), 1),
    ("minors", (1, 2), 2), ("minors", (2, 3), 2), ("minors", (3, 4), 2), ("minors", (5, 6), 2)])
def test_null_spaces_on_random_matrices(method, shape, seed):
    """Both bases and their derivatives on affine test arms of other sizes (the minors need
    n = m + 1); J affine in q, so J̈ = 0 and N̈ = N″[J̇, J̇] alone."""
    m, n = shape
    arm = AffineJacobian(m, n, seed=m * 10 + n)
    basis = _basis(method)
    rng = np.random.default_rng(seed)
    q, u = rng.normal(size=n), rng.normal(size=n)
    J, H = arm.jacobian(q), arm.jacobian_hessian(q)
    ns = NULL_SPACE_METHODS[method](J, H, H @ u, np.zeros((m, n)))
    assert_null(J, ns.N)
    fd = fd_derivative(basis, arm, q)
    np.testing.assert_allclose(ns.dN, fd, atol=1e-7 * np.abs(fd).max())
    np.testing.assert_allclose(ns.N_dot, np.einsum("irk,k->ir", fd, u), atol=1e-7 * np.abs(fd).max() * np.abs(u).sum())
    h = 1e-3
    d2 = (basis(arm.jacobian(q + h * u)) - 2 * ns.N + basis(arm.jacobian(q - h * u))) / h**2
    d2h = (basis(arm.jacobian(q + 2 * h * u)) - 2 * ns.N + basis(arm.jacobian(q - 2 * h * u))) / (2 * h) ** 2
    ref = (4 * d2 - d2h) / 3  # round-off ~ ε|N|/h² ≈ 2e-10 |N|
    np.testing.assert_allclose(ns.N_ddot, ref, atol=1e-6 * np.abs(ref).max() + 1e-9 * np.abs(ns.N).max())


@pytest.mark.parametrize("method, shape", [("split", (2, 3)), ("split", (3, 5)), ("split", (6, 7)),
                                           ("minors", (1, 2)), ("minors", (3, 4)), ("minors", (6, 7))])
def test_adjoint_of_a_covector_gives_its_derivative_along_any_direction(method, shape):
    """The bases' adjoint Γ of a covector c: cᵀ N′[X][:, a] = ⟨Γ_a, X⟩ for random
    directions X (N′ from the same kernel along X), with the basis itself unchanged."""
    from puma_redundancy.numerics.nullspace import minors_bases, split_bases

    m, n = shape
    r = n - m
    kernel = minors_bases if method == "minors" else split_bases
    rng = np.random.default_rng(m * 10 + n)
    for _ in range(5):
        J, c, X = rng.normal(size=(m, n)), rng.normal(size=n), rng.normal(size=(m, n, 4))
        adjoint = np.full((r, m, n), np.nan)
        O = kernel(J, X, J, J, 4, False, c, adjoint)
        plain = kernel(J, X, J, J, 4, False, np.zeros(0), np.zeros((0, m, n)))
        np.testing.assert_array_equal(O, plain)
        for k in range(4):
            want = c @ O[1 + k]  # (r,)
            got = np.einsum("ari,ri->a", adjoint, X[:, :, k])
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(O[1 + k]).max() * np.abs(c).sum())


def test_minors_rates_are_polynomial_in_a_path_of_J():
    """For m = 2 the minors are bilinear in the rows: along J(s) = J + s X + s² Y/2 the
    vector N(s) is a polynomial of degree 4 in s, whose first two Taylor coefficients are
    N′[X] and (N′[Y] + N″[X, X])/2; fitted exactly from five samples."""
    rng = np.random.default_rng(3)
    J, X, Y = rng.normal(size=(3, 2, 3))
    ns = NULL_SPACE_METHODS["minors"](J, None, X, Y)
    s = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
    samples = np.array([null_space_minors(J + t * X + 0.5 * t * t * Y)[:, 0] for t in s])
    coef = np.linalg.solve(np.vander(s, 5, increasing=True), samples)
    np.testing.assert_allclose(ns.N_dot[:, 0], coef[1], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(ns.N_ddot[:, 0], 2 * coef[2], rtol=1e-12, atol=1e-13)


def test_old_names_are_the_basis_and_its_derivative(puma, rng, sample_state):
    q = sample_state(puma, rng)[0]
    J, H = puma.jacobian(q), jacobian_derivatives(puma, q, order=1).H
    for method, basis, derivative in (("split", null_space_split, null_space_split_derivative),
                                      ("minors", null_space_minors, null_space_minors_derivative)):
        ns = NULL_SPACE_METHODS[method](J, H)
        np.testing.assert_array_equal(basis(J), ns.N)
        np.testing.assert_array_equal(derivative(J, H), ns.dN)
        assert ns.N_dot is None and ns.N_ddot is None


def test_minors_formula_for_m_2():
    """The explicit m = 2 cofactors Mn1, Mn2, Mn3 (the rows' cross product)."""
    J = np.random.default_rng(3).normal(size=(2, 3))
    (J11, J12, J13), (J21, J22, J23) = J
    expected = [J12 * J23 - J13 * J22, J13 * J21 - J11 * J23, J11 * J22 - J12 * J21]
    np.testing.assert_allclose(null_space_minors(J)[:, 0], expected, rtol=1e-13)
    np.testing.assert_allclose(signed_minors(J), np.cross(J[0], J[1]), rtol=1e-13)


def test_split_times_det_is_the_minors_vector():
    """For n = m + 1, (−1)^m det(J_a) [−J_a⁻¹J_b ; 1] = the signed minors."""
    rng = np.random.default_rng(12)
    for m in (1, 2, 3, 4):
        J = rng.normal(size=(m, m + 1))
        np.testing.assert_allclose((-1) ** m * np.linalg.det(J[:, :m]) * null_space_split(J), null_space_minors(J),
                                   rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("shape", [(2, 3), (3, 4)])
def test_split_and_minors_are_parallel(puma, rng, sample_state, shape):
    arm = AffineJacobian(*shape, seed=11)
    for J in [puma.jacobian(sample_state(puma, rng)[0]) for _ in range(5)] + [arm.jacobian(np.ones(shape[1]))]:
        a, b = null_space_split(J)[:, 0], null_space_minors(J)[:, 0]
        cos = abs(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b))
        assert cos == pytest.approx(1.0, abs=1e-12)


def test_manipulability_is_the_root_of_det_JJt(robot, rng, sample_state):
    """w = √det(JJᵀ), = ‖signed minors‖ where n = m + 1 (Cauchy–Binet); at the PUMA's
    stretched-out singularity w is at round-off level, not the 1e-8 floor of √det."""
    for _ in range(5):
        J = robot.jacobian(sample_state(robot, rng)[0])
        w = manipulability(J)
        assert w == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-12)
        if J.shape[1] == J.shape[0] + 1:
            assert w == pytest.approx(np.linalg.norm(signed_minors(J)), rel=1e-12)
    J = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]])
    assert manipulability(J) < 1e-14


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


def test_second_rate_needs_the_first():
    with pytest.raises(InvalidParameter, match="needs J̇"):
        split_null_space(np.ones((2, 3)), None, None, np.zeros((2, 3)))


def test_split_raises_where_the_first_columns_are_singular():
    with pytest.raises(np.linalg.LinAlgError):
        null_space_split(np.array([[1.0, 2.0, 0.5], [2.0, 4.0, 1.0]]))


def numpy_split_null_space(J, H, J_dot, J_ddot):
    """The numpy form of nullspace._bases for the split: J_a⁻¹ [J_b | X_1 | … | X_p] in one
    np.linalg.solve; returns (N, dN, Ṅ, N̈)."""
    m, n = J.shape
    r = n - m
    X = np.concatenate([H.transpose(2, 0, 1), J_dot[None], J_ddot[None]])
    p = len(X)
    Y = np.linalg.solve(J[:, :m], np.concatenate([J[:, m:], X.transpose(1, 0, 2).reshape(m, p * n)], axis=1))
    N = np.concatenate([-Y[:, :r], np.eye(r)])
    P = Y[:, r:].reshape(m, p, n).transpose(1, 0, 2)  # J_a⁻¹ X_p, (p, m, n)
    first = np.zeros((p, n, r))
    first[:, :m] = -(P @ N)  # N′[X_p] = [−J_a⁻¹ X_p N ; 0]
    second = np.zeros((n, r))  # N″[J̇, J̇] = [−2 J_a⁻¹ J̇ Ṅ ; 0]
    second[:m] = -2.0 * (P[-2] @ first[-2])
    return N, first[:n].transpose(1, 2, 0), first[n], first[n + 1] + second


@pytest.mark.parametrize("shape", [(1, 2), (2, 3), (3, 4), (2, 7), (3, 7), (4, 6)])
def test_compiled_split_matches_numpy(shape):
    """The compiled column split with its derivatives against the one-solve numpy form."""
    m, n = shape
    rng = np.random.default_rng(n)
    J, H = rng.normal(size=(m, n)), rng.normal(size=(m, n, n))
    J_dot, J_ddot = rng.normal(size=(m, n)), rng.normal(size=(m, n))
    ns = NULL_SPACE_METHODS["split"](J, H, J_dot, J_ddot)
    for got, want in zip((ns.N, ns.dN, ns.N_dot, ns.N_ddot), numpy_split_null_space(J, H, J_dot, J_ddot)):
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12 * max(1.0, np.abs(want).max()))


def numpy_minors_null_space(J, H, J_dot, J_ddot):
    """The numpy form of nullspace._bases for the minors: every replaced
    stack built by np.where and all minors in one batched np.linalg.det; returns
    (N, dN, Ṅ, N̈)."""
    m, n = J.shape
    X = np.concatenate([H.transpose(2, 0, 1), J_dot[None], J_ddot[None]])
    p = len(X)
    cols = np.array([[c for c in range(n) if c != i] for i in range(n)])
    signs = (-1.0) ** np.arange(n)
    one = np.eye(m, dtype=bool)[:, :, None]
    ab = [(a, b) for a in range(m) for b in range(a + 1, m)]
    two = np.zeros((len(ab), m, 1), dtype=bool)
    for k, (a, b) in enumerate(ab):
        two[k, [a, b]] = True
    R = np.concatenate([J[None], np.where(one, X[:, None], J).reshape(p * m, m, n),
                        np.where(two, J_dot, J)])
    D = np.linalg.det(R[:, :, cols].transpose(0, 2, 1, 3)) * signs
    first = D[1:1 + p * m].reshape(p, m, n).sum(axis=1)
    second = 2.0 * D[1 + p * m:].sum(axis=0)
    return D[0][:, None], first[:n].T[:, None, :], first[n][:, None], (first[n + 1] + second)[:, None]


@pytest.mark.parametrize("shape", [(1, 2), (2, 3), (3, 4), (5, 6), (6, 7)])
def test_compiled_minors_match_numpy(shape):
    """The compiled signed minors with their derivatives (Jacobi's formula on the bordered
    matrix) against the batched-det numpy form of the multilinear sums, on random matrices
    and on a nearly rank-deficient J (one row scaled by 1e-6, cond(J) ≈ 1e6): the
    formula goes through A⁻¹, so its error is ≈ ε cond(J) of the largest entry, the
    bound its docstring states."""
    m, n = shape
    rng = np.random.default_rng(m)
    for scale in (1.0, 1e-6):
        J = rng.normal(size=(m, n))
        J[0] *= scale
        H, J_dot, J_ddot = rng.normal(size=(m, n, n)), rng.normal(size=(m, n)), rng.normal(size=(m, n))
        ns = NULL_SPACE_METHODS["minors"](J, H, J_dot, J_ddot)
        want_all = numpy_minors_null_space(J, H, J_dot, J_ddot)
        bound = 100 * np.finfo(float).eps * np.linalg.cond(J)
        for got, want in zip((ns.N, ns.dN, ns.N_dot, ns.N_ddot), want_all):
            assert got.shape == want.shape
            np.testing.assert_allclose(got, want, rtol=0, atol=bound * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("shape", [(1, 2), (2, 3), (3, 4), (5, 6)])
def test_minors_where_J_loses_rank(shape):
    """A zero row: N is exactly 0 and ∂N/∂q, Ṅ still match the multilinear sums (the
    adjugate is applied without division); N̈ (the bordered matrix's inverse) is refused
    with LinAlgError rather than returned as NaN."""
    m, n = shape
    rng = np.random.default_rng(m)
    J = np.vstack([np.zeros((1, n)), rng.normal(size=(m - 1, n))])
    H, J_dot, J_ddot = rng.normal(size=(m, n, n)), rng.normal(size=(m, n)), rng.normal(size=(m, n))
    ns = NULL_SPACE_METHODS["minors"](J, H, J_dot)
    N, dN, N_dot, _ = numpy_minors_null_space(J, H, J_dot, J_ddot)
    assert np.all(ns.N == 0.0)
    for got, want in ((ns.dN, dN), (ns.N_dot, N_dot)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * max(1.0, np.abs(want).max()))
    with pytest.raises(np.linalg.LinAlgError, match="full row rank"):
        NULL_SPACE_METHODS["minors"](J, H, J_dot, J_ddot)
