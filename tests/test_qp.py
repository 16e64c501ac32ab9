"""Chapter III optimisation: joint bounds, the task-relaxing QP, the two QP resolvers,
the constraint-provider extension point, and the acceleration-level QP's acceptance on
the plant."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from puma_redundancy.errors import InvalidParameter
from puma_redundancy.numerics.joint_bounds import (POSITION_MARGIN, VELOCITY_MARGIN, JointLimits, _far_room,
                                          _near_limit_bounds, _uncross, acceleration_bounds, velocity_step_bounds)
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.numerics.qp_backend import (FEAS_TOL, ProxsuiteBackend, QPProblem, TaskRelaxingQP, _accept_on_task,
                                       _accept_on_task_3x2, _equality_minimiser_3x2, _equality_minimiser_general)
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.resolvers.qp import TORQUE_MARGIN, AccelerationQP, ConstraintProvider
from puma_redundancy.app.scenarios import run_scenario
from puma_redundancy.control.trajectory import Reference

DT = 1e-3
KP, KV = 400.0, 40.0
#: Random cases per property test.
N_CASES = 30


@pytest.fixture(scope="module")
def model():
    return RobotModel.planar_puma()


@pytest.fixture(scope="module")
def limits(model):
    return JointLimits.of(model, 10.0)


def _task(rng, m, w_scale=5.0):
    def ref():
        return Reference(rng.uniform(-1, 1, m), rng.uniform(-0.5, 0.5, m), rng.uniform(-2, 2, m))

    return TaskCommand(0.3, DT, ref(), ref(), rng.uniform(-w_scale, w_scale, m), KP, KV)


def _viable(lim, q, dq):
    """Inside the (margin-shrunk) limits and able to stop before them at ddq_max."""
    lo, hi = lim.q_min + POSITION_MARGIN, lim.q_max - POSITION_MARGIN
    v = lim.qdot_max - VELOCITY_MARGIN
    stop = dq * np.abs(dq) / (2 * lim.ddq_max)  # signed stopping distance
    return bool(np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12) and np.all(np.abs(dq) <= v + 1e-9)
                and np.all(q + stop <= hi + 1e-9) and np.all(q + stop >= lo - 1e-9))


# -- joint bounds -----------------------------------------------------------------------


def test_acceleration_bounds_keep_the_state_viable(limits, rng):
    """From viable states, pushing at either bound step after step never leaves the limits:
    the joints brake in time (the viability property, not just a one-step bound)."""
    lim = limits
    for _ in range(N_CASES):
        q = rng.uniform(lim.q_min + 0.05, lim.q_max - 0.05)
        dq = rng.uniform(-1.5, 1.5, 3)
        if not _viable(lim, q, dq):
            continue
        for side in (0, 1):  # always the most aggressive acceleration towards a limit
            qk, dqk = q.copy(), dq.copy()
            for _ in range(3000):
                lb, ub = acceleration_bounds(lim, qk, dqk, DT)
                assert np.all(lb <= ub)
                assert np.all(ub <= lim.ddq_max) and np.all(lb >= -lim.ddq_max)
                a = ub if side else lb
                qk, dqk = qk + DT * dqk + 0.5 * DT**2 * a, dqk + DT * a
                assert np.all(qk <= lim.q_max) and np.all(qk >= lim.q_min), qk
                assert np.all(np.abs(dqk) <= lim.qdot_max), dqk


def test_acceleration_bounds_brake_when_not_viable(limits):
    """Past a limit, or too fast to stop, both bounds are full braking away from it."""
    lim = limits
    q = (lim.q_min + lim.q_max) / 2
    q_past = q.copy()
    q_past[2] = lim.q_max[2] + 0.01
    lb, ub = acceleration_bounds(lim, q_past, np.zeros(3), DT)
    assert lb[2] == ub[2] == -lim.ddq_max[2]
    fast = np.array([0.0, 0.0, -2.5])  # beyond the 2 rad/s velocity limit
    lb, ub = acceleration_bounds(lim, q, fast, DT)
    assert lb[2] == ub[2] == lim.ddq_max[2]
    assert lb[0] < ub[0] and lb[1] < ub[1]  # the other joints keep their room


def _full_acceleration_bounds(lim, q, dq, dt):
    """acceleration_bounds with every joint through the full formulas (no far shortcut)."""
    lb, ub = [], []
    for a, qdot_max, q_max, q_min, qi, dqi in zip(lim.ddq_max, lim.qdot_max, lim.q_max, lim.q_min, q, dq):
        hi, lo = _near_limit_bounds(float(a), float(qdot_max) - VELOCITY_MARGIN,
                                    float(q_max) - POSITION_MARGIN - float(qi),
                                    float(qi) - float(q_min) - POSITION_MARGIN, float(dqi), dt)
        lb.append(lo)
        ub.append(hi)
    return _uncross(np.array(lb), np.array(ub), -lim.ddq_max, lim.ddq_max)


@pytest.mark.parametrize("dt", [DT, 0.01])
def test_far_from_limits_shortcut_is_exact(limits, rng, dt):
    """The shortcut of acceleration_bounds (position and viability terms skipped beyond
    _far_room) gives the same floats as the full formulas, anywhere in and around the
    range, at any speed, and just beyond the threshold where it starts."""
    lim = limits
    for _ in range(2000):
        q = rng.uniform(lim.q_min - 0.05, lim.q_max + 0.05)
        dq = rng.uniform(-1.2, 1.2, 3) * lim.qdot_max
        for got, want in zip(acceleration_bounds(lim, q, dq, dt), _full_acceleration_bounds(lim, q, dq, dt)):
            np.testing.assert_array_equal(got, want)
    for _ in range(500):  # at the threshold, at the velocity limit towards the limit
        far = np.array([_far_room(a, v, dt) for a, v in zip(lim.ddq_max, lim.qdot_max)])
        q = lim.q_max - POSITION_MARGIN - far * (1 + rng.uniform(1e-12, 1e-6, 3))
        dq = lim.qdot_max * rng.choice([-1.0, 1.0], 3)
        for got, want in zip(acceleration_bounds(lim, q, dq, dt), _full_acceleration_bounds(lim, q, dq, dt)):
            np.testing.assert_array_equal(got, want)


def test_velocity_step_bounds_are_chengs(limits):
    lim = limits
    q = np.array([0.0, 1.0, lim.q_max[2] - POSITION_MARGIN - 5e-6])  # wrist 5 µrad inside its bound
    dq = np.array([0.5, -0.2, 0.0])
    lb, ub = velocity_step_bounds(lim, q, dq, DT)
    step = lim.ddq_max * DT
    np.testing.assert_allclose(ub[:2], dq[:2] + step[:2])  # far from limits: the acceleration term
    np.testing.assert_allclose(lb[:2], dq[:2] - step[:2])
    assert ub[2] == pytest.approx((lim.q_max[2] - POSITION_MARGIN - q[2]) / DT)  # one-step position term


def test_velocity_step_bounds_are_the_numpy_formulas(limits, rng):
    """The float loop with the per-dt constants gives the very floats of Cheng's formulas
    written on arrays (module doc), wherever the bounds do not cross."""
    lim = limits
    for dt in (DT, 0.01):
        for _ in range(500):
            q = rng.uniform(lim.q_min - 0.01, lim.q_max + 0.01)
            dq = rng.uniform(-1.2, 1.2, 3) * lim.qdot_max
            v, step = lim.qdot_max - VELOCITY_MARGIN, lim.ddq_max * dt
            lo = np.maximum(np.maximum((lim.q_min + POSITION_MARGIN - q) / dt, -v), dq - step)
            hi = np.minimum(np.minimum((lim.q_max - POSITION_MARGIN - q) / dt, v), dq + step)
            if np.any(lo > hi):
                continue
            got_lo, got_hi = velocity_step_bounds(lim, q, dq, dt)
            np.testing.assert_array_equal(got_lo, lo)
            np.testing.assert_array_equal(got_hi, hi)


def test_velocity_command_is_the_numpy_formula(rng):
    """TaskCommand.velocity_command in floats: the same floats as ẋd⁺ + k (xd − x) on arrays."""
    for m in (2, 3):
        for _ in range(50):
            task = _task(rng, m)
            x = rng.uniform(-1, 1, m)
            want = task.ref_next.dx + task.kp_velocity * (task.ref.x - x)
            np.testing.assert_array_equal(task.velocity_command(x), want)


def test_joint_limits_refuse_crossed_or_bad_limits(model):
    with pytest.raises(InvalidParameter, match="joint 2: lower position limit .* not below the upper"):
        JointLimits(np.zeros(3), np.array([1.0, -1.0, 1.0]), np.ones(3), np.ones(3))
    with pytest.raises(InvalidParameter, match="ddq_max = -1 must be > 0"):
        JointLimits.of(model, -1.0)


# -- the QP layer --------------------------------------------------------------------------


def _random_problem(rng, n=3, m=2, k=3, feasible=True):
    L = rng.normal(size=(n, n))
    P = L @ L.T + n * np.eye(n)
    A = rng.normal(size=(m, n))
    x0 = rng.uniform(-1, 1, n)  # a point inside every constraint when feasible
    lb, ub = x0 - rng.uniform(0.2, 1, n), x0 + rng.uniform(0.2, 1, n)
    C = rng.normal(size=(k, n))
    l, u = C @ x0 - rng.uniform(0.1, 1, k), C @ x0 + rng.uniform(0.1, 1, k)
    b = A @ x0 if feasible else A @ x0 + 50.0
    return QPProblem(P, rng.normal(size=n), A, b, lb, ub, C, l, u)


def _reference(p: QPProblem, relaxed: bool, rho: float):
    """The same problem through qpsolvers' DAQP (an independent active-set solver)."""
    G, h = np.vstack([p.C, -p.C]), np.concatenate([p.u, -p.l])
    if relaxed:
        return qpsolvers.solve_qp(p.P + rho * p.A.T @ p.A, p.q - rho * p.A.T @ p.b, G, h, lb=p.lb, ub=p.ub,
                                  solver="daqp")
    return qpsolvers.solve_qp(p.P, p.q, G, h, p.A, p.b, p.lb, p.ub, solver="daqp")


