"""Chapter VI: the cyclic resolvers (resolvers/cyclic.py) and their scenarios.

Unit checks use a kinematic integration (no plant) to test the laws alone; the
acceptance reads the full-length plant runs of the session's batch (``batch_docs``)."""

from __future__ import annotations

import numpy as np
import pytest

from puma_redundancy.criteria import make_criterion
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.numerics.kinematic_derivatives import planar_signs, planar_task_hessian, planar_task_rates
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.numerics.nullspace import null_space_minors
from puma_redundancy.analysis.repeatability import extended_map, weighted_map
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.numerics.linalg import null_component_norm, pinv_full_row_rank
from puma_redundancy.resolvers import integrable_inverse as cyclic
from puma_redundancy.resolvers.integrable_inverse import (THESIS_COMPLIANCE, Z_CRITERION, Z_SIGMA, ComplianceEnergy,
                                              integrable_map)
from puma_redundancy.resolvers.extended_jacobian import optimality, project_onto_optimality
from puma_redundancy.app.scenarios import get_scenario, resolve_params, run_scenario
from puma_redundancy.control.trajectory import Reference

KP, KV, DT = 400.0, 40.0, 1e-3
#: The scenarios' start configuration [rad] (the nominal seed on the circle's start point).
Q_START = np.deg2rad([-30.00721625831062, 165.0074941945749, -4.998338074032884])
#: A rest posture other than the start, so that the springs are loaded [deg].
REST_DEG = [-30.0, 150.0, 20.0]
K = np.diag(1.0 / np.asarray(THESIS_COMPLIANCE))
CYCLIC = ["drift_z_h1", "drift_integrable_inverse", "drift_extended_jacobian"]


@pytest.fixture(scope="module")
def model():
    return RobotModel.planar_puma()


def _integrable_velocity(model, k, rest, q, v):
    """G(q) v (3-list) through the planar float path: the equilibrium's pieces at q, then
    the map applied to the task vector v (2 floats)."""
    J = model.jacobian(q).tolist()
    H = planar_task_hessian(J, planar_signs(model))
    N, AN, s, _, _, gram = cyclic._equilibrium_planar(k, rest, q, J, H)
    return cyclic._apply_integrable_map(J, N, AN, s, gram, v)


def held_still(model, resolver, q, duration):
    """Semi-implicit Euler of the resolver's q̈ with the tool commanded to stay where it
    is (w the PD law on a fixed point): the self-motion alone. Returns q, |g| per step and
    how far the tool moved [m]."""
    resolver.reset(model, q)
    x0 = model.tool_position(q)
    ref = Reference(x0, np.zeros(2), np.zeros(2))
    dq = np.zeros(3)
    g = []
    for k in range(int(round(duration / DT))):
        kin = model.compute(q, dq)
        w = KV * (-kin.J @ dq) + KP * (x0 - kin.x)
        out = resolver.solve(kin, TaskCommand(k * DT, DT, ref, ref, w, KP, KV))
        g.append(out.diagnostics["g"])
        dq = dq + DT * out.ddq
        q = q + DT * dq
    return q, np.array(g), float(np.linalg.norm(model.tool_position(q) - x0))


# -- criteria ---------------------------------------------------------------------------


def test_compliance_energy_derivatives(model, rng, sample_state, fd):
    """(h1 is chapter III's registered criterion: tests/test_criteria.py checks it.)"""
    crit = ComplianceEnergy(THESIS_COMPLIANCE, Q_START)
    for _ in range(5):
        q, dq = sample_state(model, rng)
        grad = fd(lambda v: np.array(crit.value(v, dq)), q, 1e-6)
        np.testing.assert_allclose(crit.gradient(q, dq), grad, rtol=1e-7, atol=1e-7 * np.abs(grad).max())
        hess = fd(lambda v: crit.gradient(v, dq), q, 1e-6)
        np.testing.assert_allclose(crit.hessian(q, dq), hess, atol=1e-7 * np.abs(hess).max())


