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
                                                       ExternalPenalty, InternalPenalty, ObstacleAvoidance,
                                                       INTERIOR, chain_rule, penalty_sum)
from puma_redundancy.criteria.check import check_criterion
from puma_redundancy.criteria.posture import Posture
from puma_redundancy.numerics.distance import ArmLinks, euclidean, link_clearances
from puma_redundancy.robot import puma560 as P
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.resolvers import TaskCommand, make_resolver
from puma_redundancy.resolvers.extended_jacobian import criterion_step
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
    "obstacle_euclidean": None,
    "obstacle_euclidean_line": "Euclidean, gradient projection",
    "obstacle_pseudo_internal": "pseudo-distance, gradient projection",
    "obstacle_pseudo_external": None,
    "obstacle_pseudo_ej": "pseudo-distance, extended Jacobian",
    "obstacle_euclidean_ej": None,
    "obstacle_euclidean_line_ej": "Euclidean, extended Jacobian",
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


#: The Panda's obstacle (a ball near its arm, centre in (x, y, z) [m]) and capsule radii [m].
PANDA_OBSTACLE = {"center": [0.3, 0.0, 0.6], "radius": 0.1}
PANDA_RADII = (0.06,) * 7


@pytest.fixture(scope="module")
def model():
    return RobotModel.planar_puma()


def _arm(robot):
    """(model, obstacle, link radii): the default obstacle and radii on the PUMA, a ball
    among the links on the Panda."""
    return (robot, DEFAULT_OBSTACLE, P.LINK_RADIUS) if robot.nq == 3 else (robot, PANDA_OBSTACLE, PANDA_RADII)


@pytest.fixture
def arm(robot):
    return _arm(robot)


@pytest.fixture
def active_arm(robot):
    """As :func:`arm`, the PUMA's obstacle where the links cross it at random states."""
    model, obstacle, radii = _arm(robot)
    return model, ({"center": [0.45, -0.05], "radius": 0.1} if model.nq == 3 else obstacle), radii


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
    """P‴ (for the Hessian's rate) against a central difference of P″."""
    D = np.linspace(-3.0, 0.9, 397)
    D = D[(np.abs(D) > 1e-3) & (np.abs(D + 0.5) > 1e-3)
          & (np.abs(D - getattr(penalty, "D0", 1.0)) > 1e-3)]  # away from the pieces' joins
    _close(penalty.third(D), (penalty(D + H)[2] - penalty(D - H)[2]) / (2 * H), "P‴")


def reference_chain_rule(c1, c2, c3, G, Hf, Rf=None, v=None):
    """(Hess h, its rate along v or None) of h = Σ φᵢ(fᵢ) from the coefficients and the
    links' derivatives, in numpy: the reference of the compiled chain_rule."""
    L, n = G.shape
    H = Hf.reshape(L, n * n)
    hess = (G.T * c2) @ G + (c1 @ H).reshape(n, n)
    if v is None:
        return hess, None
    f_dot = G @ v
    M = ((Hf @ v).T * c2) @ G  # Σ c₂ (Hess f v) ∇fᵀ
    flat = ((c2 * f_dot) @ H + c1 @ Rf.reshape(L, n * n)).reshape(n, n)
    return hess, (G.T * (c3 * f_dot)) @ G + M + M.T + flat


@pytest.mark.parametrize("n", [3, 7])
def test_chain_rule_kernel_matches_its_numpy_reference(n, rng):
    for _ in range(20):
        c1, c2, c3 = rng.normal(size=(3, n))
        G, v = rng.normal(size=(n, n)), rng.normal(size=n)
        Hf, Rf = rng.normal(size=(2, n, n, n))
        Hf, Rf = Hf + np.swapaxes(Hf, 1, 2), Rf + np.swapaxes(Rf, 1, 2)
        ref_hess, ref_rate = reference_chain_rule(c1, c2, c3, G, Hf, Rf, v)
        hess, rate = np.empty((n, n)), np.empty((n, n))
        chain_rule(c1, c2, c3, G, Hf, Rf, v, hess, rate)
        np.testing.assert_allclose(hess, ref_hess, rtol=0, atol=1e-12 * np.abs(ref_hess).max())
        np.testing.assert_allclose(rate, ref_rate, rtol=0, atol=1e-12 * np.abs(ref_rate).max())
        hess_only = np.empty((n, n))
        chain_rule(c1, c2, np.zeros(0), G, Hf, np.zeros((0, 0, 0)), np.zeros(0), hess_only, np.zeros((0, 0)))
        np.testing.assert_array_equal(hess_only, hess)


