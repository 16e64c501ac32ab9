r"""Criteria: scalar functions h of the state with their derivatives.

A criterion depends on one variable, q [rad] or q̇ [rad/s] (``variable``); its derivatives
are taken with respect to that variable. It implements one method, :meth:`Criterion.evaluate`,
which returns a frozen :class:`Derivatives`: gradient-projection resolvers use h and ∇h;
the extended Jacobian also needs Hess h and its rate along the motion. Every registered
criterion is checked against finite differences in ``tests/test_criteria.py``, on every
robot fixture, with :func:`~puma_redundancy.criteria.check.check_criterion`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from ..errors import InvalidParameter
from ..registry import Registry

CRITERIA: Registry = Registry("criterion")
register_criterion = CRITERIA.register


class Derivatives(NamedTuple):
    r"""A criterion h and its derivatives at one state, with respect to its variable
    (q [rad] or q̇ [rad/s], :attr:`Criterion.variable`). Immutable; a named tuple, whose
    construction costs a third of a frozen dataclass's (it is built several times in a
    control step).

    Attributes:
        value: h.
        gradient: ∇h (n,).
        hessian: Hess h (n, n), or None where it was not asked for (``order=1``).
        hessian_rate: d/ds Hess h at s = 0 with the variable moved by s v, (n, n) [Hessian
            units per unit of v], or None where no direction was given. With v = q̇ it is
            the rate d/dt Hess h the extended Jacobian needs.
    """

    value: float
    gradient: np.ndarray
    hessian: np.ndarray | None = None
    hessian_rate: np.ndarray | None = None


class Criterion(ABC):
    """h(q, q̇) and its derivatives with respect to ``variable`` ("q" or "dq")."""

    variable: str = "q"

    @abstractmethod
    def evaluate(self, q: np.ndarray, dq: np.ndarray, order: int = 1,
                 along: np.ndarray | None = None) -> Derivatives:
        """h and ∇h at (q, q̇); with ``order=2`` also Hess h; with ``along`` = v (with
        order 2) also the Hessian's rate along v. A criterion may return more than asked."""


def make_criterion(name: str, model=None, **params) -> Criterion:
    """Build the registered criterion ``name`` for ``model`` (a RobotModel)."""
    return CRITERIA.get(name)(model=model, **params)


def criterion_builder(criterion, params: dict | None = None, variable: str | None = None, who: str = "resolver"):
    """A function model ↦ Criterion for a resolver's ``criterion`` parameter: a registered
    name built with ``params`` for the run's model, or a :class:`Criterion` instance used
    as it is. Checked now, with one-line InvalidParameter: an unknown name (listing the
    valid ones), ``params`` beside an instance, or a criterion of the wrong ``variable``."""
    if isinstance(criterion, Criterion):
        if params:
            raise InvalidParameter(f"{who}: criterion_params go with a criterion name; an instance carries its own")
        have = criterion.variable
        build = (lambda model: criterion)
    elif isinstance(criterion, str):
        factory = CRITERIA.get(criterion)  # UnknownName lists the valid ones
        have = getattr(factory, "variable", variable)
        params = dict(params or {})
        build = (lambda model: make_criterion(criterion, model, **params))
    else:
        raise InvalidParameter(f"{who} criterion must be a registered name or a Criterion instance, got {criterion!r}")
    if variable is not None and have != variable:
        raise InvalidParameter(f"{who} needs a criterion of {variable}, {criterion!r} is of {have}")
    return build
