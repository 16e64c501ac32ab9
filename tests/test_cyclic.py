"""Chapter VI: the cyclic resolvers (resolvers/integrable_inverse.py) and their scenarios.

Unit checks use a kinematic integration (no plant) to test the laws alone; the
acceptance reads the full-length plant runs of the session's batch (``batch_docs``)."""

from __future__ import annotations

import numpy as np
import pytest

from puma_redundancy.criteria import make_criterion
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.numerics.nullspace import null_space_minors
from puma_redundancy.analysis.repeatability import extended_map, weighted_map
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.numerics.linalg import null_component_norm, pinv_full_row_rank
from puma_redundancy.resolvers.integrable_inverse import (THESIS_COMPLIANCE, Z_CRITERION, Z_SIGMA, ComplianceEnergy,
                                                          equilibrium_configuration, equilibrium_terms, integrable_map)
from puma_redundancy.resolvers.extended_jacobian import optimality, project_onto_optimality
from puma_redundancy.app.plots import FIGURE_NAMES, REVOLUTIONS_FIGURE, pyplot, figures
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


def held_still(model, resolver, q, duration):
    """Semi-implicit Euler of the resolver's q̈ with the tool commanded to stay where it
    is (w the PD law on a fixed point): the self-motion alone. Returns q, |g| per step and
    how far the tool moved [m]."""
    resolver.reset(model, q)
    x0 = model.task_coordinates(q)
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
    return q, np.array(g), float(np.linalg.norm(model.task_coordinates(q) - x0))


# -- criteria ---------------------------------------------------------------------------


def test_compliance_energy_derivatives(model, rng, sample_state, fd):
    """(h1 is chapter III's registered criterion: tests/test_criteria.py checks it.)"""
    crit = ComplianceEnergy(THESIS_COMPLIANCE, Q_START)
    for _ in range(5):
        q, dq = sample_state(model, rng)
        d = crit.evaluate(q, dq, order=2, along=dq)
        grad = fd(lambda v: np.array(crit.evaluate(v, dq).value), q, 1e-6)
        np.testing.assert_allclose(d.gradient, grad, rtol=1e-7, atol=1e-7 * np.abs(grad).max())
        hess = fd(lambda v: crit.evaluate(v, dq).gradient, q, 1e-6)
        np.testing.assert_allclose(d.hessian, hess, atol=1e-7 * np.abs(hess).max())
        np.testing.assert_array_equal(d.hessian_rate, np.zeros((3, 3)))  # constant Hessian
        assert crit.evaluate(q, dq).hessian is None and crit.evaluate(q, dq, order=2).hessian_rate is None


def test_compliance_energy_is_the_spring_energy():
    e = ComplianceEnergy(THESIS_COMPLIANCE, Q_START)
    assert e.evaluate(Q_START, Q_START).value == 0.0
    # 0.01 rad at the wrist against 200 N m/rad: ½ 200 (0.01)² = 0.01 J
    assert e.evaluate(Q_START + [0.0, 0.0, 0.01], Q_START).value == pytest.approx(0.01)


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


def _states_on_the_manifold(model, resolver, seed, rng, G):
    """(q, q̇, ẋ, w, kin, task) at two points of the resolver's equilibrium manifold (from
    ``seed`` and a random neighbour), with q̇ = G ẋ for random ẋ and a random task
    acceleration w."""
    for q_seed in (seed, seed + rng.uniform(-0.3, 0.3, model.nq)):
        q = resolver.start_configuration(model, q_seed)
        dx, w = rng.normal(scale=0.3, size=model.m), rng.normal(size=model.m)
        dq = G(q) @ dx
        kin = model.compute(q, dq)
        ref = Reference(kin.x, dx, w)
        yield q, dq, dx, w, kin, TaskCommand(0.0, DT, ref, ref, w, KP, KV)