@pytest.mark.parametrize("penalty", [ExternalPenalty(), InternalPenalty(), BoundedExternalPenalty(-0.5)])
def test_penalty_sum_kernel_matches_its_numpy_reference(penalty, rng):
    """penalty_sum (compiled) against numpy: h = ρ·P(D), ∇h = c₁ G and the chain rule's
    Hessian and rate (:func:`reference_chain_rule`) with c₁ = −ρP′s, c₂ = ρP″s², c₃ = −ρP‴s³,
    D = D0 − s S (the penalty's law itself is checked above, by differences and by its
    shapes); a link at or beyond ``flat_from`` adds to h only, its rows unread; exactly zero derivatives
    where every link is flat; a NaN minimum makes every derivative NaN."""
    L, n = 5, 7
    parameter = np.broadcast_to(np.asarray(penalty.parameter, dtype=float), (L,)).copy()
    for _ in range(20):
        D0, scale, weight = rng.uniform(0.5, 1.5, L), rng.uniform(5.0, 40.0, L), rng.uniform(0.0, 2.0, L)
        S = (D0 - rng.uniform(-2.0, 0.5, L)) / scale  # D over the penalties' pieces
        G, v = rng.normal(size=(L, n)), rng.normal(size=n)
        Hf, Rf = rng.normal(size=(2, L, n, n))
        Hf, Rf = Hf + np.swapaxes(Hf, 1, 2), Rf + np.swapaxes(Rf, 1, 2)
        p, dp, ddp, dddp = penalty.derivatives(D0 - scale * S)
        c1, c2, c3 = -weight * scale * dp, weight * scale**2 * ddp, -weight * scale**3 * dddp
        grad, hess, rate = np.empty(n), np.empty((n, n)), np.empty((n, n))
        flat_from = np.where(rng.random(L) < 0.3, S, np.inf)  # some links declared flat
        acts = np.isinf(flat_from)
        unread = [a.copy() for a in (G, Hf, Rf)]  # a flat link's rows are not read: NaN there
        for a in unread:
            a[~acts] = np.nan
        value = penalty_sum(penalty.kind, parameter, D0, scale, weight, S, flat_from, *unread, v, grad, hess, rate)
        assert value == pytest.approx(weight @ p, rel=1e-13, abs=1e-13)
        c1, c2, c3 = c1 * acts, c2 * acts, c3 * acts
        ref_hess, ref_rate = reference_chain_rule(c1, c2, c3, G, Hf, Rf, v)
        for got, want in ((grad, c1 @ G), (hess, ref_hess), (rate, ref_rate)):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))
    far = (D0 + 3.0) / scale  # D = −3: flat for the exterior laws
    everywhere = np.full(L, np.inf)
    grad, hess, rate = np.full(n, np.nan), np.full((n, n), np.nan), np.full((n, n), np.nan)
    penalty_sum(penalty.kind, parameter, D0, scale, weight, far, everywhere, G, Hf, Rf, v, grad, hess, rate)
    for a in (grad, hess, rate):
        assert (penalty.kind == INTERIOR) == bool(a.any()) and np.all(np.isfinite(a))
    S[2] = np.nan
    penalty_sum(penalty.kind, parameter, D0, scale, weight, S, everywhere, G, Hf, Rf, v, grad, hess, rate)
    assert np.isnan(grad).all()


@pytest.mark.parametrize("distance", ["pseudo", "euclidean_segment"])
def test_flat_links_skip_only_derivatives_that_are_zero(puma, rng, distance):
    """ObstacleAvoidance forms its minima's derivatives only where its bounded penalty is
    not flat (``_flat_from``): with the forearm within 3 % of the band's outer edge, inside
    and outside it, the criterion equals one that forms every link's derivatives."""
    arm = ArmLinks(puma)
    acting = 0
    for _ in range(40):
        q, dq = rng.uniform(-2.0, 2.0, 3), rng.normal(size=3)
        a, b = arm.points(arm.pose(q)).x[1:3]
        normal = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
        Ds = 0.08 + P.LINK_RADIUS[1] + SAFETY_DISTANCE
        center = 0.5 * (a + b) + normal * (Ds + 0.04) * (1.0 + rng.uniform(-0.03, 0.03))
        obstacle = {"center": center.tolist(), "radius": 0.08}
        crit, every = (ObstacleAvoidance(puma, obstacle, "bounded_external", distance, band=0.04) for _ in range(2))
        every._flat_from[:] = np.inf
        ours, ref = crit.evaluate(q, dq, order=2, along=dq), every.evaluate(q, dq, order=2, along=dq)
        assert ours.value == ref.value
        for name in ("gradient", "hessian", "hessian_rate"):
            want = getattr(ref, name)
            np.testing.assert_allclose(getattr(ours, name), want, rtol=0, atol=1e-14 * max(1.0, np.abs(want).max()),
                                       err_msg=name)
        acting += bool(ref.gradient.any())
    assert 5 < acting < 35  # both sides of the edge were met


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
        D = crit.constraints(q)
        clear = link_clearances(model, q, CENTER, RADIUS)
        np.testing.assert_array_equal(D <= 0, clear >= SAFETY_DISTANCE)
        np.testing.assert_allclose(crit.evaluate(q).clearance, clear, atol=1e-12)
        np.testing.assert_allclose(crit.clearances(q), clear, atol=1e-12)


