r"""Chapter VI: cyclic (repeatable) resolvers (digest §7).

A generalised-inverse scheme leaves the self-motion free, so a closed tool path need not
bring the joints back (Klein & Huang 1983): the baseline ``drift_pinv`` drifts by about
0.05 rad per revolution. Two improvements make the motion repeatable: the first brings
the arm onto an attracting periodic orbit, the second makes q an exact function of x.

**Improvement at the z level** (:class:`MidRangeSelfMotion`, "cyclic_z_h1"): keep the
pseudo-inverse and choose the self-motion term from the stationarity condition of
Liégeois' h1 (chapter III's registered criterion "joint_limits_h1",
h1 = Σ((qᵢ − q̄ᵢ)/Δqᵢ)²) on the self-motion fibre,

    q̈ = J⁺(w − J̇q̇) + (I − J⁺J)(−k_h ∇h1 − k_d q̇).

(I − J⁺J)∇h1 = N̂ N̂ᵀ∇h1 vanishes exactly on the manifold Nᵀ∇h1 = 0, where h1 is least
along the fibre, so the term drives the arm onto it and damps the internal motion.
Along the unit null vector, with s the arc length from the manifold, the linearised
self-motion is s̈ + k_d ṡ + k_h c s = 0, c = d²h1/ds² [1/rad²] the curvature of h1 along
the fibre (0.135–0.149 on the nominal circle, on the manifold). The defaults put the
double root at σ = 2 1/s (critical damping for c = 0.14): the transient from an
off-manifold start decays as (1 + σt) e^(−σt), a factor ≈ 3e-3 per 4 s revolution, so the
drift per revolution falls by about that factor from one revolution to the next. The
convergence is asymptotic: while the tool moves, the arm lags behind the moving manifold
(on the nominal circle its orbit passes the start point 1.7° of q3 and 0.6° of q2 off
it), but the lag repeats identically every revolution (an attracting periodic orbit, the
"limit cycles" Klein & Huang found), and the drift tends to zero. Measured on the plant
(scenario drift_z_h1): the drift falls by ≈ 1e-3 per revolution.

**Improvement at the J# level** (:class:`IntegrableInverse`, "integrable_inverse";
Mussa-Ivaldi & Hogan 1991): give each joint a spring of compliance C [rad/(N m)],
stiffness K = C⁻¹, relaxed at the rest posture q_r, and let the arm take the
quasi-static equilibrium with the tool held at x: min ½(q − q_r)ᵀK(q − q_r) subject to
x(q) = x, i.e.

    K(q − q_r) = Jᵀ f,   f = (JJᵀ)⁻¹ J K(q − q_r)  [N] the tool force.

Differentiating it gives the integrable inverse of the thesis's (6.8),

    q̇ = G ẋ,   G = A⁻¹Jᵀ(JA⁻¹Jᵀ)⁻¹,   A = K − Σ_a f_a ∇²x_a   (geometric stiffness),

computed here from the KKT system [[A, Jᵀ], [J, 0]] (which needs only the reduced
stiffness NᵀAN ≠ 0, not A invertible). Without the f-term G would be the constant-weight
inverse CJᵀ(JCJᵀ)⁻¹, which is *not* integrable (:mod:`..repeatability` shows it). The
equilibrium set is the manifold Nᵀ K(q − q_r) = 0 and G is its tangent map. More: with
N̂ the unit null vector and g̃ = N̂ᵀK(q − q_r), K(q − q_r) = Jᵀf + N̂ g̃ gives
∂g̃/∂q = N̂ᵀA (N̂ᵀ∂N̂ = 0, J ∂N̂ = −∂J N̂), and N̂ᵀAG = N̂ᵀJᵀ(…) = 0: G is tangent to every
level set of g̃, so it is integrable everywhere, not only on the equilibrium manifold.

At the acceleration level q must stay the function of x: a map q̇ = Gẋ is integrable,
but an acceleration law has a free self-motion velocity, and q̈ = G(w − J̇q̇) alone would
let q̇ leave the manifold's tangent space. So the law is

    q̈ = G(w − J̇q̇) + P[ Ġ J q̇ − kv P q̇ − kp e ],   P = I − GJ,

with Ġ the derivative of G along q̇ (exact for the planar arm,
:func:`_integrable_velocity_rate`; a central difference on the general path), P the projector onto the null
space of J along the range of G (JP = 0: the task rows are untouched, J q̈ = w − J̇q̇), and
e the Newton step to the equilibrium at fixed tool position, e = −δ with
[[A, Jᵀ], [J, 0]] [δ ; μ] = [−K(q − q_r) + Jᵀf ; 0] (e ≈ q − q*(x(q)), q* the
equilibrium). On the manifold with q̇ = Gẋ, e = 0 and Pq̇ = 0 and the law is exactly
q̈ = d/dt(G ẋ) = Gẍ + Ġẋ: the arm follows q*(x). Off it, e obeys ë + kv ė + kp e ≈ 0,
with kp, kv the task's gains by default (critically damped, 0.05 s). The run starts on
the manifold (:meth:`IntegrableInverse.start_configuration`); with the default rest
posture, the start configuration itself, the start already is the equilibrium (zero
spring torque), and the arm returns to it whenever the tool returns to the start point.
"""

