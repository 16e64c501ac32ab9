r"""Cyclic (repeatable) resolvers (the thesis, ch. VI).

A generalised-inverse scheme leaves the self-motion free, so a closed tool path need not
bring the joints back (Klein & Huang 1983): the baseline ``drift_pinv`` drifts by about
0.05 rad per revolution. Two improvements make the motion repeatable: the first brings
the arm onto an attracting periodic orbit, the second makes q an exact function of x.

**Improvement at the z level** (:class:`MidRangeSelfMotion`, "cyclic_z_h1"): keep the
pseudo-inverse and choose the self-motion term from the stationarity condition of
Liégeois' h1 (chapter III's registered criterion "joint_limits_h1",
h1 = Σ((qᵢ − q̄ᵢ)/Δqᵢ)²) on the self-motion fibre,

    q̈ = J⁺(w − J̇q̇) + (I − J⁺J)(−k_h ∇h1 − k_d q̇).

(I − J⁺J)∇h1 vanishes exactly on the manifold Nᵀ∇h1 = 0, where h1 is least along the
fibre, so the term drives the arm onto it and damps the internal motion. With one degree
of redundancy and s the arc length from the manifold along the unit null vector, the
linearised self-motion is s̈ + k_d ṡ + k_h c s = 0, c = d²h1/ds² [1/rad²] the curvature
of h1 along the fibre (0.135–0.149 on the nominal circle, on the manifold). The defaults
put the double root at σ = 2 1/s (critical damping for c = 0.14): the transient from an
off-manifold start decays as (1 + σt) e^(−σt), a factor ≈ 3e-3 per 4 s revolution, so the
drift per revolution falls by about that factor from one revolution to the next. The
convergence is asymptotic: while the tool moves, the arm lags behind the moving manifold
(on the nominal circle its orbit passes the start point 1.7° of q3 and 0.6° of q2 off
it), but the lag repeats identically every revolution (an attracting periodic orbit, the
"limit cycles" Klein & Huang found), and the drift tends to zero. Measured on the plant
(scenario drift_z_h1): the drift falls by ≈ 1e-3 per revolution.

**Improvement at the J# level** (:class:`IntegrableInverse`, "integrable_inverse";
Mussa-Ivaldi & Hogan 1991): give each joint a spring of compliance C [rad/(N m)],
stiffness K = C⁻¹, relaxed at the rest posture q_r (:class:`..criteria.compliance_energy.ComplianceEnergy`),
and let the arm take the quasi-static equilibrium with the tool held at x:
min ½(q − q_r)ᵀK(q − q_r) subject to x(q) = x, i.e.

    τ = K(q − q_r) = Jᵀ f,   f = (JJᵀ)⁻¹ J τ  [N] the tool force.

Differentiating it gives the integrable inverse of the thesis's (6.8),

    q̇ = G ẋ,   G = A⁻¹Jᵀ(JA⁻¹Jᵀ)⁻¹,   A = K − Σ_a f_a ∇²x_a   (geometric stiffness),

computed from the KKT system 𝒦 [G ; Λ] = [0 ; I], 𝒦 = [[A, Jᵀ], [J, 0]] (which needs only
the reduced stiffness NᵀAN invertible, not A). Without the f-term G would be the
constant-weight inverse CJᵀ(JCJᵀ)⁻¹, which is *not* integrable (:mod:`..analysis.repeatability`
shows it). The equilibrium set is the manifold where τ − Jᵀf = (I − J⁺J)τ = 0, and G is its
tangent map. More, with one degree of redundancy: with N̂ the unit null vector and
g̃ = N̂ᵀτ, τ = Jᵀf + N̂ g̃ gives ∂g̃/∂q = N̂ᵀA (N̂ᵀ∂N̂ = 0, J ∂N̂ = −∂J N̂), and
N̂ᵀAG = N̂ᵀJᵀ(…) = 0: G is tangent to every level set of g̃, so it is integrable
everywhere, not only on the equilibrium manifold.

At the acceleration level q must stay the function of x: a map q̇ = Gẋ is integrable,
but an acceleration law has a free self-motion velocity, and q̈ = G(w − J̇q̇) alone would
let q̇ leave the manifold's tangent space. So the law is

    q̈ = G(w − J̇q̇) + P[ Ġ ẋ − kv P q̇ − kp e ],   P = I − GJ,   ẋ = J q̇,

P the projector onto the null space of J along the range of G (JP = 0: the task rows are
untouched, J q̈ = w − J̇q̇) and e = −δ minus the Newton step to the equilibrium at fixed
tool position, 𝒦 [δ ; μ] = [−(τ − Jᵀf) ; 0] (e ≈ q − q*(x(q)), q* the equilibrium). Since
P q̇ = q̇ − Gẋ and e lie in the null space of J (P leaves them), and J Ġ ẋ = −J̇ G ẋ (from
J G = I), the law is evaluated as

    q̈ = G(w − J̇q̇ + J̇ G ẋ) + Ġ ẋ − kv (q̇ − G ẋ) − kp e,

with Ġ ẋ exact: 𝒦 [Ġẋ ; Λ̇ẋ] = −[Ȧ Gẋ + J̇ᵀ Λẋ ; J̇ Gẋ], Ȧ = −Σ_a (ḟ_a ∇²x_a + f_a d/dt ∇²x_a),
(JJᵀ) ḟ = J̇τ + J K q̇ − (J̇Jᵀ + JJ̇ᵀ) f, J̇ = H q̇ and d/dt ∇²x_a = T_a q̇ (H, T the first
and second derivatives of J, :func:`..numerics.kinematic_derivatives.jacobian_derivatives`).
Two KKT solves per step. On the manifold with q̇ = Gẋ, e = 0 and the law is exactly
q̈ = d/dt(G ẋ) = Gẍ + Ġẋ: the arm follows q*(x). Off it, e obeys ë + kv ė + kp e ≈ 0,
with kp, kv the task's gains by default (critically damped, 0.05 s). The run starts on
the manifold (:meth:`IntegrableInverse.start_configuration`); with the default rest
posture, the start configuration itself, the start already is the equilibrium (zero
spring torque), and the arm returns to it whenever the tool returns to the start point.

**The thesis's law as written** (``law="thesis"``): G in the place of J# in the loop's
q̈ = J#(w − J̇q̇) (the thesis, ch. I and eq. 6.8), nothing else. It misses the null-space
part of Ġẋ: the exact derivative of q̇ = Gẋ is Gẍ + Ġẋ, and with J G = I (so
J Ġ = −J̇ G) the difference between the two is

    q̈_exact − q̈_thesis = Ġẋ + G J̇ G ẋ = (I − GJ) Ġ ẋ,

a null-space acceleration quadratic in the tool's speed. Nothing restores the
equilibrium either, so the self-motion integrates it: q̇ leaves G's range, q leaves the
equilibrium manifold, and what a revolution leaves behind is not undone by the next
(measured per reading of C in the scenarios ``drift_integrable_inverse_thesis_*``).
"""

