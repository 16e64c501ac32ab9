r"""The extended Jacobian at the acceleration level (Baillieul 1985; digest §3).

The optimality condition of a criterion h(q) on the self-motion manifold,

    g(q) = N(q)ᵀ ∇h(q) = 0   (r,),   N a null-space basis of J (:mod:`..nullspace`),

is appended to the task as r extra rows, which makes the Jacobian square:

    ∂g/∂q = Nᵀ Hess h + ∇hᵀ ∂N/∂q   (r, n),      J_e = [ J ; ∂g/∂q ]   (n, n),
    J̇_e q̇ = [ J̇q̇ ; (d/dt ∂g/∂q) q̇ ].

The acceleration law is

    q̈ = J_e⁻¹ ( [ w ; g̈_d ] − J̇_e q̇ ),   g̈_d = −kv_g ġ − kp_g g,   ġ = ∂g/∂q q̇,

so the task rows give J q̈ = w − J̇q̇ (the computed-torque task law) and the g rows make
g obey g̈ + kv_g ġ + kp_g g = 0: a start off the manifold g = 0 converges to it, and on
it the arm behaves like a non-redundant one, q a function of x (hence repeatable).

(d/dt ∂g/∂q) q̇ is the directional derivative of the analytic ∂g/∂q along q̇. For a planar
arm (n = 3, m = 2, joint axes parallel, task in their plane) it is exact
(:func:`_planar_terms`): the kinematics' derivatives of every order are closed forms of J
(:func:`..kinematic_derivatives.planar_task_rates`), the null-space bases' rates are
:data:`..nullspace.PLANAR_NULL_SPACE_RATES`, and the criterion's is
:meth:`Criterion.hessian_rate`. Elsewhere (the general numpy path, any arm) it is a central
difference (see :data:`..criteria.base.FD_STEP`), the reference the exact form is tested against.

The planar step runs in Python floats (:func:`_planar_terms`, :func:`_solve_planar`):
numpy's per-call overheads on 2×3 and 3×3 arrays made the step ≈ 220 µs (split) / ≈ 420 µs
(minors); the float form of the central difference (three evaluations of the criterion
and of Pinocchio's frame Jacobian) ≈ 40 µs; the exact rate needs one evaluation, from
kin.J alone.

Near a singular J_e (J singular, or the g rows in the row space of J, i.e. h degenerate
along the self-motion) the method breaks down, as the thesis finds (digest §5). Here it
does not crash: when cond(J_e) exceeds :data:`COND_MAX` q̈ is the
minimum-norm least-squares solution with singular values below ‖J_e‖/COND_MAX dropped;
the task is then no longer met exactly and the diagnostics say so ("lstsq" = 1). Where
no basis exists at all (the split's J_a exactly singular) or a term is not finite, q̈ is
NaN and the loop stops with a "non-finite torque command" status instead of an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..criteria import CRITERIA, make_criterion
from ..criteria.base import FD_STEP
from ..checks import number
from ..errors import InvalidParameter
from ..numerics.linalg import adjugate_3x3
from ..numerics.kinematic_derivatives import planar_signs, planar_task_hessian, planar_task_rates
from ..numerics.nullspace import NULL_SPACE_METHODS, PLANAR_NULL_SPACE_METHODS, PLANAR_NULL_SPACE_RATES, null_space_minors
from .base import Resolver, ResolverOutput, register_resolver


#: Condition number of J_e above which the solve falls back to least squares: beyond it
#: a 1e-16-accurate solve loses more than 6 significant digits, and the q̈ it gives
#: would ask torques far outside the PUMA's limits anyway.
COND_MAX = 1e10


@dataclass(frozen=True)
class ExtendedTerms:
    """The extended-Jacobian quantities at one state.

    Attributes:
        h: criterion value; g: optimality residual Nᵀ∇h (r,); G: ∂g/∂q (r, n);
        Je: [J ; G] (n, n); dJe_dq: J̇_e q̇ (n,).
    """

    h: float
    g: np.ndarray
    G: np.ndarray
    Je: np.ndarray
    dJe_dq: np.ndarray


def optimality(model, criterion, method: str, q: np.ndarray, J: np.ndarray | None = None):
    """g(q) = Nᵀ∇h (r,) and ∂g/∂q (r, n) for a criterion of variable "q" (arrays); the
    planar float path (:func:`_planar_terms`) where it applies, else numpy."""
    signs = planar_signs(model)
    if signs is None:
        return _optimality_general(model, criterion, method, q, J)
    J = model.jacobian(q) if J is None else J
    g, G = _planar_terms(criterion, method, signs, q, J.tolist())[1:3]
    return np.array([g]), np.array([G])


def _optimality_general(model, criterion, method, q, J=None):
    """:func:`optimality` for any m, n, with numpy."""
    basis, dbasis = NULL_SPACE_METHODS[method]
    J = model.jacobian(q) if J is None else J
    zero = np.zeros_like(q)
    grad, hess = criterion.gradient(q, zero), criterion.hessian(q, zero)
    N = basis(J)
    dN = dbasis(J, model.jacobian_hessian(q))
    return N.T @ grad, N.T @ hess + np.einsum("i,irk->rk", grad, dN)


_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


def _planar_terms(criterion, method, signs, q, J, dq=None):
    """h, g (float), ∂g/∂q (3-list) and, with dq (a 3-array [rad/s]), the exact
    (d/dt ∂g/∂q) q̇ and ġ = ∂g/∂q q̇ (floats; else None, None) for the planar arm of axis
    signs ``signs``, with
    J = J(q) a nested 2×3 list. ∂g/∂q_k = Σ_i N_i Hess h_ik + ∇hᵀ∂N/∂q_k; its rate along q̇
    differentiates every factor: ∂N q̇ and ∂(∇hᵀ∂N) q̇ (:data:`PLANAR_NULL_SPACE_RATES`, from
    ∂J q̇ and ∂H q̇: :func:`planar_task_rates`), Hess h q̇ and :meth:`Criterion.hessian_rate`.
    Measured with h1: ≈ 6.5 µs per control step against ≈ 26 µs for the three evaluations of
    the central difference it replaces (≈ 8.5 µs each); ġ is formed here because q̇ is
    already at hand as floats (one tolist fewer in :func:`_solve_planar`)."""
    u = _ZERO3 if dq is None else dq
    h, grad, hess, (e0, e1, e2) = criterion.float_derivatives(q, _ZERO3, u)
    H = planar_task_hessian(J, signs)
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = hess
    if dq is None:
        (n0, n1, n2), gdN = PLANAR_NULL_SPACE_METHODS[method](J, H, grad)
    else:
        u0, u1, u2 = u = dq.tolist()
        d0, d1, d2 = dgrad = (a0 * u0 + a1 * u1 + a2 * u2, b0 * u0 + b1 * u1 + b2 * u2,
                              c0 * u0 + c1 * u1 + c2 * u2)  # Hess h q̇
        dJ, dH = planar_task_rates(J, signs, u)
        (n0, n1, n2), gdN, (m0, m1, m2), dgdN = PLANAR_NULL_SPACE_RATES[method](J, H, dJ, dH, grad, dgrad)
    g0, g1, g2 = grad
    k0, k1, k2 = gdN
    G0, G1, G2 = G = [n0 * a0 + n1 * b0 + n2 * c0 + k0, n0 * a1 + n1 * b1 + n2 * c1 + k1,
                      n0 * a2 + n1 * b2 + n2 * c2 + k2]
    g = n0 * g0 + n1 * g1 + n2 * g2
    if dq is None:
        return h, g, G, None, None
    # (d/dt ∂g/∂q) q̇ = Σ_k (∂N q̇ · Hess_k + N · (Hess rate)_k + ∂(∇hᵀ∂N_k) q̇) q̇_k, where
    # Σ_ik (∂N q̇)_i Hess_ik q̇_k = (∂N q̇)·dgrad and Σ_ik N_i rate_ik q̇_k = N·(rate q̇)
    (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = e0, e1, e2
    r0 = p00 * u0 + p01 * u1 + p02 * u2
    r1 = p10 * u0 + p11 * u1 + p12 * u2
    r2 = p20 * u0 + p21 * u1 + p22 * u2
    t0, t1, t2 = dgdN
    return h, g, G, (m0 * d0 + m1 * d1 + m2 * d2 + n0 * r0 + n1 * r1 + n2 * r2
                     + t0 * u0 + t1 * u1 + t2 * u2), G0 * u0 + G1 * u1 + G2 * u2


def extended_terms(model, criterion, method: str, kin) -> ExtendedTerms:
    """g, ∂g/∂q, J_e and J̇_e q̇ at the state of ``kin`` (a :class:`Kinematics`)."""
    signs = planar_signs(model)
    if signs is not None:
        h, g, G, dGdq, _ = _planar_terms(criterion, method, signs, kin.q, kin.J.tolist(), kin.dq)
        return ExtendedTerms(h, np.array([g]), np.array([G]), np.vstack([kin.J, [G]]),
                             np.concatenate([kin.dJdq, [dGdq]]))
    return _extended_terms_general(model, criterion, method, kin)


def _extended_terms_general(model, criterion, method, kin) -> ExtendedTerms:
    """:func:`extended_terms` for any m, n with numpy, (d/dt ∂g/∂q) q̇ by the central
    difference of :data:`FD_STEP`."""
    q, dq = kin.q, kin.dq
    g, G = _optimality_general(model, criterion, method, q, kin.J)
    speed = np.linalg.norm(dq)
    if speed > 0:
        u = dq / speed
        Gp = _optimality_general(model, criterion, method, q + FD_STEP * u)[1]
        Gm = _optimality_general(model, criterion, method, q - FD_STEP * u)[1]
        dGdq = (Gp - Gm) @ dq * (speed / (2 * FD_STEP))
    else:
        dGdq = np.zeros(len(g))
    h = criterion.value(q, np.zeros_like(q))
    return ExtendedTerms(h, g, G, np.vstack([kin.J, G]), np.concatenate([kin.dJdq, dGdq]))


def _newton(model, criterion, method, q, x_target, tol, max_iter):
    """Damped Newton on F(q) = [x(q) − x_target ; g(q)] = 0; returns (q, ‖F‖)."""

    def residual(q):
        return np.concatenate([model.tool_position(q) - x_target, optimality(model, criterion, method, q)[0]])

    F = residual(q)
    for _ in range(max_iter):
        if np.linalg.norm(F) < tol:
            break
        G = optimality(model, criterion, method, q)[1]
        step = np.linalg.solve(np.vstack([model.jacobian(q), G]), F)
        for _ in range(30):  # halve the step until ‖F‖ decreases
            F_new = residual(q - step)
            if np.linalg.norm(F_new) < np.linalg.norm(F):
                break
            step = step / 2
        q, F = q - step, F_new
    return q, float(np.linalg.norm(F))


def _walk_to_sign_change(model, criterion, q, x_target, step=0.01, max_arc=2 * np.pi):
    """One degree of redundancy: follow the self-motion fibre through q both ways (unit
    null vector from the signed minors, re-projected onto x_target after each step) to
    the nearest point where the normalised residual N̂ᵀ∇h changes sign."""
    zero = np.zeros_like(q)
    best = None
    for direction in (1.0, -1.0):
        p = q.copy()
        prev = None
        for k in range(int(max_arc / step)):
            N = null_space_minors(model.jacobian(p))[:, 0]
            N = N / np.linalg.norm(N)
            value = float(N @ criterion.gradient(p, zero))
            if prev is not None and np.sign(value) != np.sign(prev):
                if best is None or k < best[0]:
                    best = (k, p.copy())
                break
            prev = value
            p = p + direction * step * N
            for _ in range(3):
                p = p + np.linalg.pinv(model.jacobian(p)) @ (x_target - model.tool_position(p))
    return None if best is None else best[1]


def project_onto_optimality(model, criterion, method: str, q0, x_target=None, tol=1e-12, max_iter=50):
    """The configuration on the manifold g = 0 with the tool at x_target (default x(q0))
    nearest q0, where an extended-Jacobian run should start.

    Damped Newton on [x(q) − x_target ; g(q)] = 0 from q0; where that fails with one degree
    of redundancy (Newton's basin can be small: the split's g has poles where J_a is
    singular), the self-motion fibre is followed from q0 to the nearest sign change of the
    optimality residual and Newton restarts there. Raises InvalidParameter if neither converges."""
    q = np.array(q0, dtype=float)
    x_target = model.tool_position(q) if x_target is None else np.asarray(x_target, dtype=float)
    q_new, res = _newton(model, criterion, method, q, x_target, tol, max_iter)
    if res >= tol and model.nq == model.m + 1:
        bracket = _walk_to_sign_change(model, criterion, q, x_target)
        if bracket is not None:
            q_new, res = _newton(model, criterion, method, bracket, x_target, tol, max_iter)
    if res < tol:
        return q_new
    raise InvalidParameter(
        f"no point of g = 0 found near q0 = {np.round(q0, 4).tolist()} rad (|F| = {res:.3g} after damped "
        f"Newton); valid: a start whose self-motion fibre reaches the optimality manifold"
    )


def _gain(name, value):
    """A gain [1/s² or 1/s] >= 0, or None (the task's gain)."""
    if value is None:
        return None
    try:
        return number(f"extended Jacobian {name}", value, minimum=0.0)
    except InvalidParameter as exc:
        raise InvalidParameter(f"{exc} (or None: the task's gain)") from None


class ExtendedJacobian(Resolver):
    """q̈ = J_e⁻¹([w ; g̈_d] − J̇_e q̇) (module doc).

    Args:
        method: null-space basis, "split" or "minors".
        criterion: a registered criterion of variable "q" (default h = Σ qᵢ², the thesis's).
        kp_g, kv_g: gains of the g rows [1/s², 1/s]; ``None`` takes the task's kp, kv,
            so the self-motion settles onto g = 0 like the task error (with the project's
            kp = 400, kv = 40: critically damped, time constant 0.05 s).
    """

    def __init__(self, method: str, criterion: str = "joint_position_norm", kp_g=None, kv_g=None):
        if method not in NULL_SPACE_METHODS:
            raise InvalidParameter(
                f"unknown null-space method {method!r}; valid: {', '.join(NULL_SPACE_METHODS)}"
            )
        factory = CRITERIA.get(criterion)  # UnknownName lists the valid ones
        if getattr(factory, "variable", "q") != "q":
            raise InvalidParameter(
                f"the extended Jacobian needs a criterion of q, {criterion!r} is of {factory.variable}"
            )
        self.method, self.criterion_name = method, criterion
        self.kp_g, self.kv_g = _gain("kp_g", kp_g), _gain("kv_g", kv_g)

    def _criterion(self, model, q):
        """The criterion h of a run from q (the registered one; subclasses build their own)."""
        criterion = make_criterion(self.criterion_name, model)
        if criterion.variable != "q":
            raise InvalidParameter(
                f"the extended Jacobian needs a criterion of q, {self.criterion_name!r} is not"
            )
        return criterion

    def reset(self, model, q0):
        super().reset(model, q0)
        self._signs = planar_signs(model)  # once per run: the cache's weak lookup ≈ 0.25 µs a step
        self.criterion = self._criterion(model, np.asarray(q0, dtype=float))

    def start_configuration(self, model, q):
        """The point of g = 0 with the tool where ``q`` puts it (Newton, see
        :func:`project_onto_optimality`), so the run starts on the optimality manifold."""
        return project_onto_optimality(model, self._criterion(model, q), self.method, q)

    def diagnostic_names(self):
        return ("h", "g", "cond_Je", "lstsq")

    def solve(self, kin, task):
        kp = task.kp if self.kp_g is None else self.kp_g
        kv = task.kv if self.kv_g is None else self.kv_g
        signs = self._signs
        planar = signs is not None
        try:
            if planar:
                J = kin.J.tolist()
                terms = _planar_terms(self.criterion, self.method, signs, kin.q, J, kin.dq)
            else:
                t = _extended_terms_general(self.model, self.criterion, self.method, kin)
        except np.linalg.LinAlgError:  # no basis: the split's J_a exactly singular
            nan = np.full(len(kin.q), np.nan)
            return ResolverOutput(nan, {"h": np.nan, "g": np.nan, "cond_Je": np.inf, "lstsq": 0.0})
        if planar:
            return _solve_planar(kin, task, kp, kv, J, *terms)
        return _solve_general(kin, task, kp, kv, t)


def _solve_general(kin, task, kp, kv, t: ExtendedTerms) -> ResolverOutput:
    """q̈ = J_e⁻¹([w ; g̈_d] − J̇_e q̇) with numpy (any n), from the terms ``t``."""
    ddg = -kv * (t.G @ kin.dq) - kp * t.g
    rhs = np.concatenate([task.w, ddg]) - t.dJe_dq
    finite = bool(np.all(np.isfinite(t.Je)) and np.all(np.isfinite(rhs)))
    cond = float(np.linalg.cond(t.Je)) if finite else np.inf
    ddq, fallback = _solve_or_lstsq(t.Je, rhs, cond, finite)
    return ResolverOutput(ddq, {"h": t.h, "g": float(np.linalg.norm(t.g)), "cond_Je": cond,
                                "lstsq": float(fallback)})


def _solve_or_lstsq(Je, rhs, cond, finite):
    """(q̈, fallback): J_e⁻¹ rhs, least squares where cond ≥ COND_MAX, NaN where not finite."""
    fallback = finite and not cond < COND_MAX
    if not finite:  # NaN q̈: the loop stops with a "non-finite torque command" status
        return np.full(len(rhs), np.nan), fallback
    if fallback:
        return np.linalg.lstsq(Je, rhs, rcond=1.0 / COND_MAX)[0], fallback
    return np.linalg.solve(Je, rhs), fallback


def _solve_planar(kin, task, kp, kv, J, h, g, G, dGdq, dg):
    """:meth:`ExtendedJacobian.solve` for n = 3, m = 2, J = kin.J as a nested list and the
    terms of :func:`_planar_terms`: the 3×3 J_e solved by its adjugate,
    cond(J_e) in closed form (:func:`_cond_3x3`); the least-squares fallback and the NaN
    case as the general path (non-finite entries are caught through their sum, which is
    NaN or ±inf when any is). Measured: the general tail (np.linalg.cond, solve,
    concatenations) costs ≈ 24 µs per control step, this one ≈ 4.4 µs (cond ≈ 1.8 of it;
    J is passed in rather than converted a second time)."""
    (w0, w1), (a0, a1) = task.w.tolist(), kin.dJdq.tolist()
    G0, G1, G2 = G
    r0, r1, r2 = w0 - a0, w1 - a1, -kv * dg - kp * g - dGdq
    Je = [J[0], J[1], G]
    (a, b, c), (d, e, f) = J
    if not math.isfinite(a + b + c + d + e + f + G0 + G1 + G2 + r0 + r1 + r2):
        # NaN q̈: the loop stops with a "non-finite torque command" status
        return ResolverOutput(np.full(3, np.nan), {"h": h, "g": abs(g), "cond_Je": np.inf, "lstsq": 0.0})
    adj, det = adjugate_3x3(Je)
    cond = _cond_3x3(Je, adj, det)
    if not cond < COND_MAX * COND_CHECK_BAND:  # near or past the threshold: LAPACK's SVD decides
        cond = float(np.linalg.cond(np.array(Je)))
    if not cond < COND_MAX:
        return ResolverOutput(np.linalg.lstsq(np.array(Je), np.array([r0, r1, r2]), rcond=1.0 / COND_MAX)[0],
                              {"h": h, "g": abs(g), "cond_Je": cond, "lstsq": 1.0})
    (c00, c01, c02), (c10, c11, c12), (c20, c21, c22) = adj
    return ResolverOutput(np.array([(c00 * r0 + c01 * r1 + c02 * r2) / det, (c10 * r0 + c11 * r1 + c12 * r2) / det,
                                    (c20 * r0 + c21 * r1 + c22 * r2) / det]),
                          {"h": h, "g": abs(g), "cond_Je": cond, "lstsq": 0.0})


#: Below COND_MAX × this band (1e7) the closed-form cond(J_e) is used as it is; above it
#: cond and the decision against COND_MAX are LAPACK's SVD (np.linalg.cond), as before, so
#: the least-squares fallback switches exactly where it did. Below 1e7 the closed form is
#: within 1e-16·cond² ≤ 1 % of the SVD's value, so it cannot be on the wrong side of 1e10.
COND_CHECK_BAND = 1e-3


def _cond_3x3(A, adj, det):
    """2-norm condition number σ_max(A) σ_max(A⁻¹) = σ_max(A) σ_max(adj A)/|det A| of a 3×3
    nested list, each σ_max² the largest eigenvalue of a Gram matrix (:func:`_largest_eig_sym3`);
    inf where det A = 0. Against np.linalg.cond (tested): ≤ 1e-13 relative for cond ≤ 1e3,
    ≤ 1e-16 cond² in general (the cofactors and det carry the rounding); it is only trusted
    below COND_MAX·COND_CHECK_BAND."""
    if not det != 0.0:
        return math.inf
    (a, b, c), (d, e, f), (g, h, i) = A  # the two Gram matrices' upper triangles
    (j, k, l), (m, n, o), (p, r, s) = adj
    return math.sqrt(_largest_eig_sym3(a * a + b * b + c * c, a * d + b * e + c * f, a * g + b * h + c * i,
                                       d * d + e * e + f * f, d * g + e * h + f * i, g * g + h * h + i * i)
                     * _largest_eig_sym3(j * j + k * k + l * l, j * m + k * n + l * o, j * p + k * r + l * s,
                                         m * m + n * n + o * o, m * p + n * r + o * s, p * p + r * r + s * s)
                     ) / abs(det)


def _largest_eig_sym3(b00, b01, b02, b11, b12, b22):
    """Largest eigenvalue of a symmetric positive semi-definite 3×3 matrix given by its upper
    triangle (b00, b01, b02, b11, b12, b22): the trigonometric solution of the characteristic
    cubic, λ_max = m + 2p cos(acos(r)/3) (Smith 1961), a sum of non-negative terms. The clamp
    of r to [−1, 1] is written as comparisons: max/min calls cost ≈ 0.2 µs of its ≈ 0.8."""
    off = b01 * b01 + b02 * b02 + b12 * b12
    if off == 0.0:
        return max(b00, b11, b22)
    m = (b00 + b11 + b22) / 3
    c00, c11, c22 = b00 - m, b11 - m, b22 - m
    p2 = (c00 * c00 + c11 * c11 + c22 * c22 + 2 * off) / 6
    p = math.sqrt(p2)
    det = (c00 * (c11 * c22 - b12 * b12) - b01 * (b01 * c22 - b12 * b02)
           + b02 * (b01 * b12 - c11 * b02))
    p3 = p2 * p
    if not p3 > 0.0:  # off-diagonal underflow: LAPACK
        return float(np.linalg.eigvalsh(np.array([[b00, b01, b02], [b01, b11, b12], [b02, b12, b22]]))[-1])
    r = det / (2 * p3)
    r = 1.0 if r > 1.0 else (-1.0 if r < -1.0 else r)  # round-off can put |r| past 1
    return m + 2 * p * math.cos(math.acos(r) / 3)


@register_resolver("extended_jacobian_split")
def extended_jacobian_split(criterion: str = "joint_position_norm", kp_g=None, kv_g=None):
    """Extended Jacobian (Baillieul 1985), null space by column split N = [−J_a⁻¹J_b ; I]."""
    return ExtendedJacobian("split", criterion, kp_g, kv_g)


@register_resolver("extended_jacobian_minors")
def extended_jacobian_minors(criterion: str = "joint_position_norm", kp_g=None, kv_g=None):
    """Extended Jacobian (Baillieul 1985), null vector by signed minors (n = m + 1 only)."""
    return ExtendedJacobian("minors", criterion, kp_g, kv_g)
