r"""A posture criterion h0 = ½ k_0 |q − q_p|² (q_p [rad], k_0 ≥ 0), a criterion of q.

The obstacle extended Jacobian adds it to the anti-collision penalty (the thesis, ch. V):
a penalty that vanishes away from the obstacle cannot alone give an optimality condition
Nᵀ∇h = 0 everywhere, the posture term does (the arm stays, away from the obstacle, at
the point of each self-motion fibre nearest q_p). Its Hessian k_0 I is constant, its
rate zero.
"""

from __future__ import annotations

import numpy as np

from .criterion import Criterion, Derivatives


class Posture(Criterion):
    """h0 = ½ k_0 |q − q_p|² (module doc).

    Args:
        posture: q_p [rad] (n,); weight: k_0 [1/rad² for a dimensionless h].
    """

    variable = "q"

    def __init__(self, posture, weight: float):
        self.posture = np.asarray(posture, dtype=float)
        self.weight = float(weight)
        n = len(self.posture)
        self._hessian, self._zero = self.weight * np.eye(n), np.zeros((n, n))  # constant: built once
        for a in (self._hessian, self._zero):
            a.flags.writeable = False

    def evaluate(self, q, dq=None, order=1, along=None) -> Derivatives:
        e = np.asarray(q, dtype=float) - self.posture
        if order < 2:
            return Derivatives(0.5 * self.weight * float(e @ e), self.weight * e)
        return Derivatives(0.5 * self.weight * float(e @ e), self.weight * e, self._hessian,
                           None if along is None else self._zero)