from __future__ import annotations

import numba
import numpy as np

from ..criteria import make_criterion
from ..criteria.compliance_energy import ComplianceEnergy
from ..errors import InvalidParameter
from ..numerics.kinematic_derivatives import chain_derivatives, chain_inputs, jacobian_derivatives
from ..numerics.linalg import eliminate, null_component_norm
from .resolver import Resolver, ResolverOutput, register_resolver
from .singularity_gradient_projection import damped_acceleration

#: The thesis's joint compliance [rad/(N m)] for the PUMA: 1e-3 diag(0.5, 0.5, 5), the
#: wrist ten times softer than the shoulder and the elbow, so it takes most of the
#: self-motion (stiffness K = C⁻¹ = diag(2000, 2000, 200) N m/rad).
THESIS_COMPLIANCE = (0.5e-3, 0.5e-3, 5e-3)
#: Joint deflection [rad] of the default springs under their joint's full torque: the
#: compliance C_i = YIELD_AT_LIMIT / τ_max,i of any arm without given values (joints that
#: push less give more: on the PUMA (5.4e-4, 1.1e-3, 5.0e-3) rad/(N m), the thesis's
#: values within a factor 2.2).
YIELD_AT_LIMIT = 0.1

#: The criterion of the z-level improvement: Liégeois' h1, the thesis's choice.
Z_CRITERION = "joint_limits_h1"
#: z-level defaults (module doc): double root of s² + k_d s + k_h c at σ = 2 1/s for the
#: nominal circle's fibre curvature c ≈ 0.14 1/rad²: k_h = σ²/c, k_d = 2σ.
Z_SIGMA = 2.0
Z_CURVATURE = 0.14
Z_GAIN = Z_SIGMA**2 / Z_CURVATURE  # k_h ≈ 28.6 [rad² s⁻²]
Z_DAMPING = 2 * Z_SIGMA  # k_d = 4 [1/s]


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
        d = self.criterion.evaluate(kin.q, kin.dq)
        ddq = damped_acceleration(kin, task, d.gradient, -self.gain, self.damping)
        # g = ‖(I − J⁺J)∇h1‖: the distance to the manifold, in ∇h1 units
        return ResolverOutput(ddq, {"h": d.value, "g": null_component_norm(kin.J, d.gradient)})


