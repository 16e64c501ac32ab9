"""The extended Jacobian (Baillieul 1985; the thesis, ch. V) at the acceleration level.

Scenario of the closed-loop and integration checks: the PUMA at q0 = (−30°, 100°, −30°)
is off the manifold g = Nᵀ∇h = 0 of h = Σ qᵢ², so the scenario first projects q0 onto
it at fixed tool position (Newton steps on [x(q) − x(q0) ; g(q)] = 0,
:func:`project_onto_optimality`), then traces a 4 s circle of radius 0.1 m centred at
x(q0) − [0.1, 0] (it starts at the tool) with the project's gains kp = 400, kv = 40.
"""

import numpy as np
import pinocchio as pin
import pytest

from puma_redundancy.criteria import make_criterion
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.control.loop import run
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.robot.plant import Plant
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.resolvers.extended_jacobian import (
    COND_MAX,
    extended_terms,
    optimality,
    project_onto_optimality,
    solve_or_lstsq,
)
from puma_redundancy.control.trajectory import Reference, TrapezoidalCircle
from puma_redundancy.robot import puma560 as P

METHODS = ("split", "minors")
Q0 = np.deg2rad([-30.0, 100.0, -30.0])
KP, KV, DT = 400.0, 40.0, 1e-3
RADIUS = 0.1


@pytest.fixture(scope="module")
def puma():
    return RobotModel.planar_puma()


@pytest.fixture(scope="module")
def crit(puma):
    return make_criterion("joint_position_norm", puma)


def random_states(n_states=5, seed=3):
    rng = np.random.default_rng(seed)
    q = Q0 + rng.uniform(-np.pi / 4, np.pi / 4, size=(n_states, 3))
    return q, rng.normal(scale=1.0, size=(n_states, 3))


def circle(puma):
    x0 = puma.task_coordinates(Q0)
    return TrapezoidalCircle(center=(x0[0] - RADIUS, x0[1]), radius=RADIUS, period=4.0, accel_time=1.0)


def task_command(t, ref, ref_next, kin, kp=KP, kv=KV):
    w = ref.ddx + kv * (ref.dx - kin.J @ kin.dq) + kp * (ref.x - kin.x)
    return TaskCommand(t, DT, ref, ref_next, w, kp, kv)


def integrate(puma, resolver, traj, q, duration, dt=DT):
    """Kinematic integration (semi-implicit Euler) of the resolver's q̈ under the task law,
    no dynamics: what the resolver alone does to q. Returns q, q̇ and |g| per step."""
    resolver.reset(puma, q)
    dq = np.zeros_like(q)
    g = []
    for k in range(int(round(duration / dt))):
        t = k * dt
        kin = puma.compute(q, dq)
        out = resolver.solve(kin, task_command(t, traj(t), traj(t + dt), kin))
        g.append(out.diagnostics["g"])
        dq = dq + dt * out.ddq
        q = q + dt * dq
    return q, dq, np.array(g)


# -- derivatives ---------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_dg_dq_matches_finite_differences(puma, crit, method):
    step = 1e-6  # [rad]: central-difference error ~ step² + ε_mach/step ≈ 1e-10 relative
    for q in random_states()[0]:
        G = optimality(puma, crit, method, q)[1]
        g = lambda qq: optimality(puma, crit, method, qq)[0]  # noqa: E731
        fd = np.column_stack([(g(q + step * e) - g(q - step * e)) / (2 * step) for e in np.eye(3)])
        np.testing.assert_allclose(G, fd, atol=1e-7 * np.abs(fd).max())