from __future__ import annotations

import math

import numpy as np

from ..criteria import make_criterion
from ..criteria.base import FD_STEP, Criterion
from ..errors import InvalidParameter
from ..numerics.linalg import cross3, null_component_norm
from .singularity_gradient_projection import damped_acceleration
from .base import Resolver, ResolverOutput, register_resolver
from ..numerics.kinematic_derivatives import (hessian_contract, hessian_contract_rate, planar_signs, planar_task_hessian,
                                    planar_task_rates)
from .extended_jacobian import optimality, project_onto_optimality

#: The thesis's joint compliance [rad/(N m)] (digest §7): 1e-3 diag(0.5, 0.5, 5), the
#: wrist ten times softer than the shoulder and the elbow, so it takes most of the
#: self-motion (stiffness K = C⁻¹ = diag(2000, 2000, 200) N m/rad).
THESIS_COMPLIANCE = (0.5e-3, 0.5e-3, 5e-3)

#: The criterion of the z-level improvement: Liégeois' h1, the thesis's choice (digest §7).
Z_CRITERION = "joint_limits_h1"
#: z-level defaults (module doc): double root of s² + k_d s + k_h c at σ = 2 1/s for the
#: nominal circle's fibre curvature c ≈ 0.14 1/rad²: k_h = σ²/c, k_d = 2σ.
Z_SIGMA = 2.0
Z_CURVATURE = 0.14
Z_GAIN = Z_SIGMA**2 / Z_CURVATURE  # k_h ≈ 28.6 [rad² s⁻²]
Z_DAMPING = 2 * Z_SIGMA  # k_d = 4 [1/s]


class ComplianceEnergy(Criterion):
    r"""Spring energy E = ½ (q − q_r)ᵀ K (q − q_r) [J] of joint springs of stiffness
    K = C⁻¹ [N m/rad] relaxed at q_r [rad] (Mussa-Ivaldi & Hogan 1991): its minimum on
    the self-motion fibre is the quasi-static equilibrium of the integrable inverse."""

    variable = "q"

    def __init__(self, compliance, rest):
        self.K = np.diag(1.0 / np.asarray(compliance, dtype=float))
        self.rest = np.asarray(rest, dtype=float)

    def value(self, q, dq):
        d = np.asarray(q, dtype=float) - self.rest
        return float(0.5 * d @ self.K @ d)

    def gradient(self, q, dq):
        return self.K @ (np.asarray(q, dtype=float) - self.rest)

    def hessian(self, q, dq):
        return self.K.copy()

    def hessian_rate(self, q, dq, v):
        return np.zeros_like(self.K)  # constant Hessian


# -- z level ----------------------------------------------------------------------------


class MidRangeSelfMotion(Resolver):
    """q̈ = J⁺(w − J̇q̇) + (I − J⁺J)(−k_h ∇h1 − k_d q̇) (module doc).

    Args:
        gain: k_h [rad² s⁻²] on ∇h1 (> 0).
        damping: k_d [1/s] on the self-motion velocity (> 0).
    """

    def __init__(self, gain: float = Z_GAIN, damping: float = Z_DAMPING):
        for name, v in (("gain", gain), ("damping", damping)):
            if not (_is_number(v) and v > 0):
                raise InvalidParameter(f"cyclic_z_h1 {name} must be a number > 0, got {v!r}")
        self.gain, self.damping = float(gain), float(damping)

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criterion = make_criterion(Z_CRITERION, model)

    def diagnostic_names(self):
        return ("h", "g")

    def solve(self, kin, task):
        h, grad = self.criterion.value_and_gradient_at(kin)
        ddq = damped_acceleration(kin, task, grad, -self.gain, self.damping)
        # g = N̂ᵀ∇h1 with N̂ the unit null vector: the distance to the manifold, in ∇h1 units
        return ResolverOutput(ddq, {"h": h, "g": null_component_norm(kin.J, grad)})


