"""Chapter IV of the thesis: the singular set, the classification of singular
configurations, the kinematic derivatives and minors the singularity criteria are built
on, the criteria, the damped least-squares and gradient-projection resolvers, the CLI, and
the acceptance runs on the plant."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest

from puma_redundancy.analysis import singular_set as S
from puma_redundancy.criteria import make_criterion
from puma_redundancy.criteria.singularity_measures import JacobianMinors, _minor_gradients
from puma_redundancy.numerics.kinematic_derivatives import jacobian_derivatives
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.app.scenarios import project_seed, run_scenario
from puma_redundancy.app.singular_set_cli import main as cli_main
from puma_redundancy.control.trajectory import Reference

#: Shoulder angles [rad] at which the singular families are checked (any q1 works).
Q1S = np.linspace(-3.0, 3.0, 7)
#: Central-difference step [rad] for the derivative checks (see tests/test_criteria.py).
H = 1e-6


def _fd(f, x, h=H):
    cols = [(np.asarray(f(x + h * e)) - np.asarray(f(x - h * e))) / (2 * h) for e in np.eye(len(x))]
    return np.stack(cols, -1)


def _rel_err(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(b).max()


def planar_3r(lengths, flipped=()) -> RobotModel:
    """A planar 3R arm (joints about y, links along z) with the given link lengths [m]; the
    joints in ``flipped`` turn about −y."""
    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()
    for i, length in enumerate(lengths):
        joint = pin.JointModelRevoluteUnaligned(0.0, -1.0, 0.0) if i in flipped else pin.JointModelRY()
        parent = model.addJoint(parent, joint, placement, f"joint{i + 1}")
        model.appendBodyToJoint(parent, pin.Inertia(1.0, np.array([0.0, 0.0, length / 2]), 0.01 * np.eye(3)),
                                pin.SE3.Identity())
        placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, length]))
    model.addFrame(pin.Frame("tool", parent, 0, placement, pin.FrameType.OP_FRAME))
    return RobotModel(model, "tool", (0, 2))


# -- minors of J -------------------------------------------------------------------------------


def test_jacobian_minors_against_determinants_and_finite_differences(robot, rng, sample_state):
    """Every k×k minor of J (k = 1 … m): its value is numpy's determinant of the block, its
    gradient, Hessian and Hessian rate along v the central differences of the value,
    gradient and Hessian (k = 3 on the Panda exercises the third determinant tensor)."""
    for k in range(1, robot.m + 1):
        minors = JacobianMinors.all_of_size(robot.m, robot.nq, k)
        for _ in range(3):
            q, _ = sample_state(robot, rng)
            v = rng.normal(size=robot.nq)
            ev = lambda x, along=None: minors.evaluate(jacobian_derivatives(robot, x, 2, along), along)
            D, G, HD, RD = ev(q, v)
            J = robot.jacobian(q)
            blocks = [np.linalg.det(J[np.ix_(r, c)]) for r, c in
                      itertools.product(itertools.combinations(range(robot.m), k),
                                        itertools.combinations(range(robot.nq), k))]
            np.testing.assert_allclose(D, blocks, rtol=0, atol=1e-14)
            assert _rel_err(G, _fd(lambda x: ev(x)[0], q)) < 1e-8
            assert _rel_err(HD, _fd(lambda x: ev(x)[1], q)) < 1e-8
            assert _rel_err(RD, _fd(lambda s: ev(q + s[0] * v)[2], np.zeros(1))[..., 0]) < 1e-8


def _levi_civita(k: int) -> np.ndarray:
    """The Levi-Civita symbol of rank k, ε (k,) * k: the sign of each permutation, 0 elsewhere."""
    eps = np.zeros((k,) * k)
    for perm in itertools.permutations(range(k)):
        eps[perm] = -1.0 if sum(a > b for a, b in itertools.combinations(perm, 2)) % 2 else 1.0
    return eps


def _numpy_det_tensors(minors, M):
    """[C_0 = det, C_1, …, C_k] of the flat blocks M (p, K) in numpy, from the top tensor
    C_k = ε ⊗ ε down by Euler's theorem for homogeneous polynomials,
    C_j = (C_{j+1} : M)/(k − j): the reference of the compiled cofactors."""
    p, k, K = minors.p, minors.k, minors.k ** 2
    eps = _levi_civita(k)
    pairs = [x for i in range(k) for x in (i, k + i)]
    top = np.einsum(eps, list(range(k)), eps, list(range(k, 2 * k)), pairs).reshape(K ** (k - 1), K)
    C = [None] * (k + 1)
    C[k] = np.broadcast_to(top.reshape(-1), (p, K ** k))
    for j in range(k - 1, -1, -1):
        C[j] = (C[j + 1].reshape(p, K ** j, K) @ M[:, :, None]).reshape(p, -1) / (k - j)
    return C


def _numpy_minor_gradients(minors, J, H):
    """(D, C₁, ∇D) of the minors in numpy (:func:`_numpy_det_tensors`), the reference of the
    compiled _minor_gradients."""
    m, n = J.shape
    idx = minors._flat
    M, dM = J.reshape(-1)[idx], H.reshape(m * n, n)[idx]
    C = _numpy_det_tensors(minors, M)
    return C[0][:, 0], C[1], (C[1][:, None, :] @ dM)[:, 0]


@pytest.mark.parametrize("m, n", [(3, 4), (4, 5)])
def test_cofactor_tensors_match_euler(m, n, rng):
    """C₂ and C₃ : Ṁ by deleted rows and columns (adjugates) against the ε ⊗ ε
    construction, every block size, a random J and one of rank < m (singular blocks)."""
    from puma_redundancy.criteria.singularity_measures import _cofactor_tensors

    for k in range(1, m + 1):
        minors = JacobianMinors.all_of_size(m, n, k)
        for trial in range(2):
            J = rng.normal(size=(m, n))
            if trial:
                J[-1] = J[0]
            M = J.reshape(-1)[minors._flat]
            Mv = rng.normal(size=M.shape)
            C = _numpy_det_tensors(minors, M)
            C2, C2v = _cofactor_tensors(M, k, Mv)
            np.testing.assert_allclose(C2.reshape(minors.p, -1), C[2] if k >= 2 else 0.0, rtol=0, atol=1e-12)
            want = ((C[3].reshape(minors.p, -1, k * k) @ Mv[:, :, None])[:, :, 0] if k >= 3
                    else np.zeros((minors.p, k ** 4)))
            np.testing.assert_allclose(C2v.reshape(minors.p, -1), want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("m, n", [(2, 3), (3, 7), (4, 5)])
def test_minor_gradients_kernel_matches_numpy(m, n, rng):
    """The compiled minors, cofactors (LU adjugates) and gradients (each minor's, and the
    squared sum's value and gradient) against their numpy form (the ε ⊗ ε tensors), every
    block size k = 1 … m, random J and H (also a J of rank < m: singular blocks)."""
    for k in range(1, m + 1):
        minors = JacobianMinors.all_of_size(m, n, k)
        for trial in range(5):
            J, H = rng.normal(size=(m, n)), rng.normal(size=(m, n, n))
            if trial == 4:
                J[-1] = J[0]
            want = _numpy_minor_gradients(minors, J, H)
            args = (J.reshape(-1), H.reshape(m * n, n), minors._flat, k)
            got = _minor_gradients(*args, True, True)
            for g, w in zip(got[:3], want):
                np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-13)
            D, C1, G, E = _minor_gradients(*args, False, True)
            np.testing.assert_allclose(D, want[0], rtol=1e-12, atol=1e-13)
            assert C1.size == 0
            assert E == pytest.approx(want[0] @ want[0], rel=1e-12) and got[3] == E
            np.testing.assert_allclose(G[0], 2.0 * want[0] @ want[2], rtol=1e-11, atol=1e-12)
            _, _, G, E = _minor_gradients(*args, False, False)  # the plain sum Σ D
            assert E == pytest.approx(want[0].sum(), rel=1e-12, abs=1e-13)
            np.testing.assert_allclose(G[0], want[2].sum(axis=0), rtol=1e-11, atol=1e-12)


# -- the singular set ------------------------------------------------------------------------


def test_singular_set_is_rank_deficient(puma):
    for name, qs in S.singular_set(Q1S).items():
        family = next(f for f in S.FAMILIES if f.name == name)
        for q in qs:
            J = puma.jacobian(q)
            assert np.linalg.svd(J, compute_uv=False)[-1] < 1e-9, (name, q)
            assert np.abs(S.signed_minors(J)).max() < 1e-9
            assert np.linalg.norm(puma.task_coordinates(q)) == pytest.approx(family.radius, abs=1e-12)
            # and only there: 1 mrad off in q2 or q3 the rank is back
            for k in (1, 2):
                dq = np.zeros(3)
                dq[k] = 1e-3
                assert np.linalg.svd(puma.jacobian(q + dq), compute_uv=False)[-1] > 1e-5


def test_singular_set_is_complete(puma):
    """Nothing else is singular: on a 2° grid over a full turn of (q2, q3) (the
    manipulability does not depend on q1), every point with √det(JJᵀ) < 5e-3 m²/rad² lies
    within 5° of one of the four families, and each family has such grid points."""
    grid = np.deg2rad(np.arange(-180.0, 180.0, 2.0))
    low = [(a, b) for a in grid for b in grid if S.manipulability(puma.jacobian([0.3, a, b])) < 5e-3]
    near = set()
    for a, b in low:
        family, q_sing = S.nearest_singular(np.array([0.3, a, b]))
        d = np.angle(np.exp(1j * (q_sing[1:] - [a, b])))
        assert np.rad2deg(np.hypot(*d)) < 5.0, np.rad2deg([a, b])
        near.add(family.name)
    assert near == {f.name for f in S.FAMILIES}


def test_only_the_full_extension_lies_inside_the_joint_ranges():
    inside = {f.name for f in S.FAMILIES if f.in_joint_ranges}
    assert inside == {"full_extension"}
    assert np.rad2deg(S.BETA) == pytest.approx(87.308, abs=1e-3)


# -- classification --------------------------------------------------------------------------


def test_full_extension_is_type_1(puma):
    for q in S.singular_set(Q1S)["full_extension"]:
        c = S.classify(puma, q)
        assert c.kind == 1 and not c.avoidable
        assert c.det_Q > 0 and c.index in (0, 2)
        ev = np.sort_complex(c.eigenvalues)
        assert np.abs(ev.real).max() < 1e-12 and np.abs(ev.imag).max() > 0.1  # a centre
    # numerically: the fibre is the point itself, no self-motion leaves it
    q = S.singular_set(0.4)["full_extension"][0]
    for d in S.normal_form(puma, q).K.T:
        path = S.follow_self_motion(puma, q, d)
        assert np.abs(path - q).max() < 1e-4


def test_tool_on_the_base_axis_is_not_singular_for_this_arm(puma):
    """Type 2 needs a singular configuration with the tool on the base axis (rotating q1
    then keeps both), i.e. a2 ± l2 ± L = 0; for this arm the singular tool radii are ≥ 0.1995
    m. The base axis is reachable (outside q2, q3's ranges), but there J has full rank."""
    assert min(f.radius for f in S.FAMILIES) > 0.19
    q, residual, _ = project_seed(puma, np.deg2rad([0.0, 200.0, 0.0]), np.zeros(2))
    assert residual < 1e-12
    c = S.classify(puma, q)
    assert c.kind == 0 and c.sigma[-1] > 0.1


def test_type_2_on_a_planar_3r_folded_onto_its_base():
    """A planar 3R arm with l1 = l2 + l3, folded so that the tool is on the base axis: the
    self-motion (q1 alone) exists and every configuration along it is singular."""
    arm = planar_3r((1.0, 0.5, 0.5))
    q = np.array([0.4, np.pi, 0.0])
    assert np.linalg.norm(arm.task_coordinates(q)) < 1e-12
    c = S.classify(arm, q)
    assert c.kind == 2, c.reason
    assert c.followed_w < S.AVOIDED_W
    # the same arm, elbow straight and wrist folded: avoidable; fully stretched: type 1
    assert S.classify(arm, np.array([0.4, 0.0, np.pi])).kind == 3
    assert S.classify(arm, np.array([0.4, 0.0, 0.0])).kind == 1


def test_folded_wrist_is_type_3_and_a_self_motion_leaves_it(puma):
    for q in S.singular_set(Q1S)["folded_wrist"]:
        c = S.classify(puma, q)
        assert c.kind == 3 and c.avoidable
        assert c.det_Q < 0 and c.index == 1
        ev = c.eigenvalues
        assert np.abs(ev.imag).max() < 1e-12 and ev.real.max() > 0.1 and ev.real.min() < -0.1  # a saddle
    # cross-check: a self-motion from q* along either branch reaches regular configurations
    # while the tool stays put
    q = S.singular_set(0.3)["folded_wrist"][0]
    x = puma.task_coordinates(q)
    branches = S.normal_form(puma, q).isotropic_directions()
    assert len(branches) == 2
    for d in branches:
        path = S.follow_self_motion(puma, q, d, arc=0.5)
        assert len(path) == 101
        assert max(np.linalg.norm(puma.task_coordinates(p) - x) for p in path) < 1e-9
        w = [S.manipulability(puma.jacobian(p)) for p in path]
        assert w[0] < 1e-12 and w[-1] > 0.05


def test_folded_elbow_families_are_type_3(puma):
    for name in ("folded_elbow", "folded_elbow_and_wrist"):
        assert all(S.classify(puma, q).kind == 3 for q in S.singular_set(Q1S)[name])


def test_the_two_tests_agree(puma):
    """∇N has eigenvalues 0, ±σ_max √(−det Q) (module doc of singularity)."""
    for qs in S.singular_set(Q1S).values():
        for q in qs:
            c = S.classify(puma, q)
            lam = np.sort(np.abs(c.eigenvalues))
            assert lam[0] < 1e-12
            assert lam[1] == pytest.approx(c.sigma[0] * np.sqrt(abs(c.det_Q)), rel=1e-9)
            assert lam[2] == pytest.approx(lam[1], rel=1e-9)


def test_regular_configuration(puma):
    c = S.classify(puma, np.deg2rad([20.0, 75.0, 150.0]))
    assert c.kind == 0 and not c.singular and c.det_Q is None
    assert "full rank" in c.reason


# -- criteria ------------------------------------------------------------------------------------

CRITERIA = ("manipulability", "inverse_trace_criterion", "minors_product")


def _evaluate(crit, q, order=1, along=None):
    return crit.evaluate(q, np.zeros(len(q)), order=order, along=along)


@pytest.mark.parametrize("name", CRITERIA)
def test_criterion_derivatives_relative_to_their_size(name, puma, rng):
    """tests/test_criteria.py checks every criterion with an error relative to max(1, size);
    the minors product is ~1e-4, so here the error is relative to the derivative itself,
    also near the singularity (σ_min down to ~0.01 m/rad)."""
    crit = make_criterion(name, puma)
    near = S.singular_set(0.2)["folded_wrist"][0] + np.array([0.0, 0.02, -0.02])
    states = [rng.uniform(-np.pi, np.pi, 3) for _ in range(10)] + [near]
    for q in states:
        d = _evaluate(crit, q, order=2)
        assert _rel_err(d.gradient, _fd(lambda v: np.array(_evaluate(crit, v).value), q)) < 1e-6
        assert _rel_err(d.hessian, _fd(lambda v: _evaluate(crit, v).gradient, q)) < 1e-6


@pytest.mark.parametrize("name", CRITERIA)
def test_hessian_rate_converges_as_the_step_squared(name, puma, rng, sample_state):
    """The exact rate of Hess h along v (the extended Jacobian's) against central differences
    of the Hessian at two steps (the error falls as the step²: it is the derivative), on the
    PUMA and on a planar arm with joints about −y."""
    flipped = planar_3r((0.5, 0.4, 0.3), flipped=(0, 2))
    for robot in (puma, flipped):
        crit = make_criterion(name, robot)
        for _ in range(5):
            q, _ = sample_state(puma, rng)  # the PUMA's ranges: well-conditioned on both arms
            v = rng.uniform(-1.0, 1.0, 3)
            rate = _evaluate(crit, q, 2, v).hessian_rate
            scale = np.abs(rate).max()
            for step, tol in ((1e-4, 1e-6), (1e-5, 1e-8)):
                num = (_evaluate(crit, q + step * v, 2).hessian - _evaluate(crit, q - step * v, 2).hessian) / (2 * step)
                np.testing.assert_allclose(rate, num, rtol=0, atol=tol * scale)


def test_minors_product_on_three_task_rows(_panda_arm_model, panda_q0, rng, fd):
    """The minors product for m = 3 (the Panda with joints 1, 2, 4, 5 free, the others held
    at the ready pose, n = m + 1; any three of joints 1–3 or 5–7 meet in a point, which makes
    their minor vanish): value the product of the signed minors of J, derivatives against
    central differences."""
    arm = pin.buildReducedModel(_panda_arm_model, [3, 6, 7], panda_q0)
    robot = RobotModel(arm, "panda_hand_tcp", (0, 1, 2))
    crit = make_criterion("minors_product", robot)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, 4)
        v = rng.normal(size=4)
        d = _evaluate(crit, q, 2, v)
        assert d.value == pytest.approx(np.prod(S.signed_minors(robot.jacobian(q))), rel=1e-12)
        assert _rel_err(d.gradient, fd(lambda x: np.array(_evaluate(crit, x).value), q, H)) < 1e-7
        assert _rel_err(d.hessian, fd(lambda x: _evaluate(crit, x).gradient, q, H)) < 1e-7
        assert _rel_err(d.hessian_rate, fd(lambda s: _evaluate(crit, q + s[0] * v, 2).hessian,
                                           np.zeros(1), H)[..., 0]) < 1e-7


def test_criteria_at_an_exact_singularity(fd):
    """A stretched planar 3R arm at q = 0: every minor of J is exactly zero. The
    manipulability is zero and not differentiable there (LinAlgError); the trace criterion
    E_m/E_{m−1} is zero and smooth (its gradient matches the central difference); the
    minors product is zero."""
    arm = planar_3r((0.5, 0.4, 0.3))
    q = np.zeros(3)
    assert np.abs(S.signed_minors(arm.jacobian(q))).max() == 0.0
    with pytest.raises(np.linalg.LinAlgError, match="not differentiable"):
        _evaluate(make_criterion("manipulability", arm), q)
    trace = make_criterion("inverse_trace_criterion", arm)
    d = _evaluate(trace, q, 2)
    assert d.value == 0.0 and np.all(np.isfinite(d.hessian))
    np.testing.assert_allclose(d.gradient, fd(lambda x: np.array(_evaluate(trace, x).value), q, H), atol=1e-9)
    assert _evaluate(make_criterion("minors_product", arm), q).value == 0.0


def test_criteria_values(puma, rng):
    w, t, p = (make_criterion(n, puma) for n in CRITERIA)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 3)
        J = puma.jacobian(q)
        mn = S.signed_minors(J)
        s = np.linalg.svd(J, compute_uv=False)
        assert _evaluate(w, q).value == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)
        assert _evaluate(w, q).value == pytest.approx(np.linalg.norm(mn), rel=1e-12)  # Cauchy–Binet
        assert s[-1] ** 2 / 2 <= _evaluate(t, q).value <= s[-1] ** 2
        assert _evaluate(t, q).value == pytest.approx(1.0 / np.trace(np.linalg.inv(J @ J.T)), rel=1e-9)
        assert _evaluate(p, q).value == pytest.approx(np.prod(mn), rel=1e-12)
    q = S.singular_set(0.1)["folded_wrist"][0]
    assert _evaluate(w, q).value < 1e-15