@pytest.mark.parametrize("method", METHODS)
def test_dJe_dq_matches_derivative_along_path(puma, crit, method):
    """J̇_e q̇ against d/dt J_e(q + t q̇) q̇ (central difference, a step other than the
    resolver's), and its g row against d²/dt² g(q + t q̇), which uses g only."""
    # time steps [s] (|q̇| ~ 1.7 rad/s): first difference, error ~ eps² (1e-11) + ε_mach/eps (3e-11);
    # second difference, error ~ eps2² (1e-8) + ε_mach/eps2² (1e-8)
    eps, eps2 = 3e-6, 1e-4
    for q, dq in zip(*random_states()):
        terms = extended_terms(puma, crit, method, puma.compute(q, dq))

        def Je(qq):
            return np.vstack([puma.jacobian(qq), optimality(puma, crit, method, qq)[1]])

        fd = (Je(q + eps * dq) - Je(q - eps * dq)) @ dq / (2 * eps)
        np.testing.assert_allclose(terms.dJe_dq, fd, atol=1e-6 * np.abs(fd).max())
        g = [optimality(puma, crit, method, q + s * dq)[0] for s in (-eps2, 0.0, eps2)]
        np.testing.assert_allclose(terms.dJe_dq[2:], (g[0] - 2 * g[1] + g[2]) / eps2**2,
                                   atol=1e-5 * np.abs(terms.dJe_dq).max())


# -- the acceleration law ----------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("gains", [(None, None), (100.0, 20.0)])
def test_resolver_meets_task_and_optimality_rows(puma, crit, method, gains):
    resolver = make_resolver(f"extended_jacobian_{method}", kp_g=gains[0], kv_g=gains[1])
    kp_g, kv_g = (KP, KV) if gains[0] is None else gains
    resolver.reset(puma, Q0)
    rng = np.random.default_rng(5)
    for q, dq in zip(*random_states()):
        kin = puma.compute(q, dq)
        ref = Reference(kin.x + rng.normal(scale=0.01, size=2), rng.normal(size=2), rng.normal(size=2))
        task = task_command(0.0, ref, ref, kin)
        out = resolver.solve(kin, task)
        t = extended_terms(puma, crit, method, kin)
        assert out.diagnostics["lstsq"] == 0.0 and out.diagnostics["cond_Je"] < COND_MAX
        np.testing.assert_allclose(kin.J @ out.ddq, task.w - kin.dJdq, atol=1e-9)
        ddg_d = -kv_g * (t.G @ dq) - kp_g * t.g
        np.testing.assert_allclose(t.G @ out.ddq + t.dJe_dq[2:], ddg_d,
                                   atol=1e-9 * max(1.0, np.abs(ddg_d).max()))
        assert out.diagnostics["h"] == pytest.approx(q @ q)
        assert out.diagnostics["g"] == pytest.approx(np.linalg.norm(t.g))


@pytest.mark.parametrize("method", METHODS)
def test_projection_lands_on_manifold_at_fixed_tool(puma, crit, method):
    q = project_onto_optimality(puma, crit, method, Q0)
    np.testing.assert_allclose(puma.task_coordinates(q), puma.task_coordinates(Q0), atol=1e-12)
    assert abs(optimality(puma, crit, method, q)[0][0]) < 1e-12
    assert abs(optimality(puma, crit, method, Q0)[0][0]) > 0.1  # q0 itself is off it


def test_both_bases_define_the_same_manifold(puma, crit):
    q_split = project_onto_optimality(puma, crit, "split", Q0)
    q_minors = project_onto_optimality(puma, crit, "minors", Q0)
    np.testing.assert_allclose(q_split, q_minors, atol=1e-10)


@pytest.mark.parametrize("method", METHODS)
def test_off_manifold_start_converges(puma, method):
    """From q0 (off g = 0) with the tool held still, g follows g̈ + kv ġ + kp g = 0:
    critically damped, |g(t)| = |g0| (1 + 20 t) e^(−20 t) for kp = 400, kv = 40."""
    x0 = puma.task_coordinates(Q0)
    hold = lambda t: Reference(x0, np.zeros(2), np.zeros(2))  # noqa: E731
    duration = 0.6
    q, dq, g = integrate(puma, make_resolver(f"extended_jacobian_{method}"), hold, Q0.copy(), duration)
    t = np.arange(len(g)) * DT
    # Euler at dt = 1e-3 s against a rate of 20 1/s: a few per cent of g0 at most
    np.testing.assert_allclose(g, g[0] * (1 + 20 * t) * np.exp(-20 * t), atol=0.03 * g[0])
    assert g[-1] < 2e-4 * g[0]
    np.testing.assert_allclose(puma.task_coordinates(q), x0, atol=1e-5)