def test_segment_and_pseudo_criteria_coincide_for_a_disc(arm, rng):
    model, obstacle, radii = arm
    for penalty in ("external", "internal", "bounded_external"):
        e = ObstacleAvoidance(model, obstacle, penalty=penalty, distance="euclidean_segment", link_radius=radii)
        p = ObstacleAvoidance(model, obstacle, penalty=penalty, distance="pseudo", link_radius=radii)
        for _ in range(20):
            q = rng.uniform(model.q_min, model.q_max)
            a, b = e.evaluate(q, None, 2), p.evaluate(q, None, 2)
            scale = max(1.0, abs(a.value))
            assert abs(a.value - b.value) <= 1e-12 * scale
            np.testing.assert_allclose(b.gradient, a.gradient, atol=1e-11 * scale)
            np.testing.assert_allclose(b.hessian, a.hessian, atol=1e-10 * scale)


def test_line_criterion_is_the_thesis_line_distance(arm, rng):
    """distance="euclidean": Dᵢ = 1 − d₁ᵢ²/D_s,ᵢ² with d₁² = |X_o|² − (X_o·û)², X_o from
    each link's first joint to the centre (the thesis, ch. V, eq. 5.5), computed here from
    the model's joint origins; it equals the segment criterion's Dᵢ where the foot of the
    perpendicular lies on the link and exceeds it elsewhere; the clearances stay MuJoCo's
    (the capsules')."""
    model, obstacle, radii = arm
    line = ObstacleAvoidance(model, obstacle, distance="euclidean", link_radius=radii)
    seg = ObstacleAvoidance(model, obstacle, distance="euclidean_segment", link_radius=radii)
    links = ArmLinks(model, radii)
    c = np.asarray(obstacle["center"])
    inside = outside = 0
    for _ in range(50):
        q = rng.uniform(model.q_min, model.q_max)
        at = links.at(q)
        a, b = at.a.x, at.b.x
        length = np.linalg.norm(b - a, axis=1)
        keep = length > 1e-9  # the Panda's zero-length links have no line
        Xo, u = (c - a)[keep], ((b - a)[keep] / length[keep, None])
        along = np.einsum("lc,lc->l", Xo, u)
        d1_sq = np.einsum("lc,lc->l", Xo, Xo) - along**2
        Ds = line.safety_radius[keep]
        np.testing.assert_allclose(line.constraints(q)[keep], 1.0 - d1_sq / Ds**2, rtol=0, atol=1e-12)
        on = (along > 0) & (along < length[keep])
        Dl, Dseg = line.constraints(q)[keep], seg.constraints(q)[keep]
        np.testing.assert_allclose(Dl[on], Dseg[on], rtol=0, atol=1e-12)
        assert np.all(Dl[~on] >= Dseg[~on] - 1e-12)
        inside, outside = inside + on.sum(), outside + (~on).sum()
        np.testing.assert_allclose(line.clearances(q), seg.clearances(q), rtol=0, atol=0)
    assert inside > 0 and outside > 0  # both cases were met


@pytest.mark.parametrize("distance", ["euclidean", "euclidean_segment", "pseudo"])
def test_evaluate_gives_the_constraints_penalty_and_the_capsules_clearances(arm, rng, distance):
    """evaluate's one compiled pass (capsule_penalty) against the criterion's pieces taken
    apart: h = Σ ρᵢ P(Dᵢ) of :meth:`constraints`, and the clearances of the link segments
    (:func:`link_clearances`, also for the line distance), at orders 1 and 2."""
    model, obstacle, radii = arm
    weight = np.linspace(0.5, 2.0, model.nq)
    crit = ObstacleAvoidance(model, obstacle, distance=distance, link_radius=radii, weight=weight)
    links, near = ArmLinks(model, radii), 0
    for _ in range(30):
        q, dq = rng.uniform(model.q_min, model.q_max), rng.normal(size=model.nq)
        D = crit.constraints(q)
        want = float(weight @ crit.penalty_function(D)[0])
        clearance = link_clearances(model, q, obstacle["center"], obstacle["radius"], links)
        for ev in (crit.evaluate(q), crit.evaluate(q, dq, order=2, along=dq)):
            assert ev.value == pytest.approx(want, rel=1e-12, abs=1e-15)
            np.testing.assert_allclose(ev.clearance, clearance, rtol=0, atol=1e-12)
        near += bool(np.any(D > crit.penalty_function.flat_below))
    assert near > 0  # the penalty acted on some link