@pytest.mark.parametrize("backend", ["proxsuite", "qpsolvers"])
@pytest.mark.parametrize("n, m, k", [(3, 2, 3), (7, 3, 7)])  # the planar fast path; the general one
def test_qp_solution_satisfies_its_constraints_and_is_optimal(backend, rng, n, m, k):
    qp = TaskRelaxingQP(backend)
    for _ in range(N_CASES):
        p = _random_problem(rng, n, m, k)
        sol = qp.solve(p)
        assert sol.x is not None and not sol.relaxed
        assert p.violation(sol.x, with_task=True) <= FEAS_TOL
        np.testing.assert_allclose(p.A @ sol.x, p.b, atol=1e-12)  # exact on the task
        np.testing.assert_allclose(sol.x, _reference(p, False, qp.slack_weight), atol=1e-6)


def test_infeasible_task_is_relaxed_not_failed(rng):
    """A task outside the constraints: phase 2 keeps every inequality and meets the task
    as closely as they allow (the high-weight slack; DAQP on the same penalised problem)."""
    qp = TaskRelaxingQP("proxsuite")
    for _ in range(N_CASES):
        p = _random_problem(rng, feasible=False)
        sol = qp.solve(p)
        assert sol.x is not None and sol.relaxed
        assert p.violation(sol.x, with_task=False) <= FEAS_TOL
        ref = _reference(p, True, qp.slack_weight)
        np.testing.assert_allclose(sol.x, ref, atol=1e-6)
        assert sol.slack == pytest.approx(np.linalg.norm(p.A @ ref - p.b), rel=1e-6)


