"""Chapter III optimisation: joint bounds, the task-relaxing QP, the two QP resolvers,
the constraint-provider extension point, and the acceleration-level QP's acceptance on
the plant. The bounds and the resolvers are checked on both robots (the planar PUMA and
the Panda), the QP layer at both robots' sizes."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from puma_redundancy.errors import InvalidParameter
from puma_redundancy.numerics.joint_bounds import (POSITION_MARGIN, VELOCITY_MARGIN, JointLimits,
                                                   acceleration_bounds, velocity_step_bounds)
from puma_redundancy.numerics.linalg import closest_solution
from puma_redundancy.numerics.qp_backend import (FEAS_TOL, ProxsuiteBackend, QPProblem, QPSolution, TaskRelaxingQP,
                                                 _accept_on_task, _equality_minimiser,
                                                 residuals)
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.resolvers.qp import TORQUE_MARGIN, AccelerationQP, ConstraintProvider
from puma_redundancy.app.scenarios import run_scenario
from puma_redundancy.control.trajectory import Reference

DT = 1e-3
KP, KV = 400.0, 40.0
#: Random cases per property test.
N_CASES = 30


@pytest.fixture
def limits(robot):
    return JointLimits.of(robot, 10.0)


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
    n = len(lim.q_min)
    for _ in range(N_CASES):
        q = rng.uniform(lim.q_min + 0.05, lim.q_max - 0.05)
        dq = rng.uniform(-1.5, 1.5, n)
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
    n = len(lim.q_min)
    q = (lim.q_min + lim.q_max) / 2
    q_past = q.copy()
    q_past[-1] = lim.q_max[-1] + 0.01
    lb, ub = acceleration_bounds(lim, q_past, np.zeros(n), DT)
    assert lb[-1] == ub[-1] == -lim.ddq_max[-1]
    fast = np.zeros(n)
    fast[-1] = -1.25 * lim.qdot_max[-1]  # beyond the velocity limit
    lb, ub = acceleration_bounds(lim, q, fast, DT)
    assert lb[-1] == ub[-1] == lim.ddq_max[-1]
    assert np.all(lb[:-1] < ub[:-1])  # the other joints keep their room


def _largest_viable_step(a, v, upper, q, dq, dt):
    """The largest q̈ in [−a, a] after which the joint (limit ``upper``, speed limit ``v``)
    is within its limits and, if it moves towards ``upper``, can stop before it braking
    at a: bisection on the condition itself (none of the bound's algebra)."""

    def ok(ddq):
        dq_next, q_next = dq + dt * ddq, q + dt * dq + 0.5 * dt**2 * ddq
        return dq_next <= v and q_next <= upper and (dq_next <= 0 or dq_next**2 <= 2 * a * (upper - q_next))

    if ok(a):
        return a
    lo, hi = -a, a
    assert ok(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


@pytest.mark.parametrize("dt", [DT, 0.01])
def test_acceleration_bounds_are_the_largest_viable_step(limits, rng, dt):
    """At viable states near either limit (down to 1e-7 rad from it, at any speed towards
    or away from it), ub is the largest q̈ that keeps the joint viable after the step and
    lb the mirror image, to round-off: the module doc's root against a bisection on the
    stopping condition."""
    lim = limits
    n = len(lim.q_min)
    for _ in range(200):
        room = 10.0 ** rng.uniform(-7, -0.5, n)
        near_upper = rng.random(n) < 0.5
        q = np.where(near_upper, lim.upper - room, lim.lower + room)
        dq = rng.uniform(-1, 1, n) * lim.speed
        towards = np.where(near_upper, dq, -dq)
        if np.any((towards > 0) & (towards**2 > 2 * lim.ddq_max * room)):
            continue  # not viable: the braking case (test above)
        lb, ub = acceleration_bounds(lim, q, dq, dt)
        for i in range(n):
            a, v = lim.ddq_max[i], lim.speed[i]
            want_ub = _largest_viable_step(a, v, lim.upper[i], q[i], dq[i], dt)
            want_lb = -_largest_viable_step(a, v, -lim.lower[i], -q[i], -dq[i], dt)  # mirrored
            assert ub[i] == pytest.approx(want_ub, rel=1e-9, abs=1e-9), (i, q[i], dq[i])
            assert lb[i] == pytest.approx(want_lb, rel=1e-9, abs=1e-9), (i, q[i], dq[i])


def test_velocity_step_bounds_are_chengs(limits):
    lim = limits
    q = (lim.q_min + lim.q_max) / 2
    q[-1] = lim.q_max[-1] - POSITION_MARGIN - 5e-6  # the last joint 5 µrad inside its bound
    dq = np.linspace(0.5, -0.2, len(q))
    dq[-1] = 0.0
    lb, ub = velocity_step_bounds(lim, q, dq, DT)
    step = lim.ddq_max * DT
    np.testing.assert_allclose(ub[:-1], dq[:-1] + step[:-1])  # far from limits: the acceleration term
    np.testing.assert_allclose(lb[:-1], dq[:-1] - step[:-1])
    assert ub[-1] == pytest.approx((lim.q_max[-1] - POSITION_MARGIN - q[-1]) / DT)  # one-step position term


def test_velocity_step_bounds_brake_when_crossed(limits):
    """Past the upper limit both bounds are the fastest way back the acceleration limit
    allows, q̇ − q̈_max Δt."""
    lim = limits
    q = (lim.q_min + lim.q_max) / 2
    q[-1] = lim.q_max[-1] + 0.01
    dq = np.zeros(len(q))
    lb, ub = velocity_step_bounds(lim, q, dq, DT)
    assert lb[-1] == ub[-1] == pytest.approx(-lim.ddq_max[-1] * DT)
    assert np.all(lb[:-1] < ub[:-1])


def _numpy_uncross(lb, ub, lo_brake, hi_brake):
    crossed = lb > ub
    upper = crossed & (ub <= lo_brake)
    lower = crossed & (lb >= hi_brake) & ~upper
    value = np.where(upper, lo_brake, np.where(lower, hi_brake, (lb + ub) / 2))
    return np.where(crossed, value, lb), np.where(crossed, value, ub)


def _numpy_acceleration_bounds(lim, q, dq, dt):
    """acceleration_bounds in numpy over both sides as (2, n) rows (upper, lower): the
    reference of the compiled loop."""
    sign = np.array([[1.0], [-1.0]])
    limit = np.array([lim.upper, lim.lower])
    a = np.array([lim.ddq_max, lim.ddq_max])
    room, vel = sign * (limit - q), sign * dq
    h = a * (dt / 2)
    disc = h * h + a * (2 * room - dt * vel)
    top = np.full_like(disc, -np.inf)
    np.sqrt(disc, out=top, where=disc >= 0)
    bound = np.minimum(np.maximum((np.minimum(lim.speed, top - h) - vel) / dt, -a), a)
    return _numpy_uncross(-bound[1], bound[0], -lim.ddq_max, lim.ddq_max)


def _numpy_velocity_step_bounds(lim, q, dq, dt):
    """velocity_step_bounds in numpy: the reference of the compiled loop."""
    step = lim.ddq_max * dt
    lo, hi = dq - step, dq + step
    lb = np.maximum(np.maximum((lim.lower - q) / dt, -lim.speed), lo)
    ub = np.minimum(np.minimum((lim.upper - q) / dt, lim.speed), hi)
    return _numpy_uncross(lb, ub, lo, hi)


@pytest.mark.parametrize("dt", [1e-3, 0.02])
def test_bounds_kernel_matches_numpy(limits, rng, dt):
    """Both bounds against their numpy forms at states inside, near and past the limits,
    too fast to stop, and with a NaN."""
    lim = limits
    n = len(lim.q_min)
    span = lim.q_max - lim.q_min
    for trial in range(200):
        q = rng.uniform(lim.q_min - 0.05 * span, lim.q_max + 0.05 * span)
        dq = rng.uniform(-1.2, 1.2, n) * lim.qdot_max
        if trial % 17 == 3:
            q[rng.integers(n)] = np.nan
        if trial % 19 == 4:
            dq[rng.integers(n)] = np.nan
        for got, want in ((acceleration_bounds(lim, q, dq, dt), _numpy_acceleration_bounds(lim, q, dq, dt)),
                          (velocity_step_bounds(lim, q, dq, dt), _numpy_velocity_step_bounds(lim, q, dq, dt))):
            for g, w in zip(got, want):
                np.testing.assert_array_equal(g, w)


def test_velocity_command_is_the_numpy_formula(rng):
    """TaskCommand.velocity_command: the same floats as ẋd⁺ + k (xd − x) on arrays."""
    for m in (2, 3):
        for _ in range(50):
            task = _task(rng, m)
            x = rng.uniform(-1, 1, m)
            want = task.ref_next.dx + task.kp_velocity * (task.ref.x - x)
            np.testing.assert_array_equal(task.velocity_command(x), want)


def test_joint_limits_refuse_crossed_or_bad_limits(puma):
    with pytest.raises(InvalidParameter, match="joint 2: lower position limit .* not below the upper"):
        JointLimits(np.zeros(3), np.array([1.0, -1.0, 1.0]), np.ones(3), np.ones(3))
    with pytest.raises(InvalidParameter, match="ddq_max = -1 must be > 0"):
        JointLimits.of(puma, -1.0)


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
    P = np.eye(p.n) if p.P is None else p.P
    if relaxed:
        return qpsolvers.solve_qp(P + rho * p.A.T @ p.A, p.q - rho * p.A.T @ p.b, G, h, lb=p.lb, ub=p.ub,
                                  solver="daqp")
    return qpsolvers.solve_qp(P, p.q, G, h, p.A, p.b, p.lb, p.ub, solver="daqp")


@pytest.mark.parametrize("backend", ["proxsuite", "qpsolvers"])
@pytest.mark.parametrize("n, m, k", [(3, 2, 3), (7, 3, 7)])  # the PUMA's size; the Panda's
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


@pytest.mark.parametrize("n, m, k", [(3, 2, 0), (3, 2, 3), (7, 3, 7)])
def test_acceptance_projects_onto_the_task(rng, n, m, k):
    """_accept_on_task accepts a point exactly where every residual is ≤ FEAS_TOL (not a
    NaN), and returns it projected onto the task (an lstsq projection) with its slack."""
    for _ in range(100):
        p = _random_problem(rng, n, m, k)
        x = _reference(p, False, 0.0)
        off = rng.choice([0.0, 0.5, 2.0]) * FEAS_TOL * rng.choice([-1.0, 1.0], n) * (rng.random(n) < 0.5)
        for y in (x, x + off, np.where(rng.random(n) < 0.2, np.nan, x)):
            got = _accept_on_task(p, y)
            assert (got is None) == (not p.violation(y, with_task=True) <= FEAS_TOL)
            if got is not None:
                want = y + np.linalg.lstsq(p.A, p.b - p.A @ y, rcond=None)[0]
                np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-13)
                np.testing.assert_allclose(p.A @ got[0], p.b, rtol=0, atol=1e-13)
                # the slack: ‖A x − b‖ to the rounding of either sum (n terms of |A||x| + |b|)
                rounding = n * np.finfo(float).eps * np.linalg.norm(np.abs(p.A) @ np.abs(got[0]) + np.abs(p.b))
                assert got[1] == pytest.approx(np.linalg.norm(p.A @ got[0] - p.b), abs=rounding)


def _residuals_numpy(p: QPProblem, x) -> tuple[float, float, float]:
    """The residuals in numpy: the inequalities' differences concatenated and their max, the
    task's |Ax − b| max and norm (a NaN: +inf)."""
    Cx, r = p.C @ x, p.A @ x - p.b
    v = float(np.concatenate([p.lb - x, x - p.ub, p.l - Cx, Cx - p.u]).max())
    task = (float(np.abs(r).max()) if len(r) else 0.0, float(np.linalg.norm(r)))
    return (max(0.0, v) if v == v else np.inf, *(t if t == t else np.inf for t in task))


@pytest.mark.parametrize("n, m, k", [(3, 2, 0), (3, 2, 3), (7, 6, 7), (7, 3, 12)])
def test_residuals_are_the_numpy_form(rng, n, m, k):
    """The compiled residuals give the numpy form's values to round-off, +inf for a NaN in x
    or in a bound, with infinite bounds (no bound) and without rows; violation() is the
    largest of them (the task's only when asked)."""
    for _ in range(N_CASES):
        p = _random_problem(rng, n, m, k)
        p = p._replace(lb=np.where(rng.random(n) < 0.3, -np.inf, p.lb), u=np.where(rng.random(k) < 0.3, np.inf, p.u))
        x = p.lb.clip(-2) + rng.uniform(-0.5, 1.5, n)  # inside some bounds, outside others
        for y in (x, np.where(rng.random(n) < 0.3, np.nan, x)):
            want = _residuals_numpy(p, y)
            got = residuals(y, p.lb, p.ub, p.C, p.l, p.u, p.A, p.b)
            for g, w in zip(got, want):
                assert g == pytest.approx(w, rel=1e-12, abs=1e-15) if np.isfinite(w) else g == np.inf
            assert p.violation(y, with_task=False) == got[0]
            assert p.violation(y, with_task=True) == max(got[0], got[1])
        nan_bound = p._replace(ub=np.where(np.arange(n) == 0, np.nan, p.ub))
        assert nan_bound.residuals(x)[0] == np.inf
        no_task = p._replace(A=np.zeros((0, n)), b=np.zeros(0))
        assert no_task.residuals(x)[1:] == (0.0, 0.0)
    with pytest.raises(InvalidParameter, match=rf"QP point must have shape \({n},\), got \({n + 1},\)"):
        p.residuals(np.zeros(n + 1))


def _singular_task(p: QPProblem, x):
    """p with a rank-deficient task through x: its last row 0, so A Aᵀ has an exactly zero
    row and column (exactly singular in floats)."""
    A = p.A.copy()
    A[-1] = 0.0
    return p._replace(A=A, b=A @ x)


@pytest.mark.parametrize("n, m", [(3, 2), (7, 3)])
def test_acceptance_refuses_a_singular_task(rng, n, m):
    p = _random_problem(rng, n, m, k=0)
    x = (p.lb + p.ub) / 2  # inside the box, on the task: only the projection can fail
    p = _singular_task(p, x)
    with pytest.raises(np.linalg.LinAlgError):
        _accept_on_task(p, x)


def test_inconsistent_inequalities_return_no_solution(rng):
    p = _random_problem(rng)
    C = np.vstack([np.eye(3)[:1], -np.eye(3)[:1]])  # x1 <= lb1 - 1 and x1 >= lb1... and the box
    bad = QPProblem(p.P, p.q, p.A, p.b, p.lb, p.ub, C, np.full(2, -np.inf), np.array([p.lb[0] - 1.0, 0.0]))
    sol = TaskRelaxingQP("proxsuite").solve(bad)
    assert sol.x is None and sol.relaxed and np.isnan(sol.slack)


@pytest.mark.parametrize("identity", [False, True])
@pytest.mark.parametrize("field, message", [
    ("lb", "QP variable bound 1: lower bound 2 is above the upper bound 1; valid: lb <= ub"),
    ("l", "QP row bound 0: lower bound 5 is above the upper bound -5; valid: l <= u"),
])
def test_crossed_bounds_are_invalid(field, message, rng, identity):
    p = _random_problem(rng)
    if identity:  # (phase 0 first)
        p = p._replace(P=None)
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


@pytest.mark.parametrize("identity", [False, True])
def test_slightly_crossed_bounds_are_invalid_too(rng, identity):
    """Crossed by less than FEAS_TOL (a point can meet both within the tolerance of the
    acceptance): still refused, with P = I too (phase 0, whose inequalities must hold
    exactly, leaves the crossing to the check that follows it)."""
    p = _random_problem(rng)
    x0 = (p.lb + p.ub) / 2
    lb, ub = p.lb.copy(), p.ub.copy()
    lb[1], ub[1] = x0[1] + 1e-9, x0[1]
    bad = p._replace(lb=lb, ub=ub, b=p.A @ x0, P=None if identity else p.P, q=-x0 if identity else p.q)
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


@pytest.mark.parametrize("name", ["qp_acceleration", "qp_velocity"])
def test_ddq_max_of_the_wrong_length_is_invalid(robot, name):
    r = make_resolver(name, ddq_max=[10.0, 10.0])
    with pytest.raises(InvalidParameter, match=f"ddq_max must have 1 or {robot.nq} entries"):
        r.reset(robot, np.zeros(robot.nq))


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


# -- the resolvers (on both robots) ---------------------------------------------------------


def _states(model, rng, sample_state, n=N_CASES):
    for _ in range(n):
        q, dq = sample_state(model, rng)
        yield q, 0.5 * dq  # |q̇| ≤ ½ q̇_max: inside the velocity limits with room to spare


def _hold_task(kin, w):
    """A command at rest at the measured task position, with task acceleration w."""
    m = len(kin.x)
    return TaskCommand(0.0, DT, Reference(kin.x, np.zeros(m), np.zeros(m)),
                       Reference(kin.x, np.zeros(m), np.zeros(m)), np.asarray(w, dtype=float), KP, KV)


def test_acceleration_qp_output_satisfies_every_constraint(robot, rng, sample_state):
    r = make_resolver("qp_acceleration")
    relaxed = 0
    for q, dq in _states(robot, rng, sample_state):
        r.reset(robot, q)
        kin = robot.compute(q, dq)
        task = _task(rng, robot.m)
        out = r.solve(kin, task)
        p = r.problem(kin, task)
        assert out.diagnostics["qp_failed"] == 0.0
        assert np.all(out.ddq >= p.lb - FEAS_TOL) and np.all(out.ddq <= p.ub + FEAS_TOL)
        tau = kin.M @ out.ddq + kin.nle
        assert np.all(np.abs(tau) <= robot.tau_max - TORQUE_MARGIN + 1e-6), tau
        if out.diagnostics["relaxed"]:
            relaxed += 1
        else:
            np.testing.assert_allclose(kin.J @ out.ddq, task.w - kin.dJdq, atol=1e-10)
            # the QP's own optimum (DAQP on the same problem) where the task holds
            np.testing.assert_allclose(out.ddq, _reference(p, False, 0.0), atol=1e-6)
    assert relaxed < N_CASES  # most random commands are feasible


def test_velocity_qp_output_satisfies_chengs_bounds(robot, rng, sample_state):
    r = make_resolver("qp_velocity")
    for q, dq in _states(robot, rng, sample_state):
        r.reset(robot, q)
        kin = robot.compute(q, dq)
        task = _task(rng, robot.m)
        dq_cmd = task.velocity_command(kin.x)
        dq_next, diag = r.solve_velocity(kin, task, dq_cmd)
        lb, ub = velocity_step_bounds(r.limits, q, dq, DT)
        assert np.all(dq_next >= lb - FEAS_TOL) and np.all(dq_next <= ub + FEAS_TOL)
        if not diag["relaxed"]:
            np.testing.assert_allclose(kin.J @ dq_next, dq_cmd, atol=1e-10)
            want = _reference(r.problem(kin, task, dq_cmd), False, 0.0)  # DAQP on the same problem
            np.testing.assert_allclose(dq_next, want, atol=1e-6)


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


def test_constraint_providers_add_rows(robot, rng, sample_state):
    q, _ = sample_state(robot, rng)
    kin = robot.compute(q, np.zeros(robot.nq))
    task = _hold_task(kin, np.linspace(0.5, -0.3, robot.m))
    free = AccelerationQP()
    free.reset(robot, q)
    a = free.solve(kin, task)
    cap = _JointCap(2, a.ddq[2] - 0.05)  # 0.05 rad/s² below the free solution: the cap binds
    capped = AccelerationQP(extra_constraints=[cap, _Inactive()])
    assert isinstance(cap, ConstraintProvider) and isinstance(_Inactive(), ConstraintProvider)
    capped.reset(robot, q)
    assert cap.resets == 1
    b = capped.solve(kin, task)
    assert b.ddq[2] <= cap.cap + FEAS_TOL and b.diagnostics["relaxed"] == 0.0
    np.testing.assert_allclose(kin.J @ b.ddq, task.w - kin.dJdq, atol=1e-10)  # task kept, via self-motion
    np.testing.assert_allclose(b.ddq, _reference(capped.problem(kin, task), False, 0.0), atol=1e-6)


def test_providers_without_rows_leave_the_problem_as_it_is(robot, rng, sample_state):
    """An inactive provider adds nothing: the torque rows' own C (kin.M, not a copy), the
    same l, u and the same step as without providers; an active one stacks its rows below
    the torque rows with l = −∞."""
    n = robot.nq
    for q, dq in _states(robot, rng, sample_state, n=5):
        kin = robot.compute(q, dq)
        task = _task(rng, robot.m)
        plain, idle, capped = AccelerationQP(), AccelerationQP(extra_constraints=[_Inactive()]), \
            AccelerationQP(extra_constraints=[_Inactive(), _JointCap(1, 0.5), _JointCap(2, 0.25)])
        for r in (plain, idle, capped):
            r.reset(robot, q)
        p, p_idle, p_cap = plain.problem(kin, task), idle.problem(kin, task), capped.problem(kin, task)
        assert p_idle.C is p.C is kin.M
        np.testing.assert_array_equal(p_idle.l, p.l)
        np.testing.assert_array_equal(p_idle.u, p.u)
        np.testing.assert_array_equal(idle.solve(kin, task).ddq, plain.solve(kin, task).ddq)
        np.testing.assert_array_equal(p_cap.C, np.vstack([p.C, np.eye(n)[1:3]]))
        np.testing.assert_array_equal(p_cap.l, np.concatenate([p.l, [-np.inf, -np.inf]]))
        np.testing.assert_array_equal(p_cap.u, np.concatenate([p.u, [0.5, 0.25]]))


@pytest.mark.parametrize("kind", ["qp_acceleration", "qp_velocity"])
def test_qp_linear_term_without_posture_is_the_constant_zero(kind, robot, rng, sample_state):
    """With the posture gains 0 the cost's linear term is one read-only zero vector (not
    sent to ProxQP again), the value of the formula."""
    params = {"posture_stiffness": 0.0, "damping": 0.0} if kind == "qp_acceleration" else {"posture_rate": 0.0}
    r = make_resolver(kind, **params)
    r.reset(robot, robot.q_min / 2 + robot.q_max / 2)
    gs = []
    for q, dq in _states(robot, rng, sample_state, n=3):
        kin, task = robot.compute(q, dq), _task(rng, robot.m)
        g = r.problem(kin, task).q if kind == "qp_acceleration" else r.problem(kin, task, kin.dx).q
        np.testing.assert_array_equal(g, 0.0 * dq + 0.0 * (q - r.q_mid))
        assert not g.flags.writeable
        gs.append(g)
    assert gs[0] is gs[1] is gs[2]


def test_qp_linear_terms_are_the_posture_tasks(robot, rng, sample_state):
    """The costs' linear terms are −q̈_ref = k_d q̇ + k_p (q − q̄) (acceleration QP) and
    −q̇_ref = k_p (q − q̄) (velocity QP), q̄ the middle of the joint ranges."""
    acc = AccelerationQP(posture_stiffness=3.7, damping=6.1)
    vel = make_resolver("qp_velocity", posture_rate=1.3)
    mid = (robot.q_min + robot.q_max) / 2
    for r in (acc, vel):
        r.reset(robot, mid)
    for q, dq in _states(robot, rng, sample_state, n=10):
        kin, task = robot.compute(q, dq), _task(rng, robot.m)
        np.testing.assert_array_equal(acc.problem(kin, task).q, 6.1 * dq + 3.7 * (q - mid))
        np.testing.assert_array_equal(vel.problem(kin, task, kin.dx).q, 1.3 * (q - mid))


def test_conflicting_provider_triggers_the_documented_fallback(robot, rng, sample_state):
    """A provider row no q̈ inside the joint bounds can meet: the QP is counted as failed
    and falls back to the joint bounds and torque rows without the provider (level 1); the
    run goes on."""
    q, _ = sample_state(robot, rng)
    r = AccelerationQP(extra_constraints=[_JointCap(0, -1e3)])  # q̈1 ≤ −1000, the box is ±10
    r.reset(robot, q)
    kin = robot.compute(q, np.zeros(robot.nq))
    task = _hold_task(kin, np.zeros(robot.m))
    out = r.solve(kin, task)
    assert out.diagnostics["qp_failed"] == 1.0 and out.diagnostics["fallback"] == 1.0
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
    return p._replace(P=None, q=-(x0 + rng.normal(scale=spread, size=n)))


@pytest.mark.parametrize("n, m, k", [(3, 2, 3), (3, 2, 0), (7, 3, 7)])
def test_phase_zero_is_the_qp_solution(rng, n, m, k):
    """With P = I (None) the solver is skipped exactly when the equality-constrained minimiser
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


@pytest.mark.parametrize("n, m, k", [(3, 2, 3), (7, 3, 7)])
def test_phase_zero_leaves_other_problems_to_the_solver(rng, n, m, k):
    """Phase 0 applies to P = I (None) with task rows only: a given P (even I itself) and
    no task rows go to the solver, which solves them (DAQP); so does an exactly singular
    A Aᵀ, whose solution the acceptance then refuses (LinAlgError)."""
    p = _identity_cost_problem(rng, n, m, k, 0.01)
    assert _equality_minimiser(p) is not None
    qp = TaskRelaxingQP("proxsuite")
    for other in (p._replace(P=np.eye(n)), p._replace(P=2 * np.eye(n))):
        assert _equality_minimiser(other) is None
        sol = qp.solve(other)
        assert sol.iterations > 0 and not sol.relaxed
        np.testing.assert_allclose(sol.x, _reference(other, False, 0.0), atol=1e-6)
    free = p._replace(A=np.zeros((0, n)), b=np.zeros(0))
    assert _equality_minimiser(free) is None
    sol = qp.solve(free)
    assert sol.iterations > 0 and sol.slack == 0.0 and free.violation(sol.x, with_task=False) <= FEAS_TOL
    singular = _singular_task(p, (p.lb + p.ub) / 2)
    assert _equality_minimiser(singular) is None
    with pytest.raises(np.linalg.LinAlgError):  # the solver's x, refused by the acceptance
        qp.solve(singular)


@pytest.mark.parametrize("mass", [27.0, 35.0, 40.0, 60.0])
def test_no_commanded_torque_leaves_its_limits_whatever_the_payload(mass):
    """The torque guarantee: with torque rows the acceleration QP never commands a torque
    beyond its limit, even where the payload makes its problem infeasible (the fallback
    keeps the torque box, then clips the torque); those steps are counted."""
    r = run_scenario("qp_acceleration_payload", [f"payload.mass={mass}"])
    rec = r.record
    assert r.metrics["status"] == "ok"
    assert np.all(np.abs(rec.tau_cmd) <= rec.tau_max), np.abs(rec.tau_cmd).max(axis=0)
    assert r.metrics["tau_saturated_steps"] == [0, 0, 0]
    failed = int(np.nansum(rec.diagnostics["qp_failed"]))
    assert failed == r.metrics["qp_failed_steps"]
    if mass >= 40.0:  # no in-range posture holds the mass: the fallback is really exercised
        assert failed > 0


def test_the_last_fallback_clips_the_torque_into_its_box(puma, rng, sample_state, monkeypatch):
    """Where every QP level fails, the command is the task's minimum-norm q̈ with its torque
    clipped: |M q̈ + nle| within the limits, and equal to that q̈ where it already was."""
    resolver = make_resolver("qp_acceleration")
    q, dq = sample_state(puma, rng)
    resolver.reset(puma, q)
    monkeypatch.setattr(resolver.qp, "solve", lambda p, key=None, check=False: QPSolution(None, True, np.nan, 0))
    kin = puma.compute(q, dq)
    for scale in (1.0, 1e4):  # a modest and a huge task acceleration
        task = _task(rng, puma.m)
        task = task.__class__(task.t, task.dt, task.ref, task.ref_next, scale * task.w, task.kp, task.kv)
        out = resolver.solve(kin, task)
        assert out.diagnostics["fallback"] == 3.0 and out.diagnostics["qp_failed"] == 1.0
        tau = kin.M @ out.ddq + kin.nle
        assert np.all(np.abs(tau) <= puma.tau_max + 1e-9)
        wanted = closest_solution(kin.J, task.w - kin.dJdq)
        if np.all(np.abs(kin.M @ wanted + kin.nle) < puma.tau_max - 1e-3):
            np.testing.assert_allclose(out.ddq, wanted, rtol=1e-10, atol=1e-10)
