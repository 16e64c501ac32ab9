"""Chapter III torque optimisation: Hollerbach & Suh's self-motion and the closed-form
weighted inverse. Their runs on the payload circle (instability included) are the
scenarios' key metrics, checked by tests/test_scenarios.py. Here, on the planar PUMA with
the thesis's 27 kg payload and on the Panda: each scheme is the minimiser of its cost over
the task's solutions (a KKT solve as the reference)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from puma_redundancy.errors import InvalidParameter
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.resolvers.torque_optimisation import (TorqueSelfMotion, _self_motion_torque,
                                                            orthonormal_null_basis, torque_weights)
from puma_redundancy.control.trajectory import Reference

DT = 1e-3
N_STATES = 20


@pytest.fixture(scope="module")
def model():
    m = RobotModel.planar_puma()
    m.set_payload(27.0)  # the thesis's payload: gravity dominates the torques
    return m


@pytest.fixture
def loaded(robot):
    """Each robot with a payload at the tool (the PUMA the thesis's 27 kg, the Panda 2 kg)."""
    robot.set_payload(27.0 if robot.nq == 3 else 2.0)
    return robot


def _task(rng, m):
    def ref():
        return Reference(rng.uniform(-1, 1, m), rng.uniform(-0.5, 0.5, m), rng.uniform(-2, 2, m))

    return TaskCommand(0.3, DT, ref(), ref(), rng.uniform(-5, 5, m), 400.0, 40.0)


def _cost(kin, ddq, W):
    tau = kin.M @ ddq + kin.nle  # τ_mid = 0 for symmetric limits
    return float(tau @ (W * tau))


def _kkt_minimiser(kin, b, W):
    """argmin ‖M q̈ + nle‖²_W subject to J q̈ = b (τ_mid = 0), from the KKT system of the
    least-squares problem (the reference)."""
    n, m = kin.M.shape[0], kin.J.shape[0]
    A = kin.M @ (W[:, None] * kin.M)
    kkt = np.block([[A, kin.J.T], [kin.J, np.zeros((m, m))]])
    rhs = np.concatenate([-kin.M @ (W * kin.nle), b])
    return np.linalg.solve(kkt, rhs)[:n]


def _cases(model, rng, sample_state):
    for _ in range(N_STATES):
        q, dq = sample_state(model, rng)
        yield model.compute(q, dq), _task(rng, model.m)


def test_weights_are_inverse_squared_ranges(model):
    np.testing.assert_allclose(torque_weights(model), 1 / (2 * np.array([186.6, 89.4, 20.1])) ** 2)


@pytest.mark.parametrize("name, weighted", [("torque_self_motion", False),
                                            ("torque_self_motion_weighted", True),
                                            ("torque_weighted_inverse", True)])
def test_torque_schemes_minimise_their_cost_on_the_task(name, weighted, loaded, rng, sample_state):
    """Each meets the task exactly, is the KKT minimiser of its cost, and no other task
    solution (its q̈ plus a self-motion along any null direction) has a lower cost."""
    r = make_resolver(name)
    W = torque_weights(loaded) if weighted else np.ones(loaded.nq)
    for kin, task in _cases(loaded, rng, sample_state):
        r.reset(loaded, kin.q)
        out = r.solve(kin, task)
        ddq, b = out.ddq, task.w - kin.dJdq
        np.testing.assert_allclose(kin.J @ ddq, b, atol=1e-10 * max(1.0, np.abs(b).max()))
        ref = _kkt_minimiser(kin, b, W)
        np.testing.assert_allclose(ddq, ref, rtol=0, atol=1e-8 * max(1.0, np.abs(ref).max()))
        tau = kin.M @ ddq + kin.nle  # the diagnostic is the cost of the torque the loop sends
        assert out.diagnostics["torque_cost"] == pytest.approx(float(np.sum((tau / loaded.tau_max) ** 2)), rel=1e-9)
        best = _cost(kin, ddq, W)
        for n in orthonormal_null_basis(kin.J).T:
            for step in (1e-3, -1e-3, 0.1, -0.1, 5.0, -5.0):  # the cost is a parabola along n
                assert _cost(kin, ddq + step * n, W) >= best * (1 - 1e-12)


def test_weighted_self_motion_equals_the_closed_form(model, rng, sample_state):
    """Both minimise the same strictly convex cost over the same affine set (module doc)."""
    hs, closed = make_resolver("torque_self_motion_weighted"), make_resolver("torque_weighted_inverse")
    for kin, task in _cases(model, rng, sample_state):
        hs.reset(model, kin.q)
        closed.reset(model, kin.q)
        np.testing.assert_allclose(hs.solve(kin, task).ddq, closed.solve(kin, task).ddq, rtol=1e-9, atol=1e-9)


def test_unweighted_and_weighted_differ(model, rng, sample_state):
    kin, task = next(_cases(model, rng, sample_state))
    a, b = make_resolver("torque_self_motion"), make_resolver("torque_self_motion_weighted")
    a.reset(model, kin.q)
    b.reset(model, kin.q)
    assert np.linalg.norm(a.solve(kin, task).ddq - b.solve(kin, task).ddq) > 1e-3


def test_null_basis_is_orthonormal(robot, rng, sample_state):
    q, _ = sample_state(robot, rng)
    J = robot.jacobian(q)
    N = orthonormal_null_basis(J)
    assert N.shape == (robot.nq, robot.nq - robot.m)
    np.testing.assert_allclose(J @ N, 0.0, atol=1e-12)
    np.testing.assert_allclose(N.T @ N, np.eye(robot.nq - robot.m), atol=1e-12)


def _numpy_self_motion_torque(U, s, Vt, M, c, W, b):
    """Hollerbach & Suh's q̈ and τ − τ_mid in numpy from the SVD of J: the reference of
    the compiled _self_motion_torque."""
    m = len(s)
    ddq_p = Vt[:m].T @ ((U.T @ b) / s)
    N = Vt[m:].T
    e_p = M @ ddq_p + c
    MN = M @ N
    WMN = W[:, None] * MN
    y = -np.linalg.solve(MN.T @ WMN, WMN.T @ e_p)
    return ddq_p + N @ y, e_p + MN @ y


@pytest.mark.parametrize("weighted", [False, True])
def test_self_motion_kernel_matches_numpy(robot, weighted, rng, sample_state):
    """The compiled scheme against its numpy form at random states of both robots."""
    W = torque_weights(robot) if weighted else np.ones(robot.nq)
    for _ in range(N_STATES):
        q, dq = sample_state(robot, rng)
        kin, task = robot.compute(q, dq), _task(rng, robot.m)
        args = (*np.linalg.svd(kin.J), kin.M, kin.nle, W, task.w - kin.dJdq)
        for got, want in zip(_self_motion_torque(*args), _numpy_self_motion_torque(*args)):
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(want).max()))


