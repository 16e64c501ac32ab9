r"""Criteria: scalar functions h of the state with their gradient and Hessian.

A criterion depends on one variable, q [rad] or q̇ [rad/s] (``variable``); its gradient
and Hessian are taken with respect to that variable. Gradient-projection resolvers use
∇h, the extended Jacobian also needs Hess h. Every registered criterion is checked
against finite differences in ``tests/test_criteria.py``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..registry import Registry

CRITERIA: Registry = Registry("criterion")
register_criterion = CRITERIA.register


class Criterion(ABC):
    """h(q, q̇) with ∇h and Hess h with respect to ``variable`` ("q" or "dq")."""

    variable: str = "q"

    @abstractmethod
    def value(self, q: np.ndarray, dq: np.ndarray) -> float: ...

    @abstractmethod
    def gradient(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def hessian(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray: ...

    def value_and_gradient(self, q: np.ndarray, dq: np.ndarray) -> tuple[float, np.ndarray]:
        """(h, ∇h) at one state; criteria that share work between the two override it
        (a gradient-projection resolver asks for both every control step)."""
        return self.value(q, dq), self.gradient(q, dq)


def make_criterion(name: str, model=None, **params) -> Criterion:
    """Build the registered criterion ``name`` for ``model`` (a RobotModel)."""
    return CRITERIA.get(name)(model=model, **params)