@pytest.mark.parametrize("penalty", ["external", "internal", "bounded_external"])
def test_line_criterion_passes_the_criterion_checker(robot, penalty):
    """The project's derivative checker (criteria/check.py) on the thesis's Euclidean
    (line) criterion, where the penalty acts, on both robots."""
    model, obstacle, radii = _arm(robot)
    if model.nq == 3:
        obstacle = {"center": [0.45, -0.05], "radius": 0.1}  # where the PUMA's links cross it
    crit = ObstacleAvoidance(model, obstacle, penalty=penalty, distance="euclidean", link_radius=radii,
                             weight=np.linspace(0.5, 2.0, model.nq))
    report = check_criterion(crit, model, states=10)
    assert report.ok, report.failures


def _active_criterion(model, obstacle, radii, penalty, distance):
    """A criterion with per-link weights and an obstacle among the links."""
    return ObstacleAvoidance(model, obstacle=obstacle, penalty=penalty, distance=distance,
                             weight=np.linspace(0.5, 2.0, model.nq), link_radius=radii)


@pytest.mark.parametrize("distance", ["euclidean", "euclidean_segment", "pseudo"])
@pytest.mark.parametrize("penalty", ["external", "internal", "bounded_external"])
def test_criterion_derivatives_where_the_penalty_acts(active_arm, rng, fd, penalty, distance):
    """Gradient and Hessian by finite differences at states where the penalty is active
    (the generic test of tests/test_criteria.py builds the defaults only)."""
    model, obstacle, radii = active_arm
    crit = _active_criterion(model, obstacle, radii, penalty, distance)
    active = 0
    while active < 10:
        q = rng.uniform(model.q_min, model.q_max)
        ev = crit.evaluate(q, None, 2)
        if not np.any(ev.gradient):
            continue
        active += 1
        _close(ev.gradient, fd(lambda v: np.array(crit.evaluate(v).value), q, H),
               f"{penalty}/{distance} gradient")
        _close(ev.hessian, fd(lambda v: crit.evaluate(v).gradient, q, H), f"{penalty}/{distance} Hessian")
        np.testing.assert_array_equal(crit.evaluate(q).gradient, ev.gradient)  # order 1 is order 2's


@pytest.mark.parametrize("distance", ["euclidean", "euclidean_segment", "pseudo"])
@pytest.mark.parametrize("penalty", ["external", "internal", "bounded_external"])
def test_criterion_hessian_rate_against_finite_differences(active_arm, rng, penalty, distance):
    """The exact rate of Hess h along v (the extended Jacobian's) against central
    differences of the Hessian at two steps, Richardson-extrapolated (the error must fall
    as the step⁴, i.e. the closed form is the derivative, not a difference: on the Panda
    the plain difference's step² error alone reaches 2e-6 of the rate at 1e-4 rad), active
    links, interior and clamped λ*."""
    model, obstacle, radii = active_arm
    crit = _active_criterion(model, obstacle, radii, penalty, distance)

    def hessian(q):
        return crit.evaluate(q, None, 2).hessian

    def difference(q, v, step):
        return (hessian(q + step * v) - hessian(q - step * v)) / (2 * step)

    active = 0
    while active < 10:
        q, v = rng.uniform(model.q_min, model.q_max), rng.uniform(-1.0, 1.0, model.nq)
        ev = crit.evaluate(q, None, 2, along=v)
        if not np.any(ev.hessian):
            continue
        active += 1
        rate = ev.hessian_rate
        scale = max(1.0, np.abs(rate).max())
        for step, tol in ((1e-4, 1e-6), (1e-5, 1e-8)):
            num = (4.0 * difference(q, v, step / 2) - difference(q, v, step)) / 3.0
            np.testing.assert_allclose(rate, num, rtol=0, atol=tol * scale)
        np.testing.assert_allclose(rate, rate.T, rtol=0, atol=1e-12 * scale)


