r"""Criteria: scalar functions h of the state with their gradient and Hessian.

A criterion depends on one variable, q [rad] or q̇ [rad/s] (``variable``); its gradient
and Hessian are taken with respect to that variable. Gradient-projection resolvers use
∇h, the extended Jacobian also needs Hess h and its rate along the motion
(:meth:`Criterion.hessian_rate`). Every registered criterion is checked against finite
differences in ``tests/test_criteria.py``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..registry import Registry

#: Step [units of the variable, rad for q] of the project's central differences along a
#: unit direction: the default :meth:`Criterion.hessian_rate` (a difference of the
#: Hessian), the general extended Jacobian's (d/dt ∂g/∂q) q̇ and the general integrable
#: inverse's Ġ (the planar paths are exact). Truncation grows as s², round-off as
#: ε_mach/s, balanced near ε_mach^(1/3) ≈ 6e-6. Measured on the PUMA (10 random states,
#: against a Richardson-extrapolated reference): ≤ 5e-9 relative error for both null-space
#: bases of the extended Jacobian at 1e-5 rad (up to 9e-9 near a pole of the split's N,
#: tests/test_extended_jacobian.py).
FD_STEP = 1e-5

CRITERIA: Registry = Registry("criterion")
register_criterion = CRITERIA.register


@dataclass(frozen=True)
class Derivatives:
    r"""A criterion h and its derivatives at one state, with respect to its variable
    (q [rad] or q̇ [rad/s], :attr:`Criterion.variable`).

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
    """h(q, q̇) with ∇h and Hess h with respect to ``variable`` ("q" or "dq")."""

    variable: str = "q"

    def evaluate(self, q: np.ndarray, dq: np.ndarray, order: int = 1,
                 along: np.ndarray | None = None) -> Derivatives:
        """h and ∇h at (q, q̇); with ``order=2`` also Hess h; with ``along`` = v (needs
        order 2) also the Hessian's rate along v. TRANSITIONAL default from the old methods."""
        h, g = self.value_and_gradient(q, dq)
        if order < 2:
            return Derivatives(h, g)
        H = np.asarray(self.hessian(q, dq), dtype=float)
        R = None if along is None else np.asarray(self.hessian_rate(q, dq, along), dtype=float)
        return Derivatives(h, g, H, R)

    def value(self, q: np.ndarray, dq: np.ndarray) -> float:
        return self.evaluate(q, dq).value

    def gradient(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return self.evaluate(q, dq).gradient

    def hessian(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return self.evaluate(q, dq, order=2).hessian

    def value_and_gradient(self, q: np.ndarray, dq: np.ndarray) -> tuple[float, np.ndarray]:
        """(h, ∇h) at one state; criteria that share work between the two override it
        (a gradient-projection resolver asks for both every control step)."""
        return self.value(q, dq), self.gradient(q, dq)

    def value_and_gradient_at(self, kin) -> tuple[float, np.ndarray]:
        """(h, ∇h) at the measured state of ``kin`` (a Kinematics), what the resolvers ask
        every control step; criteria of J override it to use kin.J (no kinematics call)."""
        return self.value_and_gradient(kin.q, kin.dq)

    def value_and_gradient_list(self, kin) -> tuple[float, list]:
        """:meth:`value_and_gradient_at` with ∇h as a list of floats, for resolvers that go on
        in floats (dynamic α); criteria computed per joint in floats override it and skip
        the array (≈ 0.5 µs per call)."""
        h, grad = self.value_and_gradient_at(kin)
        return h, grad.tolist()

    def hessian_rate(self, q: np.ndarray, dq: np.ndarray, v: np.ndarray) -> np.ndarray:
        """d/ds Hess h at s = 0 with the variable moved by s v (q + s v for a criterion of q,
        q̇ + s v for one of q̇), (n, n) [Hessian units per unit of v]: the extended
        Jacobian's (d/dt ∂g/∂q) q̇ with v = q̇. This default is a central difference of
        :meth:`hessian` along v/|v| (:data:`FD_STEP`), scaled by |v|; criteria
        with a closed form override it."""
        v = np.asarray(v, dtype=float)
        speed = float(np.linalg.norm(v))
        if speed == 0.0:
            return np.zeros((len(v), len(v)))
        step = (FD_STEP / speed) * v
        if self.variable == "q":
            plus, minus = self.hessian(q + step, dq), self.hessian(q - step, dq)
        else:
            plus, minus = self.hessian(q, dq + step), self.hessian(q, dq - step)
        return (np.asarray(plus, dtype=float) - np.asarray(minus, dtype=float)) * (speed / (2 * FD_STEP))

    def float_derivatives(self, q: np.ndarray, dq: np.ndarray, v: np.ndarray):
        """(h, ∇h, Hess h, :meth:`hessian_rate` along v) at one state as a float and nested
        Python lists (n, n × n rows): what the planar extended Jacobian needs per control
        step, in one call. This default converts the array methods; criteria with cheap
        per-joint terms override it in floats (≈ 1 µs against ≈ 5 µs for the four array
        calls and conversions)."""
        h, grad = self.value_and_gradient(q, dq)
        return (h, grad.tolist(), np.asarray(self.hessian(q, dq), dtype=float).tolist(),
                np.asarray(self.hessian_rate(q, dq, v), dtype=float).tolist())


class FloatGradientCriterion(Criterion):
    """A criterion whose value and gradient are written per joint in Python floats, in
    :meth:`_value_and_gradient_floats` (q → (h, ∇h as a list)): the array and the list
    forms the resolvers ask for both come from it."""

    @abstractmethod
    def _value_and_gradient_floats(self, q) -> tuple[float, list]: ...

    def value_and_gradient(self, q, dq):
        h, grad = self._value_and_gradient_floats(q)
        return h, np.array(grad)

    def value_and_gradient_list(self, kin):
        return self._value_and_gradient_floats(kin.q)


#: Evaluations a :class:`QMemo` keeps: q, and q ± δ where a caller takes a central
#: difference (the general extended Jacobian, the base class's hessian_rate).
MEMO_SIZE = 3


class QMemo:
    """The last :data:`MEMO_SIZE` results of a pure function of q, on the exact q (its
    bytes), newest first: value, gradient, Hessian and rate at one q share one evaluation.
    ``clear()`` empties it."""

    def __init__(self):
        self._items: list = []

    @staticmethod
    def key(q) -> bytes:
        return np.asarray(q, dtype=float).tobytes()

    def get(self, key):
        """The result kept for ``key``, or None."""
        for k, hit in self._items:
            if k == key:
                return hit
        return None

    def put(self, key, value):
        """Keep ``value`` for ``key``, replacing what was kept for it (the oldest result beyond
        MEMO_SIZE goes); returns it."""
        items = self._items
        for i, (k, _) in enumerate(items):
            if k == key:  # e.g. a Hessian-free evaluation superseded by one with the Hessian
                del items[i]
                break
        items.insert(0, (key, value))
        del self._items[MEMO_SIZE:]
        return value

    def clear(self):
        self._items.clear()


def diagonal_rows(d) -> list[list[float]]:
    """The rows of diag(d) as nested float lists (for :meth:`Criterion.float_derivatives`)."""
    n = len(d)
    return [[d[i] if j == i else 0.0 for j in range(n)] for i in range(n)]


def make_criterion(name: str, model=None, **params) -> Criterion:
    """Build the registered criterion ``name`` for ``model`` (a RobotModel)."""
    return CRITERIA.get(name)(model=model, **params)