@register_resolver("cyclic_z_h1")
def cyclic_z_h1(gain: float = Z_GAIN, damping: float = Z_DAMPING):
    """Improvement at the z level: pseudo-inverse + self-motion onto Nᵀ∇h1 = 0."""
    return MidRangeSelfMotion(gain, damping)


# -- J# level ---------------------------------------------------------------------------


def equilibrium_terms(model, K, rest, q, J=None, H=None):
    """At q: the tool force f [N] (m,), the effective stiffness A = K − Σ f_a ∇²x_a
    [N m/rad] (n, n) and the spring torque K(q − q_r) [N m] (n,)."""
    J = model.jacobian(q) if J is None else J
    H = model.jacobian_hessian(q) if H is None else H  # H[a, i, k] = ∂²x_a/∂q_i∂q_k
    torque = K @ (q - rest)
    f = np.linalg.solve(J @ J.T, J @ torque)
    return f, K - np.einsum("a,aik->ik", f, H), torque


def _kkt(A, J):
    m = J.shape[0]
    return np.block([[A, J.T], [J, np.zeros((m, m))]])


def integrable_map(model, K, rest, q) -> np.ndarray:
    """The integrable inverse G(q) = A⁻¹Jᵀ(JA⁻¹Jᵀ)⁻¹ [rad/m] (n, m), from the KKT system."""
    J = model.jacobian(q)
    _, A, _ = equilibrium_terms(model, K, rest, q, J)
    n, m = A.shape[0], J.shape[0]
    return np.linalg.solve(_kkt(A, J), np.vstack([np.zeros((n, m)), np.eye(m)]))[:n]


def _equilibrium_planar(k, rest, q, J, H):
    r"""The planar (n = 3, m = 2) form of :func:`equilibrium_terms` in Python floats, for a
    diagonal stiffness K = diag(k) [N m/rad] (the resolver's): with N = r₀ × r₁ the
    signed-minors null vector (J N = 0), returns (N, AN, s = NᵀAN, torque K(q − q_r),
    f = (JJᵀ)⁻¹Jτ, JJᵀ as (p00, p01, p11, det)); AN = K N − Σ_a f_a ∇²x_a N without A.
    J, H nested lists (H[a][i][k] as :func:`..kinematic_derivatives.planar_task_hessian`).
    Raises LinAlgError where JJᵀ or NᵀAN is exactly singular, as the KKT solve would."""
    (k0, k1, k2), (x0, x1, x2), (r0, r1, r2) = k, q.tolist(), rest
    t0, t1, t2 = k0 * (x0 - r0), k1 * (x1 - r1), k2 * (x2 - r2)
    (a, b, c), (d, e, f) = J
    p00, p01, p11 = a * a + b * b + c * c, a * d + b * e + c * f, d * d + e * e + f * f
    det = p00 * p11 - p01 * p01
    if det == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    y0 = a * t0 + b * t1 + c * t2
    y1 = d * t0 + e * t1 + f * t2
    f0, f1 = (p11 * y0 - p01 * y1) / det, (p00 * y1 - p01 * y0) / det
    n0, n1, n2 = cross3(*J)  # r₀ × r₁
    u0, u1, u2 = hessian_contract(H, (f0 * n0, f0 * n1, f0 * n2), (f1 * n0, f1 * n1, f1 * n2))  # Σ_a f_a ∇²x_a N
    AN = [k0 * n0 - u0, k1 * n1 - u1, k2 * n2 - u2]
    s = n0 * AN[0] + n1 * AN[1] + n2 * AN[2]
    if s == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    return [n0, n1, n2], AN, s, [t0, t1, t2], (f0, f1), (p00, p01, p11, det)


