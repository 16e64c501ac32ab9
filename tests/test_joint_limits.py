"""Chapter III joint-limit criteria (h1, h2, h3), gradient projection, dynamic α, and the
limit metrics. The criteria's derivatives at random states are checked by
tests/test_criteria.py (every registered criterion); here: known values, the h3 corners,
and what the resolvers promise, on the planar PUMA and the Panda."""

from __future__ import annotations

import numpy as np
import pytest

from puma_redundancy.criteria import make_criterion
from puma_redundancy.criteria.joint_range import THESIS_CHI, VelocityRoom, _velocity_room
from puma_redundancy.robot import puma560 as P
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.numerics.joint_bounds import VELOCITY_MARGIN
from puma_redundancy.control.loop import Record
from puma_redundancy.analysis.metrics import compute_metrics
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.resolvers.gradient_projection import RATE_FACTOR, _dynamic_gains, admissible_gains, start_ramp
from puma_redundancy.control.trajectory import Reference

DT = 1e-3
H = 1e-6  # central-difference step (see tests/test_criteria.py)


@pytest.fixture(scope="module")
def model():
    return RobotModel.planar_puma()


def _mid(model):
    return (model.q_min + model.q_max) / 2


def _value(crit, q):
    return crit.evaluate(q, np.zeros(len(q))).value


def _gradient(crit, q):
    return crit.evaluate(q, np.zeros(len(q))).gradient


def _hessian(crit, q):
    return crit.evaluate(q, np.zeros(len(q)), order=2).hessian


def test_h1_h2_at_the_middle_and_near_the_limits(model):
    h1, h2 = make_criterion("joint_limits_h1", model), make_criterion("joint_limits_h2", model)
    mid = _mid(model)
    assert _value(h1, mid) == 0.0 and np.allclose(_gradient(h1, mid), 0.0)
    assert _value(h2, mid) == pytest.approx(3.0) and np.allclose(_gradient(h2, mid), 0.0, atol=1e-12)
    near = mid.copy()
    near[2] = model.q_max[2] - 1e-3  # the wrist 1 mrad below its upper limit
    assert _value(h1, near) == pytest.approx(0.25, abs=1e-3)  # ((Δq/2)/Δq)²
    assert _value(h2, near) > 500  # the barrier
    assert _gradient(h1, near)[2] > 0 and _gradient(h2, near)[2] > 0  # α < 0 pushes back


def test_h2_outside_the_range_stops_and_does_not_push_out(model):
    h2 = make_criterion("joint_limits_h2", model)
    out = _mid(model)
    out[0] = model.q_min[0] - 0.01
    d = h2.evaluate(out, np.zeros(3), order=2, along=np.ones(3))
    assert d.value == np.inf
    assert np.isnan(d.gradient[0]) and np.isnan(d.hessian[0, 0]) and np.isnan(d.hessian_rate[0, 0])
    assert np.all(np.isfinite(d.gradient[1:]))  # the joints inside keep their terms


def _sharp_h3(model, q):
    """h3 with the sharp min/max of the thesis's bounds (no smoothing)."""
    c = THESIS_CHI * np.array(P.DECELERATION)
    eta_max = np.minimum(model.qdot_max, c * (model.q_max - q))
    eta_min = np.maximum(-model.qdot_max, c * (model.q_min - q))
    return float(np.sum(((eta_max + eta_min) / 2 / (eta_max - eta_min)) ** 2))


def test_h3_is_the_velocity_room_criterion(model):
    h3 = make_criterion("joint_limits_h3", model)
    mid = _mid(model)
    assert _value(h3, mid) == pytest.approx(0.0, abs=1e-12)  # symmetric room at the middle
    at_limit = mid.copy()
    at_limit[2] = model.q_max[2]
    # at a limit only motion away is admissible: η_max = 0 → ¼ (up to the smoothing)
    assert _value(h3, at_limit) == pytest.approx(0.25, abs=0.01)
    # the formula: with a tiny smoothing it is the sharp min/max form
    sharp = make_criterion("joint_limits_h3", model, smoothing=1e-4)
    for q in (np.array([-1.2, 1.0, 1.2]), np.array([0.3, 3.5, -1.6])):
        assert _value(sharp, q) == pytest.approx(_sharp_h3(model, q), rel=1e-6)
    # monotone away from the middle, per joint
    values = [_value(h3, np.array([mid[0], mid[1], v])) for v in np.linspace(0, model.q_max[2], 9)]
    assert np.all(np.diff(values) > 0)