@register_resolver("cyclic_z_h1")
def cyclic_z_h1(gain: float = Z_GAIN, damping: float = Z_DAMPING):
    """Improvement at the z level: pseudo-inverse + self-motion onto Nᵀ∇h1 = 0."""
    return MidRangeSelfMotion(gain, damping)


# -- J# level ---------------------------------------------------------------------------


@numba.njit(cache=True)
def _integrable_kernel(J6, R, axes, C, J, K, torque, dq, dJdq, w, kp, kv):
    """:func:`_integrable_step` with ∂J/∂q and ∂²J/∂q² of the task formed in the same compiled
    call (:func:`..numerics.kinematic_derivatives.chain_derivatives` of J6, R, ``axes``, C):
    one call from Python a control step."""
    _, H, T, _ = chain_derivatives(J6, R, axes, C, 2, np.zeros(0))
    return _integrable_step(J, H, T, K, torque, dq, dJdq, w, kp, kv)


@numba.njit(cache=True)
def _integrable_step(J, H, T, K, torque, dq, dJdq, w, kp, kv):
    """The J#-level law of the module doc at one state, for any m and n: returns
    (q̈, f, A, τ − Jᵀf) with f the tool force [N] (m,) and A = K − Σ_a f_a ∇²x_a (n, n).

    Three linear systems, each solved by Gaussian elimination with partial pivoting
    (LAPACK's gesv method; LinAlgError where a pivot is exactly zero, as numpy's solve):
    (JJᵀ) [f | y | Z] = [Jτ | J̇τ + Jτ̇ | J̇Jᵀ + JJ̇ᵀ] (ḟ = y − Z f), then 𝒦 with the right-hand
    sides [[0, −(τ − Jᵀf)], [Jq̇, 0]] (G ẋ, Λ ẋ and −e) and with
    [[−(Ȧ Gẋ + J̇ᵀ Λẋ), 0], [−J̇ Gẋ, w − J̇q̇ + J̇ Gẋ]] (Ġ ẋ and G(w − J̇q̇ + J̇Gẋ)).
    H[a, i, k] = ∂J_ai/∂q_k, T[a, i, k, l] = ∂²J_ai/∂q_k∂q_l, τ̇ = K q̇.

    Compiled because every step of the resolver makes it, and written as numpy it is some
    thirty array calls and three LAPACK solves on 2×2 to 10×10 arrays, whose call overhead
    outweighs the arithmetic; tests/test_cyclic.py checks it against its numpy form."""
    m, n = J.shape
    N = n + m
    Jd = np.zeros((m, n))  # J̇ = H q̇
    dtau = np.zeros(n)  # τ̇ = K q̇
    for a in range(m):
        for i in range(n):
            for k in range(n):
                Jd[a, i] += H[a, i, k] * dq[k]
    for i in range(n):
        for k in range(n):
            dtau[i] += K[i, k] * dq[k]
    f = np.zeros(m)
    df = np.zeros(m)
    A = K.copy()
    dA = np.zeros((n, n))
    unbalanced = torque.copy()
    Gdx = np.zeros(n)
    Ldx = np.zeros(m)
    e = np.zeros(n)
    ddq = np.zeros(n)
    for stage in range(3):
        size, width = (m, m + 2) if stage == 0 else (N, 2)
        S = np.zeros((size, size + width))  # [matrix | right-hand sides]
        if stage == 0:
            for a in range(m):
                for c in range(m):
                    for i in range(n):
                        S[a, c] += J[a, i] * J[c, i]
                        S[a, m + 2 + c] += Jd[a, i] * J[c, i] + J[a, i] * Jd[c, i]
                for i in range(n):
                    S[a, m] += J[a, i] * torque[i]
                    S[a, m + 1] += Jd[a, i] * torque[i] + J[a, i] * dtau[i]
        else:
            for i in range(n):
                for k in range(n):
                    S[i, k] = A[i, k]
                for a in range(m):
                    S[i, n + a] = J[a, i]
                    S[n + a, i] = J[a, i]
            if stage == 1:
                for i in range(n):
                    S[i, N + 1] = -unbalanced[i]
                for a in range(m):
                    for i in range(n):
                        S[n + a, N] += J[a, i] * dq[i]
            else:
                for i in range(n):
                    t = 0.0
                    for k in range(n):
                        t += dA[i, k] * Gdx[k]
                    for a in range(m):
                        t += Jd[a, i] * Ldx[a]
                    S[i, N] = -t
                for a in range(m):
                    t = 0.0
                    for i in range(n):
                        t += Jd[a, i] * Gdx[i]
                    S[n + a, N] = -t
                    S[n + a, N + 1] = w[a] - dJdq[a] + t
        X = eliminate(S, size)
        if stage == 0:
            for a in range(m):
                f[a] = X[a, 0]
            for a in range(m):
                df[a] = X[a, 1]
                for c in range(m):
                    df[a] -= X[a, 2 + c] * f[c]
            for a in range(m):
                for i in range(n):
                    unbalanced[i] -= J[a, i] * f[a]
                    for k in range(n):
                        A[i, k] -= f[a] * H[a, i, k]
                        t = 0.0
                        for l in range(n):
                            t += T[a, i, k, l] * dq[l]
                        dA[i, k] -= df[a] * H[a, i, k] + f[a] * t
        elif stage == 1:
            for i in range(n):
                Gdx[i] = X[i, 0]
                e[i] = -X[i, 1]
            for a in range(m):
                Ldx[a] = X[n + a, 0]
        else:
            for i in range(n):
                ddq[i] = X[i, 1] + X[i, 0] - kv * (dq[i] - Gdx[i]) - kp * e[i]
    return ddq, f, A, unbalanced