def test_extended_jacobian_criterion_is_posture_plus_penalty(active_arm, rng, fd):
    """The obstacle extended Jacobian's criterion (posture + penalty): its gradient, Hessian
    and the Hessian's rate against finite differences of its value, gradient and Hessian."""
    model, obstacle, radii = active_arm
    r = make_resolver("obstacle_extended_jacobian", obstacle=obstacle, link_radius=radii,
                      method="minors" if model.nq == model.m + 1 else "split")
    crit = r._criterion(model, rng.uniform(model.q_min, model.q_max))
    for _ in range(10):
        q, v = rng.uniform(model.q_min, model.q_max), rng.uniform(-1.0, 1.0, model.nq)
        ev = crit.evaluate(q, np.zeros(model.nq), order=2, along=v)
        _close(ev.gradient, fd(lambda u: np.array(crit.evaluate(u, None).value), q, H), "sum gradient")
        _close(ev.hessian, fd(lambda u: crit.evaluate(u, None).gradient, q, H), "sum Hessian")
        step, scale = 1e-5, max(1.0, np.abs(ev.hessian_rate).max())  # the rate: the Hessian's derivative
        num = (crit.evaluate(q + step * v, None, 2).hessian
               - crit.evaluate(q - step * v, None, 2).hessian) / (2 * step)
        np.testing.assert_allclose(ev.hessian_rate, num, rtol=0, atol=1e-8 * scale)


def test_posture_criterion_refuses_a_configuration_of_another_length():
    """Posture.evaluate checks q's length before its compiled law reads it: one line naming
    the joint count."""
    posture = Posture(np.zeros(3), 0.1)
    assert posture.evaluate(np.ones(3)).value == pytest.approx(0.15)
    for q in (np.ones(5), np.ones(2)):
        with pytest.raises(InvalidParameter, match="takes 3 joint angles"):
            posture.evaluate(q)


def test_extended_jacobian_without_obstacle_is_the_zero_weight_penalty(robot, rng, panda_q0):
    """obstacle=None (the no-obstacle criterion: h, ∇h, Hess h and its rate all zero) gives
    the q̈ of the same resolver with a real obstacle whose weights are 0, state after state:
    both reduce to the posture term's extended Jacobian."""
    model, obstacle, radii = _arm(robot)
    method = "minors" if model.nq == model.m + 1 else "split"
    free = make_resolver("obstacle_extended_jacobian", obstacle=None, method=method, link_radius=radii)
    zero = make_resolver("obstacle_extended_jacobian", obstacle=obstacle, weight=0.0, method=method,
                         link_radius=radii)
    q0 = np.deg2rad([-30.0, 165.0, -5.0]) if model.nq == 3 else panda_q0.copy()
    try:
        free.reset(model, q0)
    except InvalidParameter as exc:  # the resolver's own reason where its maths does not apply
        pytest.skip(f"obstacle_extended_jacobian ({method}) on this arm: {exc}")
    zero.reset(model, q0)
    for _ in range(10):
        q, dq = q0 + rng.uniform(-0.3, 0.3, model.nq), rng.uniform(-1.0, 1.0, model.nq)
        kin, task = model.compute(q, dq), _task(rng, model)
        a, b = free.solve(kin, task), zero.solve(kin, task)
        np.testing.assert_allclose(a.ddq, b.ddq, rtol=1e-12, atol=1e-12)
        assert a.diagnostics["g"] == pytest.approx(b.diagnostics["g"], rel=1e-12, abs=1e-15)
        assert np.isinf(a.diagnostics["clearance"]) and np.isfinite(b.diagnostics["clearance"])


@pytest.mark.parametrize("fixture, method", [("puma", "minors"), ("puma", "split"), ("panda_pose", "minors")])
@pytest.mark.parametrize("distance", ["euclidean", "pseudo"])
def test_obstacle_extended_jacobian_step_is_its_criterions(request, rng, panda_q0, fixture, method, distance):
    """The resolver's one compiled step (the posture and the penalty inside the extended
    system) is the extended Jacobian's step of its criterion objects evaluated apart (the
    CriterionSum of Posture and ObstacleAvoidance): h, J_e, J̇_e q̇, q̈, g, cond and the
    status, at states where the penalty acts and where it is flat; the clearance diagnostic
    is the criterion's at that q."""
    model = request.getfixturevalue(fixture)
    obstacle, radii, q0 = (({"center": [0.45, -0.05], "radius": 0.1}, P.LINK_RADIUS, np.deg2rad([-30.0, 165.0, -5.0]))
                           if model.nq == 3 else (PANDA_OBSTACLE, PANDA_RADII, panda_q0))
    r = make_resolver("obstacle_extended_jacobian", obstacle=obstacle, link_radius=radii, distance=distance,
                      penalty="bounded_external", method=method)
    r.reset(model, q0)
    acting = 0
    for _ in range(30):
        q, dq = q0 + rng.uniform(-0.6, 0.6, model.nq), rng.uniform(-1.0, 1.0, model.nq)
        kin, task = model.compute(q, dq), _task(rng, model)
        fused = r._extended(kin, task.w, task.kp, task.kv)
        apart = criterion_step(model, r.criterion, method, kin, task.w, task.kp, task.kv)
        assert fused[0] == pytest.approx(apart[0], rel=1e-12, abs=1e-15)
        scale = np.abs(apart[1][np.isfinite(apart[1])]).max()
        np.testing.assert_allclose(fused[1], apart[1], rtol=0, atol=1e-12 * scale)
        assert fused[2] == pytest.approx(apart[2], rel=1e-9) and fused[3] == apart[3]
        assert fused[4] == pytest.approx(apart[4], rel=1e-12, abs=1e-15)
        clearance = r.solve(kin, task).diagnostics["clearance"]
        assert clearance == pytest.approx(r.penalty.clearances(q.copy()).min(), rel=0, abs=1e-15)
        acting += bool(r.penalty.evaluate(q).gradient.any())
    assert 0 < acting < 30  # both kinds of state were met