def test_criteria_values_on_the_panda(panda, rng, sample_state):
    w, t = make_criterion("manipulability", panda), make_criterion("inverse_trace_criterion", panda)
    for _ in range(5):
        q, _ = sample_state(panda, rng)
        s = np.linalg.svd(panda.jacobian(q), compute_uv=False)
        assert _evaluate(w, q).value == pytest.approx(np.prod(s), rel=1e-12)
        assert _evaluate(t, q).value == pytest.approx(1.0 / np.sum(s**-2.0), rel=1e-12)


def test_thesis_trace_criterion_is_one_over_the_trace(robot, rng, sample_state):
    """The thesis's trace criterion (ch. IV): h = 1/tr(JJᵀ) = 1/(Me11 + Me22) = 1/Σσᵢ²,
    against numpy's J; it passes the project's derivative checker on both robots; and it
    stays positive at a singular configuration, where the inverse trace is zero."""
    from puma_redundancy.criteria.check import check_criterion

    h = make_criterion("trace_criterion", robot)
    for _ in range(10):
        q, _ = sample_state(robot, rng)
        J = robot.jacobian(q)
        assert _evaluate(h, q).value == pytest.approx(1.0 / np.trace(J @ J.T), rel=1e-12)
        s = np.linalg.svd(J, compute_uv=False)
        assert _evaluate(h, q).value == pytest.approx(1.0 / np.sum(s**2), rel=1e-12)
    report = check_criterion(h, robot)
    assert report.ok, report.failures
    if robot.nq == 3:
        q = S.singular_set(0.1)["folded_wrist"][0]
        assert _evaluate(h, q).value > 0.1
        assert _evaluate(make_criterion("inverse_trace_criterion", robot), q).value < 1e-12


