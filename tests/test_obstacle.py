"""Chapter V: penalties, the anti-collision criteria, the obstacle resolvers and their
scenarios on the plant (acceptance of the obstacle issue)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from puma_redundancy.criteria.obstacle_penalty import (DEFAULT_OBSTACLE, SAFETY_DISTANCE, BoundedExternalPenalty,
                                               ExternalPenalty, InternalPenalty, ObstacleAvoidance)
from puma_redundancy.numerics.distance import link_clearances
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.app.scenarios import (NOMINAL_CENTER, NOMINAL_RADIUS, get_scenario, resolve_params,
                                       run_scenario)
from puma_redundancy.app.thesis import thesis_row
from puma_redundancy.control.trajectory import Reference

H = 1e-6  # central-difference step [rad] (tests/test_criteria.py)
FD_TOL = 1e-6
KP, KV, DT = 400.0, 40.0, 1e-3  # the project's task gains and step
CENTER, RADIUS = np.array(DEFAULT_OBSTACLE["center"]), DEFAULT_OBSTACLE["radius"]
SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "run_scenario.py"
#: The chapter's scenarios and the thesis row each reproduces (None: beyond the thesis).
CHAPTER5 = {
    "obstacle_pseudo": "pseudo-distance, gradient projection",
    "obstacle_euclidean": "Euclidean, gradient projection",
    "obstacle_pseudo_ej": "pseudo-distance, extended Jacobian",
    "obstacle_euclidean_ej": "Euclidean, extended Jacobian",
    "obstacle_priority_joints": "task priority, joints as critical points",
    "obstacle_priority_links": "task priority, critical point on links",
    "obstacle_damper_qp": None,
}
#: The issue's acceptance runs.
ACCEPTANCE = ["obstacle_pseudo", "obstacle_priority_joints", "obstacle_priority_links", "obstacle_damper_qp"]
MAX_ERR_MM = 0.1
#: Where the obstacle sits on the circle's lowest point: no self-motion can avoid it
#: (the tool's own capsule passes through it). Clockwise, the tool reaches it at t ≈ 1.25 s.
ON_THE_PATH = ["obstacle.center=[0.668,-0.382]", "obstacle.radius=0.04", "trajectory.direction=-1",
               "sim.duration=2.0"]


@pytest.fixture(scope="module")
def model():
    return RobotModel.planar_puma()


def _close(analytic, numeric, what):
    scale = max(1.0, np.abs(numeric).max())
    err = np.abs(np.asarray(analytic) - np.asarray(numeric)).max() / scale
    assert err <= FD_TOL, f"{what}: relative error {err:.3g}"


# --------------------------------------------------------------------------------------
# Penalties and criteria
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("penalty", [ExternalPenalty(), InternalPenalty(), BoundedExternalPenalty(-0.5)])
def test_penalty_derivatives(penalty):
    D = np.linspace(-3.0, 0.9, 397)
    D = D[np.abs(D) > 1e-3]
    p, dp, ddp = penalty(D)
    _close(dp, (penalty(D + H)[0] - penalty(D - H)[0]) / (2 * H), "P'")
    smooth = np.abs(D + 0.5) > 1e-3  # the bounded penalty's P'' jumps at its band edge D_b = −0.5
    _close(ddp[smooth], ((penalty(D + H)[1] - penalty(D - H)[1]) / (2 * H))[smooth], "P''")
    assert np.all(np.isfinite(p))


@pytest.mark.parametrize("penalty", [ExternalPenalty(), InternalPenalty(), BoundedExternalPenalty(-0.5)])
def test_penalty_third_derivative(penalty):
    """Penalty.third (P‴, for the Hessian's rate) against a central difference of P″ (one link)."""
    D = np.linspace(-3.0, 0.9, 397)
    D = D[(np.abs(D) > 1e-3) & (np.abs(D + 0.5) > 1e-3)
          & (np.abs(D - getattr(penalty, "D0", 1.0)) > 1e-3)]  # away from the pieces' joins
    num = [(penalty.one(d + H, 0)[2] - penalty.one(d - H, 0)[2]) / (2 * H) for d in D]
    _close([penalty.third(d, 0) for d in D], num, "P‴")


def test_penalty_shapes():
    D = np.array([-2.0, -0.6, -0.4, -0.01, 0.3])
    assert ExternalPenalty()(D)[0].tolist() == [0.0, 0.0, 0.0, 0.0, 0.3**2]  # acts once violated
    assert BoundedExternalPenalty(-0.5)(D)[0][:2].tolist() == [0.0, 0.0]  # nothing beyond the band
    assert np.all(BoundedExternalPenalty(-0.5)(D)[0][2:] > 0)  # acts before the violation
    internal = InternalPenalty(-0.1)
    assert internal(np.array([-2.0]))[0][0] == pytest.approx(0.5)  # −1/D outside the switch
    assert np.all(np.diff(internal(D)[0]) > 0)  # repulsive everywhere, finite past D = 0
    a = internal.D0  # C² at the switch
    left, right = internal(np.array([a - 1e-12])), internal(np.array([a + 1e-12]))
    np.testing.assert_allclose(np.ravel(left), np.ravel(right), rtol=1e-9)
    with pytest.raises(InvalidParameter, match="switch must be < 0"):
        InternalPenalty(0.0)


def test_constraint_sign_is_the_safety_distance_on_the_plants_clearance(model, rng):
    """D_i ≤ 0 exactly when link i's capsule keeps d_s from the cylinder."""
    crit = ObstacleAvoidance(model)
    for _ in range(200):
        q = rng.uniform(model.q_min, model.q_max)
        _, D, _, _ = crit.constraints(q)
        clear = link_clearances(model, q, CENTER, RADIUS)
        np.testing.assert_array_equal(D <= 0, clear >= SAFETY_DISTANCE)
        np.testing.assert_allclose(crit.evaluate(q).clearance, clear, atol=1e-12)


def test_euclidean_and_pseudo_criteria_coincide_for_a_disc(model, rng):
    for penalty in ("external", "internal", "bounded_external"):
        e = ObstacleAvoidance(model, penalty=penalty, distance="euclidean")
        p = ObstacleAvoidance(model, penalty=penalty, distance="pseudo")
        for _ in range(20):
            q = rng.uniform(model.q_min, model.q_max)
            a, b = e.evaluate(q, True), p.evaluate(q, True)
            scale = max(1.0, abs(a.value))
            assert abs(a.value - b.value) <= 1e-12 * scale
            np.testing.assert_allclose(b.gradient, a.gradient, atol=1e-11 * scale)
            np.testing.assert_allclose(b.hessian, a.hessian, atol=1e-10 * scale)


@pytest.mark.parametrize("distance", ["euclidean", "pseudo"])
@pytest.mark.parametrize("penalty", ["external", "internal", "bounded_external"])
def test_criterion_derivatives_where_the_penalty_acts(model, rng, fd, penalty, distance):
    """Gradient and Hessian by finite differences at states where the penalty is active
    (the generic test of tests/test_criteria.py builds the defaults only)."""
    crit = ObstacleAvoidance(model, obstacle={"center": [0.45, -0.05], "radius": 0.1}, penalty=penalty,
                             distance=distance, weight=[1.0, 2.0, 0.5])
    active = 0
    while active < 10:
        q = rng.uniform(model.q_min, model.q_max)
        ev = crit.evaluate(q, True)
        if not np.any(ev.gradient):
            continue
        active += 1
        _close(ev.gradient, fd(lambda v: np.array(crit.value(v)), q, H), f"{penalty}/{distance} gradient")
        _close(ev.hessian, fd(crit.gradient, q, H), f"{penalty}/{distance} Hessian")


@pytest.mark.parametrize("distance", ["euclidean", "pseudo"])
@pytest.mark.parametrize("penalty", ["external", "internal", "bounded_external"])
def test_criterion_float_path_equals_the_array_path(model, rng, penalty, distance):
    """evaluate() (Python floats, link points from q or from kin) equals _evaluate_arrays(),
    active links or not."""
    obstacle = {"center": [0.45, -0.05], "radius": 0.1}
    params = dict(obstacle=obstacle, penalty=penalty, distance=distance, weight=[1.0, 2.0, 0.5])
    crit = ObstacleAvoidance(model, **params)
    active = 0
    for _ in range(40):
        q = rng.uniform(model.q_min, model.q_max)
        b = crit._evaluate_arrays(q, True)
        kin = model.compute(q, np.zeros(3))
        gradient_only = crit.evaluate_at(kin)
        np.testing.assert_allclose(gradient_only.gradient, b.gradient, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(b.gradient).max()))
        assert gradient_only.hessian is None
        for kin in (None, kin):
            crit._memo.clear()
            ev = crit.evaluate(q, True, kin=kin)
            scale = max(1.0, np.abs(b.hessian).max())
            assert ev.value == pytest.approx(b.value, rel=1e-12, abs=1e-14)
            np.testing.assert_allclose(ev.gradient, b.gradient, rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(ev.hessian, b.hessian, rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(ev.clearance, b.clearance, rtol=0, atol=1e-14)
        active += bool(np.any(b.gradient))
        # the gradient-only evaluation too
        q2 = q + 1e-3
        np.testing.assert_allclose(crit.evaluate(q2).gradient, crit._evaluate_arrays(q2, False).gradient,
                                   rtol=0, atol=1e-12 * max(1.0, np.abs(b.gradient).max()))
    assert active >= 5


@pytest.mark.parametrize("distance", ["euclidean", "pseudo"])
@pytest.mark.parametrize("penalty", ["external", "internal", "bounded_external"])
def test_criterion_hessian_rate_against_finite_differences(model, rng, penalty, distance):
    """The closed-form rate of Hess h along v (the extended Jacobian's) against central
    differences of the Hessian at two steps (the error must fall as the step², i.e. the
    closed form is the derivative, not a difference), active links, interior and clamped λ*."""
    crit = ObstacleAvoidance(model, obstacle={"center": [0.45, -0.05], "radius": 0.1}, penalty=penalty,
                             distance=distance, weight=[1.0, 2.0, 0.5])
    active = 0
    while active < 10:
        q, v = rng.uniform(model.q_min, model.q_max), rng.uniform(-1.0, 1.0, 3)
        if not np.any(crit.evaluate(q, True).hessian):
            continue
        active += 1
        rate = crit.hessian_rate(q, None, v)
        scale = max(1.0, np.abs(rate).max())
        for step, tol in ((1e-4, 1e-6), (1e-5, 1e-8)):
            num = (crit.hessian(q + step * v) - crit.hessian(q - step * v)) / (2 * step)
            np.testing.assert_allclose(rate, num, rtol=0, atol=tol * scale)
        np.testing.assert_allclose(rate, rate.T, rtol=0, atol=1e-12 * scale)


def test_posture_sum_float_derivatives_equal_its_array_methods(model, rng):
    """The obstacle extended Jacobian's criterion (posture + penalty): float_derivatives (one
    evaluation, lists) equals value, gradient, hessian and hessian_rate."""
    r = make_resolver("obstacle_extended_jacobian", obstacle={"center": [0.45, -0.05], "radius": 0.1})
    r.reset(model, rng.uniform(model.q_min, model.q_max))
    crit = r.criterion
    for _ in range(10):
        q, v = rng.uniform(model.q_min, model.q_max), rng.uniform(-1.0, 1.0, 3)
        h, grad, hess, rate = crit.float_derivatives(q, np.zeros(3), v)
        assert h == pytest.approx(crit.value(q), rel=1e-13)
        np.testing.assert_allclose(grad, crit.gradient(q), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(hess, crit.hessian(q), rtol=1e-13, atol=1e-15)
        step, scale = 1e-5, max(1.0, np.abs(rate).max())  # the rate: the sum's Hessian's derivative
        num = (crit.hessian(q + step * v) - crit.hessian(q - step * v)) / (2 * step)
        np.testing.assert_allclose(rate, num, rtol=0, atol=1e-8 * scale)


def test_extended_jacobian_without_obstacle_is_the_zero_weight_penalty(model, rng):
    """obstacle=None (the no-obstacle criterion: h, ∇h, Hess h and its rate all zero) gives
    the q̈ of the same resolver with a real obstacle whose weights are 0, state after state:
    both reduce to the posture term's extended Jacobian."""
    free = make_resolver("obstacle_extended_jacobian", obstacle=None)
    zero = make_resolver("obstacle_extended_jacobian", weight=0.0)
    q0 = np.deg2rad([-30.0, 165.0, -5.0])
    free.reset(model, q0)
    zero.reset(model, q0)
    for _ in range(10):
        q, dq = q0 + rng.uniform(-0.3, 0.3, 3), rng.uniform(-1.0, 1.0, 3)
        kin, task = model.compute(q, dq), _task(rng, model)
        a, b = free.solve(kin, task), zero.solve(kin, task)
        np.testing.assert_allclose(a.ddq, b.ddq, rtol=1e-12, atol=1e-12)
        assert a.diagnostics["g"] == pytest.approx(b.diagnostics["g"], rel=1e-12, abs=1e-15)
        assert np.isinf(a.diagnostics["clearance"]) and np.isfinite(b.diagnostics["clearance"])


def test_criterion_bad_parameters(model):
    with pytest.raises(InvalidParameter, match="unknown penalty 'soft'; valid: external, internal"):
        ObstacleAvoidance(model, penalty="soft")
    with pytest.raises(InvalidParameter, match="unknown distance 'manhattan'; valid: euclidean, pseudo"):
        ObstacleAvoidance(model, distance="manhattan")
    with pytest.raises(InvalidParameter, match="safety_distance must be a number > 0"):
        ObstacleAvoidance(model, safety_distance=-0.01)
    with pytest.raises(InvalidParameter, match="obstacle radius must be a number > 0"):
        ObstacleAvoidance(model, obstacle={"center": [0.3, 0.1], "radius": -0.1})
    with pytest.raises(InvalidParameter, match="weight must be one number or 3"):
        ObstacleAvoidance(model, weight=[1.0, 2.0])


# --------------------------------------------------------------------------------------
# Resolvers at one state
# --------------------------------------------------------------------------------------

def _near_state(model, rng, resolver_test):
    """A state with some link within the penalties' band and the escape's activation."""
    while True:
        q = rng.uniform(model.q_min, model.q_max)
        clear = link_clearances(model, q, CENTER, RADIUS)
        if resolver_test(clear):
            return q


def _task(rng, model):
    ref = Reference(model.tool_position(np.zeros(3)), np.zeros(2), np.zeros(2))
    return TaskCommand(0.0, DT, ref, ref, rng.uniform(-2, 2, 2), KP, KV)


def test_gradient_projection_pushes_down_the_penalty_in_the_null_space(model, rng):
    r, free = make_resolver("obstacle_gradient_projection"), make_resolver("obstacle_gradient_projection",
                                                                           obstacle=None)
    crit = ObstacleAvoidance(model)
    for _ in range(10):
        q = _near_state(model, rng, lambda c: SAFETY_DISTANCE < c.min() < 0.07)
        r.reset(model, q)
        free.reset(model, q)
        kin, task = model.compute(q, np.zeros(3)), _task(rng, model)
        delta = r.solve(kin, task).ddq - free.solve(kin, task).ddq
        assert np.linalg.norm(kin.J @ delta) <= 1e-10 * np.linalg.norm(delta)  # self-motion only
        assert delta @ crit.gradient(q) < 0  # descends h


@pytest.mark.parametrize("critical", ["links", "joints"])
def test_task_priority_realises_the_escape_acceleration(model, rng, critical):
    """With α_h = 1 and no damping of the inverse, the critical point's clearance obeys
    d̈ = k_o (k_e (d_a − d) − ḋ) exactly, while the task is met exactly."""
    r = make_resolver("obstacle_task_priority", critical=critical, sr_damping=0.0)
    checked = 0
    while checked < 10:
        q = rng.uniform(model.q_min, model.q_max)
        r.reset(model, q)
        d, Jo, Ho, i, links = r.critical_point(q)
        if not 0.0 < d < SAFETY_DISTANCE:
            continue
        dq = rng.uniform(-0.5, 0.5, 3)
        kin, task = model.compute(q, dq), _task(rng, model)
        out = r.solve(kin, task)
        assert out.diagnostics["activation"] == 1.0
        dd = Jo @ out.ddq + dq @ Ho @ dq
        expected = r.escape_damping * (r.escape_gain * (r.activation_distance - d) - Jo @ dq)
        assert dd == pytest.approx(expected, rel=1e-8, abs=1e-9)
        np.testing.assert_allclose(kin.J @ out.ddq, task.w - kin.dJdq, rtol=1e-9, atol=1e-9)
        if critical == "links":
            assert d == pytest.approx(links.min(), abs=1e-15)
        else:  # a joint point: never nearer than the nearest link point
            assert d >= links.min() - 1e-12
        checked += 1


@pytest.mark.parametrize("critical", ["links", "joints"])
def test_task_priority_float_path_equals_the_array_path(model, rng, critical):
    """critical_point_along(kin) (floats, q̇ᵀ Hess d q̇ without the Hessian) equals
    critical_point(q), and the planar solve equals the array solve."""
    r = make_resolver("obstacle_task_priority", critical=critical)
    active = 0
    for _ in range(40):
        q = rng.uniform(model.q_min, model.q_max)
        dq = rng.uniform(-0.5, 0.5, 3)
        r.reset(model, q)
        kin = model.compute(q, dq)
        d, Jo, Ho, i, links = r.critical_point(q)
        d2, Jo2, curv, i2, links2 = r.critical_point_along(kin)
        assert (i2, d2) == (i, pytest.approx(d, abs=1e-14))
        np.testing.assert_allclose(Jo2, Jo, rtol=0, atol=1e-13)
        assert curv == pytest.approx(dq @ Ho @ dq, rel=1e-10, abs=1e-12)
        np.testing.assert_allclose(links2, links, rtol=0, atol=1e-14)
        task = _task(rng, model)
        fast, ref = r.solve(kin, task), r._solve_arrays(kin, task)
        np.testing.assert_allclose(fast.ddq, ref.ddq, rtol=1e-10, atol=1e-10)
        assert fast.diagnostics == pytest.approx(ref.diagnostics, abs=1e-14)
        active += fast.diagnostics["activation"] > 0
    assert active >= 5


def test_damper_rows_bound_the_distance_acceleration(model, rng):
    """The QP's solution keeps d̈ ≥ k_v(−ξ(d − d_s) − ḋ) for every link in the influence
    zone (ḋ = ∇d·q̇ from the witness-point Jacobian) and has no rows far away."""
    r = make_resolver("obstacle_damper_qp")
    damper = r.damper
    solved = 0
    for _ in range(10):
        q = _near_state(model, rng, lambda c: SAFETY_DISTANCE < c.min() < 0.07 and np.all(c > 0))
        dq = rng.uniform(-0.3, 0.3, 3)
        r.reset(model, q)
        kin, task = model.compute(q, dq), _task(rng, model)
        G, h = damper.rows(kin, task)
        d, grad, hess = damper.distances(q, True)
        active = d < damper.influence_distance
        assert len(h) == active.sum() >= 1
        out = r.solve(kin, task)
        if out.diagnostics["fallback"] < 2:  # the damper rows were kept (module doc of obstacle_qp)
            solved += 1
            np.testing.assert_array_less(G @ out.ddq, h + 1e-6)
            dd = grad[active] @ out.ddq + np.einsum("q,kqr,r->k", dq, hess[active], dq)
            bound = KV * (-(KP / KV) * (d[active] - SAFETY_DISTANCE) - grad[active] @ dq)
            np.testing.assert_array_less(bound - 1e-6, dd)
    assert solved >= 5
    far = make_resolver("obstacle_damper_qp", obstacle={"center": [2.0, 2.0], "radius": 0.05}).damper
    far.reset(model, q)
    assert far.rows(model.compute(q, dq), _task(rng, model))[0].shape == (0, 3)


def test_damper_float_rows_equal_the_array_rows(model, rng):
    """rows() (floats, q̇ᵀ Hess dᵢ q̇ without the Hessian) equals the rows built from
    distances(q, hessian=True), and clearances(kin) the distances' clearances."""
    damper = make_resolver("obstacle_damper_qp").damper
    checked = 0
    for _ in range(40):
        q, dq = rng.uniform(model.q_min, model.q_max), rng.uniform(-0.5, 0.5, 3)
        damper.reset(model, q)
        kin, task = model.compute(q, dq), _task(rng, model)
        d, grad, hess = damper.distances(q, True)
        np.testing.assert_allclose(damper.clearances(kin), d, rtol=0, atol=1e-14)
        G, h = damper.rows(kin, task)
        active = d < damper.influence_distance
        xi, kv = task.kp_velocity, task.kv
        ref_h = (np.einsum("q,kqr,r->k", dq, hess[active], dq)
                 + kv * (grad[active] @ dq + xi * (d[active] - damper.safety_distance)))
        assert G.shape == (active.sum(), 3)
        np.testing.assert_allclose(G, -grad[active], rtol=0, atol=1e-13)
        np.testing.assert_allclose(h, ref_h, rtol=1e-10, atol=1e-10)
        checked += bool(active.any())
    assert checked >= 5


@pytest.mark.parametrize("name", ["obstacle_gradient_projection", "obstacle_extended_jacobian",
                                  "obstacle_task_priority", "obstacle_damper_qp"])
def test_resolvers_check_their_parameters(name):
    with pytest.raises(InvalidParameter, match="obstacle must be"):
        make_resolver(name, obstacle=[0.3, 0.1])
    with pytest.raises(InvalidParameter, match="safety_distance must be a number > 0"):
        make_resolver(name, safety_distance=0.0)


# --------------------------------------------------------------------------------------
# Scenario layer: the resolver is told the scenario's obstacle
# --------------------------------------------------------------------------------------

def test_scenarios_name_their_thesis_rows():
    for name, row in CHAPTER5.items():
        s = get_scenario(name)
        assert s.thesis_row == (None if row is None else ("5.1", row))
        if row is not None:
            thesis_row(*s.thesis_row)
        assert s.params["resolver_params"]["safety_distance"] == SAFETY_DISTANCE


def test_the_resolver_follows_the_scenarios_obstacle():
    p = resolve_params("obstacle_pseudo", ["obstacle.center=[0.3,-0.2]", "obstacle.radius=0.05"])
    assert p["resolver_params"]["obstacle"] == {"center": [0.3, -0.2], "radius": 0.05}
    p = resolve_params("obstacle_pseudo", ["obstacle=null"])
    assert p["resolver_params"]["obstacle"] is None
    explicit = {"center": [0.4, -0.2], "radius": 0.05}  # a controller that is told otherwise keeps it
    p = resolve_params("obstacle_pseudo", [("resolver_params.obstacle", explicit)])
    assert p["resolver_params"]["obstacle"] == explicit and p["obstacle"]["center"] == [0.35, -0.1]
    assert "obstacle" not in resolve_params("obstacle_pinv")["resolver_params"]  # pinv takes none


def test_start_inside_the_obstacle_is_refused():
    with pytest.raises(InvalidParameter, match="overlaps the arm at the start configuration: link forearm"):
        resolve_params("obstacle_pseudo", ["obstacle.center=[0.45,0.05]"])


def test_cli_moves_the_obstacle_for_plant_and_resolver(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "obstacle_pseudo", "--set", "obstacle.center=[0.3,-0.2]",
                        "--set", "obstacle.radius=0.05", "--set", "sim.duration=0.2", "--no-plots"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "out" / "obstacle_pseudo" / "metrics.json").read_text())
    assert doc["params"]["obstacle"] == {"center": [0.3, -0.2], "radius": 0.05}
    assert doc["params"]["resolver_params"]["obstacle"] == doc["params"]["obstacle"]


# --------------------------------------------------------------------------------------
# On the plant
# --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def acceptance_runs():
    return {name: run_scenario(name) for name in ACCEPTANCE}


@pytest.mark.parametrize("name", ACCEPTANCE)
def test_acceptance_on_the_plant(acceptance_runs, name):
    """No contact, MuJoCo's minimum clearance ≥ d_s, tracking ≤ 0.1 mm, no saturation."""
    m = acceptance_runs[name].metrics
    assert m["status"] == "ok"
    assert m["contact_steps"] == 0
    assert m["min_clearance_mm"] >= SAFETY_DISTANCE * 1e3
    assert m["max_err_mm"] <= MAX_ERR_MM
    assert m["tau_saturated_steps"] == [0, 0, 0]


def test_the_baseline_collides_where_the_methods_do_not(acceptance_runs):
    m = run_scenario("obstacle_pinv").metrics
    assert m["contact_steps"] > 0 and m["min_clearance_mm"] < 0


def test_euclidean_scenario_is_pseudo_for_a_disc():
    a, b = (run_scenario(n, ["sim.duration=2.0"]).record for n in ("obstacle_euclidean", "obstacle_pseudo"))
    np.testing.assert_allclose(a.q, b.q, atol=1e-9)


@pytest.mark.parametrize("name, avoided", [("obstacle_pseudo", False), ("obstacle_priority_links", False),
                                           ("obstacle_damper_qp", True)])
def test_unavoidable_obstacle_is_reported_not_crashed(name, avoided):
    """An obstacle on the circle: the self-motion methods keep the task and collide (contact
    steps, tracking error); the damper QP keeps its clearance and gives the path up."""
    r = run_scenario(name, ON_THE_PATH)
    m = r.metrics
    assert m["status"] == "ok" and m["steps"] == 2000
    assert m["max_err_mm"] > 10.0
    if avoided:
        assert m["contact_steps"] == 0 and m["min_clearance_mm"] >= SAFETY_DISTANCE * 1e3 - 1e-6
        assert np.nansum(r.record.diagnostics["relaxed"]) > 0
    else:
        assert m["contact_steps"] > 0


#: Placements for the property test [m]: centre in the region between the shoulder and
#: the circle that the forearm and the last link sweep (where obstacle_pinv's cylinder
#: is), radius 0.04–0.10 m, its surface ≥ 80 mm from the path (outside the circle) and
#: from the arm at the start. Above the shoulder the pinv motion raises the upper arm
#: into the obstacle, and the self-motion can hardly move the upper arm (|N̂₁| < 0.05 for
#: t ∈ [1, 2] s): not a placement the self-motion can avoid within the joint speeds.
BOX = ((0.25, 0.50), (-0.30, -0.05))
GAP = 0.08


def _placement_ok(center, radius, model, q0):
    c = np.asarray(center)
    outside = np.linalg.norm(c - NOMINAL_CENTER) >= NOMINAL_RADIUS + radius + GAP
    return outside and link_clearances(model, q0, c, radius).min() >= GAP


@pytest.fixture(scope="module")
def start_q():
    return np.deg2rad(resolve_params("obstacle_pseudo")["initial"]["q0_deg"])


@settings(max_examples=5, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.function_scoped_fixture])
@given(x=st.floats(*BOX[0]), z=st.floats(*BOX[1]), radius=st.floats(0.04, 0.10))
@example(x=0.35, z=-0.17, radius=0.09)  # one the pseudo-inverse hits (25 contact steps)
def test_obstacle_pseudo_avoids_placements_away_from_the_path(x, z, radius, model, start_q):
    assume(_placement_ok((x, z), radius, model, start_q))
    overrides = [f"obstacle.center={json.dumps([x, z])}", f"obstacle.radius={radius}"]
    m = run_scenario("obstacle_pseudo", overrides).metrics
    assert m["status"] == "ok"
    assert m["contact_steps"] == 0, (x, z, radius, m["min_clearance_mm"])