@pytest.mark.parametrize("q3_deg", [-8.1, 8.1, 0.0, 99.0])
def test_h3_derivatives_at_its_corners(model, fd, q3_deg):
    """Where the smoothed min/max turn (χβ(q_max − q) = q̇_max, q3 ≈ ±8.1°) the Hessian
    peaks; the random states of test_criteria rarely land there."""
    h3 = make_criterion("joint_limits_h3", model)
    q = np.array([-0.5, 1.0, np.deg2rad(q3_deg)])
    v = np.array([0.3, -1.1, 0.7])
    d = h3.evaluate(q, np.zeros(3), order=2, along=v)
    np.testing.assert_allclose(d.gradient, fd(lambda x: np.array(_value(h3, x)), q, H), atol=1e-7)
    np.testing.assert_allclose(d.hessian, fd(lambda x: _gradient(h3, x), q, H), atol=1e-6)
    rate = fd(lambda s: _hessian(h3, q + s[0] * v), np.zeros(1), H)[..., 0]
    np.testing.assert_allclose(d.hessian_rate, rate, atol=1e-5)


@pytest.mark.parametrize("name", ["joint_limits_h1", "joint_limits_h2", "joint_limits_h3",
                                  "joint_position_norm", "joint_velocity_norm"])
def test_derivatives_on_both_arms(name, robot, rng, sample_state, fd):
    """evaluate(order=2, along=v) against central differences of itself at random states of
    each arm (h3 with one β per joint on the Panda): gradient, Hessian and its rate along v;
    order 1 gives the same value and gradient without the Hessian."""
    params = {"beta": np.full(robot.nq, 1.5)} if name == "joint_limits_h3" and robot.nq != 3 else {}
    crit = make_criterion(name, robot, **params)
    for _ in range(5):
        q, dq = sample_state(robot, rng)
        v = rng.normal(size=robot.nq)
        at = q if crit.variable == "q" else dq

        def ev(x, order=1):
            return crit.evaluate(x, dq, order) if crit.variable == "q" else crit.evaluate(q, x, order)

        d = crit.evaluate(q, dq, order=2, along=v)
        first = crit.evaluate(q, dq)
        assert first.value == d.value and first.hessian is None and first.hessian_rate is None
        np.testing.assert_array_equal(first.gradient, d.gradient)
        for got, ref in ((d.gradient, fd(lambda x: np.array(ev(x).value), at, H)),
                         (d.hessian, fd(lambda x: ev(x).gradient, at, H)),
                         (d.hessian_rate, fd(lambda s: ev(at + s[0] * v, 2).hessian, np.zeros(1), H)[..., 0])):
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6 * max(1.0, np.abs(ref).max()))
        np.testing.assert_array_equal(d.hessian, np.diag(np.diag(d.hessian)))  # one term per joint


def test_h3_takes_its_beta_from_the_robot(model):
    """h3's default β is the robot's deceleration: the thesis's on the planar PUMA (its
    description and RobotModel.planar_puma), the default on every joint of a robot whose
    description gives none, even one with the PUMA's three joints."""
    from puma_redundancy.app.scenarios.core import robot_model
    from puma_redundancy.app.scenarios import resolve_params
    from puma_redundancy.robot.model import DEFAULT_DECELERATION

    def c_of(m):
        return make_criterion("joint_limits_h3", m).c

    np.testing.assert_array_equal(c_of(model), THESIS_CHI * np.array(P.DECELERATION))
    np.testing.assert_array_equal(c_of(robot_model(resolve_params("pinv"))), THESIS_CHI * np.array(P.DECELERATION))
    full = robot_model(resolve_params("pinv", ["robot=puma560", "task.kind=position_axis"]))
    np.testing.assert_array_equal(c_of(full), THESIS_CHI * np.array(P.FULL_DECELERATION))
    other = RobotModel(model.model, "tool", (0, 2))  # three joints, no deceleration given
    np.testing.assert_array_equal(c_of(other), np.full(3, THESIS_CHI * DEFAULT_DECELERATION))
    panda = robot_model(resolve_params("panda_pose_pinv"))
    np.testing.assert_array_equal(c_of(panda), np.full(7, THESIS_CHI * DEFAULT_DECELERATION))
    with pytest.raises(ValueError, match="deceleration must be 3 values > 0"):
        RobotModel(model.model, "tool", (0, 2), deceleration=[1.0, -1.0, 1.0])


