"""Your own resolver, registered on import: the damped pseudo-inverse of Nakamura & Hanafusa
(q̈ = Jᵀ(JJᵀ + λ²I)⁻¹(w − J̇q̇)), with λ a parameter.

Run it from the command line with ``--plugin``:

    python scripts/run_scenario.py pinv --plugin examples/my_resolver.py --set resolver=my_damped_pinv
    python scripts/run_scenario.py pinv --plugin examples/my_resolver.py --set resolver=my_damped_pinv \\
        --set resolver_params.damping=0.05
"""

import numpy as np

from puma_redundancy import Resolver, ResolverOutput, register_resolver


@register_resolver("my_damped_pinv")
class MyDampedPinv(Resolver):
    """Damped least squares with a constant damping λ [m/rad]."""

    def __init__(self, damping: float = 0.01):
        self.damping = float(damping)

    def solve(self, kin, task):
        J = kin.J
        A = J @ J.T + self.damping**2 * np.eye(len(J))
        return ResolverOutput(J.T @ np.linalg.solve(A, task.w - kin.dJdq))