def test_criterion_bad_parameters(model):
    with pytest.raises(InvalidParameter, match="unknown penalty 'soft'; valid: external, internal"):
        ObstacleAvoidance(model, penalty="soft")
    with pytest.raises(InvalidParameter, match="unknown distance 'manhattan'; valid: euclidean, euclidean_segment, pseudo"):
        ObstacleAvoidance(model, distance="manhattan")
    with pytest.raises(InvalidParameter, match="safety_distance must be a number > 0"):
        ObstacleAvoidance(model, safety_distance=-0.01)
    with pytest.raises(InvalidParameter, match="obstacle radius must be a number > 0"):
        ObstacleAvoidance(model, obstacle={"center": [0.3, 0.1], "radius": -0.1})
    with pytest.raises(InvalidParameter, match="weight must be one number or 3"):
        ObstacleAvoidance(model, weight=[1.0, 2.0])
    with pytest.raises(InvalidParameter, match="obstacle center must have 2 coordinates"):
        ObstacleAvoidance(model, obstacle={"center": [0.3, 0.0, 0.1], "radius": 0.1})
    with pytest.raises(InvalidParameter, match="one capsule radius per link"):
        ObstacleAvoidance(model, link_radius=[0.05, 0.05])


# --------------------------------------------------------------------------------------
# Resolvers at one state
# --------------------------------------------------------------------------------------

def _near_state(model, rng, resolver_test, obstacle=DEFAULT_OBSTACLE, radii=P.LINK_RADIUS):
    """A state with some link within the penalties' band and the escape's activation."""
    links = ArmLinks(model, radii)
    while True:
        q = rng.uniform(model.q_min, model.q_max)
        clear = link_clearances(model, q, obstacle["center"], obstacle["radius"], links)
        if resolver_test(clear):
            return q


def _task(rng, model):
    ref = Reference(model.task_coordinates(np.zeros(model.nq)), np.zeros(model.m), np.zeros(model.m))
    return TaskCommand(0.0, DT, ref, ref, rng.uniform(-2, 2, model.m), KP, KV)


def test_gradient_projection_pushes_down_the_penalty_in_the_null_space(arm, rng):
    model, obstacle, radii = arm
    r = make_resolver("obstacle_gradient_projection", obstacle=obstacle, link_radius=radii)
    free = make_resolver("obstacle_gradient_projection", obstacle=None, link_radius=radii)
    crit = ObstacleAvoidance(model, obstacle, link_radius=radii)
    for _ in range(10):
        q = _near_state(model, rng, lambda c: SAFETY_DISTANCE < c.min() < 0.07, obstacle, radii)
        r.reset(model, q)
        free.reset(model, q)
        kin, task = model.compute(q, np.zeros(model.nq)), _task(rng, model)
        delta = r.solve(kin, task).ddq - free.solve(kin, task).ddq
        assert np.linalg.norm(kin.J @ delta) <= 1e-10 * np.linalg.norm(delta)  # self-motion only
        assert delta @ crit.evaluate(q).gradient < 0  # descends h


def _critical_reference(model, radii, obstacle, critical, q):
    """(d, ∇d, Hess d) of the critical point from the distance functions at order 2."""
    linkset = ArmLinks(model, radii)
    c, R = np.asarray(obstacle["center"]), obstacle["radius"]
    pose = linkset.pose(q)
    if critical == "links":
        segments, radius = linkset.links(pose), linkset.radii
    else:  # the joints the self-motion moves, as points
        radius = np.maximum(linkset.radii[:-1], linkset.radii[1:])
        segments = linkset.joints(pose, np.arange(1, model.nq), radius)
    m = euclidean(segments, c, order=2)
    i = int(np.argmin(m.value - radius - R))
    return m.value[i] - radius[i] - R, m.gradient[i], m.hessian[i]


