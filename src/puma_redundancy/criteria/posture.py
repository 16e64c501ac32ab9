r"""A posture criterion h0 = ½ k_0 |q − q_p|² (q_p [rad], k_0 ≥ 0), a criterion of q.

The obstacle extended Jacobian adds it to the anti-collision penalty (the thesis, ch. V):
a penalty that vanishes away from the obstacle cannot alone give an optimality condition
Nᵀ∇h = 0 everywhere, the posture term does (the arm stays, away from the obstacle, at
the point of each self-motion fibre nearest q_p). Its Hessian k_0 I is constant, its
rate zero.
"""

from __future__ import annotations

import numba
import numpy as np

from ..errors import InvalidParameter
from .criterion import Criterion, Derivatives

@numba.njit(cache=True)
def add_posture(q, posture, weight, grad):
    """h0 = ½ k_0 |q − q_p|² (returned) of q, q_p (n,) [rad] and k_0 = ``weight``
    [1/rad²], with ∇h0 = k_0 (q − q_p) added into ``grad`` (n,): the law of :class:`Posture`
    (its Hessian k_0 I is :attr:`Posture.hessian`), compiled so that a resolver's compiled
    step adds it to another criterion's terms (the caller checks the shapes: q, q_p and
    ``grad`` of one length n)."""
    value = 0.0
    for i in range(q.shape[0]):
        e = q[i] - posture[i]
        value += e * e
        grad[i] += weight * e
    return 0.5 * weight * value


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
        #: Hess h0 = k_0 I (n, n), constant: built once
        self.hessian = self.weight * np.eye(n)
        self._zero = np.zeros((n, n))
        for a in (self.hessian, self._zero):
            a.flags.writeable = False
        #: (q_p, k_0, Hess h0): the law's constants as a compiled step takes them
        #: (:func:`add_posture` and the constant Hessian), one tuple
        self.kernel_arguments = (self.posture, self.weight, self.hessian)

    def evaluate(self, q, dq=None, order=1, along=None) -> Derivatives:
        q = np.asarray(q, dtype=float)
        if q.shape != self.posture.shape:
            raise InvalidParameter(f"the posture criterion takes {len(self.posture)} joint angles [rad], got q of "
                                   f"shape {q.shape}")
        grad = np.zeros(len(self.posture))
        value = add_posture(q, self.posture, self.weight, grad)
        if order < 2:
            return Derivatives(value, grad)
        return Derivatives(value, grad, self.hessian, None if along is None else self._zero)