def test_integrable_law_on_the_manifold_is_the_derivative_of_G_xdot(robot, rng, panda_q0):
    """On the manifold with q̇ = G ẋ, q̈ = G ẍ + Ġ ẋ (ẍ = w): the arm stays on q*(x)."""
    model = robot
    compliance, rest_deg, seed = _loaded_springs(model, panda_q0)
    r = make_resolver("integrable_inverse", compliance=compliance, rest_deg=rest_deg)
    rest, K = np.deg2rad(rest_deg), np.diag(1.0 / np.asarray(compliance))
    q0 = r.start_configuration(model, seed)
    r.reset(model, q0)
    G = lambda q: integrable_map(model, K, rest, q)  # noqa: E731
    for q, dq, dx, w, kin, task in _states_on_the_manifold(model, r, seed, rng, G):
        out = r.solve(kin, task)
        assert out.diagnostics["g"] < 1e-9
        step = 1e-6  # [s] along q̇ (not the resolver's step)
        dG = (G(q + step * dq) - G(q - step * dq)) / (2 * step)
        expected = G(q) @ w + dG @ dx
        np.testing.assert_allclose(out.ddq, expected, atol=1e-6 * np.abs(expected).max())


def test_thesis_law_is_G_in_place_of_J_sharp(robot, rng, panda_q0):
    """law="thesis": q̈ = G(w − J̇q̇) (G from integrable_map, J̇q̇ from the model), so the task
    rows hold; on the manifold with q̇ = Gẋ it differs from d/dt(Gẋ), the equilibrium law's
    q̈, by exactly the null-space part (I − GJ)Ġẋ (Ġẋ by central differences of G along q̇;
    resolvers.integrable_inverse module doc)."""
    model = robot
    compliance, rest_deg, seed = _loaded_springs(model, panda_q0)
    thesis = make_resolver("integrable_inverse", compliance=compliance, rest_deg=rest_deg, law="thesis")
    exact = make_resolver("integrable_inverse", compliance=compliance, rest_deg=rest_deg)
    rest, K = np.deg2rad(rest_deg), np.diag(1.0 / np.asarray(compliance))
    q0 = exact.start_configuration(model, seed)
    thesis.reset(model, q0)
    exact.reset(model, q0)
    G = lambda q: integrable_map(model, K, rest, q)  # noqa: E731
    for q, dq, dx, w, kin, task in _states_on_the_manifold(model, exact, seed, rng, G):
        a, b = thesis.solve(kin, task).ddq, exact.solve(kin, task).ddq
        expected = G(q) @ (w - kin.dJdq)
        np.testing.assert_allclose(a, expected, atol=1e-9 * np.abs(expected).max())
        np.testing.assert_allclose(kin.J @ a, w - kin.dJdq, atol=1e-9)
        step = 1e-6
        dG_dx = (G(q + step * dq) - G(q - step * dq)) / (2 * step) @ dx
        missing = dG_dx - G(q) @ (kin.J @ dG_dx)  # (I − GJ) Ġẋ
        np.testing.assert_allclose(b - a, missing, atol=1e-6 * np.abs(b).max())
        np.testing.assert_allclose(kin.J @ missing, 0.0, atol=1e-9)  # a self-motion acceleration
        assert np.abs(missing).max() > 1e-5  # and not zero: far above the differences' error (≈ 1e-9)


def test_thesis_law_drifts_and_recovers_on_the_plant():
    """C = 1e-3 diag(0.5, 0.05, 5): after the first revolution the wrist drifts by ≈ 0.1 rad
    a revolution, alternating, so that the start of the fourth is nearer the first than the
    third's is (the thesis: cyclicity "not kept for the 2nd and 3rd cycle … recovered at the
    next"); tracking within 0.1 mm, no saturation."""
    m = run_scenario("drift_integrable_inverse_thesis_c2_005").metrics
    drift = np.array(m["cycle_drift_rad"])
    assert m["max_err_mm"] <= 0.1 and m["tau_saturated_steps"] == [0, 0, 0]
    assert np.all(np.abs(drift[1:, 2]) > 0.05) and np.all(np.abs(drift[1:, 2]) < 0.2)
    assert np.all(np.sign(drift[1:-1, 2]) != np.sign(drift[2:, 2]))  # alternating
    offset = np.cumsum(drift[:, 2])  # q3 at each next revolution's start, from the first's
    assert abs(offset[2]) < 0.2 * abs(offset[1])