def test_h3_bad_parameters(model):
    with pytest.raises(InvalidParameter, match="chi and beta must be > 0"):
        make_criterion("joint_limits_h3", model, beta=[1.0, 2.0])
    with pytest.raises(InvalidParameter, match="smoothing must be > 0"):
        make_criterion("joint_limits_h3", model, smoothing=0.0)


# -- gradient projection -------------------------------------------------------------------


def _task(rng, m):
    def ref():
        return Reference(rng.uniform(-1, 1, m), rng.uniform(-0.5, 0.5, m), rng.uniform(-2, 2, m))

    return TaskCommand(0.5, DT, ref(), ref(), rng.uniform(-5, 5, m), 400.0, 40.0)


def _dx_cmd(task, kin):
    return task.velocity_command(kin.x)


def _criterion_or_skip(name, robot):
    """The criterion for ``robot``, or skip where it refuses the arm (h3's β on the Panda)."""
    try:
        return make_criterion(name, robot)
    except InvalidParameter as exc:
        pytest.skip(f"{name} on the {robot.nq}-joint arm: {exc}")


@pytest.mark.parametrize("criterion", ["joint_limits_h1", "joint_limits_h2", "joint_limits_h3"])
def test_gradient_projection_descends_h_without_moving_the_tool(criterion, robot, rng, sample_state):
    """q̇⁺ − J⁺ẋ⁺ = α (I − J⁺J) ∇h: in the null space, against ∇h, and the projection of α∇h
    (the reference from numpy's pinv)."""
    crit = _criterion_or_skip(criterion, robot)
    gp = make_resolver("gradient_projection", criterion=criterion, ramp_time=0.0)
    for _ in range(20):
        q, dq = sample_state(robot, rng)
        gp.reset(robot, q)
        kin = robot.compute(q, dq)
        task = _task(rng, robot.m)
        dx = _dx_cmd(task, kin)
        a, diag = gp.solve_velocity(kin, task, dx)
        Jp = np.linalg.pinv(kin.J)
        d = crit.evaluate(q, dq)
        delta = a - Jp @ dx
        np.testing.assert_allclose(kin.J @ delta, 0.0, atol=1e-12)
        np.testing.assert_allclose(delta, gp.alpha * (d.gradient - Jp @ (kin.J @ d.gradient)), atol=1e-12)
        assert delta @ d.gradient <= 0.0  # α < 0: the self-motion lowers h
        assert diag["h"] == d.value


def test_start_ramp_is_smooth_from_zero_to_one():
    assert start_ramp(0.0, 0.25) == 0.0 and start_ramp(0.25, 0.25) == 1.0 and start_ramp(3.0, 0.25) == 1.0
    assert start_ramp(0.125, 0.25) == pytest.approx(0.5) and start_ramp(0.0, 0.0) == 1.0
    t = np.linspace(0, 0.25, 101)
    assert np.all(np.diff([start_ramp(v, 0.25) for v in t]) >= 0)


def test_gradient_projection_bad_parameters():
    with pytest.raises(InvalidParameter, match="needs a criterion of q"):
        make_resolver("gradient_projection", criterion="joint_velocity_norm")
    with pytest.raises(InvalidParameter, match="ramp_time must be >= 0"):
        make_resolver("gradient_projection", ramp_time=-1.0)


def _numpy_velocity_room(crit, q):
    """h3 and its per-joint derivatives f′, f″, f‴ in numpy over both rows of smooth
    minima: the reference of the compiled _velocity_room."""
    k, V, eps2 = crit._k, crit.vmax, crit.eps**2
    x = k * (q - crit._bounds)
    d = V - x
    s = np.sqrt(d * d + eps2)
    Y, Y1 = V + x - s, k * (1 + d / s)
    Y2, Y3 = -eps2 * k * k / (s * s * s), -3 * eps2 * k * k * k * d / (s ** 5)
    (N, N1, N2, N3), (D, D1, D2, D3) = ([y[0] - y[1] for y in (Y, Y1, Y2, Y3)],
                                        [y[0] + y[1] for y in (Y, Y1, Y2, Y3)])
    f = N / D
    f1 = (N1 - f * D1) / D
    f2 = (N2 - 2 * f1 * D1 - f * D2) / D
    f3 = (N3 - 3 * f2 * D1 - 3 * f1 * D2 - f * D3) / D
    return 0.25 * float(f @ f), 0.5 * f * f1, 0.5 * (f1 * f1 + f * f2), 0.5 * (3 * f1 * f2 + f * f3)


