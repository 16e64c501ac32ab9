"""The controller's link–obstacle distances: against hand cases, Pinocchio, finite
differences and MuJoCo's mj_geomDistance (the plant's clearances)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from puma_redundancy.robot import puma560 as P
from puma_redundancy.numerics.distance import (PlanarLinks, PlanarQuadratic, Quadric, distance_from_squared_along,
                                      euclidean, link_clearances, point_distance, pseudo, squared_distance)
from puma_redundancy.robot.plant import Obstacle, Plant

#: Central-difference step [rad] and tolerance relative to the derivative's size (as
#: tests/test_criteria.py: truncation ~h², round-off ~ε/h).
H = 1e-6
FD_TOL = 1e-6
#: Random configurations per check; obstacles are drawn around the arm so that every
#: link's nearest point is sometimes interior and sometimes a joint.
N_STATES = 40
#: An ellipse x²/0.1² + (z/0.2)² ≤ 1 around (0.4, −0.1): a quadric that is not a disc.
ELLIPSE = Quadric(np.diag([1 / 0.1**2, 1 / 0.2**2]), -2 * np.diag([1 / 0.1**2, 1 / 0.2**2]) @ [0.4, -0.1],
                  0.4**2 / 0.1**2 + 0.1**2 / 0.2**2 - 1.0)


@pytest.fixture(scope="module")
def links(model):
    return PlanarLinks(model)


@pytest.fixture(scope="module")
def model():
    from puma_redundancy.robot.model import RobotModel

    return RobotModel.planar_puma()


def _states(rng, model, n=N_STATES):
    for _ in range(n):
        yield rng.uniform(model.q_min, model.q_max), rng.uniform(-0.6, 0.9, 2)


def _close(analytic, numeric, what):
    scale = max(1.0, np.abs(numeric).max())
    err = np.abs(np.asarray(analytic) - np.asarray(numeric)).max() / scale
    assert err <= FD_TOL, f"{what}: relative error {err:.3g}\nanalytic {analytic}\nnumeric {numeric}"


def test_link_points_are_the_models_joints_and_tool(links, model, rng):
    for _ in range(10):
        q = rng.uniform(model.q_min, model.q_max)
        at = links.at(q)
        np.testing.assert_allclose(at.a[0], [0.0, 0.0], atol=1e-15)  # the shoulder
        np.testing.assert_allclose(at.b[-1], model.tool_position(q), atol=1e-14)
        np.testing.assert_allclose(at.b[:-1], at.a[1:], atol=0)  # a chain
        lengths = np.linalg.norm(at.b - at.a, axis=1)
        np.testing.assert_allclose(lengths, [P.A2, np.hypot(P.A3, P.D4), P.TOOL_LENGTH], atol=1e-12)
        np.testing.assert_array_equal(at.radius, P.LINK_RADIUS)


def test_endpoint_jacobians_and_hessians(links, model, rng, fd):
    """The tool endpoint against Pinocchio's task Jacobian and kinematic Hessian; every
    endpoint against finite differences of the points."""
    for _ in range(10):
        q = rng.uniform(model.q_min, model.q_max)
        at = links.at(q, hessians=True)
        np.testing.assert_allclose(at.Jb[-1], model.jacobian(q), atol=1e-12)
        np.testing.assert_allclose(at.Hb[-1], model.jacobian_hessian(q), atol=1e-12)
        _close(at.Jb, fd(lambda v: links.at(v).b, q, H), "endpoint Jacobians")
        _close(at.Hb, fd(lambda v: links.at(v).Jb, q, H), "endpoint Hessians")
        np.testing.assert_array_equal(at.Ja[0], 0.0)  # the shoulder does not move


def test_hand_case_point_to_segment():
    """q = 0: the upper arm lies on the x axis from 0 to a2; a centre at (0.2, 0.5) is
    0.5 m from it with λ* = 0.2/a2, one at (−0.3, 0.4) 0.5 m from the shoulder (λ* = 0)."""
    from puma_redundancy.robot.model import RobotModel

    at = PlanarLinks(RobotModel.planar_puma()).at(np.zeros(3))
    m = euclidean(at, [0.2, 0.5])
    assert m.value[0] == pytest.approx(0.5, abs=1e-12) and m.lam[0] == pytest.approx(0.2 / P.A2, abs=1e-12)
    np.testing.assert_allclose(m.point[0], [0.2, 0.0], atol=1e-12)
    m = euclidean(at, [-0.3, 0.4])
    assert m.value[0] == pytest.approx(0.5, abs=1e-12) and m.lam[0] == 0.0


@pytest.mark.parametrize("kind", ["euclidean", "squared", "pseudo_disc", "pseudo_ellipse"])
def test_distance_derivatives_against_finite_differences(kind, links, model, rng, fd):
    interior = clamped = 0
    for q, c in _states(rng, model):
        if kind == "euclidean":
            f = lambda at, h=False: euclidean(at, c, h)  # noqa: E731
        elif kind == "squared":
            f = lambda at, h=False: squared_distance(at, c, h)  # noqa: E731
        else:
            quad = Quadric.disc(c, 0.08) if kind == "pseudo_disc" else ELLIPSE
            f = lambda at, h=False: pseudo(at, quad, h)  # noqa: E731
        m = f(links.at(q, True), True)
        interior += int(np.sum((m.lam > 0) & (m.lam < 1)))
        clamped += int(np.sum((m.lam == 0) | (m.lam == 1)))
        _close(m.gradient, fd(lambda v: f(links.at(v)).value, q, H), f"{kind} gradient")
        _close(m.hessian, fd(lambda v: f(links.at(v)).gradient, q, H), f"{kind} Hessian")
        np.testing.assert_allclose(m.hessian, np.swapaxes(m.hessian, 1, 2), atol=1e-12)
    assert interior > 10 and clamped > 10, (interior, clamped)  # both branches were checked


def test_point_distance_derivatives(links, model, rng, fd):
    for q, c in _states(rng, model, 20):
        at = links.at(q, True)
        m = point_distance(at.b, at.Jb, at.Hb, c, hessian=True)
        np.testing.assert_allclose(m.value, np.linalg.norm(at.b - c, axis=1), rtol=1e-14)
        _close(m.gradient, fd(lambda v: point_distance(links.at(v).b, links.at(v).Jb, None, c).value, q, H),
               "point gradient")
        _close(m.hessian, fd(lambda v: point_distance(links.at(v).b, links.at(v).Jb, None, c).gradient, q, H),
               "point Hessian")


def test_pseudo_distance_of_a_disc_is_the_squared_distance_less_r2(links, model, rng):
    for q, c in _states(rng, model):
        at = links.at(q, True)
        e, s = euclidean(at, c, True), pseudo(at, Quadric.disc(c, 0.08), True)
        np.testing.assert_allclose(s.value, e.value**2 - 0.08**2, atol=1e-14)
        np.testing.assert_allclose(s.lam, e.lam, atol=1e-12)
        np.testing.assert_allclose(s.gradient, 2 * e.value[:, None] * e.gradient, atol=1e-12)


def test_pseudo_critical_point_minimises_the_quadric_along_the_link(links, model, rng):
    """λ* of the ellipse is the minimiser of S(X(λ)) over λ ∈ [0, 1] (dense search), and
    it differs from the Euclidean nearest point to the ellipse's centre somewhere."""
    lam = np.linspace(0.0, 1.0, 20001)
    differs = False
    for q, _ in _states(rng, model, 20):
        at = links.at(q)
        m = pseudo(at, ELLIPSE)
        for i in range(len(at.a)):
            X = at.a[i] + lam[:, None] * (at.b[i] - at.a[i])
            S = ELLIPSE.value(X)
            assert m.value[i] <= S.min() + 1e-12
            assert abs(m.lam[i] - lam[np.argmin(S)]) <= 1e-4  # the grid's step is 5e-5
        differs |= bool(np.any(np.abs(m.lam - euclidean(at, [0.4, -0.1]).lam) > 0.05))
    assert differs