def test_minors_product_needs_one_degree_of_redundancy(panda):
    from puma_redundancy.errors import InvalidParameter

    with pytest.raises(InvalidParameter, match=r"n = m \+ 1.*got m = 3, n = 7"):
        make_criterion("minors_product", panda)


# -- resolvers -----------------------------------------------------------------------------------


def _task(b):
    b = np.asarray(b, dtype=float)
    ref = Reference(np.zeros(len(b)), np.zeros(len(b)), np.zeros(len(b)))
    return TaskCommand(0.0, 1e-3, ref, ref, b, 400.0, 40.0)


def test_damped_least_squares_is_pinv_away_from_singularities(robot, rng, sample_state):
    dls, pinv = make_resolver("damped_least_squares"), make_resolver("pinv")
    for _ in range(10):
        q, dq = sample_state(robot, rng)  # σ_min ≥ 0.05 > ε = 0.04
        kin = robot.compute(q, np.zeros(robot.nq))
        dls.reset(robot, q)
        pinv.reset(robot, q)
        task = _task(rng.uniform(-5, 5, robot.m))
        np.testing.assert_allclose(dls.solve(kin, task).ddq, pinv.solve(kin, task).ddq, rtol=1e-10,
                                   atol=1e-12)
        assert dls.solve(kin, task).diagnostics["lambda"] == 0.0