def test_integrable_start_configuration(model):
    default = make_resolver("integrable_inverse")
    assert default.start_configuration(model, Q_START) is Q_START  # rest = the start: no spring torque
    default.reset(model, Q_START)
    np.testing.assert_array_equal(default.rest, Q_START)
    loaded = make_resolver("integrable_inverse", compliance=THESIS_COMPLIANCE, rest_deg=REST_DEG)
    q = loaded.start_configuration(model, Q_START)
    np.testing.assert_allclose(model.task_coordinates(q), model.task_coordinates(Q_START), atol=1e-12)
    energy = ComplianceEnergy(THESIS_COMPLIANCE, np.deg2rad(REST_DEG))
    assert abs(optimality(model, energy, "minors", q)[0][0]) < 1e-9
    assert abs(optimality(model, energy, "minors", Q_START)[0][0]) > 1.0  # the start is off it


def test_integrable_returns_to_the_equilibrium(model):
    """Off the manifold, with the tool held: e obeys ë + kv ė + kp e ≈ 0 (critically
    damped at 20 1/s with the task gains); |g| follows (1 + 20t) e^(−20t) within a factor."""
    resolver = make_resolver("integrable_inverse", compliance=THESIS_COMPLIANCE, rest_deg=REST_DEG)
    q, g, moved = held_still(model, resolver, Q_START.copy(), 0.6)
    for t in (0.05, 0.1, 0.2, 0.3):
        ratio = g[int(round(t / DT))] / g[0] / ((1 + 20 * t) * np.exp(-20 * t))
        assert 0.3 < ratio < 1.1, (t, ratio)
    assert g[-1] < 1e-4 * g[0] and moved < 1e-5


@pytest.mark.parametrize("params, message", [
    ({"compliance": [1e-3, 0.0, 1e-3]}, "compliance must be a list of numbers > 0"),
    ({"compliance": []}, "compliance must be a list of numbers > 0"),
    ({"compliance": "soft"}, "compliance must be a list of numbers > 0"),
    ({"rest_deg": [0.0, 90.0], "compliance": [1e-3, 1e-3, 1e-3]}, "rest_deg must be null or a list of 3 numbers"),
    ({"kp": -1.0}, "kp must be a number >= 0 or null"),
    ({"law": "exact"}, "law must be one of equilibrium, thesis"),
    ({"stiffness": 1.0}, "valid: compliance, rest_deg, kp, kv"),
])
def test_integrable_bad_parameters(params, message):
    with pytest.raises(InvalidParameter, match=message):
        make_resolver("integrable_inverse", **params)


def test_default_compliance_is_the_torque_scaled_one_on_any_arm(task_robot):
    """Without given values each joint's spring yields YIELD_AT_LIMIT under its full torque:
    C_i = 0.1 rad / τ_max,i, on every robot fixture."""
    from puma_redundancy.resolvers.integrable_inverse import YIELD_AT_LIMIT

    energy = make_resolver("integrable_inverse")._energy(task_robot, np.zeros(task_robot.nq))
    np.testing.assert_allclose(energy.K, np.diag(task_robot.tau_max / YIELD_AT_LIMIT), rtol=1e-12)


def test_rest_posture_needs_one_entry_per_joint(model):
    r = make_resolver("integrable_inverse", rest_deg=[0.0, 90.0])
    with pytest.raises(InvalidParameter, match=r"rest_deg must have one entry per joint \(3\), got 2"):
        r.reset(model, Q_START)


def test_compliance_needs_one_entry_per_joint(model):
    r = make_resolver("integrable_inverse", compliance=[1e-3, 1e-3])
    with pytest.raises(InvalidParameter, match=r"compliance must have one entry per joint \(3\), got 2"):
        r.reset(model, Q_START)
    with pytest.raises(InvalidParameter, match=r"one entry per joint \(3\)"):
        r.start_configuration(model, Q_START)


def _loaded_springs(model, panda_q0):
    """(compliance, rest_deg, a seed q) of a loaded-spring test on ``model``: the thesis's
    on the PUMA; on the Panda the shoulder-and-elbow joints stiff, the wrist soft, and the
    rest posture 10–15° off the ready pose."""
    if model.nq == 3:
        return list(THESIS_COMPLIANCE), REST_DEG, Q_START.copy()
    rest = np.rad2deg(panda_q0) + [10.0, -10.0, 15.0, 10.0, -10.0, 10.0, 0.0]
    return [0.5e-3] * 4 + [5e-3] * 3, list(rest), panda_q0.copy()


