"""3-D obstacles: the plant's shapes, the controller's collision distances (coal) against
MuJoCo's ``mj_geomDistance``, their gradients and curvatures against finite differences,
the obstacle resolvers on the Panda, and the refusals of bad obstacles."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from puma_redundancy.app.scenarios import resolve_params, run_scenario, simulate
from puma_redundancy.criteria.obstacle_penalty import SAFETY_DISTANCE, ClearancePenalty, obstacle_distance
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.numerics import collision
from puma_redundancy.numerics.collision import CollisionDistance
from puma_redundancy.numerics.distance import ArmLinks, CapsuleDistance
from puma_redundancy.resolvers import make_resolver
from puma_redundancy.robot.description import random_states, robot_description
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.robot.plant import Obstacle, Plant

ROOT = Path(__file__).resolve().parents[1]
ARM4 = str(ROOT / "examples" / "robots" / "arm4.xml")
ROBOTS = ("panda", ARM4)
#: One obstacle of each shape, placed where random configurations of both arms reach it
#: (some states penetrate: the signed distances are compared there too).
SHAPES = {
    "sphere": Obstacle((0.4, 0.1, 0.5), 0.08),
    "capsule": Obstacle((0.3, 0.0, 0.4), 0.05, "capsule", (0.1,), (0.9, 0.3, 0.1, 0.2)),
    "cylinder": Obstacle((0.3, 0.0, 0.45), 0.06, "cylinder", (0.08,), (0.9, 0.3, 0.1, 0.2)),
    "box": Obstacle((0.35, 0.2, 0.3), 0.0, "box", (0.05, 0.08, 0.1), (0.8, 0.1, 0.4, 0.3)),
}
#: clearances above this [m] have a unique witness away from contact: the derivative checks
MARGIN = 1e-3


def _distance(robot, shape):
    loaded = robot_description(robot).load()
    return loaded, CollisionDistance(loaded.model, loaded, SHAPES[shape])


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_coal_matches_mujoco_on_the_same_shapes(robot, shape):
    loaded, distance = _distance(robot, shape)
    plant = Plant(SHAPES[shape], robot=loaded)
    worst, penetrating = 0.0, 0
    for q in random_states(loaded, 20, 1)[0]:
        plant.reset(q)
        truth = plant.clearances()
        worst = max(worst, float(np.max(np.abs(distance(q, order=0).value - truth))))
        penetrating += int(np.any(truth < 0))
    assert worst <= 1e-6
    assert penetrating > 0  # the signed (penetration) side is compared too


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("shape", ["sphere", "box"])
def test_gradient_and_curvature_against_finite_differences(robot, shape):
    loaded, distance = _distance(robot, shape)
    h, s = 1e-6, 1e-4
    for q, dq in zip(*random_states(loaded, 8, 2)):
        c = distance(q, dq, 1)
        far = c.value > MARGIN
        fd = np.array([(distance(q + h * e, order=0).value - distance(q - h * e, order=0).value) / (2 * h)
                       for e in np.eye(len(q))]).T
        np.testing.assert_allclose(c.gradient[far], fd[far], rtol=0, atol=1e-8)
        # q̇ᵀ Hess c q̇ against the second difference of c itself along q̇
        v = [distance(q + k * s * dq, order=0).value for k in (-1, 0, 1)]
        second = (v[0] - 2 * v[1] + v[2]) / s**2
        np.testing.assert_allclose(c.curvature[far], second[far], rtol=0, atol=1e-5)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("shape", ["sphere", "box"])
def test_the_nearest_link_is_the_smallest_clearance(robot, shape):
    """nearest() (coal's nearest pair, one distance read) names the link of the smallest
    clearance and gives that clearance (to coal's round-off under penetration, where EPA's
    last bits vary between two queries of one state), after any other query."""
    loaded, distance = _distance(robot, shape)
    states = random_states(loaded, 8, 5)[0]
    for q, other in zip(states, states[::-1]):
        distance(other, order=0)
        value = distance(q, order=0).value
        distance(other, order=0)
        k, clearance = distance.nearest(q)
        assert k == int(value.argmin()) and clearance == pytest.approx(value.min(), rel=0, abs=1e-15)


def test_the_nearest_of_no_finite_clearance(monkeypatch):
    """Where coal finds no clearance below +inf it returns the number of pairs: nearest()
    then names the first NaN clearance (a NaN is not hidden), else the first link at +inf."""
    loaded, distance = _distance("panda", "sphere")
    monkeypatch.setattr(collision.pin, "computeDistances", lambda geometry, data: len(geometry.collisionPairs))
    for r in distance.results:
        r.min_distance = np.inf
    q = np.zeros(loaded.model.nq)
    assert distance.nearest(q) == (0, np.inf)
    distance.results[3].min_distance = np.nan
    k, clearance = distance.nearest(q)
    assert k == 3 and np.isnan(clearance)


def test_rotated_box_is_the_box_of_swapped_extents():
    """The plant places the orientation: a box turned 90° about z is the box of its x and
    y half-extents swapped."""
    loaded = robot_description(ARM4).load()
    turned = Plant(Obstacle((0.3, 0.1, 0.4), 0.0, "box", (0.05, 0.1, 0.03), (np.sqrt(0.5), 0, 0, np.sqrt(0.5))),
                   robot=loaded)
    swapped = Plant(Obstacle((0.3, 0.1, 0.4), 0.0, "box", (0.1, 0.05, 0.03)), robot=loaded)
    for q in random_states(loaded, 5, 3)[0]:
        turned.reset(q)
        swapped.reset(q)
        np.testing.assert_allclose(turned.clearances(), swapped.clearances(), rtol=0, atol=1e-12)


def test_planar_capsule_distance_is_the_plants():
    model = RobotModel.planar_puma()
    obstacle = Obstacle((0.35, -0.1), 0.08)
    distance = CapsuleDistance(ArmLinks(model), obstacle.center, obstacle.radius)
    plant = Plant(obstacle)
    for q in np.deg2rad([[-30, 100, -30], [-10, 60, 20], [-50, 120, -60]]):
        plant.reset(q)
        np.testing.assert_allclose(distance(q, order=0).value, plant.clearances(), rtol=0, atol=1e-9)


def test_clearance_penalty_gradient_against_finite_differences():
    loaded = robot_description("panda").load()
    model = RobotModel(loaded.model, loaded.tool_frame, (0, 1, 2))
    obstacle = {"center": [0.4, 0.1, 0.5], "radius": 0.08}
    h_of = ClearancePenalty(obstacle_distance(model, obstacle, "panda"), "bounded_external", SAFETY_DISTANCE)
    checked = 0
    for q in random_states(loaded, 60, 4)[0]:
        ev = h_of.evaluate(q)
        if ev.value == 0.0 or ev.clearance.min() < MARGIN:
            continue
        fd = np.array([(h_of.evaluate(q + 1e-6 * e).value - h_of.evaluate(q - 1e-6 * e).value) / 2e-6
                       for e in np.eye(len(q))])
        np.testing.assert_allclose(ev.gradient, fd, rtol=1e-6, atol=1e-9)
        checked += 1
    assert checked >= 2


def test_clearance_penalty_is_zero_with_its_slope_beyond_its_reach():
    loaded = robot_description("panda").load()
    model = RobotModel(loaded.model, loaded.tool_frame, (0, 1, 2))
    distance = obstacle_distance(model, {"center": [0.4, 0.1, 0.5], "radius": 0.08}, "panda")
    band = 0.03
    for penalty, reach in (("bounded_external", SAFETY_DISTANCE + band), ("external", SAFETY_DISTANCE)):
        h_of = ClearancePenalty(distance, penalty, SAFETY_DISTANCE, band=band)
        np.testing.assert_allclose(h_of.reach, reach, rtol=1e-12)
        L = distance.links
        for c, acting in ((reach + 1e-9, False), (reach - 1e-6, True)):
            # the links evaluate sums are those where the penalty's own law acts
            assert h_of._within_reach([c] * L) == (list(range(L)) if acting else [])
            u = (c + h_of.offset) / h_of.safety_radius
            P, dP, _ = h_of.penalty_function(1.0 - u * u)
            assert np.all((dP != 0.0) == acting) and np.all((P > 0.0) == acting)
        assert h_of._within_reach([np.nan] + [reach + 1e-9] * (L - 1)) == [0]  # a NaN's link is summed
    assert np.all(ClearancePenalty(distance, "internal", SAFETY_DISTANCE).reach == np.inf)


# -- the Panda avoiding a sphere at its elbow -------------------------------------------------

AVOIDERS = ("gradient_projection", "task_priority", "damper_qp")


@pytest.fixture(scope="module")
def panda_runs():
    return {name: run_scenario(f"panda_position_obstacle_{name}").metrics for name in ("pinv", *AVOIDERS)}


def test_the_pseudo_inverse_hits_the_sphere(panda_runs):
    m = panda_runs["pinv"]
    assert m["contact_steps"] > 0 and m["min_clearance_mm"] < SAFETY_DISTANCE * 1e3


@pytest.mark.parametrize("name", AVOIDERS)
def test_the_avoiders_keep_the_safety_distance_and_the_task(panda_runs, name):
    m = panda_runs[name]
    assert m["status"] == "ok"
    assert m["contact_steps"] == 0
    assert m["min_clearance_mm"] >= SAFETY_DISTANCE * 1e3
    assert m["max_pos_err_mm"] <= 0.1
    assert not any(m["tau_saturated_steps"])


def test_the_scenario_starts_clear_and_tells_the_resolver_the_robot():
    p = resolve_params("panda_position_obstacle_damper_qp")
    assert p["resolver_params"]["robot"] == "panda"
    assert p["resolver_params"]["obstacle"] == p["obstacle"]
    loaded = robot_description("panda").load()
    plant = Plant(Obstacle.from_params(p["obstacle"]), robot=loaded)
    plant.reset(np.deg2rad(p["initial"]["q0_deg"]))
    assert plant.clearances().min() > SAFETY_DISTANCE


def test_simulate_with_a_capsule_obstacle_measures_it_on_both_sides():
    """The Python API: a capsule obstacle object reaches the plant and, through the tree,
    the resolver's collision model; both report the same clearance at the start."""
    capsule = Obstacle((-0.33, -0.14, 0.38), 0.04, "capsule", (0.06,), (np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0))
    r = simulate("obstacle_damper_qp", robot="panda", obstacle=capsule, duration=0.05)
    assert r.params["obstacle"]["shape"] == "capsule" and r.params["resolver_params"]["robot"] == "panda"
    np.testing.assert_allclose(r.record.diagnostics["clearance"][0], r.record.clearance[0].min(), rtol=0, atol=1e-6)


# -- refusals ---------------------------------------------------------------------------------

@pytest.mark.parametrize("overrides, message", [
    (["obstacle.shape=cube"], "obstacle.shape must be one of sphere, capsule, cylinder, box"),
    (["obstacle.shape=box"], "obstacle.size [] for a box; valid: three half-extents > 0 [m]"),
    (["obstacle.shape=capsule", "obstacle.size=[0.1, 0.2, 0.3]"], "obstacle.size [0.1, 0.2, 0.3] for a capsule"),
    (["obstacle.shape=capsule", "obstacle.size=[-0.1]"], "obstacle.size [-0.1] for a capsule"),
    (["obstacle.quat=[0, 0, 0, 0]"], "obstacle.quat [0.0, 0.0, 0.0, 0.0]; valid: four finite numbers"),
    (["obstacle.center=[-0.17, 0.0, 0.62]"], "obstacle overlaps the arm at the start configuration"),
])
def test_bad_3d_obstacles_are_refused_in_one_line(overrides, message):
    with pytest.raises(InvalidParameter) as e:
        resolve_params("panda_position_obstacle_task_priority", overrides)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_a_planar_obstacle_takes_no_shape():
    with pytest.raises(InvalidParameter, match="a planar obstacle"):
        resolve_params("obstacle_pseudo", ["obstacle.shape=box"])


@pytest.mark.parametrize("resolver, params, message", [
    ("obstacle_extended_jacobian", {"robot": "panda"}, "needs the anti-collision criterion's Hessian"),
    ("obstacle_task_priority", {"critical": "joints", "robot": "panda"}, "valid with the collision model: critical"),
    ("obstacle_gradient_projection", {"robot": "panda"}, "valid with the collision model"),
    ("obstacle_damper_qp", {"obstacle": {"center": [-0.33, -0.14, 0.38], "radius": 0.0, "shape": "box",
                                         "size": [0.05, 0.05, 0.05]}}, "a box obstacle is measured by the collision"),
])
def test_resolvers_refuse_what_the_distances_cannot_give(resolver, params, message):
    loaded = robot_description("panda").load()
    model = RobotModel(loaded.model, loaded.tool_frame, (0, 1, 2))
    params = {"obstacle": {"center": [-0.33, -0.14, 0.38], "radius": 0.05}, **params}
    with pytest.raises(InvalidParameter, match=message):
        make_resolver(resolver, **params).reset(model, loaded.home)


def test_cli_exits_2_on_an_unknown_shape(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_scenario.py"), "panda_position_obstacle_pinv",
                        "--set", "obstacle.shape=cone"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "obstacle.shape must be one of" in lines[0], r.stderr
    assert list(tmp_path.iterdir()) == []