@pytest.mark.parametrize("critical", ["links", "joints"])
def test_task_priority_realises_the_escape_acceleration(arm, rng, critical):
    """With α_h = 1 and no damping of the inverse, the critical point's clearance obeys
    d̈ = k_o (k_e (d_a − d) − ḋ) exactly (ḋ, d̈ from the distance's gradient and Hessian),
    while the task is met exactly."""
    model, obstacle, radii = arm
    r = make_resolver("obstacle_task_priority", critical=critical, sr_damping=0.0, obstacle=obstacle,
                      link_radius=radii)
    checked = 0
    while checked < 10:
        q = rng.uniform(model.q_min, model.q_max)
        r.reset(model, q)
        d, Jo, Ho = _critical_reference(model, radii, obstacle, critical, q)
        if not 0.0 < d < SAFETY_DISTANCE:
            continue
        dq = rng.uniform(-0.5, 0.5, model.nq)
        kin, task = model.compute(q, dq), _task(rng, model)
        out = r.solve(kin, task)
        assert out.diagnostics["activation"] == 1.0
        dd = Jo @ out.ddq + dq @ Ho @ dq
        expected = r.escape_damping * (r.escape_gain * (r.activation_distance - d) - Jo @ dq)
        assert dd == pytest.approx(expected, rel=1e-8, abs=1e-9)
        np.testing.assert_allclose(kin.J @ out.ddq, task.w - kin.dJdq, rtol=1e-9, atol=1e-9)
        point = r.critical_point(q, dq)
        assert point.clearance == pytest.approx(d, abs=1e-14)
        assert point.curvature == pytest.approx(dq @ Ho @ dq, rel=1e-10, abs=1e-12)
        links = point.link_clearances
        np.testing.assert_allclose(links, link_clearances(model, q, obstacle["center"], obstacle["radius"],
                                                          ArmLinks(model, radii)), atol=1e-14)
        if critical == "links":
            assert d == pytest.approx(links.min(), abs=1e-15)
        else:  # a joint point: never nearer than the nearest link point
            assert d >= links.min() - 1e-12
        checked += 1


def _damper_reference(model, radii, obstacle, q, dq, kv, xi, ds):
    """(active, G, h, d, ∇d, Hess d) of the damper rows from the distances' Hessians."""
    linkset = ArmLinks(model, radii)
    m = euclidean(linkset.at(q), obstacle["center"], order=2)
    d = m.value - linkset.radii - obstacle["radius"]
    active = d < ds + 0.04
    grad, hess = m.gradient[active], m.hessian[active]
    h = np.einsum("q,kqr,r->k", dq, hess, dq) + kv * (grad @ dq + xi * (d[active] - ds))
    return active, -grad, h, d, grad, hess


def test_damper_rows_bound_the_distance_acceleration(arm, rng):
    """The QP's solution keeps d̈ ≥ k_v(−ξ(d − d_s) − ḋ) for every link in the influence
    zone (ḋ = ∇d·q̇ from the witness-point Jacobian) and has no rows far away."""
    model, obstacle, radii = arm
    r = make_resolver("obstacle_damper_qp", obstacle=obstacle, link_radius=radii)
    damper = r.damper
    solved = 0
    for _ in range(10):
        q = _near_state(model, rng, lambda c: SAFETY_DISTANCE < c.min() < 0.07 and np.all(c > 0), obstacle,
                        radii)
        dq = rng.uniform(-0.3, 0.3, model.nq)
        r.reset(model, q)
        kin, task = model.compute(q, dq), _task(rng, model)
        G, h = damper.rows(kin, task)
        active, _, _, d, grad, hess = _damper_reference(model, radii, obstacle, q, dq, KV, KP / KV,
                                                        SAFETY_DISTANCE)
        assert len(h) == active.sum() >= 1
        out = r.solve(kin, task)
        if out.diagnostics["fallback"] < 2:  # the damper rows were kept (module doc of obstacle_damper_qp)
            solved += 1
            np.testing.assert_array_less(G @ out.ddq, h + 1e-6)
            dd = grad @ out.ddq + np.einsum("q,kqr,r->k", dq, hess, dq)
            bound = KV * (-(KP / KV) * (d[active] - SAFETY_DISTANCE) - grad @ dq)
            np.testing.assert_array_less(bound - 1e-6, dd)
            assert out.diagnostics["clearance"] == pytest.approx(d.min(), abs=1e-14)
    assert solved >= 5
    far = make_resolver("obstacle_damper_qp", obstacle={"center": [2.0] * model.m, "radius": 0.05},
                        link_radius=radii).damper
    far.reset(model, q)
    assert far.rows(model.compute(q, dq), _task(rng, model))[0].shape == (0, model.nq)