def test_equilibrium_configuration_on_both_robots(robot, panda_q0):
    """The Newton start: tool where the seed puts it, no unbalanced spring torque; on the
    PUMA the point of Nᵀ∇E = 0 the extended Jacobian's projection finds."""
    compliance, rest_deg, q_seed = _loaded_springs(robot, panda_q0)
    K, rest = np.diag(1.0 / np.asarray(compliance)), np.deg2rad(rest_deg)
    q = equilibrium_configuration(robot, K, rest, q_seed)
    np.testing.assert_allclose(robot.task_coordinates(q), robot.task_coordinates(q_seed), atol=1e-12)
    f, _, torque = equilibrium_terms(robot, K, rest, q)
    J = robot.jacobian(q)
    assert np.linalg.norm(torque - J.T @ f) < 1e-9 * np.linalg.norm(torque)
    assert np.linalg.norm(q - q_seed) > 1e-3  # the seed itself is off the manifold
    if robot.nq == 3:
        np.testing.assert_allclose(q, project_onto_optimality(robot, ComplianceEnergy(compliance, rest), "minors",
                                                              q_seed), atol=1e-10)


def test_integrable_rate_is_exact_on_both_robots(robot, rng, sample_state, panda_q0):
    """With kp = kv = 0 and w = J̇q̇ the law is q̈ = P Ġẋ (P = I − GJ): against central
    differences of G(q) (integrable_map) along q̇, whose error falls as h² (≥ 50× from
    h = 1e-4 to 1e-5) towards the resolver's exact value, which a Richardson extrapolation
    meets to 1e-9; off the manifold as on it."""
    compliance, rest_deg, _ = _loaded_springs(robot, panda_q0)
    K, rest = np.diag(1.0 / np.asarray(compliance)), np.deg2rad(rest_deg)
    r = make_resolver("integrable_inverse", compliance=compliance, rest_deg=rest_deg, kp=0.0, kv=0.0)
    r.reset(robot, rest)
    m = robot.m
    for _ in range(4):
        q, dq = sample_state(robot, rng)
        kin = robot.compute(q, dq)
        ref = Reference(kin.x, np.zeros(m), np.zeros(m))
        ddq = r.solve(kin, TaskCommand(0.0, DT, ref, ref, kin.dJdq.copy(), KP, KV)).ddq
        G, dx = integrable_map(robot, K, rest, q), kin.J @ dq
        P = np.eye(robot.nq) - G @ kin.J

        def rate(h):
            return P @ (integrable_map(robot, K, rest, q + h * dq) - integrable_map(robot, K, rest, q - h * dq)) @ dx / (2 * h)

        def error(ref):
            return np.abs(ref - ddq).max() / np.abs(ddq).max()

        coarse, fine = error(rate(1e-4)), error(rate(1e-5))
        assert fine < coarse / 50, (coarse, fine)
        assert error((4 * rate(1e-4) - rate(2e-4)) / 3) < 1e-9  # Richardson: truncation ~ h⁴


def test_integrable_meets_the_task_rows_on_both_robots(robot, rng, sample_state, panda_q0):
    """J q̈ = w − J̇q̇ at any state, and the self-motion part of q̈ is the law's
    P[Ġẋ − kv P q̇ − kp e] (e from the KKT Newton step), so kp and kv act only there."""
    compliance, rest_deg, _ = _loaded_springs(robot, panda_q0)
    gains = make_resolver("integrable_inverse", compliance=compliance, rest_deg=rest_deg)
    free = make_resolver("integrable_inverse", compliance=compliance, rest_deg=rest_deg, kp=0.0, kv=0.0)
    K, rest = np.diag(1.0 / np.asarray(compliance)), np.deg2rad(rest_deg)
    for r in (gains, free):
        r.reset(robot, rest)
    m, n = robot.m, robot.nq
    for _ in range(4):
        q, dq = sample_state(robot, rng)
        kin = robot.compute(q, dq)
        ref = Reference(kin.x, rng.normal(size=m), rng.normal(size=m))
        task = TaskCommand(0.0, DT, ref, ref, rng.normal(size=m), KP, KV)
        a, b = gains.solve(kin, task).ddq, free.solve(kin, task).ddq
        np.testing.assert_allclose(kin.J @ a, task.w - kin.dJdq, atol=1e-9 * np.abs(task.w - kin.dJdq).max())
        f, A, torque = equilibrium_terms(robot, K, rest, q)
        kkt = np.block([[A, kin.J.T], [kin.J, np.zeros((m, m))]])
        e = -np.linalg.solve(kkt, np.concatenate([kin.J.T @ f - torque, np.zeros(m)]))[:n]
        P = np.eye(n) - integrable_map(robot, K, rest, q) @ kin.J
        expected = P @ (-KV * (P @ dq) - KP * e)
        np.testing.assert_allclose(a - b, expected, atol=1e-9 * np.abs(expected).max())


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
        return n @ ddq, n @ h1.evaluate(q, q).gradient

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