@pytest.mark.parametrize("k", [0, 3])
def test_planar_acceptance_matches_the_general_one(rng, k):
    """_accept_on_task_3x2 (floats, n = 3, m = 2) accepts and rejects exactly where the
    numpy path does (violation ≤ FEAS_TOL), with the same projection and slack up to
    round-off: feasible points, points off one constraint by 0.5 or 2 × FEAS_TOL, NaN."""
    for _ in range(300):
        p = _random_problem(rng, k=k)
        x = TaskRelaxingQP("qpsolvers").solve(p).x
        off = rng.choice([0.0, 0.5, 2.0]) * FEAS_TOL * rng.choice([-1.0, 1.0], 3) * (rng.random(3) < 0.5)
        for y in (x, x + off, np.where(rng.random(3) < 0.2, np.nan, x)):
            fast, general = _accept_on_task_3x2(p, y), _accept_on_task(p, y)
            assert (fast is None) == (general is None), (y, p.violation(y, with_task=True))
            if fast is not None:
                np.testing.assert_allclose(fast[0], general[0], rtol=0, atol=1e-14)
                assert fast[1] == pytest.approx(general[1], abs=1e-14)
                np.testing.assert_allclose(p.A @ fast[0], p.b, rtol=0, atol=1e-13)


def test_planar_acceptance_refuses_a_singular_task(rng):
    p = _random_problem(rng, k=0)
    x = (p.lb + p.ub) / 2  # inside the box, on the task: only the projection can fail
    A = np.vstack([p.A[0], 2 * p.A[0]])  # rank 1: A Aᵀ exactly singular
    p = p._replace(A=A, b=A @ x)
    with pytest.raises(np.linalg.LinAlgError):
        _accept_on_task_3x2(p, x)
    with pytest.raises(np.linalg.LinAlgError):
        _accept_on_task(p, x)