def equilibrium_terms(model, K, rest, q, J=None, H=None):
    """At q: the tool force f = (JJᵀ)⁻¹Jτ [N] (m,), the effective stiffness
    A = K − Σ f_a ∇²x_a [N m/rad] (n, n) and the spring torque τ = K(q − q_r) [N m] (n,),
    from the law's kernel at rest."""
    J = model.jacobian(q) if J is None else J
    H = jacobian_derivatives(model, q, order=1).H if H is None else H  # H[a, i, k] = ∂²x_a/∂q_i∂q_k
    m, n = J.shape
    torque = K @ (q - rest)
    _, f, A, _ = _integrable_step(J, H, np.zeros((m, n, n, n)), K, torque, np.zeros(n), np.zeros(m),
                                  np.zeros(m), 0.0, 0.0)
    return f, A, torque


def _kkt(A, J):
    """𝒦 = [[A, Jᵀ], [J, 0]] ((n + m) square)."""
    m, n = J.shape
    kkt = np.zeros((n + m, n + m))
    kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = A, J.T, J
    return kkt


def integrable_map(model, K, rest, q) -> np.ndarray:
    """The integrable inverse G(q) = A⁻¹Jᵀ(JA⁻¹Jᵀ)⁻¹ [rad/m] (n, m), from the KKT system."""
    J = model.jacobian(q)
    _, A, _ = equilibrium_terms(model, K, rest, q, J)
    m, n = J.shape
    return np.linalg.solve(_kkt(A, J), np.concatenate([np.zeros((n, m)), np.eye(m)]))[:n]


