"""The controller's link–obstacle distances: against hand cases, Pinocchio, finite
differences and MuJoCo's mj_geomDistance (the plant's clearances), on the planar PUMA
and the Panda (a spatial arm: its points in (x, y, z), some links of zero length)."""

from __future__ import annotations

import numpy as np
import pytest

from puma_redundancy.numerics.distance import (CURVATURE_FLOOR, ArmLinks, PlanarLinks, Quadric, ball_distance, below,
                                               euclidean, line_distance, link_clearances, nearest_element,
                                               pseudo_distance, smallest)
from puma_redundancy.numerics.kinematic_derivatives import jacobian_derivatives
from puma_redundancy.robot import puma560 as P
from puma_redundancy.robot.plant import Obstacle, Plant

#: Central-difference step [rad] and tolerance relative to the derivative's size (as
#: tests/test_criteria.py: truncation ~h², round-off ~ε/h).
H = 1e-6
FD_TOL = 1e-6
#: Random configurations per check; obstacles are drawn around the arm so that every
#: link's nearest point is sometimes interior and sometimes a joint.
N_STATES = 40
#: Capsule radii [m] of the Panda's 7 links for these tests.
PANDA_RADII = (0.06,) * 7


@pytest.fixture
def arm(robot):
    """(model, its ArmLinks) for each robot."""
    return robot, ArmLinks(robot, P.LINK_RADIUS if robot.nq == 3 else PANDA_RADII)


@pytest.fixture(scope="module")
def model():
    from puma_redundancy.robot.model import RobotModel

    return RobotModel.planar_puma()


@pytest.fixture(scope="module")
def links(model):
    return PlanarLinks(model)


def _ellipsoid(m):
    """A quadric that is not a ball, around (0.4, −0.1) (PUMA) or (0.4, 0.1, 0.5) (Panda):
    x²/0.1² + (z/0.2)² ≤ 1 in the plane, semi-axes 0.1, 0.15, 0.2 m in space."""
    if m == 2:
        A = np.diag([1 / 0.1**2, 1 / 0.2**2])
        return Quadric.general(A, -2 * A @ [0.4, -0.1], 0.4**2 / 0.1**2 + 0.1**2 / 0.2**2 - 1.0)
    return Quadric(np.diag([1 / 0.1**2, 1 / 0.15**2, 1 / 0.2**2]), [0.4, 0.1, 0.5], -1.0)


def _states(rng, model, linkset, n=N_STATES):
    """(q, v, a centre near a random point of the arm)."""
    for _ in range(n):
        q = rng.uniform(model.q_min, model.q_max)
        pts = linkset.points(linkset.pose(q)).x
        center = pts[rng.integers(1, len(pts))] + rng.uniform(-0.15, 0.15, model.m)
        yield q, rng.uniform(-1, 1, model.nq), center


def _close(analytic, numeric, what):
    scale = max(1.0, np.abs(numeric).max())
    err = np.abs(np.asarray(analytic) - np.asarray(numeric)).max() / scale
    assert err <= FD_TOL, f"{what}: relative error {err:.3g}\nanalytic {analytic}\nnumeric {numeric}"


def _along(f, q, v, h=H):
    """Central difference of f along v at q."""
    return (np.asarray(f(q + h * v)) - np.asarray(f(q - h * v))) / (2 * h)


# -- the numpy form of the compiled kernel (numerics.distance.link_minima), its reference --

#: (ω @ SKEW).reshape(k, 3, 3) is K(ω) with K(ω) x = ω × x, for k axes ω at once.
SKEW = np.zeros((3, 3, 3))
SKEW[2, 1, 0] = SKEW[0, 2, 1] = SKEW[1, 0, 2] = 1.0
SKEW[1, 2, 0] = SKEW[2, 0, 1] = SKEW[0, 1, 2] = -1.0
SKEW = SKEW.reshape(3, 9)


def _skew(w):
    """K(ω) (k, 3, 3) of the rows of w (k, 3): K(ω) x = ω × x."""
    return (w @ SKEW).reshape(-1, 3, 3)