def test_damped_least_squares_is_its_matrix_law(robot, rng, sample_state):
    """q̈ = J#(w − J̇q̇) − k_d P q̇ with J# = V diag(g(σ)) Uᵀ formed as a matrix and P = I − J⁺J
    from numpy's pseudo-inverse, on J scaled so that σ_min falls below ε (damped) or not."""
    dls = make_resolver("damped_least_squares")
    dls.reset(robot, np.zeros(robot.nq))
    for scale in (1.0, 0.3, 0.05):
        for _ in range(5):
            q, dq = sample_state(robot, rng)
            kin = robot.compute(q, dq)
            kin = type(kin)(**{**kin.__dict__, "J": scale * kin.J})
            task = _task(rng.uniform(-5, 5, robot.m))
            out = dls.solve(kin, task)
            U, s, Vt = np.linalg.svd(kin.J, full_matrices=False)
            lam = dls.damping_factor(s[-1])
            g = np.array([1 / x if x >= dls.epsilon else x / (x**2 + lam**2) for x in s])
            P = np.eye(robot.nq) - np.linalg.pinv(kin.J) @ kin.J
            ref = Vt.T @ np.diag(g) @ U.T @ (task.w - kin.dJdq) - dls.damping * P @ kin.dq
            np.testing.assert_allclose(out.ddq, ref, rtol=1e-9, atol=1e-9)
            assert out.diagnostics["sigma_min"] == pytest.approx(s[-1], rel=1e-12)
            assert out.diagnostics["lambda"] == lam


