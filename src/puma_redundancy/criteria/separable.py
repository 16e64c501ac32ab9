r"""Derivatives of a separable criterion, h(x) = Σ_i f_i(x_i): one term per joint.

Its Hessian is diagonal, diag(f_i''), and the Hessian's rate along a direction v is
diag(f_i''' v_i). The joint norms and the joint-limit criteria (h1, h2, h3) are of this
form and give their per-joint derivatives as arrays over the joints.
"""

from __future__ import annotations

import numpy as np

from .criterion import Derivatives


def separable_derivatives(value: float, d1: np.ndarray, d2: np.ndarray | None = None,
                          d3: np.ndarray | None = None, along: np.ndarray | None = None) -> Derivatives:
    """:class:`~.criterion.Derivatives` of h = Σ_i f_i(x_i) from h and the per-joint
    derivatives f_i′ (``d1``), f_i″ (``d2``, None for first order) and f_i‴ (``d3``), all
    (n,): ∇h = f′, Hess h = diag(f″), its rate along v = diag(f‴ ⊙ v) (None without v)."""
    if d2 is None:
        return Derivatives(value, d1)
    rate = None if along is None else np.diag(d3 * along)
    return Derivatives(value, d1, np.diag(d2), rate)