def reference_points(linkset, pose, order=1, along=None):
    """(x, J, H, dJ, dH) of the joint origins and the tool point in task coordinates (None:
    not asked): ∂p/∂q_l = ω_l × (p − o_l), ∂²p/∂q_k∂q_l = ω_a × ∂p/∂q_b and their rates
    along v (the module doc of numerics.distance), in numpy."""
    axes = pose.axes.T  # (n, 3), a joint axis per row
    ax, (N, n) = linkset.rows, (len(pose.points), len(axes))
    k = np.arange(n)
    moves = k[None, :] < np.arange(N)[:, None]  # point j moves with joints k < j
    diff = np.zeros((N, n, N))
    j_idx, k_idx = np.nonzero(moves)
    diff[j_idx, k_idx, j_idx] += 1.0
    diff[j_idx, k_idx, k_idx] -= 1.0
    diff = diff.reshape(N * n, N)
    lo, hi = np.minimum.outer(k, k), np.maximum.outer(k, k)
    x = pose.points[:, ax]
    K = _skew(axes)
    rel = (diff @ pose.points).reshape(N, n, 3)
    J3 = np.swapaxes((K @ rel[..., None])[..., 0], 1, 2)
    H = dJ3 = dH = None
    if order >= 2:
        Kt, J3b = K[:, ax][lo], J3[:, :, hi]
        H = np.einsum("klcd,jdkl->jckl", Kt, J3b)
    if along is not None:
        v = np.asarray(along, dtype=float)
        wv = axes * v[:, None]
        parent = np.cumsum(wv, axis=0) - wv
        K_dot = _skew(np.cross(parent, axes))
        rel_dot = (diff @ (J3 @ v)).reshape(N, n, 3)
        dJ3 = np.swapaxes((K_dot @ rel[..., None] + K @ rel_dot[..., None])[..., 0], 1, 2)
        if order >= 2:
            dH = (np.einsum("klcd,jdkl->jckl", K_dot[:, ax][lo], J3b)
                  + np.einsum("klcd,jdkl->jckl", Kt, dJ3[:, :, hi]))
    return x, J3[:, ax], H, None if dJ3 is None else dJ3[:, ax], dH