def test_damped_least_squares_bounds_the_acceleration_near_a_singularity(puma):
    dls = make_resolver("damped_least_squares")
    q = S.singular_set(0.3)["folded_wrist"][0] + np.array([0.0, 1e-4, 0.0])  # σ_min ≈ 4e-5 m/rad
    kin = puma.compute(q, np.zeros(3))
    dls.reset(puma, q)
    U, s, _ = np.linalg.svd(kin.J)
    b = U[:, -1] + kin.dJdq  # a unit command along the near-singular direction
    out = dls.solve(kin, _task(b))
    lam = out.diagnostics["lambda"]
    assert s[-1] < 1e-4 and lam == pytest.approx(dls.lambda_max, rel=1e-5)
    assert np.linalg.norm(out.ddq) <= 1 / (2 * lam) + 1e-9  # σ/(σ² + λ²) ≤ 1/(2λ)
    assert np.linalg.norm(np.linalg.pinv(kin.J) @ U[:, -1]) > 1e4  # what the pseudo-inverse would ask
    # the damping grows continuously from 0 at σ_min = ε
    assert dls.damping_factor(dls.epsilon) == 0.0
    assert dls.damping_factor(0.999 * dls.epsilon) < 0.05 * dls.lambda_max


@pytest.mark.parametrize("name", ["pinv_manipulability", "pinv_trace", "pinv_trace_thesis", "pinv_minors_product"])
def test_gradient_projection_ascends_h_without_moving_the_tool(name, robot, rng, sample_state):
    """The self-motion term does not move the tool; at rest it is α(I − J⁺J)∇h, which ascends
    h; the diagnostic is h at the state."""
    from puma_redundancy.errors import InvalidParameter

    r, plain = make_resolver(name), make_resolver("pinv")
    for _ in range(10):
        q, dq = sample_state(robot, rng)
        try:
            r.reset(robot, q)
        except InvalidParameter as exc:
            pytest.skip(f"{name} on this robot: {exc}")
        plain.reset(robot, q)
        task = _task(rng.uniform(-5, 5, robot.m))
        for v in (np.zeros(robot.nq), dq):
            kin = robot.compute(q, v)
            out = r.solve(kin, task)
            delta = out.ddq - plain.solve(kin, task).ddq
            assert np.linalg.norm(kin.J @ delta) <= 1e-12 * max(1.0, np.linalg.norm(delta))
        kin = robot.compute(q, np.zeros(robot.nq))  # at rest the self-motion is α P∇h alone: it ascends h
        grad = _evaluate(r.criterion, q).gradient
        delta = r.solve(kin, task).ddq - plain.solve(kin, task).ddq
        assert delta @ grad >= 0
        projected = grad - np.linalg.pinv(kin.J) @ (kin.J @ grad)
        np.testing.assert_allclose(delta, r.alpha * projected, atol=1e-10)
        assert out.diagnostics["h"] == pytest.approx(_evaluate(r.criterion, q).value)