def test_compliance_energy_is_the_spring_energy():
    e = ComplianceEnergy(THESIS_COMPLIANCE, Q_START)
    assert e.value(Q_START, Q_START) == 0.0
    # 0.01 rad at the wrist against 200 N m/rad: ½ 200 (0.01)² = 0.01 J
    assert e.value(Q_START + [0.0, 0.0, 0.01], Q_START) == pytest.approx(0.01)


# -- the integrable inverse ----------------------------------------------------------------


def test_integrable_map_is_a_right_inverse_and_the_manifold_tangent(model, rng, sample_state):
    rest = np.deg2rad(REST_DEG)
    energy = ComplianceEnergy(THESIS_COMPLIANCE, rest)
    tangent = extended_map(model, energy)
    constant_weight = weighted_map(model, K)
    for _ in range(5):
        q = project_onto_optimality(model, energy, "minors", sample_state(model, rng)[0])
        G = integrable_map(model, K, rest, q)
        np.testing.assert_allclose(model.jacobian(q) @ G, np.eye(2), atol=1e-10)
        # on the equilibrium manifold it is the tangent map J_e⁻¹[I ; 0] of Nᵀ∇E = 0
        np.testing.assert_allclose(G, tangent(q), rtol=1e-8, atol=1e-10 * np.abs(G).max())
        # and not the constant-weight inverse CJᵀ(JCJᵀ)⁻¹: the geometric stiffness counts
        assert np.abs(G - constant_weight(q)).max() > 1e-3 * np.abs(G).max()


def test_integrable_law_on_the_manifold_is_the_derivative_of_G_xdot(model, rng):
    """On the manifold with q̇ = G ẋ, q̈ = G ẍ + Ġ ẋ (ẍ = w): the arm stays on q*(x)."""
    r = make_resolver("integrable_inverse", rest_deg=REST_DEG)
    rest = np.deg2rad(REST_DEG)
    q0 = r.start_configuration(model, Q_START)
    r.reset(model, q0)
    G = lambda q: integrable_map(model, K, rest, q)  # noqa: E731
    for q_seed in (Q_START, Q_START + [0.1, -0.2, 0.3]):
        q = r.start_configuration(model, q_seed)
        dx, w = rng.normal(scale=0.3, size=2), rng.normal(size=2)
        dq = G(q) @ dx
        kin = model.compute(q, dq)
        ref = Reference(kin.x, dx, w)
        out = r.solve(kin, TaskCommand(0.0, DT, ref, ref, w, KP, KV))
        assert out.diagnostics["g"] < 1e-9
        step = 1e-6  # [s] along q̇ (not the resolver's step)
        dG = (G(q + step * dq) - G(q - step * dq)) / (2 * step)
        expected = G(q) @ w + dG @ dx
        np.testing.assert_allclose(out.ddq, expected, atol=1e-6 * np.abs(expected).max())


def test_integrable_start_configuration(model):
    default = make_resolver("integrable_inverse")
    assert default.start_configuration(model, Q_START) is Q_START  # rest = the start: no spring torque
    default.reset(model, Q_START)
    np.testing.assert_array_equal(default.rest, Q_START)
    loaded = make_resolver("integrable_inverse", rest_deg=REST_DEG)
    q = loaded.start_configuration(model, Q_START)
    np.testing.assert_allclose(model.tool_position(q), model.tool_position(Q_START), atol=1e-12)
    energy = ComplianceEnergy(THESIS_COMPLIANCE, np.deg2rad(REST_DEG))
    assert abs(optimality(model, energy, "minors", q)[0][0]) < 1e-9
    assert abs(optimality(model, energy, "minors", Q_START)[0][0]) > 1.0  # the start is off it