def reference_minimum(points, start, end, quadric, order, along=None, line=False):
    """(value, λ*, X(λ*), gradient, Hessian, vᵀ Hess v, Hessian rate) of ``quadric``'s
    minimum along the segments from points ``start`` to ``end`` (``points`` from
    :func:`reference_points`), in numpy (the module doc of numerics.distance); along the
    supporting lines (λ* not clamped) with ``line``."""
    x, J, H, dJ, dH = points
    xa, xb = x[start], x[end]
    ua = xa - quadric.center
    e = xb - xa
    Ae = e @ quadric.A2
    f_ll = np.maximum(np.einsum("lc,lc->l", Ae, e), CURVATURE_FLOOR)
    raw = np.einsum("lc,lc->l", Ae, ua) / -f_ll
    lam = raw if line else np.minimum(np.maximum(raw, 0.0), 1.0)
    step = lam[:, None] * e
    u = ua + step
    g = u @ quadric.A2
    value = 0.5 * np.einsum("lc,lc->l", u, g) + quadric.offset
    out = [value, lam, xa + step, None, None, None, None]
    if order < 1:
        return out
    v = along
    w = lam[:, None, None]
    Ja, Jb = J[start], J[end]
    Je = Jb - Ja
    JX = Ja + w * Je
    out[3] = np.einsum("lc,lcq->lq", g, JX)
    cut = ((line & (f_ll > CURVATURE_FLOOR)) | ((raw > 0.0) & (raw < 1.0))) / f_ll
    if v is not None:
        X0, e_dot = JX @ v, Je @ v
        f_lv = np.einsum("lc,lc->l", Ae, X0) + np.einsum("lc,lc->l", g, e_dot)
        dJX = dJ[start] + w * (dJ[end] - dJ[start])
        out[5] = (np.einsum("lc,lc->l", X0 @ quadric.A2, X0) + np.einsum("lc,lc->l", g, dJX @ v)
                  - cut * f_lv * f_lv)
    if order >= 2:
        Ha, Hb = H[start], H[end]
        f_ql = np.einsum("lc,lcq->lq", Ae, JX) + np.einsum("lc,lcq->lq", g, Je)
        He = Hb - Ha
        HX = Ha + w[..., None] * He
        B = quadric.A2 @ JX
        out[4] = (np.swapaxes(JX, 1, 2) @ B + np.einsum("lc,lcqr->lqr", g, HX)
                  - cut[:, None, None] * f_ql[:, :, None] * f_ql[:, None, :])
        if v is not None:
            lam_dot = -cut * f_lv
            lam_dot3 = lam_dot[:, None, None]
            dJe = dJ[end] - dJ[start]
            dJX_total = dJX + lam_dot3 * Je
            g_dot = (X0 + lam_dot[:, None] * e) @ quadric.A2
            M = np.swapaxes(dJX_total, 1, 2) @ B
            dHX_total = dH[start] + w[..., None] * (dH[end] - dH[start]) + lam_dot3[..., None] * He
            d_fqq = (M + np.swapaxes(M, 1, 2) + np.einsum("lc,lcqr->lqr", g_dot, HX)
                     + np.einsum("lc,lcqr->lqr", g, dHX_total))
            d_fql = (np.einsum("lc,lcq->lq", Ae, dJX_total) + np.einsum("lc,lcq->lq", e_dot @ quadric.A2, JX)
                     + np.einsum("lc,lcq->lq", g, dJe) + np.einsum("lc,lcq->lq", g_dot, Je))
            d_fll = 2.0 * np.einsum("lc,lc->l", Ae, e_dot)
            cross = d_fql[:, :, None] * f_ql[:, None, :]
            out[6] = (d_fqq - cut[:, None, None] * (cross + np.swapaxes(cross, 1, 2))
                      + (cut * cut * d_fll)[:, None, None] * f_ql[:, :, None] * f_ql[:, None, :])
    return out


def reference_root(out, along=None):
    """(d, λ*, X(λ*), ∇d, Hess d, vᵀ Hess d v, None) from the outputs of
    :func:`reference_minimum` of a ball of radius 0 (d = √f), in numpy."""
    value, lam, point, grad_f, hess_f, curv_f, _ = out
    d = np.sqrt(np.maximum(value, 0.0))
    half = np.divide(0.5, d, out=np.zeros_like(d), where=d > 0)  # 1/(2d)
    grad = hess = curvature = None
    if grad_f is not None:
        grad = grad_f * half[:, None]
    if hess_f is not None:
        hess = (hess_f - 2.0 * grad[:, :, None] * grad[:, None, :]) * half[:, None, None]
    if curv_f is not None:
        rate = grad @ along
        curvature = (curv_f - 2.0 * rate * rate) * half
    return [d, lam, point, grad, hess, curvature, None]


def test_link_points_are_the_models_joints_and_tool(links, model, rng):
    for _ in range(10):
        q = rng.uniform(model.q_min, model.q_max)
        at = links.at(q)
        np.testing.assert_allclose(at.a.x[0], [0.0, 0.0], atol=1e-15)  # the shoulder
        np.testing.assert_allclose(at.b.x[-1], model.task_coordinates(q), atol=1e-14)
        np.testing.assert_array_equal(at.b.x[:-1], at.a.x[1:])  # a chain
        lengths = np.linalg.norm(at.b.x - at.a.x, axis=1)
        np.testing.assert_allclose(lengths, [P.A2, np.hypot(P.A3, P.D4), P.TOOL_LENGTH], atol=1e-12)
        np.testing.assert_array_equal(at.radius, P.LINK_RADIUS)