def _apply_integrable_map(J, N, AN, s, gram, v):
    r"""G v (3-list) for a task vector v (2 floats), G = (I − N (AN)ᵀ/s) J⁺, J⁺ = Jᵀ(JJᵀ)⁻¹:
    the KKT solution of :func:`integrable_map` (J G = I and Nᵀ A G = 0, which fix G since
    [J ; NᵀA] is invertible where s ≠ 0, the KKT system's own condition), by one degree of
    redundancy instead of a 5×5 solve."""
    p00, p01, p11, det = gram
    v0, v1 = v
    u0, u1 = (p11 * v0 - p01 * v1) / det, (p00 * v1 - p01 * v0) / det  # (JJᵀ)⁻¹ v
    (a, b, c), (d, e, f) = J
    y = [a * u0 + d * u1, b * u0 + e * u1, c * u0 + f * u1]  # J⁺ v
    t = (AN[0] * y[0] + AN[1] * y[1] + AN[2] * y[2]) / s
    return [y[0] - N[0] * t, y[1] - N[1] * t, y[2] - N[2] * t]


def _integrable_velocity_rate(k, J, H, dJ, dH, u, equilibrium, v):
    r"""d/ds [G(q + s u) v] at s = 0 (3-list) for a fixed task vector v (2 floats), exact:
    the product rule through :func:`_apply_integrable_map` and :func:`_equilibrium_planar`,
    with dJ = ∂J u, dH = ∂H u (:func:`..kinematic_derivatives.planar_task_rates`) and
    ``equilibrium`` that function's outputs at q. With P = JJᵀ, w = P⁻¹v, y = Jᵀw = J⁺v,
    f = P⁻¹Jτ, t = AN·y/s:

        dw = −P⁻¹ dP w,  dy = dJᵀw + Jᵀdw,  df = P⁻¹(dJ τ + J K u − dP f),  dN = dr₀ × r₁ + r₀ × dr₁,
        d(AN) = K dN − Σ_a (df_a H_a N + f_a (dH_a N + H_a dN)),  ds = dN·AN + N·d(AN),
        d(Gv) = dy − dN t − N (d(AN)·y + AN·dy − t ds)/s.

    Replaces the central difference of G(q ± FD_STEP u) v (two Pinocchio Jacobians and
    two equilibria, ≈ 14 µs per control step) by ≈ 5 µs of floats."""
    N, AN, s, torque, (f0, f1), (p00, p01, p11, det) = equilibrium
    (a, b, c), (d, e, f) = J
    (da, db, dc), (dd, de, df) = dJ
    v0, v1 = v
    w0, w1 = (p11 * v0 - p01 * v1) / det, (p00 * v1 - p01 * v0) / det
    dp00, dp11 = 2 * (a * da + b * db + c * dc), 2 * (d * dd + e * de + f * df)
    dp01 = da * d + db * e + dc * f + a * dd + b * de + c * df
    z0, z1 = dp00 * w0 + dp01 * w1, dp01 * w0 + dp11 * w1
    dw0, dw1 = (p01 * z1 - p11 * z0) / det, (p01 * z0 - p00 * z1) / det
    y = (a * w0 + d * w1, b * w0 + e * w1, c * w0 + f * w1)
    dy = (da * w0 + dd * w1 + a * dw0 + d * dw1, db * w0 + de * w1 + b * dw0 + e * dw1,
          dc * w0 + df * w1 + c * dw0 + f * dw1)
    t0, t1, t2 = torque
    u0, u1, u2 = u
    k0, k1, k2 = k
    x0 = da * t0 + db * t1 + dc * t2 + a * k0 * u0 + b * k1 * u1 + c * k2 * u2 - dp00 * f0 - dp01 * f1
    x1 = dd * t0 + de * t1 + df * t2 + d * k0 * u0 + e * k1 * u1 + f * k2 * u2 - dp01 * f0 - dp11 * f1
    df0, df1 = (p11 * x0 - p01 * x1) / det, (p00 * x1 - p01 * x0) / det
    n0, n1, n2 = N
    dN = (db * f - dc * e + b * df - c * de, dc * d - da * f + c * dd - a * df, da * e - db * d + a * de - b * dd)
    m0, m1, m2 = dN
    # Σ_a (df_a H_a N + f_a (dH_a N + H_a dN)), the rate of Σ_a f_a H_a N
    _, (c0, c1, c2) = hessian_contract_rate(
        H, (df0 * n0 + f0 * m0, df0 * n1 + f0 * m1, df0 * n2 + f0 * m2),
        (df1 * n0 + f1 * m0, df1 * n1 + f1 * m1, df1 * n2 + f1 * m2),
        dH, (f0 * n0, f0 * n1, f0 * n2), (f1 * n0, f1 * n1, f1 * n2))
    dA0, dA1, dA2 = k0 * m0 - c0, k1 * m1 - c1, k2 * m2 - c2
    A0, A1, A2 = AN
    ds = m0 * A0 + m1 * A1 + m2 * A2 + n0 * dA0 + n1 * dA1 + n2 * dA2
    t = (A0 * y[0] + A1 * y[1] + A2 * y[2]) / s
    dt = (dA0 * y[0] + dA1 * y[1] + dA2 * y[2] + A0 * dy[0] + A1 * dy[1] + A2 * dy[2] - t * ds) / s
    return [dy[0] - m0 * t - n0 * dt, dy[1] - m1 * t - n1 * dt, dy[2] - m2 * t - n2 * dt]