@pytest.mark.parametrize("center, radius", [((0.35, -0.10), 0.08), ((0.5, 0.2), 0.05), ((0.2, -0.4), 0.12)])
def test_clearance_equals_mujoco_geom_distance(model, links, rng, center, radius):
    """Capsule–cylinder clearance d − rᵢ − r against the plant's mj_geomDistance at random
    configurations: to 1e-9 m when apart, to 1e-5 m under penetration (MuJoCo's convex
    solver's depth), with the same sign."""
    plant = Plant(Obstacle(center, radius))
    apart = 0
    for _ in range(30):
        q = rng.uniform(model.q_min, model.q_max)
        plant.reset(q)
        ours, theirs = link_clearances(model, q, center, radius, links), plant.clearances()
        out = ours > 0
        np.testing.assert_allclose(ours[out], theirs[out], rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours[~out], theirs[~out], rtol=0, atol=1e-5)
        assert np.all(np.sign(ours) == np.sign(theirs))
        apart += int(out.sum())
    assert apart > 0


def test_penetration_is_checked_somewhere(model, links, rng):
    """The base-side obstacle sits on the upper arm for q1 near its angle: both signs seen."""
    plant = Plant(Obstacle((0.25, -0.05), 0.1))
    signs = set()
    for q1 in np.deg2rad(np.linspace(-40, 40, 17)):
        q = np.array([q1, 1.5, 0.0])
        plant.reset(q)
        ours, theirs = link_clearances(model, q, (0.25, -0.05), 0.1, links)[0], plant.clearances()[0]
        assert ours == pytest.approx(theirs, abs=1e-5)
        signs.add(np.sign(ours))
    assert signs == {-1.0, 1.0}


