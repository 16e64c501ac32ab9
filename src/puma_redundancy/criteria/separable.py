r"""Derivatives of a separable criterion, h(x) = Σ_i f_i(x_i): one term per joint.

Its Hessian is diagonal, diag(f_i''), and the Hessian's rate along a direction v is
diag(f_i''' v_i). The joint norms and the joint-limit criteria (h1, h2, h3) are of this
form and give their per-joint derivatives as arrays over the joints.
"""

from __future__ import annotations

import numpy as np

from .criterion import Derivatives


def separable_derivatives(value: float, d1: np.ndarray, d2=None, d3: np.ndarray | None = None,
                          along: np.ndarray | None = None) -> Derivatives:
    """:class:`~.criterion.Derivatives` of h = Σ_i f_i(x_i) from h and the per-joint
    derivatives f_i′ (``d1``), f_i″ (``d2``, (n,) or one number for all joints; None for
    first order) and f_i‴ (``d3``, (n,); None where it is zero), all (n,): ∇h = f′,
    Hess h = diag(f″), its rate along v = diag(f‴ ⊙ v) (None without v)."""
    if d2 is None:
        return Derivatives(value, d1)
    return Derivatives(value, d1, _diagonal(len(d1), d2),
                       None if along is None else _diagonal(len(d1), 0.0 if d3 is None else d3 * along))


def _diagonal(n: int, entries) -> np.ndarray:
    """The (n, n) matrix with ``entries`` on its diagonal (written through the flat view:
    a third of np.diag's cost at these sizes, where it is built every control step)."""
    D = np.zeros((n, n))
    D.flat[::n + 1] = entries
    return D