@pytest.mark.parametrize("method", METHODS)
def test_bad_parameters(method):
    name = f"extended_jacobian_{method}"
    with pytest.raises(InvalidParameter, match="criterion of q"):
        make_resolver(name, criterion="joint_velocity_norm")
    with pytest.raises(InvalidParameter, match="unknown criterion 'nope'; valid:"):
        make_resolver(name, criterion="nope")
    for bad in (-1.0, np.inf, "fast"):
        with pytest.raises(InvalidParameter, match=r"kv_g must be a number >= 0, got .* \(or None"):
            make_resolver(name, kv_g=bad)
    with pytest.raises(InvalidParameter, match="valid: criterion, kp_g, kv_g"):
        make_resolver(name, alpha=1.0)


def test_singular_jacobian_does_not_crash(puma):
    """At a true singularity (all links collinear: q2 = atan2(d4, a3), q2 + q3 = 90°) J_e has
    rank 2: the minors resolver falls back to least squares and says so; the split one
    (whose J_a is singular there too) returns a finite q̈ or NaN, never raises."""
    q2 = np.arctan2(P.D4, P.A3)
    q = np.array([0.0, q2, np.pi / 2 - q2])
    kin = puma.compute(q, np.array([0.1, -0.2, 0.3]))
    assert np.linalg.svd(kin.J, compute_uv=False)[-1] < 1e-12
    ref = Reference(kin.x, np.zeros(2), np.zeros(2))
    resolver = make_resolver("extended_jacobian_minors")
    resolver.reset(puma, q)
    out = resolver.solve(kin, task_command(0.0, ref, ref, kin))
    assert out.diagnostics["lstsq"] == 1.0 and out.diagnostics["cond_Je"] >= COND_MAX
    assert np.all(np.isfinite(out.ddq))
    resolver = make_resolver("extended_jacobian_split")
    resolver.reset(puma, q)
    out = resolver.solve(kin, task_command(0.0, ref, ref, kin))
    assert np.all(np.isfinite(out.ddq)) or np.all(np.isnan(out.ddq))


# -- closed loop and repeatability --------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_circle_on_the_plant(puma, crit, method):
    """Tracking error from MuJoCo's tool site ≤ 0.1 mm, and the arm stays on g = 0: at every
    0.1 s its configuration is within 1e-5 rad of the manifold point of its own tool
    position (1e-5 rad: the order of the 5 µm tracking error over the 0.9 m arm)."""
    q_start = project_onto_optimality(puma, crit, method, Q0)
    rec = run(puma, Plant(None), make_resolver(f"extended_jacobian_{method}"), circle(puma), q_start,
              kp=KP, kv=KV, dt=DT)
    assert rec.status == "ok"
    err = np.linalg.norm(rec.x - rec.xd, axis=1).max()
    print(f"{method}: max tracking error {err * 1e3:.4f} mm, max |g| {rec.diagnostics['g'].max():.2e}, "
          f"max cond(J_e) {rec.diagnostics['cond_Je'].max():.0f}, max |tau| {np.abs(rec.tau_cmd).max(0)}")
    assert err <= 1e-4
    assert not rec.diagnostics["lstsq"].any()
    for q in list(rec.q[::100]) + [rec.q_end]:
        q_star = project_onto_optimality(puma, crit, method, q, puma.task_coordinates(q))
        assert np.linalg.norm(q - q_star) < 1e-5