# -- the planar fast path (Python floats) against the array functions ----------------------


def test_point_lists_are_the_link_points(links, model, rng):
    """points_from(kin.x, kin.J) (o_k = p − s_k R⁻¹ J_k) and point_list(q) equal points(q)."""
    for _ in range(10):
        q = rng.uniform(model.q_min, model.q_max)
        kin = model.compute(q, np.zeros(3))
        np.testing.assert_allclose(links.points_from(kin.x, kin.J), links.points(q), rtol=0, atol=1e-15)
        np.testing.assert_allclose(links.point_list(q), links.points(q), rtol=0, atol=1e-15)


@pytest.mark.parametrize("kind", ["squared", "pseudo_disc", "pseudo_ellipse"])
def test_planar_quadratic_equals_the_array_functions(kind, links, model, rng):
    """nearest_on_link and value (X(λ*), interior, f*), and link_minimum_along (value, ∇, the
    second derivative along q̇, λ*) equal squared_distance / pseudo, on interior and clamped λ*."""
    interior = clamped = 0
    for q, c in _states(rng, model):
        at, pts, s = links.at(q, True), links.point_list(q), links.sign_list
        if kind == "squared":
            form, ref = PlanarQuadratic.squared_distance(c), squared_distance(at, c, True)
        else:
            quad = Quadric.disc(c, 0.08) if kind == "pseudo_disc" else ELLIPSE
            form, ref = PlanarQuadratic.from_quadric(quad), pseudo(at, quad, True)
        nearest = [form.nearest_on_link(pts, i) for i in range(3)]  # (λ*, x, z, interior)
        minima = [form.value(x, z) for _, x, z, _ in nearest]
        np.testing.assert_allclose(minima, ref.value, rtol=1e-12, atol=1e-14)
        if kind == "squared":  # clearances with radii sums s: √f* − s, f* the same floats as above
            surface = rng.uniform(0, 0.1, 3).tolist()
            np.testing.assert_allclose(form.link_clearances(pts, surface), np.sqrt(ref.value) - surface, rtol=1e-12,
                                       atol=1e-14)
            assert form.link_clearances(pts, surface) == [math.sqrt(f) - s for f, s in zip(minima, surface)]
        for (_, x, z, inside), X, lam_ref in zip(nearest, ref.point, ref.lam):
            np.testing.assert_allclose([x, z], X, rtol=0, atol=1e-15)
            assert inside == (0.0 < lam_ref < 1.0)
        dq = rng.uniform(-1, 1, 3)
        for i in range(3):
            f, grad, curv, lam = form.link_minimum_along(pts, s, i, dq.tolist())
            scale = max(1.0, np.abs(ref.hessian[i]).max())
            assert lam == pytest.approx(ref.lam[i], abs=1e-12)
            assert f == pytest.approx(ref.value[i], rel=1e-12, abs=1e-14)
            np.testing.assert_allclose(grad, ref.gradient[i], rtol=0, atol=1e-13 * scale)
            assert curv == pytest.approx(dq @ ref.hessian[i] @ dq, rel=1e-10, abs=1e-13 * scale)
            interior += 0.0 < lam < 1.0
            clamped += lam in (0.0, 1.0)
    assert interior > 10 and clamped > 10, (interior, clamped)


def test_planar_point_distance_equals_point_distance(links, model, rng):
    """at_point_along on a joint point with distance_from_squared_along equals point_distance
    (d, ∇d, q̇ᵀ Hess d q̇), and on a link minimum euclidean."""
    for q, c in _states(rng, model, 20):
        at, pts, s = links.at(q, True), links.point_list(q), links.sign_list
        ref = point_distance(at.b, at.Jb, at.Hb, c, hessian=True)
        sq = PlanarQuadratic.squared_distance(c)
        dq = rng.uniform(-1, 1, 3)
        for i in range(3):  # the point b of link i (elbow, wrist, tool) moves with joints 0..i
            along = sq.at_point_along(pts, s, i, *pts[i + 1], dq.tolist())
            d, grad, curv = distance_from_squared_along(*along, dq.tolist())
            assert d == pytest.approx(ref.value[i], rel=1e-14)
            np.testing.assert_allclose(grad, ref.gradient[i], rtol=0, atol=1e-13)
            assert curv == pytest.approx(dq @ ref.hessian[i] @ dq, rel=1e-10, abs=1e-12)
    e = euclidean(links.at(q, True), c, True)  # and of a link minimum: euclidean's ∇d, Hess d
    along = sq.link_minimum_along(pts, s, 2, dq.tolist())[:3]
    d, grad, curv = distance_from_squared_along(*along, dq.tolist())
    assert d == pytest.approx(e.value[2], rel=1e-14)
    np.testing.assert_allclose(grad, e.gradient[2], rtol=0, atol=1e-13)
    assert curv == pytest.approx(dq @ e.hessian[2] @ dq, rel=1e-10, abs=1e-12)