def test_endpoint_derivatives(arm, rng, fd):
    """The reference's points: the tool point against Pinocchio's task Jacobian and
    kinematic Hessian; every point's Jacobian, Hessian and their rates along v against
    finite differences."""
    model, linkset = arm

    def points(q, order=0):
        return reference_points(linkset, linkset.pose(q), order)

    for _ in range(10):
        q, v = rng.uniform(model.q_min, model.q_max), rng.uniform(-1, 1, model.nq)
        x, J, Hp, dJ, dH = reference_points(linkset, linkset.pose(q), 2, v)
        np.testing.assert_allclose(x, linkset.points(linkset.pose(q)).x, rtol=0, atol=0)
        np.testing.assert_allclose(x[-1], model.task_coordinates(q), atol=1e-14)
        np.testing.assert_allclose(J[-1], model.jacobian(q), atol=1e-12)
        np.testing.assert_allclose(Hp[-1], jacobian_derivatives(model, q, order=1).H, atol=1e-12)
        _close(J, fd(lambda u: points(u)[0], q, H), "point Jacobians")
        _close(Hp, fd(lambda u: points(u, 1)[1], q, H), "point Hessians")
        _close(dJ, _along(lambda u: points(u, 1)[1], q, v), "Jacobians' rate")
        _close(dH, _along(lambda u: points(u, 2)[2], q, v), "Hessians' rate")
        np.testing.assert_array_equal(J[0], 0.0)  # the first joint's origin does not move


def test_origins_are_the_poses_points(arm, rng):
    """The origins of one forward-kinematics pass at q are the points of the pose of one
    frame Jacobian, entry for entry, whatever the links' data held before."""
    model, linkset = arm
    for _ in range(5):
        q = rng.uniform(model.q_min, model.q_max)
        alone = linkset.pose(q).points.copy()
        linkset.pose(rng.uniform(model.q_min, model.q_max))  # the links' data elsewhere
        origins = linkset.origins(q)
        assert len(origins) == model.nq + 1 and all(o.shape == (3,) for o in origins)
        np.testing.assert_allclose(np.array(origins), alone, rtol=0, atol=1e-15)


@pytest.mark.parametrize("kind", ["ball", "disc", "ellipse", "joints", "distance", "joint_distance", "line"])
def test_kernel_matches_its_numpy_reference(kind, arm, rng):
    """link_minima (compiled) against :func:`reference_minimum` and :func:`reference_root`
    (numpy): every output at every order, with and without joint rates, on links and on
    points (a = b), of S* and of d = √S* (:func:`ball_distance`)."""
    model, linkset = arm
    n = model.nq
    for q, v, c in _states(rng, model, linkset, 20):
        quad = {"disc": Quadric.ball(c, 0.08), "ellipse": _ellipsoid(model.m), "joints": _ellipsoid(model.m)
                }.get(kind, Quadric.ball(c))
        pose = linkset.pose(q)
        for along in (None, v):
            if kind in ("joints", "joint_distance"):
                index = np.arange(1, n + 1)
                links, start, end = linkset.joints(pose, index, 0.0, along), index, index
            else:
                links, start, end = linkset.links(pose, along), linkset.start, linkset.end
            for order in (0, 1, 2):
                points = reference_points(linkset, pose, order, along)
                ref = reference_minimum(points, start, end, quad, order, along, kind == "line")
                gain = 1.0  # d = √f divides f's rounding by 2d
                if kind == "line":
                    ours = line_distance(links, c, order)
                elif kind.endswith("distance"):
                    ours, ref = ball_distance(links, quad, order), reference_root(ref, along)
                    gain = max(1.0, 0.5 / ref[0].min())
                else:
                    ours = pseudo_distance(links, quad, order)
                for name, a, b in zip(("value", "lam", "point", "gradient", "hessian", "curvature",
                                       "hessian_rate"), ours, ref):
                    if b is None:
                        assert a is None, name
                        continue
                    scale = max(1.0, np.abs(b).max())
                    np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * scale * gain,
                                               err_msg=f"{name} order {order}")
            rate = pseudo_distance(links, quad, 2, curvature=False)
            assert rate.curvature is None and (along is None) == (rate.hessian_rate is None)


