r"""Quadratic criteria of the thesis's chapter II: the joint-velocity and joint-position
norms, h = Σ xᵢ² with x = q̇ or q (separable, constant Hessian 2 I)."""

from __future__ import annotations

import numpy as np

from .criterion import Criterion, Derivatives, register_criterion
from .separable import separable_derivatives


def _square_norm(x, order: int, along) -> Derivatives:
    """h = Σ xᵢ², ∇h = 2x, Hess h = 2 I, its rate 0 (the per-joint terms xᵢ²)."""
    x = np.asarray(x, dtype=float)
    h = float(x.dot(x))
    if order < 2:
        return separable_derivatives(h, 2.0 * x)
    return separable_derivatives(h, 2.0 * x, 2.0, None, along)


@register_criterion("joint_velocity_norm")
class JointVelocityNorm(Criterion):
    r"""h = Σ q̇ᵢ² [rad²/s²], the thesis's energy-like self-motion criterion (ch. II). Its
    gradient 2q̇ in the self-motion term α (I − J⁺J) ∇h damps the internal motion."""

    variable = "dq"

    def __init__(self, model=None):
        pass

    def evaluate(self, q, dq, order=1, along=None):
        return _square_norm(dq, order, along)


@register_criterion("joint_position_norm")
class JointPositionNorm(Criterion):
    r"""h = Σ qᵢ² [rad²], the criterion of the thesis's extended-Jacobian test (ch. II)."""

    variable = "q"

    def __init__(self, model=None):
        pass

    def evaluate(self, q, dq, order=1, along=None):
        return _square_norm(q, order, along)
