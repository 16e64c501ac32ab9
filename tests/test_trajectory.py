"""TrapezoidalCircle: on the circle, derivatives consistent, the trapezoidal law."""

from __future__ import annotations

import numpy as np
import pytest

from puma_redundancy.control.trajectory import TrapezoidalCircle

#: Time step of the central differences [s]: truncation ~h²·|x'''| ≈ 1e-12, round-off
#: ~ε/h ≈ 1e-10 on positions of order 1 m.
H = 1e-6
#: Tolerance of those differences [m/s, m/s²].
FD_TOL = 1e-6
#: Half-width [s] of the gap around the instants where ẍ jumps in the continuity check.
EPS = 1e-9


@pytest.fixture(params=[(1, 1.0, 0.0), (3, -1.0, 1.0)], ids=["ccw-1rev", "cw-3rev"])
def circle(request):
    revolutions, direction, start_angle = request.param
    return TrapezoidalCircle(center=(0.3, 0.4), radius=0.15, period=4.0, revolutions=revolutions,
                             accel_time=1.0, start_angle=start_angle, direction=int(direction))


def _switches(c):
    T, ta = c.period, c.accel_time
    return np.array([k * T + s for k in range(c.revolutions) for s in (0.0, ta, T - ta)] + [c.duration])


def _smooth_times(c, count=200, seed=1):
    """Random instants at least 10 H away from every switching instant."""
    t = np.random.default_rng(seed).uniform(0, c.duration, count)
    return t[np.min(np.abs(t[:, None] - _switches(c)[None, :]), axis=1) > 10 * H]


def test_on_the_circle(circle):
    for t in np.linspace(0, circle.duration, 501):
        x = circle(t).x
        assert abs(np.linalg.norm(x - circle.center) - circle.radius) <= 1e-12
    x0 = circle(0.0).x
    np.testing.assert_allclose(x0, np.array(circle.center) + circle.radius * np.array(
        [np.cos(circle.start_angle), np.sin(circle.start_angle)]), atol=1e-15)


def test_velocity_and_acceleration_against_finite_differences(circle):
    for t in _smooth_times(circle):
        ref = circle(t)
        dx_fd = (circle(t + H).x - circle(t - H).x) / (2 * H)
        ddx_fd = (circle(t + H).dx - circle(t - H).dx) / (2 * H)
        np.testing.assert_allclose(ref.dx, dx_fd, rtol=0, atol=FD_TOL)
        np.testing.assert_allclose(ref.ddx, ddx_fd, rtol=0, atol=FD_TOL)


def test_position_and_velocity_continuous_at_switches(circle):
    vmax = circle.radius * 2 * np.pi / (circle.period - circle.accel_time)
    amax = max(np.linalg.norm(circle(t).ddx) for t in np.linspace(0, circle.duration, 401))
    for ts in _switches(circle)[1:-1]:
        a, b = circle(ts - EPS), circle(ts + EPS)
        assert np.linalg.norm(b.x - a.x) <= 2 * EPS * vmax * 1.001 + 1e-15
        assert np.linalg.norm(b.dx - a.dx) <= 2 * EPS * amax * 1.001 + 1e-15


def test_trapezoidal_law(circle):
    T, ta = circle.period, circle.accel_time
    rate = 2 * np.pi / (T - ta)
    for k in range(circle.revolutions):
        s, ds, _ = circle.angle(k * T)
        assert s == pytest.approx(2 * np.pi * k, abs=1e-12) and ds == 0.0
        np.testing.assert_array_equal(circle(k * T).dx, [0.0, 0.0])
        # plateau at the rate that covers 2π in one revolution, constant s̈ in the ramps
        for tau in np.linspace(ta, T - ta, 7):
            assert circle.angle(k * T + tau)[1] == pytest.approx(rate, rel=1e-12)
        for tau in np.linspace(0.01, ta - 0.01, 5):
            assert circle.angle(k * T + tau)[2] == pytest.approx(rate / ta, rel=1e-12)
            assert circle.angle(k * T + T - tau)[2] == pytest.approx(-rate / ta, rel=1e-12)
    s_end, ds_end, _ = circle.angle(circle.duration)
    assert s_end == pytest.approx(2 * np.pi * circle.revolutions, rel=1e-12)
    assert ds_end == 0.0
    np.testing.assert_allclose(circle(circle.duration).dx, 0.0, atol=1e-15)


def test_revolutions_back_to_back_repeat(circle):
    for t in np.linspace(0, circle.period, 37):
        for k in range(1, circle.revolutions):
            a, b = circle(t), circle(t + k * circle.period)
            np.testing.assert_allclose(b.x, a.x, atol=1e-12)
            np.testing.assert_allclose(b.dx, a.dx, atol=1e-12)
    assert circle.duration == circle.period * circle.revolutions


def test_direction(circle):
    """σ = +1 turns counter-clockwise in (x, z): (x − c) × ẋ > 0; σ = −1 the reverse."""
    for t in _smooth_times(circle, 20):
        r, v = circle(t).x - circle.center, circle(t).dx
        assert np.sign(r[0] * v[1] - r[1] * v[0]) == circle.direction


def test_clamped_outside_the_duration(circle):
    np.testing.assert_array_equal(circle(-1.0).x, circle(0.0).x)
    end = circle(circle.duration + 1.0)
    np.testing.assert_array_equal(end.x, circle(circle.duration).x)
    np.testing.assert_array_equal(end.dx, [0.0, 0.0])


def test_points_on_the_circle(circle):
    pts = circle.points(50)
    assert pts.shape == (50, 2)
    np.testing.assert_allclose(np.linalg.norm(pts - circle.center, axis=1), circle.radius, atol=1e-15)


@pytest.mark.parametrize("bad, field", [
    (dict(radius=0.0), "radius"), (dict(radius=-0.1), "radius"),
    (dict(period=0.0), "period"),
    (dict(accel_time=0.0), "accel_time"), (dict(accel_time=-1.0), "accel_time"),
    (dict(accel_time=2.5), "accel_time"),  # > period / 2 = 2 s
    (dict(revolutions=0), "revolutions"), (dict(revolutions=1.5), "revolutions"),
    (dict(revolutions="2"), "revolutions"),
    (dict(direction=0), "direction"), (dict(direction=2), "direction"),
])
def test_constructor_rejects_bad_parameters(bad, field):
    params = dict(center=(0.0, 0.0), radius=0.1, period=4.0, revolutions=1, accel_time=1.0) | bad
    with pytest.raises(ValueError, match=f"trajectory.{field} must be"):
        TrapezoidalCircle(**params)


def test_accel_time_half_period_is_a_triangle():
    """accel_time = period/2 is valid: no plateau, peak rate at mid-revolution."""
    c = TrapezoidalCircle(center=(0.0, 0.0), radius=0.1, period=4.0, accel_time=2.0)
    assert c.angle(2.0)[1] == pytest.approx(2 * np.pi / 2.0)
    assert c.angle(c.duration)[0] == pytest.approx(2 * np.pi)