def test_derivatives_only_below_the_given_minimum(arm, rng):
    """pseudo_distance with ``below``: the links whose S* is below it carry the derivatives
    of the full call, the others zero ones; values, λ* and points are the full call's."""
    model, linkset = arm
    for q, v, c in _states(rng, model, linkset, 10):
        quad = Quadric.ball(c, 0.08)
        links = linkset.links(linkset.pose(q), v)
        full = pseudo_distance(links, quad, 2)
        below = np.full(len(full.value), 0.5 * (full.value.min() + full.value.max()))  # the nearer links
        part = pseudo_distance(links, quad, 2, below=below)
        near = full.value < below
        assert 0 < near.sum() < len(near)
        for name, a, b in zip(full._fields, part, full):
            expected = b if name in ("value", "lam", "point") else np.where(
                near.reshape((-1,) + (1,) * (b.ndim - 1)), b, 0.0)
            np.testing.assert_array_equal(a, expected, err_msg=name)
        none = pseudo_distance(links, quad, 2, below=np.full(len(near), -np.inf))
        assert not (none.gradient.any() or none.hessian.any() or none.curvature.any() or none.hessian_rate.any())


def test_hand_case_point_to_segment(links):
    """q = 0: the upper arm lies on the x axis from 0 to a2; a centre at (0.2, 0.5) is
    0.5 m from it with λ* = 0.2/a2, one at (−0.3, 0.4) 0.5 m from the shoulder (λ* = 0)."""
    at = links.at(np.zeros(3))
    m = euclidean(at, [0.2, 0.5])
    assert m.value[0] == pytest.approx(0.5, abs=1e-12) and m.lam[0] == pytest.approx(0.2 / P.A2, abs=1e-12)
    np.testing.assert_allclose(m.point[0], [0.2, 0.0], atol=1e-12)
    m = euclidean(at, [-0.3, 0.4])
    assert m.value[0] == pytest.approx(0.5, abs=1e-12) and m.lam[0] == 0.0


def test_hand_case_point_to_line(links):
    """q = 0: the upper arm lies on the x axis from 0 to a2. A centre at (−0.3, 0.4) is 0.4 m
    from its line (foot at x = −0.3, λ* = −0.3/a2, beyond the shoulder) though 0.5 m from
    the segment; one at (0.2, 0.5), whose foot lies on the link, is 0.5 m from both."""
    at = links.at(np.zeros(3))
    m = line_distance(at, [-0.3, 0.4], 0)
    assert m.value[0] == pytest.approx(0.4**2, abs=1e-12) and m.lam[0] == pytest.approx(-0.3 / P.A2, abs=1e-12)
    np.testing.assert_allclose(m.point[0], [-0.3, 0.0], atol=1e-12)
    assert line_distance(at, [0.2, 0.5], 0).value[0] == pytest.approx(0.25, abs=1e-12)


def test_line_distance_derivatives_against_finite_differences(arm, rng, fd):
    """The squared distance to each link's line (the thesis's Euclidean distance): ∇,
    Hess, vᵀ Hess v and the Hessian's rate along v, with feet on and beyond the links;
    on the Panda's links of zero length the value is the point's (λ* = 0)."""
    model, linkset = arm
    beyond = on = 0
    for q, v, c in _states(rng, model, linkset):
        def f(links, order=0):
            return line_distance(links, c, order)
        m = f(linkset.at(q, v), 2)
        length = np.linalg.norm(linkset.at(q).b.x - linkset.at(q).a.x, axis=1)
        real = length > 1e-9
        on += int(np.sum(real & (m.lam > 0) & (m.lam < 1)))
        beyond += int(np.sum(real & ((m.lam < 0) | (m.lam > 1))))
        _close(m.gradient, fd(lambda u: f(linkset.at(u)).value, q, H), "line gradient")
        _close(m.hessian, fd(lambda u: f(linkset.at(u), 1).gradient, q, H), "line Hessian")
        scale = max(1.0, np.abs(m.hessian).max())
        np.testing.assert_allclose(m.curvature, np.einsum("lqr,q,r->l", m.hessian, v, v), rtol=0,
                                   atol=1e-12 * scale)
        _close(m.hessian_rate, _along(lambda u: f(linkset.at(u), 2).hessian, q, v), "line Hessian rate")
    assert on > 10 and beyond > 10, (on, beyond)