def test_integrated_circle_returns_to_start(puma, crit):
    """Repeatability: integrating q̈ around the closed circle brings q back to its start.
    What is left is the Euler integration error, first order in dt (halving dt halves
    it), so it vanishes with dt; a non-repeatable scheme keeps a drift as dt → 0."""
    q_start = project_onto_optimality(puma, crit, "split", Q0)
    drift = {}
    for dt in (2e-3, 1e-3):
        q, dq, _ = integrate(puma, make_resolver("extended_jacobian_split"), circle(puma), q_start, 4.0, dt)
        drift[dt] = np.linalg.norm(q - q_start)
    print(f"return error: {drift[2e-3]:.2e} rad at dt = 2 ms, {drift[1e-3]:.2e} rad at dt = 1 ms")
    assert drift[1e-3] < 1e-4
    assert drift[2e-3] / drift[1e-3] == pytest.approx(2.0, rel=0.1)



# -- both robots: the exact derivatives against finite differences ---------------------
#: The 4-joint Panda's active joints: a 3-D position task with one degree of redundancy
#: (n = m + 1, both bases) whose first three columns (the split's J_a) stay invertible.
PANDA4_JOINTS = (1, 2, 4, 5)
PUMA_CRITERIA = ("joint_position_norm", "joint_limits_h1", "joint_limits_h2", "joint_limits_h3",
                 "manipulability", "trace_criterion", "minors_product")
PANDA_CRITERIA = ("joint_position_norm", "joint_limits_h1", "joint_limits_h2", "manipulability", "trace_criterion")
CASES = ([("puma", method, name) for method in METHODS for name in PUMA_CRITERIA]
         + [("panda4", method, name) for method in METHODS for name in PANDA_CRITERIA]
         + [("panda_xz", "split", name) for name in ("joint_position_norm", "joint_limits_h1")])


@pytest.fixture(scope="module")
def panda4(_panda_arm_model, panda_q0):
    locked = [_panda_arm_model.getJointId(f"panda_joint{i}") for i in range(1, 8) if i not in PANDA4_JOINTS]
    return RobotModel(pin.buildReducedModel(_panda_arm_model, locked, panda_q0), "panda_hand_tcp", (0, 1, 2))


@pytest.fixture(scope="module")
def panda_xz(_panda_arm_model):
    """The 7-joint Panda with an x–z task: m = 2, r = 5 (split only)."""
    return RobotModel(pin.Model(_panda_arm_model), "panda_hand_tcp", (0, 2))


@pytest.mark.parametrize("robot_name, method, name", CASES)
def test_dg_dq_on_both_robots(request, rng, sample_state, robot_name, method, name):
    """∂g/∂q against central differences of g (step 1e-6: error ~ 1e-10 relative)."""
    model = request.getfixturevalue(robot_name)
    crit = make_criterion(name, model)
    step = 1e-6
    for _ in range(4):
        q = sample_state(model, rng)[0]
        G = optimality(model, crit, method, q)[1]
        g = lambda qq: optimality(model, crit, method, qq)[0]  # noqa: E731
        fd = np.stack([(g(q + step * e) - g(q - step * e)) / (2 * step) for e in np.eye(model.nq)], axis=-1)
        np.testing.assert_allclose(G, fd, atol=1e-7 * np.abs(fd).max())


