r"""Damped least squares (singularity-robust inverse) with variable damping, acceleration level.

    J# = Σ_i g(σ_i) v_i u_iᵀ,   g(σ) = 1/σ for σ ≥ ε,   g(σ) = σ / (σ² + λ²) for σ < ε,
    λ² = λ_max² (1 − (σ_min/ε)²)   (zero until σ_min falls below ε),

    q̈ = J# (w − J̇q̇) − k_d P q̇,   P = V_r V_rᵀ the projector onto ker J (its last n − m
    right singular vectors).

J# minimises ‖J q̈ − b‖² + λ²‖q̈‖² in the damped directions (Nakamura & Hanafusa 1986;
Wampler 1986); the damping grows smoothly from 0 as the smallest singular value passes ε
(Maciejewski & Klein 1988; Chiaverini 1997), the rule of KDL's ChainIkSolverVel_wdls, and
only the singular values below ε are damped. Away from singularities (σ_min ≥ ε) J# = J⁺
and the task is met exactly; near them the task acceleration is given up in the
near-singular direction in exchange for bounded joint accelerations, so the tool lags
and the PD law brings it back once J recovers. The optional −k_d P q̇ damps the
self-motion, which J# alone leaves undamped at the acceleration level.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidParameter
from .resolver import Resolver, ResolverOutput, register_resolver

#: Singular value [m/rad] below which damping starts. On the singularity circle the
#: pseudo-inverse's torques saturate once σ_min falls below 0.037 m/rad; the nominal
#: circle never goes below σ_min = 0.25 and the singularity circle starts at 0.153. So
#: ε = 0.04 leaves ordinary paths undamped (J# = J⁺) and switches on only near the
#: singularity (measured: 92 steps, t ∈ [0.714, 0.805] s of the singularity circle).
EPSILON = 0.04
#: Largest damping λ_max [m/rad]: the gain σ/(σ² + λ²) of a damped direction is at most
#: 1/(2λ) = 12.5 rad/m, so a task acceleration of ~1 m/s² asks at most ~12 rad/s² of it.
#: Measured on the singularity circle (ε = λ_max): 0.02 still saturates (τ1 up to 407 N m),
#: 0.04 tracks to 4.4 mm without saturation, 0.08 to 9.3 mm (more damping, more lag).
LAMBDA_MAX = 0.04
#: Self-motion damping k_d [1/s] (time constant 0.125 s). Measured on the singularity
#: circle: k_d = 4, 8, 12 give 4.6, 4.4, 4.2 mm in x and no saturation; 0 lets the wrist
#: spin (q3 up to 460°); 16 slows the self-motion that carries the arm past the folded
#: wrist, so it comes closer to it (√det JJᵀ = 0.0007) and saturates.
DAMPING = 8.0


class DampedLeastSquares(Resolver):
    """q̈ = J#(w − J̇q̇) − k_d P q̇ with the variable-damping J# of the module doc.

    Args:
        epsilon: ε [m/rad], > 0; lambda_max: λ_max [m/rad], ≥ 0; damping: k_d [1/s], ≥ 0.
    """

    def __init__(self, epsilon: float = EPSILON, lambda_max: float = LAMBDA_MAX, damping: float = DAMPING):
        for name, v, low in (("epsilon", epsilon, "> 0"), ("lambda_max", lambda_max, ">= 0"),
                             ("damping", damping, ">= 0")):
            ok = isinstance(v, (int, float)) and np.isfinite(v) and (v > 0 if low == "> 0" else v >= 0)
            if not ok:
                raise InvalidParameter(f"damped least squares {name} must be a number {low}, got {v!r}")
        self.epsilon, self.lambda_max, self.damping = float(epsilon), float(lambda_max), float(damping)

    def diagnostic_names(self):
        return ("sigma_min", "lambda")

    def damping_factor(self, sigma_min: float) -> float:
        """λ [m/rad] for the smallest singular value σ_min [m/rad]."""
        if sigma_min >= self.epsilon:
            return 0.0
        return self.lambda_max * math.sqrt(1.0 - (sigma_min / self.epsilon) ** 2)

    def solve(self, kin, task):
        """J# b − k_d V_r (V_rᵀ q̇), b = w − J̇q̇, from one SVD J = U Σ Vᵀ: with
        c = [g(σ) ⊙ (Uᵀb) ; −k_d V_rᵀ q̇] (the coordinates of q̈ along the right singular
        vectors) q̈ = V c. Where σ_min ≥ ε no value is damped and g(σ) = 1/σ."""
        J = kin.J
        m = J.shape[0]
        U, s, Vt = np.linalg.svd(J)
        sigma_min = float(s[-1])
        lam = self.damping_factor(sigma_min)
        if sigma_min >= self.epsilon:
            g = 1.0 / s
        else:
            g = np.where(s >= self.epsilon, 1.0 / np.where(s > 0, s, 1.0), s / (s * s + lam * lam + 1e-300))
        c = Vt @ kin.dq
        c *= -self.damping
        c[:m] = g * (U.T @ (task.w - kin.dJdq))
        return ResolverOutput(Vt.T @ c, {"sigma_min": sigma_min, "lambda": lam})


@register_resolver("damped_least_squares")
def damped_least_squares(epsilon: float = EPSILON, lambda_max: float = LAMBDA_MAX, damping: float = DAMPING):
    """Damped least-squares inverse, damping switched on below σ_min = ε (KDL's wdls rule)."""
    return DampedLeastSquares(epsilon, lambda_max, damping)