@pytest.mark.parametrize("center, radius", [((0.35, -0.10), 0.08), ((0.5, 0.2), 0.05), ((0.2, -0.4), 0.12)])
def test_line_distance_is_mujocos_where_the_foot_is_on_the_link(model, links, rng, center, radius):
    """Where the foot of the perpendicular lies on the link, √d₁² − rᵢ − r is the plant's
    capsule–cylinder clearance (mj_geomDistance, apart: to 1e-9 m); elsewhere it is below it."""
    plant = Plant(Obstacle(center, radius))
    checked = 0
    for _ in range(30):
        q = rng.uniform(model.q_min, model.q_max)
        plant.reset(q)
        at = links.at(q)
        m = line_distance(at, center, 0)
        ours, theirs = np.sqrt(m.value) - at.radius - radius, plant.clearances()
        on = (m.lam > 0) & (m.lam < 1) & (theirs > 0)
        np.testing.assert_allclose(ours[on], theirs[on], rtol=0, atol=1e-9)
        assert np.all(ours <= theirs + 1e-5)
        checked += int(on.sum())
    assert checked > 0


def test_hand_case_zero_length_link(panda):
    """The Panda's first link (joint 1 to joint 2, one point): its distance is the
    distance to that point, λ* = 0."""
    at = ArmLinks(panda, PANDA_RADII).at(np.zeros(7))
    np.testing.assert_array_equal(at.a.x[0], at.b.x[0])
    c = at.a.x[0] + [0.3, 0.0, 0.4]
    m = euclidean(at, c, order=2)
    assert m.value[0] == pytest.approx(0.5, abs=1e-12) and m.lam[0] == 0.0
    assert np.all(np.isfinite(m.hessian))


@pytest.mark.parametrize("kind", ["euclidean", "squared", "pseudo_disc", "pseudo_ellipse"])
def test_distance_derivatives_against_finite_differences(kind, arm, rng, fd):
    """∇, Hess, vᵀ Hess v and (pseudo-distance) the Hessian's rate along v, on interior and
    clamped λ*."""
    model, linkset = arm
    interior = clamped = 0
    for q, v, c in _states(rng, model, linkset):
        if kind == "euclidean":
            def f(links, order=0):
                return euclidean(links, c, order)
        else:
            quads = {"squared": Quadric.ball(c), "pseudo_disc": Quadric.ball(c, 0.08)}
            quad = quads.get(kind, _ellipsoid(model.m))

            def f(links, order=0):
                return pseudo_distance(links, quad, order)
        m = f(linkset.at(q, v), 2)
        interior += int(np.sum((m.lam > 0) & (m.lam < 1)))
        clamped += int(np.sum((m.lam == 0) | (m.lam == 1)))
        _close(m.gradient, fd(lambda u: f(linkset.at(u)).value, q, H), f"{kind} gradient")
        _close(m.hessian, fd(lambda u: f(linkset.at(u), 1).gradient, q, H), f"{kind} Hessian")
        np.testing.assert_allclose(m.hessian, np.swapaxes(m.hessian, 1, 2), atol=1e-12)
        scale = max(1.0, np.abs(m.hessian).max())
        np.testing.assert_allclose(m.curvature, np.einsum("lqr,q,r->l", m.hessian, v, v), rtol=0,
                                   atol=1e-12 * scale)
        np.testing.assert_allclose(f(linkset.at(q, v), 1).curvature, m.curvature, rtol=0,
                                   atol=1e-12 * scale)
        if kind != "euclidean":
            _close(m.hessian_rate, _along(lambda u: f(linkset.at(u), 2).hessian, q, v),
                   f"{kind} Hessian rate")
    assert interior > 10 and clamped > 10, (interior, clamped)  # both branches were checked