def test_inconsistent_inequalities_return_no_solution(rng):
    p = _random_problem(rng)
    C = np.vstack([np.eye(3)[:1], -np.eye(3)[:1]])  # x1 <= lb1 - 1 and x1 >= lb1... and the box
    bad = QPProblem(p.P, p.q, p.A, p.b, p.lb, p.ub, C, np.full(2, -np.inf), np.array([p.lb[0] - 1.0, 0.0]))
    sol = TaskRelaxingQP("proxsuite").solve(bad)
    assert sol.x is None and sol.relaxed and np.isnan(sol.slack)


@pytest.mark.parametrize("field, message", [
    ("lb", "QP variable bound 1: lower bound 2 is above the upper bound 1; valid: lb <= ub"),
    ("l", "QP row bound 0: lower bound 5 is above the upper bound -5; valid: l <= u"),
])
def test_crossed_bounds_are_invalid(field, message, rng):
    p = _random_problem(rng)
    kw = dict(P=p.P, q=p.q, A=p.A, b=p.b, lb=p.lb, ub=p.ub, C=p.C, l=p.l, u=p.u)
    if field == "lb":
        kw["lb"], kw["ub"] = np.array([0.0, 2.0, 0.0]), np.array([1.0, 1.0, 1.0])
    else:
        kw["l"], kw["u"] = np.array([5.0, -1.0, -1.0]), np.array([-5.0, 1.0, 1.0])
    bad = QPProblem(**kw)
    for check in (True, False):  # refused even on the resolvers' unchecked path
        with pytest.raises(InvalidParameter) as exc:
            TaskRelaxingQP().solve(bad, check=check)
        assert str(exc.value) == message


def test_slightly_crossed_bounds_are_invalid_too(rng):
    """Crossed by less than FEAS_TOL (a point can meet both within the tolerance, and the
    planar path only looks for the crossing after its acceptance): still refused."""
    p = _random_problem(rng)
    x0 = (p.lb + p.ub) / 2
    lb, ub = p.lb.copy(), p.ub.copy()
    lb[1], ub[1] = x0[1] + 1e-9, x0[1]
    bad = p._replace(lb=lb, ub=ub, b=p.A @ x0)
    with pytest.raises(InvalidParameter, match="QP variable bound 1: lower bound"):
        TaskRelaxingQP().solve(bad, check=False)


def test_malformed_problem_is_invalid(rng):
    p = _random_problem(rng)
    with pytest.raises(InvalidParameter, match=r"QP P must have shape \(3, 3\), got \(2, 2\)"):
        QPProblem(np.eye(2), p.q, p.A, p.b, p.lb, p.ub, p.C, p.l, p.u).check()


@pytest.mark.parametrize("name, params, message", [
    ("qp_acceleration", {"ddq_min": 1.0, "ddq_max": 10.0}, r"joint 1: \[1, 10\] must contain 0"),
    ("qp_acceleration", {"ddq_max": [10.0, -1.0, 10.0]},
     "ddq_max of joint 2 must be > 0 \\[rad/s²\\], got -1"),
    ("qp_acceleration", {"ddq_min": -5.0, "ddq_max": 10.0}, "must be symmetric"),
    ("qp_acceleration", {"slack_weight": 0.0}, "slack_weight must be a number > 0, got 0.0"),
    ("qp_acceleration", {"backend": "cvxopt"}, "unknown QP backend 'cvxopt'; valid: proxsuite, qpsolvers"),
    ("qp_acceleration", {"damping": -1.0}, "damping must be a number >= 0"),
    ("qp_acceleration", {"torque_limits": "yes"}, "torque_limits must be true or false"),
    ("qp_velocity", {"ddq_min": 2.0, "ddq_max": 1.0},
     "joint 1: lower bound ddq_min = 2 is above the upper bound ddq_max = 1; valid: ddq_min < 0 < ddq_max"),
    ("qp_velocity", {"posture_rate": "fast"}, "posture_rate must be a number >= 0"),
])
def test_bad_qp_parameters_are_invalid(name, params, message):
    with pytest.raises(InvalidParameter, match=message):
        make_resolver(name, **params)


