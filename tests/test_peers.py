"""mink_ik and pink_ik: the peers' differential IK as resolvers on the plant.

References: the project's velocity-level minimum-norm inverse J⁺ ẋ⁺ (what both QPs solve
where no limit is active), MuJoCo's own link–obstacle distances (what pink's coal
geometry must reproduce), and the plant's measured limits, torques and clearances."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from puma_redundancy.app.scenarios import resolve_params, robot_model, run_scenario
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.resolvers import make_resolver, peers
from puma_redundancy.resolvers.resolver import Reference, TaskCommand
from puma_redundancy.robot.description import robot_description
from puma_redundancy.robot.plant import OBSTACLE_GEOM

needs_mink = pytest.mark.skipif(peers.mink is None, reason=f"mink not installed: {peers.INSTALL_HINT}")
needs_pink = pytest.mark.skipif(peers.pink is None, reason=f"pin-pink not installed: {peers.INSTALL_HINT}")
PEERS = [pytest.param("mink_ik", marks=needs_mink), pytest.param("pink_ik", marks=needs_pink)]


def _command(kin, dt=1e-3):
    """A task command asking a 0.2 m/s tool velocity along a fixed direction."""
    v = np.linspace(1.0, 2.0, len(kin.x))
    v *= 0.2 / np.linalg.norm(v)
    ref = Reference(kin.x, v, np.zeros_like(v))
    return TaskCommand(0.0, dt, ref, ref, np.zeros_like(v), 400.0, 40.0)


@pytest.mark.parametrize("name", PEERS)
@pytest.mark.parametrize("scenario", ["pinv", "panda_pose_pinv", "ur5_position_axis_pinv"])
def test_away_from_limits_the_peer_solves_the_minimum_norm_velocity(name, scenario):
    """No limit active: q̇⁺ = J⁺ ẋ⁺ (both QPs minimise ‖Δq‖ damped by 1e-12 subject to the
    task), up to the SE(3) logarithm's first-order Jacobian, which departs from the
    identity by ½ |Δx| ≈ dt |ẋ| = 2e-4 of the step."""
    params = resolve_params(scenario, [f"resolver={name}"])
    model = robot_model(params)
    q = np.deg2rad(params["initial"]["q0_deg"])
    resolver = make_resolver(name)
    resolver.reset(model, q)
    kin = model.compute(q, np.zeros_like(q))
    task = _command(kin)
    dx = task.velocity_command(kin.x)
    dq, _ = resolver.solve_velocity(kin, task, dx)
    reference = np.linalg.pinv(kin.J) @ dx
    assert np.linalg.norm(dq - reference) <= 1e-3 * np.linalg.norm(reference)


@pytest.mark.parametrize("name", PEERS)
def test_nominal_circle_tracked_on_the_plant(name):
    r = run_scenario("pinv", [f"resolver={name}", "sim.duration=1.0"])
    m = r.metrics
    assert m["status"] == "ok" and m["max_err_mm"] < 0.05 and sum(m["tau_saturated_steps"]) == 0


@pytest.mark.parametrize("name", PEERS)
def test_joint_limit_circle_defaults_saturate_tuned_hold_every_limit(name):
    """The libraries' default configuration gains (0.95 and 0.5 per step) stop a joint at
    its limit within a step or two: torques far beyond the motors'; the tuned rate holds
    both the range and the torques."""
    tuned = run_scenario("qp_velocity_joint_limits", [f"resolver={name}"]).metrics
    assert tuned["q_limit_violation_rad"] == 0 and sum(tuned["tau_saturated_steps"]) == 0
    assert tuned["max_err_mm"] < 0.1
    defaults = run_scenario("qp_velocity_joint_limits", [f"resolver={name}", "resolver_params.settings=defaults"])
    assert sum(defaults.metrics["tau_saturated_steps"]) > 0


@pytest.mark.parametrize("name", PEERS)
def test_obstacle_circle_tuned_keeps_the_safety_distance(name):
    m = run_scenario("obstacle_pseudo", [f"resolver={name}", "resolver_params.safety_distance=0.04"]).metrics
    assert m["contact_steps"] == 0 and m["min_clearance_mm"] >= 40.0 and m["max_err_mm"] < 0.1


@pytest.mark.parametrize("name", PEERS)
def test_start_outside_the_joint_limits_ends_the_run_with_the_library_refusal(name):
    r = run_scenario("singularity_pinv", [f"resolver={name}"])
    assert r.metrics["status"].startswith("diverged at step 0") and "NoSolutionFound" in r.metrics["status"]


@needs_pink
@pytest.mark.parametrize("robot, obstacle", [("puma560_planar", {"center": [0.35, -0.1], "radius": 0.08}),
                                             ("panda", {"center": [0.45, 0.0, 0.75], "radius": 0.05})])
def test_pink_collision_geometry_measures_the_plant_distances(robot, obstacle):
    """coal's distances on the geometry built for pink = MuJoCo's mj_geomDistance on the
    plant's geoms (capsules vs the cylinder; the Panda's mesh hulls vs a sphere)."""
    import pinocchio as pin

    loaded = robot_description(robot).load()
    mj = peers.peer_spec(loaded, obstacle).compile()
    md = mujoco.MjData(mj)
    model = loaded.model
    rng = np.random.default_rng(3)
    geo = peers.collision_model(model, mj, loaded.link_geoms, loaded.home)
    gdata = pin.GeometryData(geo)
    data = model.createData()
    lo, hi = np.maximum(model.lowerPositionLimit, -np.pi), np.minimum(model.upperPositionLimit, np.pi)
    obs = mj.geom(OBSTACLE_GEOM).id
    fromto = np.zeros(6)
    for q in rng.uniform(lo, hi, (4, model.nq)):
        md.qpos[:] = q
        mujoco.mj_kinematics(mj, md)
        truth = [mujoco.mj_geomDistance(mj, md, mj.geom(g).id, obs, 10.0, fromto) for g in loaded.link_geoms]
        pin.computeDistances(model, data, geo, gdata, q)
        ours = [r.min_distance for r in gdata.distanceResults]
        positive = np.array(truth) > 0  # under penetration the two solvers' depths differ by their tolerances
        assert np.allclose(np.array(ours)[positive], np.array(truth)[positive], atol=1e-6)


@pytest.mark.parametrize("name", ["mink_ik", "pink_ik"])
def test_missing_library_says_how_to_install(name, monkeypatch):
    monkeypatch.setattr(peers, "mink" if name == "mink_ik" else "pink", None)
    with pytest.raises(InvalidParameter, match=r"pip install -e '\.\[peers\]'"):
        make_resolver(name)


@pytest.mark.parametrize("name", PEERS)
@pytest.mark.parametrize("params, message", [({"settings": "best"}, "settings must be one of tuned, defaults"),
                                             ({"limit_rate": 0}, "limit_rate must be a number > 0"),
                                             ({"safety_distance": 0.05, "influence_distance": 0.04},
                                              "influence_distance must be > safety_distance")])
def test_bad_parameters_one_line(name, params, message):
    with pytest.raises(InvalidParameter, match=message):
        make_resolver(name, **params)


@needs_mink
@needs_pink
def test_report_peers_table_shows_the_measured_runs():
    from puma_redundancy.app.report import _peers_table, peer_runs

    rows = peer_runs(scenarios=("obstacle_pseudo",), overrides=["sim.duration=0.3"])
    assert [(r["resolver"], r["settings"]) for r in rows] == [
        ("obstacle_gradient_projection", "–"), ("mink_ik", "defaults"), ("mink_ik", "tuned"),
        ("pink_ik", "defaults"), ("pink_ik", "tuned")]
    table = _peers_table(rows)
    body = [line for line in table if line.startswith("| `obstacle_pseudo`")]
    assert len(body) == len(rows)
    for line, row in zip(body, rows):
        cells = [c.strip() for c in line.strip("|").split("|")]
        m = row["metrics"]
        assert float(cells[3]) == pytest.approx(m["max_err_mm"], rel=5e-3)  # printed to 3 digits
        assert float(cells[6]) == pytest.approx(m["min_clearance_mm"], rel=5e-4)
        assert cells[7] == str(m["contact_steps"])
        assert cells[8] == row["verdict"] and cells[8].split(":")[0] in ("claim holds", "claim does not hold")
        assert len(cells) == 9  # the solve time is the benchmark's (docs/benchmark.md), not the report's


@pytest.mark.parametrize("name", PEERS)
def test_tuned_rates_without_a_velocity_gain_are_refused(name):
    params = resolve_params("pinv", [f"resolver={name}"])
    model = robot_model(params)
    q = np.deg2rad(params["initial"]["q0_deg"])
    resolver = make_resolver(name)
    resolver.reset(model, q)
    kin = model.compute(q, np.zeros_like(q))
    ref = Reference(kin.x, np.zeros_like(kin.x), np.zeros_like(kin.x))
    task = TaskCommand(0.0, 1e-3, ref, ref, np.zeros_like(kin.x), 400.0, 0.0)
    with pytest.raises(InvalidParameter, match="controller.kv = 0"):
        resolver.solve(kin, task)
    explicit = make_resolver(name, limit_rate=10.0, collision_rate=10.0)
    explicit.reset(model, q)
    assert np.allclose(explicit.solve(kin, task).ddq, 0.0, atol=1e-6)  # at rest on the reference