def test_integrable_returns_to_the_equilibrium(model):
    """Off the manifold, with the tool held: e obeys ë + kv ė + kp e ≈ 0 (critically
    damped at 20 1/s with the task gains); |g| follows (1 + 20t) e^(−20t) within a factor."""
    resolver = make_resolver("integrable_inverse", rest_deg=REST_DEG)
    q, g, moved = held_still(model, resolver, Q_START.copy(), 0.6)
    for t in (0.05, 0.1, 0.2, 0.3):
        ratio = g[int(round(t / DT))] / g[0] / ((1 + 20 * t) * np.exp(-20 * t))
        assert 0.3 < ratio < 1.1, (t, ratio)
    assert g[-1] < 1e-4 * g[0] and moved < 1e-5


@pytest.mark.parametrize("params, message", [
    ({"compliance": [1e-3, 1e-3]}, "compliance must be a list of 3 numbers > 0"),
    ({"compliance": [1e-3, 0.0, 1e-3]}, "compliance must be a list of 3 numbers > 0"),
    ({"compliance": "soft"}, "compliance must be a list of 3 numbers > 0"),
    ({"rest_deg": [0.0, 90.0]}, "rest_deg must be null or a list of 3 numbers"),
    ({"kp": -1.0}, "kp must be a number >= 0 or null"),
    ({"stiffness": 1.0}, "valid: compliance, rest_deg, kp, kv"),
])
def test_integrable_bad_parameters(params, message):
    with pytest.raises(InvalidParameter, match=message):
        make_resolver("integrable_inverse", **params)