@pytest.mark.parametrize("beta", [None, (1.0, 2.0, 3.0, 0.5, 1.5, 2.5, 4.0)])
def test_velocity_room_kernel_matches_numpy(beta, rng):
    """h3's compiled law against its numpy form, inside, near and outside the range, at
    first and second order, on the PUMA (thesis β) and a 7-joint arm."""
    n = 3 if beta is None else len(beta)
    lo, hi, vmax = -np.linspace(1.0, 2.5, n), np.linspace(1.5, 3.0, n), np.full(n, 2.0)
    limits = {"q_min": lo, "q_max": hi, "qdot_max": vmax, "deceleration": np.array(P.DECELERATION)}
    model = type("Limits", (), limits)()  # its deceleration: the β of beta None
    crit = VelocityRoom(model, beta=beta)
    for _ in range(100):
        q = rng.uniform(lo - 0.3, hi + 0.3)
        want = _numpy_velocity_room(crit, q)
        first = _velocity_room(q, crit._k, crit._bounds, crit.vmax, crit.eps**2, False)
        second = _velocity_room(q, crit._k, crit._bounds, crit.vmax, crit.eps**2, True)
        assert first[0] == pytest.approx(want[0], rel=1e-13) and second[0] == pytest.approx(want[0], rel=1e-13)
        np.testing.assert_allclose(first[1], want[1], rtol=1e-12, atol=1e-15)
        assert first[2].size == first[3].size == 0
        for got, ref in zip(second[1:], want[1:]):
            np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-14)


# -- dynamic α ------------------------------------------------------------------------------


@pytest.mark.parametrize("n, k", [(3, 1), (3, 2), (7, 3)])
def test_admissible_gain_reaches_the_velocity_limit(n, k, rng):
    """For each column z_j: |p − ᾱ_j z_j| ≤ vmax with one joint at its limit (the largest
    such gain), against a bisection on the feasibility of the gain."""
    vmax = np.full(n, 2.0)
    for _ in range(50):
        dq_p, Z = rng.uniform(-1.5, 1.5, n), rng.normal(size=(n, k))
        a = admissible_gains(dq_p, Z, vmax)
        assert a.shape == (k,)
        for j in range(k):
            dq = dq_p - a[j] * Z[:, j]
            assert a[j] > 0 and np.all(np.abs(dq) <= vmax + 1e-12)
            assert np.isclose(np.abs(dq).max(), 2.0)  # one joint at its limit
            lo, hi = 0.0, 1e3  # bisection on "every joint inside" (monotone in a)
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if np.all(np.abs(dq_p - mid * Z[:, j]) <= vmax) else (lo, mid)
            assert a[j] == pytest.approx(lo, rel=1e-12)


def test_admissible_gain_without_room_or_bound_is_zero():
    vmax = np.full(3, 2.0)
    Z = np.column_stack([np.ones(3), np.zeros(3), [1.0, np.nan, 0.0]])
    np.testing.assert_array_equal(admissible_gains(np.zeros(3), Z, vmax), [2.0, 0.0, 0.0])  # z = 0, NaN
    np.testing.assert_array_equal(admissible_gains(np.array([2.5, 0, 0]), Z, vmax), 0.0)  # p outside
    # a zero entry bounds nothing: only the joints that move
    assert admissible_gains(np.array([1.9, 0.0, 1.0]), np.array([[0.0], [1.0], [0.0]]), vmax)[0] == 2.0