def test_damped_acceleration_is_the_projected_law(robot, rng, sample_state):
    """damped_acceleration, v + J⁺(w − J̇q̇ − Jv) in one Gram solve, equals
    J⁺(w − J̇q̇) + (I − J⁺J)(α∇h − k_d q̇) with numpy's pseudo-inverse."""
    from puma_redundancy.resolvers.singularity_gradient_projection import damped_acceleration

    for _ in range(10):
        q, dq = sample_state(robot, rng)
        kin, task = robot.compute(q, dq), _task(rng.uniform(-5, 5, robot.m))
        grad = rng.uniform(-1, 1, robot.nq)
        Jp = np.linalg.pinv(kin.J)
        v = 200.0 * grad - 16.0 * kin.dq
        ref = Jp @ (task.w - kin.dJdq) + v - Jp @ (kin.J @ v)  # J⁺b + (I − J⁺J) v
        ddq = damped_acceleration(kin, task, grad, 200.0, 16.0)
        np.testing.assert_allclose(ddq, ref, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(ref).max()))


def test_gradient_projection_rejects_bad_parameters():
    from puma_redundancy.errors import InvalidParameter

    with pytest.raises(InvalidParameter, match="damping must be >= 0"):
        make_resolver("pinv_manipulability", damping=-1.0)
    with pytest.raises(InvalidParameter, match="lambda_max must be a number >= 0"):
        make_resolver("damped_least_squares", lambda_max=-0.1)
    with pytest.raises(InvalidParameter, match="epsilon must be a number > 0"):
        make_resolver("damped_least_squares", epsilon=0.0)


