r"""Quadratic criteria of chapter II: joint-velocity and joint-position norms."""

from __future__ import annotations

import functools

import numpy as np

from .base import Criterion, diagonal_rows, register_criterion


@register_criterion("joint_velocity_norm")
class JointVelocityNorm(Criterion):
    r"""h = Σ q̇ᵢ² [rad²/s²], the thesis's energy-like self-motion criterion (digest §3).
    Its gradient 2q̇ in the self-motion term damps the internal motion."""

    variable = "dq"

    def __init__(self, model=None):
        pass

    def value(self, q, dq):
        return float(dq @ dq)

    def gradient(self, q, dq):
        return 2.0 * np.asarray(dq, dtype=float)

    def hessian(self, q, dq):
        return 2.0 * np.eye(len(dq))

    def hessian_rate(self, q, dq, v):
        return np.zeros((len(dq), len(dq)))  # constant Hessian


@register_criterion("joint_position_norm")
class JointPositionNorm(Criterion):
    r"""h = Σ qᵢ² [rad²], the criterion of the thesis's extended-Jacobian test (digest §3)."""

    variable = "q"

    def __init__(self, model=None):
        pass

    def value(self, q, dq):
        return float(q @ q)

    def gradient(self, q, dq):
        return 2.0 * np.asarray(q, dtype=float)

    def hessian(self, q, dq):
        return 2.0 * np.eye(len(q))

    def hessian_rate(self, q, dq, v):
        return np.zeros((len(q), len(q)))  # constant Hessian

    def float_derivatives(self, q, dq, v):
        x = q.tolist()
        return sum(a * a for a in x), [2.0 * a for a in x], *_constant_rows(len(x))


@functools.lru_cache(maxsize=None)
def _constant_rows(n: int):
    """(rows of 2 I, rows of 0) for n joints, built once (shared: read-only)."""
    return (tuple(map(tuple, diagonal_rows([2.0] * n))), tuple(map(tuple, diagonal_rows([0.0] * n))))