def _numpy_dynamic_gains(p, Z, G, vmax, m_max, alpha0, ramp):
    """The dynamic-α law in numpy, the reference of the compiled _dynamic_gains: (q̇⁺, α,
    ᾱ, the updated M_j)."""
    if (np.abs(p) > vmax).any():
        a_bar = np.zeros(Z.shape[1])
    else:
        with np.errstate(divide="ignore", invalid="ignore"):  # z_ij = 0 → +∞; a NaN stays NaN
            a = ((vmax[:, None] + np.sign(Z) * p[:, None]) / np.abs(Z)).min(axis=0)
        a_bar = np.where(a < np.inf, a, 0.0)
    m = np.maximum(a_bar * (Z * Z).sum(axis=0) - G @ p, 0.0)
    m_max = np.fmax(m_max, m)
    alpha = alpha0 * (1.0 - np.exp(-RATE_FACTOR * (m / m_max))) * a_bar * ramp
    return p + Z @ alpha, alpha, a_bar, m_max


@pytest.mark.parametrize("n, k", [(3, 1), (3, 2), (7, 3)])
def test_dynamic_gains_kernel_matches_numpy(n, k, rng):
    """The compiled law against its numpy form, step after step (the running maxima),
    with zero and NaN columns and a p outside the limits among the draws."""
    vmax = np.full(n, 2.0)
    m_kernel = np.full(k, np.finfo(float).tiny)
    m_ref = m_kernel.copy()
    alpha0 = -rng.uniform(0.1, 1.0 / k, k)
    for trial in range(200):
        p, Z, G = rng.uniform(-1.5, 1.5, n), rng.normal(size=(n, k)), rng.normal(size=(k, n))
        if trial % 7 == 3:
            Z[:, 0] = 0.0
        if trial % 11 == 5:
            Z[rng.integers(n), -1] = np.nan
        if trial % 13 == 6:
            p[0] = 2.5
        ramp = rng.uniform(0.0, 1.0)
        got = _dynamic_gains(p, Z, G, vmax, m_kernel, alpha0, ramp)
        want = _numpy_dynamic_gains(p, Z, G, vmax, m_ref, alpha0, ramp)
        m_ref = want[3]
        for g, w in zip(got, want[:3]):
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(m_kernel, m_ref, rtol=1e-12, atol=0)


def _dynamic_alpha_criteria(robot):
    """The thesis's h1 + h3 on the PUMA; h1 + h2 on the Panda (h3's β are the PUMA's)."""
    return ("joint_limits_h1", "joint_limits_h3") if robot.nq == 3 else ("joint_limits_h1", "joint_limits_h2")


def test_dynamic_alpha_keeps_velocities_inside_their_limits(robot, rng, sample_state):
    """With Σ|α_j0| = 1 (the most allowed) the commanded velocity stays within ±q̇_max
    whenever the task's own J⁺ẋ⁺ does."""
    r = make_resolver("dynamic_alpha", criteria=_dynamic_alpha_criteria(robot), alpha0=[-0.6, -0.4],
                      ramp_time=0.0)
    vmax = robot.qdot_max - VELOCITY_MARGIN
    checked = 0
    while checked < 20:
        q, dq = sample_state(robot, rng)
        r.reset(robot, q)
        kin = robot.compute(q, dq)
        task = _task(rng, robot.m)
        dx = 0.2 * _dx_cmd(task, kin)
        dq_p = np.linalg.pinv(kin.J) @ dx
        if np.any(np.abs(dq_p) > vmax):
            continue
        for _ in range(3):  # a few steps so the running maxima M_j build up
            dq_next, diag = r.solve_velocity(kin, task, dx)
        assert np.all(np.abs(dq_next) <= vmax + 1e-12)
        assert diag["alpha_1"] <= 0 and diag["alpha_2"] <= 0
        np.testing.assert_allclose(kin.J @ dq_next, dx, atol=1e-12)
        checked += 1