# -- metrics ---------------------------------------------------------------------------------------


def test_run_singularity_metrics(puma):
    q_sing = S.singular_set(0.2)["folded_wrist"][0]
    q_reg = np.deg2rad([20.0, 75.0, 150.0])
    rows = np.array([q_reg, q_sing, [np.nan] * 3])
    m = S.run_singularity_metrics(rows, puma)
    assert m["min_manipulability_m2"] < 1e-15
    assert len(m["min_abs_minor_m2"]) == 3 and max(m["min_abs_minor_m2"]) < 1e-15
    m = S.run_singularity_metrics(rows[:1], puma)
    assert m["min_manipulability_m2"] == pytest.approx(S.manipulability(puma.jacobian(q_reg)))
    # no model, or one of other joints: no figure (a run's rows say nothing of its robot)
    assert S.run_singularity_metrics(rows)["min_manipulability_m2"] is None
    assert S.run_singularity_metrics(np.zeros((4, 7)), puma)["min_manipulability_m2"] is None


# -- CLI ---------------------------------------------------------------------------------------------


def test_cli_classifies(capsys):
    assert cli_main(["20", "87.3", "182.7", "--snap"]) == 0
    out = capsys.readouterr().out
    assert "type       3" in out and "Mn1" in out and "indefinite" in out
    assert cli_main(["20", "87.3", "182.7"]) == 0
    out = capsys.readouterr().out
    assert "type       0: regular" in out and "nearest    folded_wrist" in out
    assert cli_main(["0", str(np.rad2deg(S.BETA)), str(90 - np.rad2deg(S.BETA))]) == 0
    assert "type       1" in capsys.readouterr().out
    assert cli_main(["--list"]) == 0
    listing = capsys.readouterr().out
    assert all(f.name in listing for f in S.FAMILIES)