def test_damper_rows_are_the_distance_laws(arm, rng):
    """rows() (q̇ᵀ Hess dᵢ q̇ without the Hessian) equals the rows built from the distances'
    gradients and Hessians, clearances(kin) the distances' clearances and
    smallest_clearance(kin) their minimum."""
    model, obstacle, radii = arm
    damper = make_resolver("obstacle_damper_qp", obstacle=obstacle, link_radius=radii).damper
    checked = 0
    for _ in range(40):
        q, dq = rng.uniform(model.q_min, model.q_max), rng.uniform(-0.5, 0.5, model.nq)
        damper.reset(model, q)
        kin, task = model.compute(q, dq), _task(rng, model)
        active, G_ref, h_ref, d, _, _ = _damper_reference(model, radii, obstacle, q, dq, task.kv,
                                                           task.kp_velocity, damper.safety_distance)
        np.testing.assert_allclose(damper.clearances(kin), d, rtol=0, atol=1e-14)
        G, h = damper.rows(kin, task)
        assert G.shape == (active.sum(), model.nq)
        np.testing.assert_allclose(G, G_ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(h, h_ref, rtol=1e-10, atol=1e-10)
        # with rows or without (then the distances were not all read), the same clearances
        np.testing.assert_allclose(damper.clearances(kin), d, rtol=0, atol=1e-14)
        assert damper.smallest_clearance(kin) == pytest.approx(d.min(), abs=1e-14)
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
                        "--set", "obstacle.radius=0.05", "--set", "sim.duration=0.2", "--no-plots", "--out", "o"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "o" / "metrics.json").read_text())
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


def test_segment_scenario_is_pseudo_for_a_disc():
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


def test_line_distance_saturates_where_the_pseudo_distance_tracks():
    """The thesis's contrast (ch. V): with the same internal penalty and gradient
    projection, the distance to the links' lines saturates the torques and loses the task,
    the pseudo-distance tracks within 0.1 mm and keeps d_s; the external penalty lets a
    link inside the safety circle, the internal and bounded ones do not."""
    line, pseudo, external = (run_scenario(n).metrics for n in
                              ("obstacle_euclidean_line", "obstacle_pseudo_internal", "obstacle_pseudo_external"))
    assert all(s > 0 for s in line["tau_saturated_steps"]) and line["max_err_mm"] > 1.0
    assert pseudo["tau_saturated_steps"] == [0, 0, 0] and pseudo["max_err_mm"] <= MAX_ERR_MM
    assert pseudo["min_clearance_mm"] >= SAFETY_DISTANCE * 1e3
    assert 0 < external["min_clearance_mm"] < SAFETY_DISTANCE * 1e3 and external["contact_steps"] == 0


@pytest.mark.parametrize("critical", ["links", "joints"])
def test_task_priority_gain_scales_the_secondary_term(arm, rng, critical):
    """The thesis's α on the secondary term (eq. 5.14): q̈(α) = q̈₁ + α (q̈(1) − q̈₁), q̈₁ the
    primary law (α = 0); the default is α = 1."""
    model, obstacle, radii = arm
    made = {a: make_resolver("obstacle_task_priority", critical=critical, obstacle=obstacle, link_radius=radii,
                             alpha=a) for a in (0.0, 0.5, 1.0)}
    default = make_resolver("obstacle_task_priority", critical=critical, obstacle=obstacle, link_radius=radii)
    checked = 0
    while checked < 5:
        q = rng.uniform(model.q_min, model.q_max)
        clear = link_clearances(model, q, obstacle["center"], obstacle["radius"], ArmLinks(model, radii))
        if not 0.0 < clear.min() < SAFETY_DISTANCE:
            continue
        kin, task = model.compute(q, rng.uniform(-0.5, 0.5, model.nq)), _task(rng, model)
        out = {}
        for a, r in made.items():
            r.reset(model, q)
            out[a] = r.solve(kin, task).ddq
        default.reset(model, q)
        np.testing.assert_array_equal(default.solve(kin, task).ddq, out[1.0])
        if np.abs(out[1.0] - out[0.0]).max() < 1e-9:
            continue  # the critical point is a joint the self-motion cannot move
        np.testing.assert_allclose(out[0.5], out[0.0] + 0.5 * (out[1.0] - out[0.0]), rtol=1e-12,
                                   atol=1e-12 * np.abs(out[1.0]).max())
        checked += 1
    with pytest.raises(InvalidParameter, match="alpha"):
        make_resolver("obstacle_task_priority", alpha=-1.0)