def test_revolution_count_is_a_parameter():
    """Two revolutions of the z-level scenario: two drift rows, and a revolutions figure
    with one curve per revolution, the second's joint path the record's second revolution."""
    r = run_scenario("drift_z_h1", ["trajectory.revolutions=2"])
    drift = r.metrics["cycle_drift_rad"]
    assert r.metrics["steps"] == 8000 and len(drift) == 2
    assert 1e-2 < _worst(drift[0]) and _worst(drift[1]) < 1e-3 * _worst(drift[0])
    plt = pyplot()
    figs = figures(r.record, r.params, plt=plt)
    try:
        assert list(figs) == [*FIGURE_NAMES, REVOLUTIONS_FIGURE]
        wrist = figs[REVOLUTIONS_FIGURE].axes[4]  # q3 over the phase, one line per revolution
        assert len(wrist.get_lines()) == 2
        np.testing.assert_allclose(wrist.get_lines()[1].get_ydata(), np.rad2deg(r.record.q[4000:, 2]))
    finally:
        for fig in figs.values():
            plt.close(fig)


def numpy_integrable_step(J, H, T, K, torque, dq, dJdq, w, kp, kv):
    """The numpy form of integrable_inverse._integrable_step (module doc): q̈ and the tool
    force f = (JJᵀ)⁻¹Jτ with its rate, A and Ȧ, and the two KKT solves."""
    m, n = J.shape
    J_dot = H @ dq
    JdJ = J_dot @ J.T
    Y = np.linalg.solve(J @ J.T, np.column_stack([J @ torque, J_dot @ torque + J @ (K @ dq), JdJ + JdJ.T]))
    f, df = Y[:, 0], Y[:, 1] - Y[:, 2:] @ Y[:, 0]

    def contract(v, H):
        return (v @ H.reshape(len(v), -1)).reshape(H.shape[1:])

    A = K - contract(f, H)
    dA = -contract(df, H) - contract(f, T @ dq)
    kkt = np.block([[A, J.T], [J, np.zeros((m, m))]])
    unbalanced = torque - J.T @ f
    rhs = np.zeros((n + m, 2))
    rhs[n:, 0], rhs[:n, 1] = J @ dq, -unbalanced
    sol = np.linalg.solve(kkt, rhs)
    Gdx, Ldx, e = sol[:n, 0], sol[n:, 0], -sol[:n, 1]
    rhs[:n, 0], rhs[n:, 0] = -(dA @ Gdx + J_dot.T @ Ldx), -(J_dot @ Gdx)
    rhs[:n, 1], rhs[n:, 1] = 0.0, w - dJdq + J_dot @ Gdx
    sol = np.linalg.solve(kkt, rhs)
    return sol[:n, 1] + sol[:n, 0] - kv * (dq - Gdx) - kp * e, f, A, unbalanced


def test_compiled_integrable_step_matches_numpy(robot, rng, sample_state, panda_q0):
    """The compiled law (q̈, f, A, τ − Jᵀf) against its numpy form, off the manifold."""
    from puma_redundancy.numerics.kinematic_derivatives import jacobian_derivatives
    from puma_redundancy.resolvers.integrable_inverse import _integrable_step

    compliance, rest_deg, _ = _loaded_springs(robot, panda_q0)
    K, rest = np.diag(1.0 / np.asarray(compliance)), np.deg2rad(rest_deg)
    m = robot.m
    for _ in range(4):
        q, dq = sample_state(robot, rng)
        kin = robot.compute(q, dq)
        kd = jacobian_derivatives(robot, q)
        args = (kin.J, kd.H, kd.T, K, K @ (q - rest), dq, kin.dJdq, rng.normal(size=m), KP, KV)
        for got, want in zip(_integrable_step(*args), numpy_integrable_step(*args)):
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12 * np.abs(want).max())