@pytest.mark.parametrize("argv, message", [
    (["20", "87.3"], "expected 3 joint angles"),
    (["20", "87.3", "x"], "must be numbers"),
    (["20", "87.3", "nan"], "must be finite"),
    (["--list", "1", "2", "3"], "--list takes no joint angles"),
    (["--bogus"], "unrecognized arguments"),
])
def test_cli_bad_input(argv, message, capsys):
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and message in err[0]


# -- acceptance on the plant ------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["singularity_manipulability_gp", "singularity_trace_gp"])
def test_gradient_projection_passes_the_singular_region(name):
    """Issue acceptance: ≤ 0.1 mm in x and in z through the singular region, no saturation."""
    m = run_scenario(name).metrics
    assert m["status"] == "ok"
    assert m["max_err_x_mm"] <= 0.1 and m["max_err_z_mm"] <= 0.1, (m["max_err_x_mm"], m["max_err_z_mm"])
    assert m["tau_saturated_steps"] == [0, 0, 0]
    assert m["min_manipulability_m2"] > 0.01  # it really kept away (pinv: 0.006)


def test_damped_least_squares_stays_stable_with_bounded_error():
    """The DLS does not avoid the singularity but stays stable: no saturation, joint
    accelerations an order of magnitude below the pseudo-inverse's, error within 10 mm."""
    dls = run_scenario("singularity_dls").metrics
    pinv = run_scenario("singularity_pinv").metrics
    assert dls["status"] == "ok" and dls["tau_saturated_steps"] == [0, 0, 0]
    assert max(dls["max_abs_ddq_rad_s2"]) < 0.1 * max(pinv["max_abs_ddq_rad_s2"])
    assert dls["max_err_mm"] < 10.0
    assert dls["min_manipulability_m2"] < 0.01  # it passes close to the singularity