def test_point_distance_derivatives(arm, rng, fd):
    """Points as links of zero length (a = b, the task priority's joints): d = |p − c|,
    its gradient, Hessian and vᵀ Hess v."""
    model, linkset = arm

    def joints(u, order=1, v=None):
        return linkset.joints(linkset.pose(u), np.arange(1, model.nq + 1), 0.0, v)

    for q, v, c in _states(rng, model, linkset, 20):
        m = euclidean(joints(q, 2, v), c, 2)
        np.testing.assert_allclose(m.value, np.linalg.norm(joints(q, 0).a.x - c, axis=1), rtol=1e-14)
        _close(m.gradient, fd(lambda u: euclidean(joints(u, 0), c, 0).value, q, H), "point gradient")
        _close(m.hessian, fd(lambda u: euclidean(joints(u), c, 1).gradient, q, H), "point Hessian")
        np.testing.assert_allclose(m.curvature, np.einsum("lqr,q,r->l", m.hessian, v, v), rtol=1e-10,
                                   atol=1e-12)


def test_pseudo_distance_of_a_disc_is_the_squared_distance_less_r2(arm, rng):
    model, linkset = arm
    for q, v, c in _states(rng, model, linkset):
        at = linkset.at(q)
        e, s = euclidean(at, c, 2), pseudo_distance(at, Quadric.ball(c, 0.08), 2)
        np.testing.assert_allclose(s.value, e.value**2 - 0.08**2, atol=1e-14)
        np.testing.assert_allclose(s.lam, e.lam, atol=1e-12)
        np.testing.assert_allclose(s.gradient, 2 * e.value[:, None] * e.gradient, atol=1e-12)


def test_pseudo_critical_point_minimises_the_quadric_along_the_link(arm, rng):
    """λ* of the ellipse (ellipsoid) is the minimiser of S(X(λ)) over λ ∈ [0, 1] (dense
    search), and it differs from the Euclidean nearest point to its centre somewhere."""
    model, linkset = arm
    quad = _ellipsoid(model.m)
    lam = np.linspace(0.0, 1.0, 20001)
    differs = False
    for q, _, _ in _states(rng, model, linkset, 20):
        at = linkset.at(q)
        m = pseudo_distance(at, quad, 0)
        for i in range(len(at.a.x)):
            X = at.a.x[i] + lam[:, None] * (at.b.x[i] - at.a.x[i])
            S = quad.value(X)
            assert m.value[i] <= S.min() + 1e-12
            if np.ptp(S) > 1e-9:  # a link of zero length has every λ
                assert abs(m.lam[i] - lam[np.argmin(S)]) <= 1e-4  # the grid's step is 5e-5
        differs |= bool(np.any(np.abs(m.lam - euclidean(at, quad.center, 0).lam) > 0.05))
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


def test_below_names_the_elements_under_their_limits_and_nan():
    """below(): the indices whose value is under its own limit, or NaN; values beyond the
    limits' count are not candidates."""
    assert below([0.1, 0.5, np.nan, 0.2, 0.0], [0.3, 0.3, 0.3, 0.1]) == [0, 2]
    assert below([0.3, np.inf], [0.3, np.inf]) == [] and below([], []) == []


def test_the_nearest_element_is_the_first_smallest_or_the_first_nan():
    """nearest_element(): the index of the smallest clearance and the clearance (the first
    of equal ones), the first NaN wherever one is, index 0 of all +inf."""
    assert nearest_element([0.3, 0.1, 0.2, 0.1]) == (1, 0.1)
    k, d = nearest_element([0.3, -0.5, np.nan, 0.1, np.nan])
    assert k == 2 and np.isnan(d)
    assert nearest_element([np.inf, np.inf]) == (0, np.inf)


def test_the_smallest_clearance_is_nan_where_one_is():
    """smallest(): the minimum of a list of clearances, NaN wherever a NaN sits in it
    (Python's min would skip one that is not first), +inf for no obstacle."""
    values = [0.3, -0.02, 0.5, np.inf]
    assert smallest(values) == -0.02 and smallest([np.inf] * 3) == np.inf
    for k in range(len(values)):
        with_nan = values[:k] + [np.nan] + values[k + 1:]
        assert np.isnan(smallest(with_nan)), with_nan