def equilibrium_configuration(model, K, rest, q0, x_target=None, tol=1e-12, max_iter=50) -> np.ndarray:
    """The spring equilibrium with the tool at x_target (default x(q0)) reached from q0 by
    Newton on the Lagrange conditions τ = Jᵀf, x(q) = x_target: each step solves
    𝒦 [δ ; μ] = [−(τ − Jᵀf) ; x_target − x(q)] (its first block the step e of the law).
    Raises InvalidParameter where it does not converge (‖δ‖ [rad] below ``tol``)."""
    q = np.array(q0, dtype=float)
    x_target = model.task_coordinates(q) if x_target is None else np.asarray(x_target, dtype=float)
    n = len(q)
    for _ in range(max_iter):
        J = model.jacobian(q)
        f, A, torque = equilibrium_terms(model, K, rest, q, J)
        step = np.linalg.solve(_kkt(A, J), np.concatenate([J.T @ f - torque, x_target - model.task_coordinates(q)]))[:n]
        q = q + step
        if np.linalg.norm(step) < tol:
            return q
    raise InvalidParameter(
        f"no spring equilibrium found near q0 = {np.round(q0, 4).tolist()} rad (last Newton step "
        f"{np.linalg.norm(step):.3g} rad); valid: a start near the equilibrium manifold")


#: The acceleration laws of the integrable inverse (module doc): "equilibrium", the law
#: that keeps q on the springs' equilibrium q*(x); "thesis", q̈ = G(w − J̇q̇) as written.
LAWS = ("equilibrium", "thesis")