@pytest.mark.parametrize("robot_name, method, name", CASES)
def test_rate_of_dg_dq_on_both_robots(request, rng, sample_state, robot_name, method, name):
    """The exact (d/dt ∂g/∂q) q̇ of extended_terms against a Richardson-extrapolated central
    difference of ∂g/∂q along q̇ (the rate's own definition); ġ = ∂g/∂q q̇; 0 at rest."""
    model = request.getfixturevalue(robot_name)
    crit = make_criterion(name, model)
    m = model.m
    for _ in range(4):
        q, dq = sample_state(model, rng)
        terms = extended_terms(model, crit, method, model.compute(q, dq))
        rest = extended_terms(model, crit, method, model.compute(q, np.zeros_like(q)))
        assert np.all(rest.dJe_dq[m:] == 0.0)

        def dG(step):
            Gp = optimality(model, crit, method, q + step * dq)[1]
            Gm = optimality(model, crit, method, q - step * dq)[1]
            return (Gp - Gm) @ dq / (2 * step)

        ref = (4 * dG(1e-4) - dG(2e-4)) / 3
        np.testing.assert_allclose(terms.dJe_dq[m:], ref, rtol=1e-8, atol=1e-9 * max(1.0, np.abs(ref).max()))
        g, G = optimality(model, crit, method, q)
        np.testing.assert_allclose(terms.g, g, rtol=1e-13, atol=1e-15 * np.abs(G).max())
        np.testing.assert_allclose(terms.G, G, rtol=1e-12, atol=1e-13 * np.abs(G).max())
        np.testing.assert_allclose(terms.Je, np.concatenate([model.jacobian(q), G]), rtol=1e-12,
                                   atol=1e-13 * np.abs(terms.Je).max())


@pytest.mark.parametrize("method", METHODS)
def test_resolver_rows_on_the_four_joint_panda(panda4, method):
    """n = m + 1 with a 3-D task: the resolver meets its task rows and g rows exactly."""
    resolver = make_resolver(f"extended_jacobian_{method}", criterion="joint_limits_h1")
    q0 = (panda4.q_min + panda4.q_max) / 2
    resolver.reset(panda4, q0)
    rng = np.random.default_rng(4)
    for _ in range(3):
        q, dq = q0 + rng.uniform(-0.4, 0.4, 4), rng.normal(scale=0.5, size=4)
        kin = panda4.compute(q, dq)
        ref = Reference(kin.x + rng.normal(scale=0.01, size=3), rng.normal(size=3), rng.normal(size=3))
        task = task_command(0.0, ref, ref, kin)
        out = resolver.solve(kin, task)
        t = extended_terms(panda4, resolver.criterion, method, kin)
        assert t.Je.shape == (4, 4) and out.diagnostics["lstsq"] == 0.0
        np.testing.assert_allclose(kin.J @ out.ddq, task.w - kin.dJdq, atol=1e-9 * np.abs(task.w - kin.dJdq).max())
        ddg_d = -KV * (t.G @ dq) - KP * t.g
        np.testing.assert_allclose(t.G @ out.ddq + t.dJe_dq[3:], ddg_d, atol=1e-9 * max(1.0, np.abs(ddg_d).max()))


# -- the solve -------------------------------------------------------------------------
def test_solve_matches_lapack():
    """The SVD solve against np.linalg.solve and np.linalg.cond where cond < COND_MAX, and
    against np.linalg.lstsq (rcond = 1/COND_MAX) beyond it."""
    rng = np.random.default_rng(2)
    for n in (3, 4, 7):
        for log_cond in (0.0, 3.0, 8.0, 11.0, 14.0):
            U, _, Vt = np.linalg.svd(rng.normal(size=(n, n)))
            s = np.logspace(0, -log_cond, n) * 10.0 ** rng.uniform(-2, 2)
            A, b = (U * s) @ Vt, rng.normal(size=n)
            ddq, cond, fallback = solve_or_lstsq(A, b)
            assert cond == pytest.approx(np.linalg.cond(A), rel=1e-9)
            assert fallback == (log_cond > 10)
            if fallback:
                ref = np.linalg.lstsq(A, b, rcond=1.0 / COND_MAX)[0]
                np.testing.assert_allclose(ddq, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())
                assert np.abs(A @ ddq - b).max() > 1e-6  # the dropped direction is not met
            else:
                ref = np.linalg.solve(A, b)
                np.testing.assert_allclose(ddq, ref, rtol=0, atol=1e-15 * 10**log_cond * np.abs(ref).max() * n)