def test_weighted_flag_must_be_boolean():
    with pytest.raises(InvalidParameter, match="weighted must be true or false"):
        TorqueSelfMotion(weighted="yes")


def test_general_path_on_the_panda_agrees_with_the_closed_form(panda, rng, sample_state):
    """Four degrees of redundancy (J 3×7): the matrix form of y, not the 1-DOF scalar one;
    both schemes still give the same minimiser (module doc) and meet the task."""
    hs, closed = make_resolver("torque_self_motion_weighted"), make_resolver("torque_weighted_inverse")
    for _ in range(5):
        q, dq = sample_state(panda, rng)
        kin, task = panda.compute(q, dq), _task(rng, panda.m)
        hs.reset(panda, q)
        closed.reset(panda, q)
        a, b = hs.solve(kin, task).ddq, closed.solve(kin, task).ddq
        np.testing.assert_allclose(kin.J @ a, task.w - kin.dJdq, atol=1e-9)
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-8)


def test_rank_deficient_jacobian_is_refused(model):
    """A J of numerical rank < m has no null basis of dimension n − m: the self-motion
    schemes raise LinAlgError (the loop stops)."""
    q = np.deg2rad([-30.0, 100.0, -30.0])
    kin = dataclasses.replace(model.compute(q, np.zeros(3)), J=np.array([[0.3, -0.2, 0.1], [0.6, -0.4, 0.2]]))
    task = _task(np.random.default_rng(0), 2)
    for name in ("torque_self_motion", "torque_self_motion_weighted"):
        r = make_resolver(name)
        r.reset(model, q)
        with pytest.raises(np.linalg.LinAlgError):
            r.solve(kin, task)