def test_ddq_max_of_the_wrong_length_is_invalid(model):
    r = make_resolver("qp_acceleration", ddq_max=[10.0, 10.0])
    with pytest.raises(InvalidParameter, match="ddq_max must have 1 or 3 entries"):
        r.reset(model, np.zeros(3))


def test_proxsuite_backend_reuses_its_warm_solver(rng):
    backend = ProxsuiteBackend()
    p = _random_problem(rng)
    args = (p.P, p.q, p.A, p.b, p.lb, p.ub, p.C, p.l, p.u)
    backend.solve("k", *args)
    solver = next(iter(backend._solvers.values()))[0]
    x, _ = backend.solve("k", *args)
    assert next(iter(backend._solvers.values()))[0] is solver  # the same ProxQP object, warm
    assert x is not None
    x_before = x.copy()
    p2 = p._replace(q=2 * p.q)
    x2, _ = backend.solve("k", *p2)
    np.testing.assert_array_equal(x, x_before)  # a returned x is a copy: later solves leave it
    np.testing.assert_allclose(x2, _reference(p2, False, 0.0), atol=1e-6)  # the warm solve's own x


@pytest.mark.parametrize("field", ["P", "q", "lb", "ub"])
def test_proxsuite_backend_sends_a_changed_array(field, rng):
    """P, q, lb and ub are left out of the warm update only when each is the same
    read-only array as in the key's last call: a writable one changed in place, or another
    read-only one, reaches the solver."""
    p = _random_problem(rng)
    scale = {"P": (4.0, 9.0), "q": (-2.0, 3.0), "lb": (1.5, 2.0), "ub": (1.5, 2.0)}[field]
    backend = ProxsuiteBackend()

    def solve_with(a):
        x, _ = backend.solve("k", *p._replace(**{field: a}))
        return x

    a = getattr(p, field).copy()
    solve_with(a)
    a[:] = scale[0] * getattr(p, field)  # in place, same object
    np.testing.assert_allclose(solve_with(a), _reference(p._replace(**{field: a.copy()}), False, 0.0), atol=1e-6)
    frozen = scale[1] * getattr(p, field)
    frozen.flags.writeable = False
    want = _reference(p._replace(**{field: frozen.copy()}), False, 0.0)  # (the reference needs writable arrays)
    np.testing.assert_allclose(solve_with(frozen), want, atol=1e-6)
    np.testing.assert_allclose(solve_with(frozen), want, atol=1e-6)  # unchanged: not sent again, same answer
    # another problem around the held array: still its problem (another q, or another b
    # when the held array is q itself)
    other = p._replace(q=-p.q) if field != "q" else p._replace(b=0.5 * p.b)
    x, _ = backend.solve("k", *other._replace(**{field: frozen}))
    np.testing.assert_allclose(x, _reference(other._replace(**{field: frozen.copy()}), False, 0.0), atol=1e-6)


# -- the resolvers -------------------------------------------------------------------------


def _states(model, rng, sample_state, n=N_CASES):
    for _ in range(n):
        q, dq = sample_state(model, rng)
        yield q, 0.5 * dq  # |q̇| ≤ 1 rad/s: inside the velocity limits with room to spare


def test_acceleration_qp_output_satisfies_every_constraint(model, rng, sample_state):
    r = make_resolver("qp_acceleration")
    relaxed = 0
    for q, dq in _states(model, rng, sample_state):
        r.reset(model, q)
        kin = model.compute(q, dq)
        task = _task(rng, model.m)
        out = r.solve(kin, task)
        p = r.problem(kin, task)
        assert out.diagnostics["qp_failed"] == 0.0
        assert np.all(out.ddq >= p.lb - FEAS_TOL) and np.all(out.ddq <= p.ub + FEAS_TOL)
        tau = kin.M @ out.ddq + kin.nle
        assert np.all(np.abs(tau) <= model.tau_max - TORQUE_MARGIN + 1e-6), tau
        if out.diagnostics["relaxed"]:
            relaxed += 1
        else:
            np.testing.assert_allclose(kin.J @ out.ddq, task.w - kin.dJdq, atol=1e-10)
    assert relaxed < N_CASES  # most random commands are feasible


