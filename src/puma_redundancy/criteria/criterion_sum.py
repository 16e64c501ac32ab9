r"""A sum of criteria h = Σ hⱼ of one variable, built from criterion objects (e.g. the
obstacle extended Jacobian's posture + penalty): value, gradient, Hessian and the
Hessian's rate are the sums of the terms'."""

from __future__ import annotations

from ..errors import InvalidParameter
from .criterion import Criterion, Derivatives


class CriterionSum(Criterion):
    """h = Σ hⱼ of criteria of the same variable ("q" or "dq")."""

    def __init__(self, *terms: Criterion):
        if not terms:
            raise InvalidParameter("a sum of criteria needs at least one term")
        variables = {t.variable for t in terms}
        if len(variables) != 1:
            raise InvalidParameter(f"a sum of criteria needs one variable, got {sorted(variables)}")
        self.terms = terms
        self.variable = variables.pop()

    def evaluate(self, q, dq=None, order=1, along=None) -> Derivatives:
        first, *rest = (t.evaluate(q, dq, order, along) for t in self.terms)
        value, grad, hess, rate = first.value, first.gradient, first.hessian, first.hessian_rate
        for d in rest:
            value, grad = value + d.value, grad + d.gradient
            if order >= 2:
                hess = hess + d.hessian
                if along is not None:
                    rate = rate + d.hessian_rate
        return Derivatives(value, grad, hess if order >= 2 else None,
                           rate if order >= 2 and along is not None else None)