def test_planar_integrable_map_is_the_kkt_solution(model, rng, sample_state):
    """G v = (I − N(AN)ᵀ/s) J⁺ v of the float fast path against the 5×5 KKT solve, and its
    pieces: f, torque, AN against equilibrium_terms, e = N Nᵀτ/s against the KKT Newton step."""
    rest = np.deg2rad(REST_DEG)
    k = np.diag(K).tolist()
    for _ in range(6):
        q = sample_state(model, rng)[0]
        J, H = model.jacobian(q), model.jacobian_hessian(q)
        N, AN, s, torque, f, gram = cyclic._equilibrium_planar(k, rest.tolist(), q, J.tolist(), H.tolist())
        ref = integrable_map(model, K, rest, q)
        G = np.column_stack([cyclic._apply_integrable_map(J.tolist(), N, AN, s, gram, v) for v in np.eye(2)])
        np.testing.assert_allclose(G, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        v = rng.normal(size=2)
        np.testing.assert_allclose(_integrable_velocity(model, k, rest.tolist(), q, v.tolist()),
                                   ref @ v, rtol=0, atol=1e-12 * np.abs(ref).max() * np.abs(v).max())
        f_ref, A, torque_ref = cyclic.equilibrium_terms(model, K, rest, q, J, H)
        np.testing.assert_allclose(f, f_ref, rtol=1e-12, atol=1e-12 * np.abs(f_ref).max())
        np.testing.assert_allclose(torque, torque_ref, rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(AN, A @ N, rtol=0, atol=1e-12 * np.abs(A @ N).max())
        rhs = np.concatenate([-(torque_ref - J.T @ f_ref), np.zeros(2)])
        step = np.linalg.solve(cyclic._kkt(A, J), rhs)[:3]
        np.testing.assert_allclose(np.array(N) * (np.dot(N, torque) / s), -step, rtol=0,
                                   atol=1e-12 * np.abs(step).max())


@pytest.mark.parametrize("rest_deg", [None, REST_DEG])
def test_planar_integrable_solve_matches_general_path(model, rng, sample_state, rest_deg):
    r = make_resolver("integrable_inverse", rest_deg=rest_deg)
    r.reset(model, Q_START)
    for _ in range(6):
        q, dq = sample_state(model, rng)
        kin = model.compute(q, dq)
        ref = Reference(kin.x, rng.normal(size=2), rng.normal(size=2))
        task = TaskCommand(0.0, DT, ref, ref, rng.normal(size=2), KP, KV)
        fast = r.solve(kin, task)
        r._planar = False
        slow = r.solve(kin, task)
        r._planar = True
        # the general path's Ġ is a central difference of step FD_STEP: its truncation error
        # (≤ 2e-8 relative at these states, up to q̇_max; see the next test) bounds the agreement
        np.testing.assert_allclose(fast.ddq, slow.ddq, rtol=0, atol=5e-8 * np.abs(slow.ddq).max())
        for key, value in slow.diagnostics.items():
            assert fast.diagnostics[key] == pytest.approx(value, rel=1e-10, abs=1e-12)


def test_planar_integrable_rate_is_the_derivative_of_G_v(model, rng, sample_state):
    """The exact d/ds [G(q + s u) v] against central differences of the planar G v: the
    difference's error falls as h² (≥ 50× from h = 1e-4 to 1e-5) towards the exact value."""

    rest, signs = np.deg2rad(REST_DEG).tolist(), planar_signs(model)
    k = np.diag(K).tolist()
    for _ in range(6):
        q, u = sample_state(model, rng)
        v = rng.normal(size=2).tolist()
        J = model.jacobian(q).tolist()
        H = planar_task_hessian(J, signs)
        dJ, dH = planar_task_rates(J, signs, u.tolist())
        exact = np.array(cyclic._integrable_velocity_rate(k, J, H, dJ, dH, u.tolist(),
                                                          cyclic._equilibrium_planar(k, rest, q, J, H), v))

        def error(h):
            plus = _integrable_velocity(model, k, rest, q + h * u, v)
            minus = _integrable_velocity(model, k, rest, q - h * u, v)
            return np.abs((np.array(plus) - np.array(minus)) / (2 * h) - exact).max() / np.abs(exact).max()

        coarse, fine = error(1e-4), error(1e-5)
        assert fine < 1e-7 and fine < coarse / 50, (coarse, fine)
    assert cyclic._integrable_velocity_rate(k, J, H, *planar_task_rates(J, signs, [0.0] * 3), [0.0] * 3,
                                            cyclic._equilibrium_planar(k, rest, q, J, H), v) == [0.0] * 3


def test_null_component_is_the_projected_length(model, rng, sample_state):
    for _ in range(6):
        J = model.jacobian(sample_state(model, rng)[0])
        v = rng.normal(size=3)
        Jp = pinv_full_row_rank(J)
        ref = np.linalg.norm(v - Jp @ (J @ v))
        assert null_component_norm(J, v) == pytest.approx(ref, rel=1e-12)


# -- the z-level improvement ---------------------------------------------------------------


def test_z_level_self_motion_points_to_the_manifold(model):
    r = make_resolver("cyclic_z_h1")
    r.reset(model, Q_START)
    h1 = make_criterion(Z_CRITERION, model)

    def null_part(q):
        kin = model.compute(q, np.zeros(3))
        ref = Reference(kin.x, np.zeros(2), np.zeros(2))
        n = null_space_minors(kin.J)[:, 0]
        n /= np.linalg.norm(n)
        ddq = r.solve(kin, TaskCommand(0.0, DT, ref, ref, np.zeros(2), KP, KV)).ddq
        return n @ ddq, n @ h1.gradient(q, q)

    on = project_onto_optimality(model, h1, "minors", Q_START)
    assert abs(null_part(on)[0]) < 1e-12  # at rest on Nᵀ∇h1 = 0: no self-motion
    accel, slope = null_part(Q_START)
    assert slope != 0 and np.sign(accel) == -np.sign(slope)  # downhill along the fibre


def test_z_level_convergence_as_documented(model):
    """With the tool held, the distance to the manifold decays like the critically damped
    (1 + σt) e^(−σt), σ = 2 1/s, or faster (the fibre curvature only grows towards the
    manifold here): within [0.3, 1.1] × that envelope over the first 4 s."""
    q, g, moved = held_still(model, make_resolver("cyclic_z_h1"), Q_START.copy(), 4.0)
    for t in (0.5, 1.0, 2.0, 3.0, 3.999):
        ratio = g[int(round(t / DT))] / g[0] / ((1 + Z_SIGMA * t) * np.exp(-Z_SIGMA * t))
        assert 0.3 < ratio < 1.1, (t, ratio)
    assert moved < 1e-9


@pytest.mark.parametrize("params, message", [
    ({"gain": 0.0}, "gain must be a number > 0"), ({"damping": -4.0}, "damping must be a number > 0"),
    ({"alpha": 1.0}, "valid: gain, damping"),
])
def test_z_level_bad_parameters(params, message):
    with pytest.raises(InvalidParameter, match=message):
        make_resolver("cyclic_z_h1", **params)


# -- scenarios and the plant acceptance (issue 6) ------------------------------------------


def _worst(row):
    return max(abs(v) for v in row)


def test_scenarios_are_the_drift_setting_with_their_resolver():
    base = get_scenario("drift_pinv").params
    for name in CYCLIC:
        params = {k: v for k, v in get_scenario(name).params.items() if not k.startswith("resolver_params.")}
        assert params.pop("resolver") != "pinv_self_motion"
        assert params == {k: v for k, v in base.items() if k != "resolver"}
    assert get_scenario("drift_z_h1").thesis_row == ("6.1", "improvement at z")
    assert get_scenario("drift_integrable_inverse").thesis_row == ("6.1", "improvement at J#")
    assert get_scenario("drift_extended_jacobian").thesis_row is None
    six = resolve_params("drift_z_h1", ["trajectory.revolutions=6"])
    assert six["sim"]["duration"] == pytest.approx(24.0)


@pytest.mark.parametrize("name", ["drift_integrable_inverse", "drift_extended_jacobian"])
def test_exactly_cyclic_on_the_plant(name, batch_docs):
    m = batch_docs[name]["metrics"]
    assert m["status"] == "ok" and len(m["cycle_drift_rad"]) == 4
    assert m["max_cycle_drift_after_first_rad"] <= 1e-6, m["cycle_drift_rad"]
    assert m["max_err_mm"] <= 0.1 and m["tau_saturated_steps"] == [0, 0, 0]


def test_z_level_drift_dies_out_on_the_plant(batch_docs):
    m = batch_docs["drift_z_h1"]["metrics"]
    worst = [_worst(r) for r in m["cycle_drift_rad"]]
    assert m["status"] == "ok" and len(worst) == 4
    assert all(b < a for a, b in zip(worst, worst[1:])), worst  # decreasing revolution over revolution
    assert worst[-1] < 1e-5, worst
    assert m["q_limit_violation_rad"] == 0.0 and m["qdot_limit_violation_rad_s"] == 0.0


def test_baseline_drift_is_reported_and_persists(batch_docs):
    worst = [_worst(r) for r in batch_docs["drift_pinv"]["metrics"]["cycle_drift_rad"]]
    assert len(worst) == 4 and min(worst) > 1e-2  # ≈ 0.05 rad every revolution, no decay to zero


def test_revolution_count_is_a_parameter(tmp_path):
    """Two revolutions of the z-level scenario: two drift rows, and a revolutions figure."""
    from puma_redundancy.app.plots import FIGURE_NAMES, REVOLUTIONS_FIGURE, plot_run

    r = run_scenario("drift_z_h1", ["trajectory.revolutions=2"])
    drift = r.metrics["cycle_drift_rad"]
    assert r.metrics["steps"] == 8000 and len(drift) == 2
    assert 1e-2 < _worst(drift[0]) and _worst(drift[1]) < 1e-3 * _worst(drift[0])
    paths = plot_run(r.record, r.params, tmp_path)
    assert [p.name for p in paths] == [*FIGURE_NAMES, REVOLUTIONS_FIGURE]
    assert all(p.stat().st_size > 10_000 for p in paths)