def test_velocity_qp_output_satisfies_chengs_bounds(model, rng, sample_state):
    r = make_resolver("qp_velocity")
    for q, dq in _states(model, rng, sample_state):
        r.reset(model, q)
        kin = model.compute(q, dq)
        task = _task(rng, model.m)
        dq_cmd = task.velocity_command(kin.x)
        dq_next, diag = r.solve_velocity(kin, task, dq_cmd)
        lb, ub = velocity_step_bounds(r.limits, q, dq, DT)
        assert np.all(dq_next >= lb - FEAS_TOL) and np.all(dq_next <= ub + FEAS_TOL)
        if not diag["relaxed"]:
            np.testing.assert_allclose(kin.J @ dq_next, dq_cmd, atol=1e-10)


class _JointCap:
    """A provider: q̈_i ≤ cap [rad/s²] for one joint; counts its resets."""

    def __init__(self, joint, cap):
        self.joint, self.cap, self.resets = joint, cap, 0

    def reset(self, model, q0):
        self.resets += 1

    def rows(self, kin, task):
        G = np.zeros((1, len(kin.q)))
        G[0, self.joint] = 1.0
        return G, np.array([self.cap])


class _Inactive:
    def rows(self, kin, task):
        return np.zeros((0, len(kin.q))), np.zeros(0)


def test_constraint_providers_add_rows(model, q0):
    kin = model.compute(q0, np.zeros(3))
    task = TaskCommand(0.0, DT, Reference(kin.x, np.zeros(2), np.zeros(2)),
                       Reference(kin.x, np.zeros(2), np.zeros(2)), np.array([0.5, -0.3]), KP, KV)
    free = AccelerationQP()
    free.reset(model, q0)
    a = free.solve(kin, task)
    cap = _JointCap(2, a.ddq[2] - 0.05)  # 0.05 rad/s² below the free solution: the cap binds
    capped = AccelerationQP(extra_constraints=[cap, _Inactive()])
    assert isinstance(cap, ConstraintProvider) and isinstance(_Inactive(), ConstraintProvider)
    capped.reset(model, q0)
    assert cap.resets == 1
    b = capped.solve(kin, task)
    assert b.ddq[2] <= cap.cap + FEAS_TOL and b.diagnostics["relaxed"] == 0.0
    np.testing.assert_allclose(kin.J @ b.ddq, task.w - kin.dJdq, atol=1e-10)  # task kept, via self-motion


def test_providers_without_rows_leave_the_problem_as_it_is(model, rng, sample_state):
    """An inactive provider adds nothing: the torque rows' own C (kin.M, not a copy), the
    same l, u and the same step as without providers; an active one stacks its rows below
    the torque rows with l = −∞."""
    for q, dq in _states(model, rng, sample_state, n=5):
        kin = model.compute(q, dq)
        task = _task(rng, model.m)
        plain, idle, capped = AccelerationQP(), AccelerationQP(extra_constraints=[_Inactive()]), \
            AccelerationQP(extra_constraints=[_Inactive(), _JointCap(1, 0.5), _JointCap(2, 0.25)])
        for r in (plain, idle, capped):
            r.reset(model, q)
        p, p_idle, p_cap = plain.problem(kin, task), idle.problem(kin, task), capped.problem(kin, task)
        assert p_idle.C is p.C is kin.M
        np.testing.assert_array_equal(p_idle.l, p.l)
        np.testing.assert_array_equal(p_idle.u, p.u)
        np.testing.assert_array_equal(idle.solve(kin, task).ddq, plain.solve(kin, task).ddq)
        np.testing.assert_array_equal(p_cap.C, np.vstack([p.C, np.eye(3)[1:]]))
        np.testing.assert_array_equal(p_cap.l, np.concatenate([p.l, [-np.inf, -np.inf]]))
        np.testing.assert_array_equal(p_cap.u, np.concatenate([p.u, [0.5, 0.25]]))