class IntegrableInverse(Resolver):
    """q̈ = G(w − J̇q̇) + P[Ġ J q̇ − kv P q̇ − kp e] (module doc; Mussa-Ivaldi & Hogan 1991).

    Written for the planar PUMA (3 joints, one degree of redundancy: the diagnostics and
    the start use the signed-minors null vector).

    Args:
        compliance: diagonal of the joint compliance C [rad/(N m)], the thesis's by default.
        rest_deg: rest posture q_r [deg] of the springs; ``None`` takes the run's start
            configuration (set at :meth:`reset`).
        kp, kv: gains of the return to the equilibrium [1/s², 1/s]; ``None`` takes the
            task's.
    """

    def __init__(self, compliance=THESIS_COMPLIANCE, rest_deg=None, kp=None, kv=None):
        c = np.asarray(compliance, dtype=float) if _is_vector(compliance) else None
        if c is None or not (c.shape == (3,) and np.all(np.isfinite(c)) and np.all(c > 0)):
            raise InvalidParameter(f"integrable_inverse compliance must be a list of 3 numbers > 0 "
                                   f"[rad/(N m)], got {compliance!r}")
        if rest_deg is not None and not (_is_vector(rest_deg) and len(rest_deg) == 3
                                         and np.all(np.isfinite(np.asarray(rest_deg, dtype=float)))):
            raise InvalidParameter(f"integrable_inverse rest_deg must be null or a list of 3 numbers [deg], "
                                   f"got {rest_deg!r}")
        for name, v in (("kp", kp), ("kv", kv)):
            if v is not None and not (_is_number(v) and v >= 0):
                raise InvalidParameter(f"integrable_inverse {name} must be a number >= 0 or null, got {v!r}")
        self.compliance = c
        self.K = np.diag(1.0 / c)
        self.rest_deg = None if rest_deg is None else [float(a) for a in rest_deg]
        self.kp, self.kv = kp, kv

    def _rest(self, q):
        return np.asarray(q, dtype=float).copy() if self.rest_deg is None else np.deg2rad(self.rest_deg)

    def start_configuration(self, model, q):
        """The equilibrium with the tool where ``q`` puts it: q itself when the rest
        posture is the start (no spring torque), else Newton onto Nᵀ K(q − q_r) = 0."""
        if self.rest_deg is None:
            return q
        return project_onto_optimality(model, ComplianceEnergy(self.compliance, self._rest(q)), "minors", q)

    def reset(self, model, q0):
        super().reset(model, q0)
        self.rest = self._rest(q0)
        self.criterion = ComplianceEnergy(self.compliance, self.rest)
        self._signs = planar_signs(model)
        self._planar = self._signs is not None
        # the planar path's K = diag(1/C) and q_r as floats
        self._stiffness, self._rest_list = np.diag(self.K).tolist(), self.rest.tolist()

    def diagnostic_names(self):
        return ("energy", "g", "tool_force")

    def solve(self, kin, task):
        if self._planar:
            return self._solve_planar(kin, task)
        model, q, dq = self.model, kin.q, kin.dq
        n, m = len(q), len(kin.x)
        f, A, torque = equilibrium_terms(model, self.K, self.rest, q, kin.J)
        kkt = _kkt(A, kin.J)
        sol = np.linalg.solve(kkt, np.block([[np.zeros((n, m)), -(torque - kin.J.T @ f)[:, None]],
                                             [np.eye(m), np.zeros((m, 1))]]))
        G, e = sol[:n, :m], -sol[:n, m]  # e: minus the Newton step to the equilibrium
        speed = np.linalg.norm(dq)
        if speed > 0:
            u = dq / speed
            dG = (integrable_map(model, self.K, self.rest, q + FD_STEP * u)
                  - integrable_map(model, self.K, self.rest, q - FD_STEP * u)) * (speed / (2 * FD_STEP))
        else:
            dG = np.zeros_like(G)
        P = np.eye(n) - G @ kin.J
        kp = task.kp if self.kp is None else self.kp
        kv = task.kv if self.kv is None else self.kv
        dx = kin.J @ dq
        ddq = G @ (task.w - kin.dJdq) + P @ (dG @ dx - kv * (P @ dq) - kp * e)
        g = optimality(model, self.criterion, "minors", q, kin.J)[0]
        return ResolverOutput(ddq, {"energy": self.criterion.value(q, dq), "g": float(np.linalg.norm(g)),
                                    "tool_force": float(np.linalg.norm(f))})

    def _solve_planar(self, kin, task):
        """:meth:`solve` for the planar arm (n = 3, m = 2) in Python floats
        (:func:`_equilibrium_planar`): the same law, with P z = N (AN·z)/s (P = I − GJ, the
        projector onto N along the range of G) and Ġ J q̇ exact
        (:func:`_integrable_velocity_rate`), everything from kin.J. Measured per control step
        (tight loop): ≈ 300 µs for the numpy path, ≈ 25 µs with the central difference of Ġ
        in floats (two more Pinocchio Jacobians and equilibria), ≈ 11 µs now."""
        k, rest, q, dq, signs = self._stiffness, self._rest_list, kin.q, kin.dq, self._signs
        J = kin.J.tolist()
        H = planar_task_hessian(J, signs)
        equilibrium = N, AN, s, torque, f, gram = _equilibrium_planar(k, rest, q, J, H)
        d = dq.tolist()
        dx = [r[0] * d[0] + r[1] * d[1] + r[2] * d[2] for r in J]
        dJ, dH = planar_task_rates(J, signs, d)
        dGdx = _integrable_velocity_rate(k, J, H, dJ, dH, d, equilibrium, dx)
        kp = task.kp if self.kp is None else self.kp
        kv = task.kv if self.kv is None else self.kv
        n0, n1, n2 = N
        A0, A1, A2 = AN
        t0, t1, t2 = torque
        g = n0 * t0 + n1 * t1 + n2 * t2  # Nᵀ∇E, ∇E = K(q − q_r)
        tP = kv * (A0 * d[0] + A1 * d[1] + A2 * d[2]) / s  # P q̇ = N tP / kv
        z0 = dGdx[0] - tP * n0 - kp * (n0 * g / s)  # z = Ġ J q̇ − kv P q̇ − kp e, e = N g/s
        z1 = dGdx[1] - tP * n1 - kp * (n1 * g / s)
        z2 = dGdx[2] - tP * n2 - kp * (n2 * g / s)
        tz = (A0 * z0 + A1 * z1 + A2 * z2) / s  # P z = N tz
        (w0, w1), (a0, a1) = task.w.tolist(), kin.dJdq.tolist()
        Gv0, Gv1, Gv2 = _apply_integrable_map(J, N, AN, s, gram, (w0 - a0, w1 - a1))
        x0, x1, x2 = q.tolist()
        r0, r1, r2 = rest
        energy = 0.5 * (t0 * (x0 - r0) + t1 * (x1 - r1) + t2 * (x2 - r2))  # ½ (q − q_r)ᵀK(q − q_r)
        return ResolverOutput(np.array([Gv0 + n0 * tz, Gv1 + n1 * tz, Gv2 + n2 * tz]),
                              {"energy": energy, "g": abs(g), "tool_force": math.hypot(*f)})


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))


def _is_vector(v) -> bool:
    return isinstance(v, (list, tuple, np.ndarray)) and all(
        isinstance(a, (int, float, np.floating, np.integer)) and not isinstance(a, bool) for a in v)


@register_resolver("integrable_inverse")
def integrable_inverse(compliance=THESIS_COMPLIANCE, rest_deg=None, kp=None, kv=None):
    """Improvement at the J# level: the integrable inverse of a joint compliance
    (Mussa-Ivaldi & Hogan 1991), q the springs' quasi-static equilibrium."""
    return IntegrableInverse(compliance, rest_deg, kp, kv)
