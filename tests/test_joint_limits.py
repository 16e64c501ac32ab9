"""Chapter III joint-limit criteria (h1, h2, h3), gradient projection, dynamic α, and the
limit metrics. The criteria's derivatives at random states are checked by
tests/test_criteria.py (every registered criterion); here: known values, the h3 corners,
and what the resolvers promise."""

from __future__ import annotations

import numpy as np
import pytest

from puma_redundancy.criteria import make_criterion
from puma_redundancy.criteria.joint_range import THESIS_BETA, THESIS_CHI
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.numerics.joint_bounds import VELOCITY_MARGIN
from puma_redundancy.control.loop import Record
from puma_redundancy.analysis.metrics import compute_metrics
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.resolvers.gradient_projection import DynamicAlpha, start_ramp
from puma_redundancy.control.trajectory import Reference

DT = 1e-3
H = 1e-6  # central-difference step (see tests/test_criteria.py)


@pytest.fixture(scope="module")
def model():
    return RobotModel.planar_puma()


def _mid(model):
    return (model.q_min + model.q_max) / 2


def test_h1_h2_at_the_middle_and_near_the_limits(model):
    h1, h2 = make_criterion("joint_limits_h1", model), make_criterion("joint_limits_h2", model)
    mid, zero = _mid(model), np.zeros(3)
    assert h1.value(mid, zero) == 0.0 and np.allclose(h1.gradient(mid, zero), 0.0)
    assert h2.value(mid, zero) == pytest.approx(3.0) and np.allclose(h2.gradient(mid, zero), 0.0, atol=1e-12)
    near = mid.copy()
    near[2] = model.q_max[2] - 1e-3  # the wrist 1 mrad below its upper limit
    assert h1.value(near, zero) == pytest.approx(0.25, abs=1e-3)  # ((Δq/2)/Δq)²
    assert h2.value(near, zero) > 500  # the barrier
    assert h1.gradient(near, zero)[2] > 0 and h2.gradient(near, zero)[2] > 0  # α < 0 pushes back


def test_h2_outside_the_range_stops_instead_of_pushing_out(model):
    h2 = make_criterion("joint_limits_h2", model)
    out = _mid(model)
    out[0] = model.q_min[0] - 0.01
    assert h2.value(out, np.zeros(3)) == np.inf
    assert np.isnan(h2.gradient(out, np.zeros(3))[0]) and np.isnan(h2.hessian(out, np.zeros(3))[0, 0])


def _sharp_h3(model, q):
    """h3 with the sharp min/max of the thesis's bounds (no smoothing)."""
    c = THESIS_CHI * np.array(THESIS_BETA)
    eta_max = np.minimum(model.qdot_max, c * (model.q_max - q))
    eta_min = np.maximum(-model.qdot_max, c * (model.q_min - q))
    return float(np.sum(((eta_max + eta_min) / 2 / (eta_max - eta_min)) ** 2))


def test_h3_is_the_velocity_room_criterion(model):
    h3 = make_criterion("joint_limits_h3", model)
    zero = np.zeros(3)
    mid = _mid(model)
    assert h3.value(mid, zero) == pytest.approx(0.0, abs=1e-12)  # symmetric room at the middle
    at_limit = mid.copy()
    at_limit[2] = model.q_max[2]
    # at a limit only motion away is admissible: η_max = 0 → ¼ (up to the smoothing)
    assert h3.value(at_limit, zero) == pytest.approx(0.25, abs=0.01)
    # the formula: with a tiny smoothing it is the sharp min/max form
    sharp = make_criterion("joint_limits_h3", model, smoothing=1e-4)
    for q in (np.array([-1.2, 1.0, 1.2]), np.array([0.3, 3.5, -1.6])):
        assert sharp.value(q, zero) == pytest.approx(_sharp_h3(model, q), rel=1e-6)
    # monotone away from the middle, per joint
    values = [h3.value(np.array([mid[0], mid[1], v]), zero) for v in np.linspace(0, model.q_max[2], 9)]
    assert np.all(np.diff(values) > 0)


@pytest.mark.parametrize("q3_deg", [-8.1, 8.1, 0.0, 99.0])
def test_h3_derivatives_at_its_corners(model, fd, q3_deg):
    """Where the smoothed min/max turn (χβ(q_max − q) = q̇_max, q3 ≈ ±8.1°) the Hessian
    peaks; the random states of test_criteria rarely land there."""
    h3 = make_criterion("joint_limits_h3", model)
    q = np.array([-0.5, 1.0, np.deg2rad(q3_deg)])
    zero = np.zeros(3)
    numeric_grad = fd(lambda v: np.array(h3.value(v, zero)), q, H)
    np.testing.assert_allclose(h3.gradient(q, zero), numeric_grad, atol=1e-7)
    np.testing.assert_allclose(h3.hessian(q, zero), fd(lambda v: h3.gradient(v, zero), q, H), atol=1e-6)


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