def test_acceleration_bounds_return_the_same_arrays_while_they_hold(limits, rng):
    """Equal bounds come back as the very read-only arrays of the previous call (the QP
    backend then does not send them again); other bounds as new arrays of their floats."""
    lim = limits
    q = (lim.q_min + lim.q_max) / 2
    lb, ub = acceleration_bounds(lim, q, np.zeros(3), DT)
    assert not lb.flags.writeable and not ub.flags.writeable
    lb2, ub2 = acceleration_bounds(lim, q + 0.01, 0.1 * np.ones(3), DT)  # far: ±q̈_max again
    assert lb2 is lb and ub2 is ub
    np.testing.assert_array_equal(ub2, lim.ddq_max)
    near = lim.q_max - 0.01  # near the upper limits: other bounds
    lb3, ub3 = acceleration_bounds(lim, near, np.ones(3), DT)
    assert ub3 is not ub
    want = _full_acceleration_bounds(lim, near, np.ones(3), DT)
    np.testing.assert_array_equal(lb3, want[0])
    np.testing.assert_array_equal(ub3, want[1])


@pytest.mark.parametrize("kind", ["qp_acceleration", "qp_velocity"])
def test_qp_linear_term_without_posture_is_the_constant_zero(kind, model, rng, sample_state):
    """With the posture gains 0 the cost's linear term is one read-only zero vector (not
    sent to ProxQP again), the value of the formula."""
    params = {"posture_stiffness": 0.0, "damping": 0.0} if kind == "qp_acceleration" else {"posture_rate": 0.0}
    r = make_resolver(kind, **params)
    r.reset(model, model.q_min / 2 + model.q_max / 2)
    gs = []
    for q, dq in _states(model, rng, sample_state, n=3):
        kin, task = model.compute(q, dq), _task(rng, model.m)
        g = r.problem(kin, task).q if kind == "qp_acceleration" else r.problem(kin, task, kin.dx).q
        np.testing.assert_array_equal(g, 0.0 * dq + 0.0 * (q - r.q_mid))
        assert not g.flags.writeable
        gs.append(g)
    assert gs[0] is gs[1] is gs[2]


def test_acceleration_qp_linear_term_is_the_numpy_formula(model, rng, sample_state):
    """The cost's linear term in floats: the floats of k_d q̇ + k_p (q − q̄) on arrays."""
    r = AccelerationQP(posture_stiffness=3.7, damping=6.1)
    r.reset(model, model.q_min / 2 + model.q_max / 2)
    for q, dq in _states(model, rng, sample_state, n=10):
        kin = model.compute(q, dq)
        g = r.problem(kin, _task(rng, model.m)).q
        np.testing.assert_array_equal(g, np.full(3, 6.1) * dq + np.full(3, 3.7) * (q - r.q_mid))


def test_conflicting_provider_triggers_the_documented_fallback(model, q0):
    """A provider row no q̈ inside the joint bounds can meet: the QP is counted as failed
    and falls back to the joint bounds alone (level 2); the run goes on."""
    r = AccelerationQP(extra_constraints=[_JointCap(0, -1e3)])  # q̈1 ≤ −1000, the box is ±10
    r.reset(model, q0)
    kin = model.compute(q0, np.zeros(3))
    task = TaskCommand(0.0, DT, Reference(kin.x, np.zeros(2), np.zeros(2)),
                       Reference(kin.x, np.zeros(2), np.zeros(2)), np.zeros(2), KP, KV)
    out = r.solve(kin, task)
    assert out.diagnostics["qp_failed"] == 1.0 and out.diagnostics["fallback"] == 2.0
    p = r.problem(kin, task)
    assert np.all(out.ddq >= p.lb - FEAS_TOL) and np.all(out.ddq <= p.ub + FEAS_TOL)


def test_provider_without_rows_is_invalid():
    with pytest.raises(InvalidParameter, match="has no rows"):
        AccelerationQP(extra_constraints=[object()])


# -- acceptance on the plant (issue 3) --------------------------------------------------------


@pytest.mark.parametrize("name", ["qp_acceleration_joint_limits", "qp_acceleration_payload"])
def test_acceleration_qp_keeps_every_limit_on_the_plant(name):
    m = run_scenario(name).metrics
    assert m["status"] == "ok"
    assert m["q_limit_violation_rad"] == 0.0 and m["qdot_limit_violation_rad_s"] == 0.0
    assert min(m["min_q_margin_per_joint_rad"]) > 0 and min(m["min_qdot_margin_per_joint_rad_s"]) > 0
    assert m["tau_saturated_steps"] == [0, 0, 0] and max(m["max_tau_ratio_per_joint"]) <= 1.0
    assert m["relaxed_steps"] == 0 and m["qp_failed_steps"] == 0
    assert m["max_err_mm"] <= 0.1