def test_condition_threshold_at_cond_max(puma):
    """A J_e just below / above COND_MAX: the fallback switches there, cond is exact."""
    for target, lstsq in ((0.5 * COND_MAX, False), (2.0 * COND_MAX, True)):
        Je = np.diag([1.0, 1.0, 1.0 / target])
        ddq, cond, fallback = solve_or_lstsq(Je, np.array([1.0, 2.0, 3.0]))
        assert fallback == lstsq
        assert cond == pytest.approx(target, rel=1e-12)
        np.testing.assert_allclose(ddq, [1.0, 2.0, 0.0 if lstsq else 3.0 * target], rtol=1e-12)


def test_non_finite_terms_give_nan():
    Je = np.eye(3)
    for A, b in ((Je, np.array([1.0, np.nan, 0.0])), (np.diag([1.0, np.inf, 1.0]), np.ones(3))):
        ddq, cond, fallback = solve_or_lstsq(A, b)
        assert np.all(np.isnan(ddq)) and cond == np.inf and not fallback
    ddq, cond, fallback = solve_or_lstsq(np.zeros((3, 3)), np.ones(3))
    assert cond == np.inf and fallback and np.all(ddq == 0.0)


def test_general_path_on_a_seven_joint_arm(panda_xz, panda_q0):
    """The Panda (n = 7) with an x–z task: m = 2, r = 5 (its 3-D task has no column split,
    the first three axes meet at the shoulder); the split resolver meets its task rows and
    g rows exactly."""
    arm = panda_xz
    resolver = make_resolver("extended_jacobian_split")
    resolver.reset(arm, panda_q0)
    rng = np.random.default_rng(8)
    q, dq = panda_q0 + np.array([0.3, 0.6, -0.4, 0.2, 0.3, -0.2, 0.1]), rng.normal(scale=0.5, size=7)
    kin = arm.compute(q, dq)
    ref = Reference(kin.x + rng.normal(scale=0.01, size=2), rng.normal(size=2), rng.normal(size=2))
    w = ref.ddx + KV * (ref.dx - kin.J @ dq) + KP * (ref.x - kin.x)
    out = resolver.solve(kin, TaskCommand(0.0, DT, ref, ref, w, KP, KV))
    t = extended_terms(arm, resolver.criterion, "split", kin)
    assert t.Je.shape == (7, 7) and out.diagnostics["lstsq"] == 0.0
    np.testing.assert_allclose(kin.J @ out.ddq, w - kin.dJdq, atol=1e-9 * np.abs(w - kin.dJdq).max())
    ddg_d = -KV * (t.G @ dq) - KP * t.g
    np.testing.assert_allclose(t.G @ out.ddq + t.dJe_dq[2:], ddg_d, atol=1e-9 * np.abs(ddg_d).max())


# -- the compiled step against its numpy form ------------------------------------------
def numpy_extended_terms(model, criterion, method, kin):
    """The numpy form of the terms of extended_jacobian._extended_step (module doc):
    g = Nᵀ∇h, ∂g/∂q = Nᵀ Hess h + ∇hᵀ ∂N/∂q, J_e = [J ; ∂g/∂q] and
    J̇_e q̇ = [J̇q̇ ; 2 Ṅᵀ(Hess h q̇) + Nᵀ(d/dt Hess h) q̇ + N̈ᵀ∇h]."""
    from puma_redundancy.numerics.kinematic_derivatives import jacobian_derivatives
    from puma_redundancy.numerics.nullspace import NULL_SPACE_METHODS

    q, dq, J = kin.q, kin.dq, kin.J
    kd = jacobian_derivatives(model, q)
    ns = NULL_SPACE_METHODS[method](J, kd.H, kd.H @ dq, kd.T @ dq @ dq)
    d = criterion.evaluate(q, dq, order=2, along=dq)
    n, r = ns.N.shape
    G = ns.N.T @ d.hessian + (d.gradient @ ns.dN.reshape(n, r * n)).reshape(r, n)
    dGdq = 2.0 * ns.N_dot.T @ (d.hessian @ dq) + ns.N.T @ (d.hessian_rate @ dq) + ns.N_ddot.T @ d.gradient
    return ns.N.T @ d.gradient, G, np.concatenate([J, G]), np.concatenate([kin.dJdq, dGdq])