class IntegrableInverse(Resolver):
    """q̈ = G(w − J̇q̇) + P[Ġẋ − kv P q̇ − kp e] (module doc; Mussa-Ivaldi & Hogan 1991), any
    n ≥ m; or, with ``law="thesis"``, q̈ = G(w − J̇q̇) (the thesis's eq. 6.8 in its loop).

    Args:
        compliance: diagonal of the joint compliance C [rad/(N m)], one entry per joint;
            ``None``: C_i = :data:`YIELD_AT_LIMIT` / τ_max,i from the model's torque limits
            (the thesis's PUMA values are :data:`THESIS_COMPLIANCE`).
        rest_deg: rest posture q_r [deg] of the springs; ``None`` takes the run's start
            configuration (set at :meth:`reset`).
        kp, kv: gains of the return to the equilibrium [1/s², 1/s]; ``None`` takes the
            task's (not used by the thesis's law).
        law: "equilibrium" (default) or "thesis" (:data:`LAWS`).
    """

    def __init__(self, compliance=None, rest_deg=None, kp=None, kv=None, law="equilibrium"):
        if law not in LAWS:
            raise InvalidParameter(f"integrable_inverse law must be one of {', '.join(LAWS)}, got {law!r}")
        self.law = law
        c = np.asarray(compliance, dtype=float) if _is_vector(compliance) else None
        if compliance is not None and (c is None or not (c.ndim == 1 and len(c) > 0 and np.all(np.isfinite(c))
                                                         and np.all(c > 0))):
            raise InvalidParameter(f"integrable_inverse compliance must be a list of numbers > 0 [rad/(N m)], "
                                   f"one per joint, or null, got {compliance!r}")
        if rest_deg is not None and not (_is_vector(rest_deg) and (c is None or len(rest_deg) == len(c))
                                         and np.all(np.isfinite(np.asarray(rest_deg, dtype=float)))):
            count = "one per joint" if c is None else f"{len(c)} numbers"
            raise InvalidParameter(f"integrable_inverse rest_deg must be null or a list of {count} [deg] "
                                   f"(one per joint, as compliance), got {rest_deg!r}")
        for name, v in (("kp", kp), ("kv", kv)):
            if v is not None and not (_is_number(v) and v >= 0):
                raise InvalidParameter(f"integrable_inverse {name} must be a number >= 0 or null, got {v!r}")
        self.compliance = c
        self.rest_deg = None if rest_deg is None else [float(a) for a in rest_deg]
        self.kp, self.kv = kp, kv

    def _energy(self, model, q) -> ComplianceEnergy:
        """The spring energy of a run from q (rest posture q unless rest_deg is given)."""
        compliance = YIELD_AT_LIMIT / model.tau_max if self.compliance is None else self.compliance
        if len(compliance) != model.nq:
            raise InvalidParameter(f"integrable_inverse compliance must have one entry per joint ({model.nq}), "
                                   f"got {len(compliance)}")
        if self.rest_deg is not None and len(self.rest_deg) != model.nq:
            raise InvalidParameter(f"integrable_inverse rest_deg must have one entry per joint ({model.nq}), "
                                   f"got {len(self.rest_deg)}")
        rest = np.array(q, dtype=float) if self.rest_deg is None else np.deg2rad(self.rest_deg)
        return ComplianceEnergy(compliance, rest)

    def start_configuration(self, model, q):
        """The equilibrium with the tool where ``q`` puts it: q itself when the rest
        posture is the start (no spring torque), else :func:`equilibrium_configuration`."""
        energy = self._energy(model, q)
        if self.rest_deg is None:
            return q
        return equilibrium_configuration(model, energy.K, energy.rest, q)

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criterion = self._energy(model, q0)
        self.K, self.rest = self.criterion.K, self.criterion.rest

    def diagnostic_names(self):
        """energy: E [J]; g: ‖τ − Jᵀf‖ = ‖(I − J⁺J)τ‖ [N m], the spring torque the tool
        force cannot balance (zero on the equilibrium manifold); tool_force: ‖f‖ [N]."""
        return ("energy", "g", "tool_force")

    def solve(self, kin, task):
        q, dq = kin.q, kin.dq
        energy = self.criterion.evaluate(q, dq)  # τ = ∇E = K(q − q_r)
        kp = task.kp if self.kp is None else self.kp
        kv = task.kv if self.kv is None else self.kv
        ddq, f, A, unbalanced = _integrable_kernel(*chain_inputs(self.model, q, kin), kin.J, self.K, energy.gradient,
                                                   dq, kin.dJdq, task.w, float(kp), float(kv))
        if self.law == "thesis":  # q̈ = G(w − J̇q̇): 𝒦 [q̈ ; λ] = [0 ; w − J̇q̇]
            n = len(q)
            ddq = np.linalg.solve(_kkt(A, kin.J), np.concatenate([np.zeros(n), task.w - kin.dJdq]))[:n]
        # unbalanced = (I − J⁺J)τ, zero on the equilibrium manifold
        return ResolverOutput(ddq, {"energy": energy.value, "g": float(np.sqrt(unbalanced @ unbalanced)),
                                    "tool_force": float(np.sqrt(f @ f))})


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))


def _is_vector(v) -> bool:
    return isinstance(v, (list, tuple, np.ndarray)) and all(
        isinstance(a, (int, float, np.floating, np.integer)) and not isinstance(a, bool) for a in v)


@register_resolver("integrable_inverse")
def integrable_inverse(compliance=None, rest_deg=None, kp=None, kv=None, law="equilibrium"):
    """Improvement at the J# level: the integrable inverse of a joint compliance
    (Mussa-Ivaldi & Hogan 1991), q the springs' quasi-static equilibrium (``law="thesis"``:
    the thesis's q̈ = G(w − J̇q̇), no return to it)."""
    return IntegrableInverse(compliance, rest_deg, kp, kv, law)