def test_infeasible_circle_is_relaxed_and_the_limits_still_hold():
    r = run_scenario("qp_acceleration_infeasible")
    m = r.metrics
    assert m["status"] == "ok" and m["relaxed_steps"] > 0 and m["qp_failed_steps"] == 0
    assert m["q_limit_violation_rad"] == 0.0 and m["qdot_limit_violation_rad_s"] == 0.0
    assert m["tau_saturated_steps"] == [0, 0, 0]
    assert np.abs(r.record.ddq).max() <= 3.0 + 1e-6  # the lowered acceleration limit holds too
    relaxed = r.record.diagnostics["relaxed"] > 0.5
    err = np.linalg.norm(r.record.x - r.record.xd, axis=1) * 1e3
    assert m["max_err_mm"] > 0.1  # the relaxation costs tracking ...
    before = r.record.t < r.record.t[relaxed][0]
    assert err[before].max() <= 0.1  # ... not where the task is feasible


# -- phase 0: the equality-constrained minimiser -----------------------------------------------


def _identity_cost_problem(rng, n, m, k, spread):
    """A feasible problem with P = I whose equality-constrained minimiser (the projection of
    −q onto A x = b) lies near an interior point for a small ``spread``, often outside a
    bound for a large one."""
    p = _random_problem(rng, n, m, k)
    x0 = (p.lb + p.ub) / 2
    p = p._replace(b=p.A @ x0, l=np.minimum(p.l, p.C @ x0 - 0.1), u=np.maximum(p.u, p.C @ x0 + 0.1))
    return p._replace(P=np.eye(n), q=-(x0 + rng.normal(scale=spread, size=n)))


@pytest.mark.parametrize("n, m, k", [(3, 2, 3), (3, 2, 0), (7, 3, 7)])
def test_phase_zero_is_the_qp_solution(rng, n, m, k):
    """With P = I the solver is skipped exactly when the equality-constrained minimiser
    x* = −q + A⁺(b + Aq) meets every inequality (0 iterations, x = x*), which is then the
    QP's solution (DAQP); otherwise x* breaks an inequality and the solver decides."""
    qp = TaskRelaxingQP("proxsuite")
    used = skipped = 0
    for spread in (0.01, 1.0):
        for _ in range(N_CASES):
            p = _identity_cost_problem(rng, n, m, k, spread)
            x_star = -p.q + np.linalg.pinv(p.A) @ (p.b + p.A @ p.q)
            sol = qp.solve(p)
            np.testing.assert_allclose(sol.x, _reference(p, False, qp.slack_weight), atol=1e-6)
            if sol.iterations == 0:
                used += 1
                np.testing.assert_allclose(sol.x, x_star, rtol=0, atol=1e-12)
                assert p.violation(sol.x, with_task=True) <= 1e-12 and sol.slack <= 1e-12
            else:
                skipped += 1
                assert p.violation(x_star, with_task=False) > 0.0
    assert used and skipped  # both branches were exercised


@pytest.mark.parametrize("k", [0, 3])
def test_planar_phase_zero_matches_the_general_one(rng, k):
    """_equality_minimiser_3x2 (floats) accepts and rejects where the numpy path does, with
    the same x* and slack; another P, and a singular A, are left to the solver."""
    for spread in (0.01, 0.3, 1.0):
        for _ in range(100):
            p = _identity_cost_problem(rng, 3, 2, k, spread)
            fast, general = _equality_minimiser_3x2(p), _equality_minimiser_general(p)
            assert (fast is None) == (general is None)
            if fast is not None:  # (the two sum the terms in other orders: round-off of cond(A A ᵀ))
                np.testing.assert_allclose(fast[0], general[0], rtol=0, atol=1e-12)
                assert fast[1] == pytest.approx(general[1], abs=1e-12)
    p = _identity_cost_problem(rng, 3, 2, k, 0.01)
    assert _equality_minimiser_3x2(p) is not None
    for other in (p._replace(P=2 * np.eye(3)), p._replace(A=np.vstack([p.A[0], 2 * p.A[0]]))):
        assert _equality_minimiser_3x2(other) is None and _equality_minimiser_general(other) is None
