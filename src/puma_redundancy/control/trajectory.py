r"""Desired tool paths: the thesis's circle with a trapezoidal velocity law (the thesis, annex A).

Per revolution the angle s(t) ∈ [0, 2π] follows a trapezoidal velocity law: constant
angular acceleration for ``accel_time``, a plateau, and a symmetric deceleration, with
zero rate at both ends. Revolutions follow each other back to back (each starts at rest
where the previous one stopped, as in the thesis's cyclicity runs):

    xd(t) = cx + R cos(θ0 + σ s(t)),   zd(t) = cz + R sin(θ0 + σ s(t))

with σ = ±1 the direction. First and second derivatives are exact (piecewise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..resolvers.resolver import Reference


@dataclass(frozen=True)
class TrapezoidalCircle:
    """Circle in the x-z plane traced with a trapezoidal velocity law on the angle.

    Args:
        center: (x, z) [m].
        radius: R [m], > 0.
        period: duration of one revolution [s].
        revolutions: number of revolutions, back to back.
        accel_time: duration of the acceleration (and deceleration) phase [s],
            0 < accel_time ≤ period / 2.
        start_angle: θ0 [rad], where on the circle the tool starts.
        direction: +1 counter-clockwise in (x, z), −1 clockwise.
    """

    center: tuple[float, float]
    radius: float
    period: float = 4.0
    revolutions: int = 1
    accel_time: float = 1.0
    start_angle: float = 0.0
    direction: int = 1

    def __post_init__(self):
        if not self.radius > 0:
            raise ValueError(f"trajectory.radius must be > 0 m, got {self.radius}")
        if not self.period > 0:
            raise ValueError(f"trajectory.period must be > 0 s, got {self.period}")
        if not (isinstance(self.revolutions, (int, np.integer)) and self.revolutions >= 1):
            raise ValueError(f"trajectory.revolutions must be an integer >= 1, got {self.revolutions}")
        if not 0 < self.accel_time <= self.period / 2:
            raise ValueError(
                f"trajectory.accel_time must be in (0, period/2 = {self.period / 2}] s, got {self.accel_time}"
            )
        if self.direction not in (1, -1):
            raise ValueError(f"trajectory.direction must be 1 or -1, got {self.direction}")

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return self.period * self.revolutions

    def angle(self, t: float) -> tuple[float, float, float]:
        """s(t) [rad] accumulated over the revolutions, with ṡ [rad/s] and s̈ [rad/s²]."""
        T, ta = self.period, self.accel_time
        t = min(max(t, 0.0), self.duration)
        k = min(int(t // T), self.revolutions - 1)
        tau = t - k * T
        rate = 2 * np.pi / (T - ta)  # plateau rate
        acc = rate / ta
        if tau < ta:
            s, ds, dds = 0.5 * acc * tau**2, acc * tau, acc
        elif tau <= T - ta:
            s, ds, dds = 0.5 * acc * ta**2 + rate * (tau - ta), rate, 0.0
        else:
            r = T - tau
            s, ds, dds = 2 * np.pi - 0.5 * acc * r**2, acc * r, -acc
        return 2 * np.pi * k + s, ds, dds

    def __call__(self, t: float) -> Reference:
        # Evaluated twice per control step: written with Python floats (math.cos/sin, one
        # np.array per vector), ≈ 5× faster than the same formulas on small numpy arrays.
        s, ds, dds = self.angle(t)
        th = self.start_angle + self.direction * s
        dth, ddth = self.direction * ds, self.direction * dds
        c, sn = math.cos(th), math.sin(th)
        R = self.radius
        v, a, cent = R * dth, R * ddth, R * dth**2  # tangential speed, acceleration; centripetal
        x = np.array([self.center[0] + R * c, self.center[1] + R * sn])
        dx = np.array([v * -sn, v * c])
        ddx = np.array([a * -sn - cent * c, a * c - cent * sn])
        return Reference(x, dx, ddx)

    def points(self, n: int = 200) -> np.ndarray:
        """n points (n, 2) on the circle, for drawing and reach checks."""
        th = np.linspace(0, 2 * np.pi, n)
        return np.column_stack([self.center[0] + self.radius * np.cos(th), self.center[1] + self.radius * np.sin(th)])