def test_dynamic_alpha_is_the_law_of_the_thesis(robot, rng, sample_state):
    """q̇⁺ and the gains against the module doc's formulas written out per criterion with
    numpy's pinv and a per-joint bound, step after step (the running maxima M_j)."""
    names = _dynamic_alpha_criteria(robot)
    alpha0 = np.array([-0.3, -0.5])
    r = make_resolver("dynamic_alpha", criteria=names, alpha0=alpha0, ramp_time=0.25)
    crits = [make_criterion(c, robot) for c in names]
    vmax = robot.qdot_max - VELOCITY_MARGIN
    for _ in range(10):
        q, dq = sample_state(robot, rng)
        kin = robot.compute(q, dq)
        r.reset(robot, q)
        m_max = np.zeros(2)
        for t, scale in ((0.1, 0.2), (0.3, 0.2), (0.3, 0.05), (0.5, 3.0)):  # ramping, then a large ẋ⁺
            task = _task(rng, robot.m)
            task = type(task)(t, task.dt, task.ref, task.ref_next, task.w, task.kp, task.kv)
            dx = scale * _dx_cmd(task, kin)
            got, diag = r.solve_velocity(kin, task, dx)
            Jp = np.linalg.pinv(kin.J)
            p = Jp @ dx
            want = p.copy()
            for j, crit in enumerate(crits):
                g = crit.evaluate(q, dq).gradient
                z = g - Jp @ (kin.J @ g)
                bounds = [(vmax[i] + np.sign(z[i]) * p[i]) / abs(z[i]) for i in range(robot.nq) if z[i] != 0]
                a_bar = min(bounds) if np.all(np.abs(p) <= vmax) else 0.0
                m = max(a_bar * (g @ z) - g @ p, 0.0)
                m_max[j] = max(m_max[j], m)
                scale_j = 1 - np.exp(-2.3 * m / m_max[j]) if m_max[j] > 0 else 0.0
                alpha = alpha0[j] * scale_j * a_bar * start_ramp(t, 0.25)
                want += alpha * z
                assert diag[f"alpha_{j + 1}"] == pytest.approx(alpha, rel=1e-9, abs=1e-15)
                assert diag[f"h_{j + 1}"] == crit.evaluate(q, dq).value
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("params, message", [
    ({"alpha0": [-0.7, -0.5]}, "sum \\|alpha0\\| <= 1"),
    ({"alpha0": [0.1, -0.5]}, "must each be in \\[-1, 0\\)"),
    ({"alpha0": [-0.1]}, "one value per criterion \\(2\\)"),
    ({"criteria": "joint_limits_h1"}, "non-empty list of names"),
])
def test_dynamic_alpha_bad_parameters(params, message):
    with pytest.raises(InvalidParameter, match=message):
        make_resolver("dynamic_alpha", **params)


# -- metrics ---------------------------------------------------------------------------------


def test_limit_metrics_known(model):
    N = 4
    q = np.tile(_mid(model), (N, 1))
    q[1, 2] = model.q_max[2] - 0.1  # wrist 0.1 rad inside its upper limit
    q[2, 0] = model.q_min[0] - 0.05  # shoulder 0.05 rad past its lower limit
    dq = np.zeros((N, 3))
    dq[3, 1] = -1.5
    tau = np.zeros((N, 3))
    tau[2] = [0.0, -44.7, 20.1]
    diag = {"relaxed": np.array([0.0, 1.0, 1.0, 0.0]), "qp_failed": np.array([0.0, 0.0, 1.0, np.nan])}
    rec = Record(t=np.arange(N) * DT, q=q, dq=dq, x=np.zeros((N, 2)), xd=np.zeros((N, 2)),
                 ddq=np.zeros((N, 3)), tau_cmd=tau, tau_applied=tau, contacts=np.zeros(N, dtype=int),
                 clearance=np.full((N, 3), np.nan),
                 diagnostics=diag, q_end=q[-1], dq_end=dq[-1], tau_max=model.tau_max, q_min=model.q_min,
                 q_max=model.q_max, qdot_max=model.qdot_max, dt=DT)
    params = {"trajectory": {"period": 4.0, "revolutions": 1}, "obstacle": None, "payload": {"mass": 0.0}}
    m = compute_metrics(rec, params)
    assert m["relaxed_steps"] == 2 and m["qp_failed_steps"] == 1
    half = (model.q_max - model.q_min) / 2
    np.testing.assert_allclose(m["min_q_margin_per_joint_rad"], [-0.05, half[1], 0.1])
    np.testing.assert_allclose(m["min_qdot_margin_per_joint_rad_s"], [2.0, 0.5, 2.0])
    np.testing.assert_allclose(m["max_tau_ratio_per_joint"], [0.0, 0.5, 1.0], atol=1e-3)
    rec.diagnostics = {}
    m = compute_metrics(rec, params)
    assert m["relaxed_steps"] is None and m["qp_failed_steps"] is None  # resolvers without a QP