@pytest.mark.parametrize("criterion", ["joint_limits_h1", "joint_limits_h2", "joint_limits_h3"])
def test_gradient_projection_descends_h_without_moving_the_tool(criterion, model, rng, sample_state):
    gp, plain = make_resolver("gradient_projection", criterion=criterion), make_resolver(
        "gradient_projection", criterion=criterion, alpha=0.0)
    crit = make_criterion(criterion, model)
    for _ in range(20):
        q, dq = sample_state(model, rng)
        gp.reset(model, q)
        plain.reset(model, q)
        kin = model.compute(q, dq)
        task = _task(rng, model.m)
        a, _ = gp.solve_velocity(kin, task, _dx_cmd(task, kin))
        b, _ = plain.solve_velocity(kin, task, _dx_cmd(task, kin))
        delta = a - b
        np.testing.assert_allclose(kin.J @ delta, 0.0, atol=1e-12)
        assert delta @ crit.gradient(q, dq) <= 0.0  # α < 0: the self-motion lowers h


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


# -- dynamic α ------------------------------------------------------------------------------


def test_admissible_gain_reaches_the_velocity_limit(rng):
    vmax = np.full(3, 2.0)
    for _ in range(50):
        dq_p, z = rng.uniform(-1.5, 1.5, 3), rng.normal(size=3)
        a = DynamicAlpha.admissible_gain(dq_p, z, vmax)
        dq = dq_p - a * z
        assert a > 0 and np.all(np.abs(dq) <= vmax + 1e-12)
        assert np.isclose(np.abs(dq).max(), 2.0)  # the largest such gain: one joint at its limit
    assert DynamicAlpha.admissible_gain(np.array([2.5, 0, 0]), np.ones(3), vmax) == 0.0


def test_dynamic_alpha_keeps_velocities_inside_their_limits(model, rng, sample_state):
    """With Σ|α_j0| = 1 (the most allowed) the commanded velocity stays within ±q̇_max
    whenever the task's own J⁺ẋ⁺ does."""
    r = make_resolver("dynamic_alpha", alpha0=[-0.6, -0.4], ramp_time=0.0)
    checked = 0
    while checked < 20:
        q, dq = sample_state(model, rng)
        r.reset(model, q)
        kin = model.compute(q, dq)
        task = _task(rng, model.m)
        dx = 0.2 * _dx_cmd(task, kin)
        dq_p = np.linalg.pinv(kin.J) @ dx
        if np.any(np.abs(dq_p) > model.qdot_max - VELOCITY_MARGIN):
            continue
        for _ in range(3):  # a few steps so the running maxima M_j build up
            dq_next, diag = r.solve_velocity(kin, task, dx)
        assert np.all(np.abs(dq_next) <= model.qdot_max - VELOCITY_MARGIN + 1e-12)
        assert diag["alpha_1"] <= 0 and diag["alpha_2"] <= 0
        np.testing.assert_allclose(kin.J @ dq_next, dx, atol=1e-12)
        checked += 1


@pytest.mark.parametrize("scale", [0.2, 3.0])  # inside the velocity limits, and beyond them
def test_dynamic_alpha_one_dof_path_is_the_general_law(model, rng, sample_state, scale):
    """The 2×3 fast path (gains from one interval along the null vector) gives the general
    per-criterion law's q̇⁺ and diagnostics, step after step (the running maxima M_j)."""
    for _ in range(20):
        q, dq = sample_state(model, rng)
        kin = model.compute(q, dq)
        dx = scale * rng.normal(size=2)
        p = np.linalg.pinv(kin.J) @ dx
        fast, general = make_resolver("dynamic_alpha"), make_resolver("dynamic_alpha")
        fast.reset(model, q)
        general.reset(model, q)
        for ramp in (0.3, 1.0, 1.0):
            a, diag_a = fast._solve_one_dof(kin, dx, ramp)
            b, diag_b = general._solve_general(kin, p.tolist(), ramp)
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)
            assert diag_a.keys() == diag_b.keys()
            np.testing.assert_allclose(list(diag_a.values()), list(diag_b.values()), rtol=1e-12, atol=1e-15)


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