@pytest.mark.parametrize("robot_name, method, name", CASES)
def test_compiled_step_matches_numpy(request, rng, sample_state, robot_name, method, name):
    """extended_terms and the resolver's q̈ (compiled) against the numpy terms and the
    LAPACK solve of solve_or_lstsq."""
    model = request.getfixturevalue(robot_name)
    resolver = make_resolver(f"extended_jacobian_{method}", criterion=name)
    resolver.reset(model, sample_state(model, rng)[0])
    for _ in range(4):
        q, dq = sample_state(model, rng)
        kin = model.compute(q, dq)
        ref = Reference(kin.x + rng.normal(scale=0.01, size=model.m), rng.normal(size=model.m),
                        rng.normal(size=model.m))
        task = task_command(0.0, ref, ref, kin)
        g, G, Je, dJe = numpy_extended_terms(model, resolver.criterion, method, kin)
        t = extended_terms(model, resolver.criterion, method, kin)
        for got, want in ((t.g, g), (t.G, G), (t.Je, Je), (t.dJe_dq, dJe)):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
        ddg = -KV * (G @ dq) - KP * g
        want, cond, fallback = solve_or_lstsq(Je, np.concatenate([task.w, ddg]) - dJe)
        out = resolver.solve(kin, task)
        np.testing.assert_allclose(out.ddq, want, rtol=1e-10, atol=1e-12 * cond * np.abs(want).max())
        assert out.diagnostics["cond_Je"] == pytest.approx(cond, rel=1e-6)
        assert out.diagnostics["lstsq"] == float(fallback)


def test_compiled_solve_matches_lapack():
    """The compiled solve of _extended_step with its guard (r = 0: J_e = J) against the
    LAPACK SVD of solve_or_lstsq, below and beyond COND_MAX; it leaves to LAPACK only a
    singular value within GUARD_BAND of the threshold."""
    from puma_redundancy.resolvers.extended_jacobian import GUARD_BAND, _extended_step

    rng = np.random.default_rng(5)
    for n in (3, 4, 7):
        empty = np.zeros((n, 0))
        for log_cond in (0.0, 3.0, 8.0, 11.0, 14.0):
            U, _, Vt = np.linalg.svd(rng.normal(size=(n, n)))
            s = np.logspace(0, -log_cond, n) * 10.0 ** rng.uniform(-2, 2)
            A, b = (U * s) @ Vt, rng.normal(size=n)
            out, cond, status, _ = _extended_step(A, np.zeros(n), empty, np.zeros((0, n)), empty, empty,
                                                  np.zeros(n), np.zeros((n, n)), np.zeros((n, n)), np.zeros(n),
                                                  b, 0.0, 0.0, COND_MAX, GUARD_BAND)
            ddq = out[n + 1]
            want, want_cond, fallback = solve_or_lstsq(A, b)
            assert status == int(fallback)
            assert cond == pytest.approx(want_cond, rel=1e-9 if log_cond < 8 else 1e-1)
            tol = 1e-6 if fallback else 1e-15 * 10**log_cond * n
            np.testing.assert_allclose(ddq, want, rtol=1e-6 if fallback else 0, atol=tol * np.abs(want).max())
    threshold = 1.0 / COND_MAX  # a singular value on the threshold: LAPACK's call
    A = np.diag([1.0, 1.0, threshold])
    assert _extended_step(A, np.zeros(3), np.zeros((3, 0)), np.zeros((0, 3)), np.zeros((3, 0)),
                          np.zeros((3, 0)), np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3),
                          np.ones(3), 0.0, 0.0, COND_MAX, GUARD_BAND)[2] == 2
