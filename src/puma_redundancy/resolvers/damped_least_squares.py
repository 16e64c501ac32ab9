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
from ..numerics.linalg import gain_inverse_2row, gain_solve_2row, null_vector_2x3, singular_2row
from .base import Resolver, ResolverOutput, register_resolver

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
#: Self-motion damping k_d [1/s] (time constant 0.125 s, the prototypes' value in
#: /tmp/phenomena.md). Measured on the singularity circle: k_d = 4, 8, 12 give 4.6, 4.4,
#: 4.2 mm in x and no saturation; 0 lets the wrist spin (q3 up to 460°); 16 slows the
#: self-motion that carries the arm past the folded wrist, so it comes closer to it
#: (√det JJᵀ = 0.0007) and saturates.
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

    def inverse(self, J: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(J# (n, m), ker-J projector P (n, n), σ_min, λ)."""
        if J.shape == (2, 3):
            out = self._inverse_2x3(J)
            if out is not None:
                return out
        return self._inverse_svd(J)

    def _inverse_svd(self, J):
        """:meth:`inverse` by ``np.linalg.svd`` (any J, also rank-deficient)."""
        m = J.shape[0]
        U, s, Vt = np.linalg.svd(J)
        lam = self.damping_factor(s[-1])
        g = np.where(s >= self.epsilon, 1.0 / np.where(s > 0, s, 1.0), s / (s**2 + lam**2 + 1e-300))
        Jsharp = (Vt[:m].T * g) @ U.T
        Vr = Vt[m:].T
        return Jsharp, Vr @ Vr.T, float(s[-1]), lam

    def _gains(self, sig, lam):
        """h_i = g_i/σ_i of the two singular values (:func:`~..linalg.gain_inverse_2row`)."""
        return [1.0 / s**2 if s >= self.epsilon else 1.0 / (s**2 + lam**2 + 1e-300) for s in sig]

    def _spectrum_2x3(self, J):
        """(n = r₀ × r₁, ‖n‖², σ, U, λ, gains h) of a 2×3 J in closed form (σ and U from
        :func:`~..linalg.singular_2row`; n spans ker J); None where J has rank < 2 (n = 0)."""
        nv = null_vector_2x3(J)
        nn = nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]
        if not nn > 0:
            return None
        sig, U = singular_2row(J)
        lam = self.damping_factor(sig[1])
        return nv, nn, sig, U, lam, self._gains(sig, lam)

    def _inverse_2x3(self, J):
        """:meth:`inverse` in closed form for the planar task (J 2×3), ≈ 15 µs per step
        cheaper than ``np.linalg.svd``: J# with the gains h_i = g_i/σ_i, and P = n nᵀ/‖n‖².
        None where J has rank < 2: the SVD path then picks the basis."""
        spec = self._spectrum_2x3(J)
        if spec is None:
            return None
        nv, nn, sig, U, lam, h = spec
        nvec = np.array(nv)
        return gain_inverse_2row(J, U, h), np.outer(nvec, nvec / nn), sig[1], lam

    def solve(self, kin, task):
        b = task.w - kin.dJdq
        if kin.J.shape == (2, 3):
            out = self._solve_2x3(kin.J, b, kin.dq)
            if out is not None:
                ddq, sigma_min, lam = out
                return ResolverOutput(ddq, {"sigma_min": sigma_min, "lambda": lam})
        # not 2×3, or rank < 2 (the closed form already declined): the SVD
        Jsharp, P, sigma_min, lam = self._inverse_svd(kin.J)
        ddq = Jsharp @ b - self.damping * (P @ kin.dq)
        return ResolverOutput(ddq, {"sigma_min": sigma_min, "lambda": lam})

    def _solve_2x3(self, J, b, dq):
        """(q̈, σ_min, λ) of :meth:`solve` for the planar task without forming J# or P:
        J# b = Jᵀ Σ_i h_i u_i (u_iᵀ b) (:func:`~..linalg.gain_solve_2row`) and
        P q̇ = n (n·q̇)/‖n‖², n = r₀ × r₁, with Python floats (≈ 6 µs;
        :meth:`inverse` and the two products ≈ 14 µs per control step). None where J has
        rank < 2, as :meth:`_inverse_2x3`."""
        spec = self._spectrum_2x3(J)
        if spec is None:
            return None
        (nx, ny, nz), nn, sig, U, lam, h = spec
        d0, d1, d2 = dq.tolist()
        s = self.damping * (nx * d0 + ny * d1 + nz * d2) / nn
        ddq = gain_solve_2row(J, U, h, b) - np.array([s * nx, s * ny, s * nz])
        return ddq, sig[1], lam


@register_resolver("damped_least_squares")
def damped_least_squares(epsilon: float = EPSILON, lambda_max: float = LAMBDA_MAX, damping: float = DAMPING):
    """Damped least-squares inverse, damping switched on below σ_min = ε (KDL's wdls rule)."""
    return DampedLeastSquares(epsilon, lambda_max, damping)
