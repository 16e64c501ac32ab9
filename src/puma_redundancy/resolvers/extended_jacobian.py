r"""The extended Jacobian at the acceleration level (Baillieul 1985; the thesis, ch. V).

The optimality condition of a criterion h(q) on the self-motion manifold,

    g(q) = N(q)ᵀ ∇h(q) = 0   (r,),   N a null-space basis of J (:mod:`..numerics.nullspace`),

is appended to the task as r = n − m extra rows, which makes the Jacobian square:

    ∂g/∂q = Nᵀ Hess h + ∇hᵀ ∂N/∂q   (r, n),      J_e = [ J ; ∂g/∂q ]   (n, n),
    J̇_e q̇ = [ J̇q̇ ; (d/dt ∂g/∂q) q̇ ].

The acceleration law is

    q̈ = J_e⁻¹ ( [ w ; g̈_d ] − J̇_e q̇ ),   g̈_d = −kv_g ġ − kp_g g,   ġ = ∂g/∂q q̇,

so the task rows give J q̈ = w − J̇q̇ (the computed-torque task law) and the g rows make
g obey g̈ + kv_g ġ + kp_g g = 0: a start off the manifold g = 0 converges to it, and on
it the arm behaves like a non-redundant one, q a function of x (hence repeatable).

(d/dt ∂g/∂q) q̇ is d²/dt² g(q + t q̇) at t = 0, exact by the chain rule: with Ṅ, N̈ the
first and second derivatives of N along q̇ (from J̇ = H q̇ and J̈ = T[q̇, q̇], H and T the
first and second derivatives of J, :func:`..numerics.kinematic_derivatives.jacobian_derivatives`),

    (d/dt ∂g/∂q) q̇ = 2 Ṅᵀ (Hess h q̇) + Nᵀ (d/dt Hess h) q̇ + N̈ᵀ ∇h,

and the criterion's Hessian and its rate along q̇ come from one
``criterion.evaluate(q, q̇, order=2, along=q̇)``.

Near a singular J_e (J singular, or the g rows in the row space of J, i.e. h degenerate
along the self-motion) the method breaks down, as the thesis finds. Here it does not
crash: J_e is solved through its SVD, and where cond(J_e) reaches :data:`COND_MAX` the
singular values below ‖J_e‖/COND_MAX are dropped (the minimum-norm least-squares
solution); the task is then no longer met exactly and the diagnostics say so
("lstsq" = 1). Where no basis exists at all (the split's J_a exactly singular) or a term
is not finite, q̈ is NaN and the loop stops with a "non-finite torque command" status;
the solve itself never raises.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..checks import number
from ..criteria import criterion_builder
from ..errors import InvalidParameter
from ..numerics.kinematic_derivatives import (chain_inputs, jacobian_derivatives, stack_accelerations,
                                              stack_contraction, stacked_columns)
from ..numerics.linalg import closest_solution, orthogonalize_rows
from ..numerics.nullspace import (NULL_SPACE_METHODS, minors_bases, minors_null_space, null_space_minors,
                                  split_bases)
from .resolver import Resolver, ResolverOutput, register_resolver

#: Condition number of J_e from which the solve drops the smallest singular values: beyond
#: it a 1e-16-accurate solve loses more than 6 significant digits, and the q̈ it gives
#: would ask torques far outside the PUMA's limits anyway.
COND_MAX = 1e10

#: Relative width of the band around the guard's threshold σ_max/COND_MAX in which the
#: compiled solve leaves the decision to LAPACK's SVD (:func:`solve_or_lstsq`): its
#: singular values carry an absolute error ≈ n ε σ_max, as LAPACK's do, a 1e-5 relative
#: error at the threshold, so outside the band both drop the same singular values.
GUARD_BAND = 1e-3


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
    """g(q) = Nᵀ∇h (r,) and ∂g/∂q (r, n) for a criterion of variable "q"; ``method`` names
    the null-space basis (:data:`..numerics.nullspace.NULL_SPACE_METHODS`)."""
    J = model.jacobian(q) if J is None else J
    m, n = J.shape
    ns = NULL_SPACE_METHODS[method](J, jacobian_derivatives(model, q, order=1).H)
    d = criterion.evaluate(q, np.zeros_like(q), order=2)
    still, zero = np.zeros_like(ns.N), np.zeros((n, n))  # at rest: Ṅ, N̈, q̇ and the rate vanish
    gdN = np.einsum("i,iak->ak", d.gradient, ns.dN)
    out = _extended_step(J, np.zeros(m), ns.N, gdN, still, still, d.gradient, d.hessian, zero, zero[0],
                         np.zeros(m), 0.0, 0.0, COND_MAX, GUARD_BAND)[0]
    return out[n + 2, m:], out[m:n]


@numba.njit(cache=True, inline="always")
def _extended_step(J, dJdq, N, gdN, N_dot, N_ddot, grad, hess, rate, dq, w, kp, kv, cond_max, band):
    """The extended system of the module doc and its solve, for any m, n = m + r, with
    ∇hᵀ ∂N/∂q given as ``gdN`` (r, n), gdN[a, k] = Σᵢ ∂_iN_a/∂q_k ∂h/∂q_i.

    Assembles g = Nᵀ∇h, J_e = [J ; ∂g/∂q], J̇_e q̇ and the right-hand side
    rhs = [w ; −kv ġ − kp g] − J̇_e q̇, and solves J_e q̈ = rhs by a one-sided Jacobi SVD
    of the rows (:func:`..numerics.linalg.orthogonalize_rows`): plane rotations of pairs
    of equations of [J_e | rhs] until the rows of J_e are orthogonal, row j then σ_j v_jᵀ with right-hand side u_jᵀ rhs, so
    q̈ = Σ_j v_j u_jᵀ rhs / σ_j with neither U nor V formed. The guard is that of
    :func:`solve_or_lstsq`: the σ ≤ σ_max/``cond_max`` dropped (the minimum-norm
    least-squares solution).

    Returns (out, cond(J_e), status, ‖g‖), the arrays in one (n + 3, n) block
    out = [J_e ; J̇_e q̇ ; q̈ ; (0, g)] (each array a kernel returns costs a boxing); status
    0 solved, 1 solved with singular values dropped, 2 left to :func:`solve_or_lstsq`
    (J_e zero, the sweeps not converged, or a σ within ``band`` (relative) of the
    threshold); q̈ NaN, cond inf and status 0 where a term is not finite.

    Compiled because every step of the resolver makes it, and written as numpy it is some
    twenty array calls on 3×3 to 7×7 arrays plus an SVD, whose call overhead outweighs the
    arithmetic; tests/test_extended_jacobian.py checks it against its numpy form.

    Inlined into its compiled callers (:mod:`..numerics.compile_target`, "Inlining").
    """
    m, n = J.shape
    r = n - m
    out = np.zeros((n + 3, n))
    Je = out[:n]
    dJe = out[n]
    ddq = out[n + 1]
    g = out[n + 2, m:]
    C = np.empty((n, n + 1))  # [J_e | b], its rows (equations) rotated in place by the solve
    b = C[:, n]
    products = np.zeros((2, n))
    hd, rd = products[0], products[1]  # Hess h q̇, (d/dt Hess h) q̇
    for i in range(n):
        for j in range(n):
            hd[i] += hess[i, j] * dq[j]
            rd[i] += rate[i, j] * dq[j]
    for i in range(m):
        for j in range(n):
            Je[i, j] = J[i, j]
        dJe[i] = dJdq[i]
        b[i] = w[i] - dJdq[i]
    gg = 0.0
    for a in range(r):
        ga, dga, gdq = 0.0, 0.0, 0.0
        for i in range(n):
            ga += N[i, a] * grad[i]
            dga += 2.0 * N_dot[i, a] * hd[i] + N[i, a] * rd[i] + N_ddot[i, a] * grad[i]
        for k in range(n):
            s = gdN[a, k]
            for i in range(n):
                s += N[i, a] * hess[i, k]
            Je[m + a, k] = s
            gdq += s * dq[k]
        g[a] = ga
        gg += ga * ga
        dJe[m + a] = dga
        b[m + a] = -kv * gdq - kp * ga - dga
    gnorm = np.sqrt(gg)
    ddq[:] = np.nan
    finite = True
    for i in range(n):
        for j in range(n):
            C[i, j] = Je[i, j]
            finite = finite and np.isfinite(Je[i, j])
        finite = finite and np.isfinite(b[i])
    if not finite:
        return out, np.inf, 0, gnorm
    converged = orthogonalize_rows(C, n)
    sigma = np.empty(n)
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += C[j, i] * C[j, i]
        sigma[j] = np.sqrt(s)
    top, low = sigma.max(), sigma.min()
    cond = top / low if low > 0.0 else np.inf
    threshold = top / cond_max
    if not (converged and top > 0.0):
        return out, cond, 2, gnorm
    for j in range(n):
        if abs(sigma[j] - threshold) <= band * threshold:
            return out, cond, 2, gnorm
    ddq[:] = 0.0
    status = 0
    for j in range(n):  # q̈ = Σ_kept v_j (u_jᵀ b)/σ_j, row j of C = [σ_j v_jᵀ | u_jᵀ b]
        if not sigma[j] * cond_max > top:
            status = 1
            continue
        s = C[j, n] / (sigma[j] * sigma[j])
        for i in range(n):
            ddq[i] += C[j, i] * s
    return out, cond, status, gnorm


@numba.njit(cache=True, inline="always")
def extended_kernel(J6, R, axes, C, minors, J, dJdq, grad, hess, rate, dq, w, kp, kv, cond_max, band):
    """:func:`_extended_step` with its kinematic inputs formed in the same compiled call: the
    null-space basis N with Ṅ and N̈ along q̇ (the signed minors where ``minors``, else the
    column split, :mod:`..numerics.nullspace`) from J̇ = ∂J[q̇] and J̈ = ∂²J[q̇, q̇]
    (:func:`..numerics.kinematic_derivatives.chain_accelerations` of J6, R, ``axes``, C),
    and the g rows' ∇hᵀ ∂N/∂q without ∂N/∂q: N′ is linear in the direction X of J, so
    ∇hᵀ N′[X] = ⟨Γ, X⟩ for the basis's adjoint Γ (m, n) of the covector ∇h, and
    ∇hᵀ ∂N/∂q_k = ⟨Γ, ∂J/∂q_k⟩ is the derivative of ⟨Γ, J(q)⟩ at Γ held
    (:func:`..numerics.kinematic_derivatives.chain_contraction`, O(n) cross products where
    ∂J/∂q has n² columns). One call from Python a control step: the four are short loops
    on arrays of a few dozen entries, whose separate calls and the numpy between them
    would cost as much as their arithmetic.

    Inlined into its compiled callers (:mod:`..numerics.compile_target`, "Inlining").
    """
    m, n = J.shape
    X, axes_w = stacked_columns(J6, R, axes), J6[3:]  # the chain's columns, formed once for both
    Jd, Jdd = stack_accelerations(X, axes_w, C, dq)
    adjoint = np.empty((n - m, m, n))
    no_H = np.empty((m, n, 0))
    O = (minors_bases(J, no_H, Jd, Jdd, 2, True, grad, adjoint) if minors else
         split_bases(J, no_H, Jd, Jdd, 2, True, grad, adjoint))
    gdN = stack_contraction(X, axes_w, C, adjoint)
    return _extended_step(J, dJdq, O[0], gdN, O[1], O[2], grad, hess, rate, dq, w, kp, kv, cond_max, band)


def criterion_step(model, criterion, method, kin, w, kp, kv):
    """(h, out, cond, status, ‖g‖) of :func:`_extended_step` at the state of ``kin`` for the
    criterion object ``criterion``: the criterion evaluated to order 2 along q̇, then J's
    derivatives, the null space with Ṅ, N̈ and the extended system in one compiled call
    (:func:`extended_kernel`)."""
    q, dq = kin.q, kin.dq
    d = criterion.evaluate(q, dq, order=2, along=dq)
    return (d.value, *extended_kernel(*chain_inputs(model, q, kin), method == "minors", kin.J, kin.dJdq, d.gradient,
                                       d.hessian, d.hessian_rate, dq, w, float(kp), float(kv), COND_MAX,
                                       GUARD_BAND))


def extended_terms(model, criterion, method: str, kin) -> ExtendedTerms:
    """h, g, ∂g/∂q, J_e and J̇_e q̇ at the state of ``kin`` (a :class:`Kinematics`), exact
    (module doc). Raises LinAlgError where the split's J_a is exactly singular."""
    m, n = kin.J.shape
    h, out = criterion_step(model, criterion, method, kin, np.zeros(m), 0.0, 0.0)[:2]
    return ExtendedTerms(h, out[n + 2, m:], out[m:n], out[:n], out[n])


def solve_or_lstsq(Je: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, float, bool]:
    """(q̈, cond(J_e), fallback): J_e⁻¹ rhs through the SVD J_e = U Σ Vᵀ, with the singular
    values σ ≤ σ_max/COND_MAX dropped where there are any (``fallback``: the minimum-norm
    least-squares solution, as np.linalg.lstsq with rcond = 1/COND_MAX); q̈ NaN and cond
    inf where J_e or rhs is not finite. The resolver's solve where the compiled one of
    :func:`_extended_step` leaves the guard's decision to LAPACK (:data:`GUARD_BAND`)."""
    if not (np.isfinite(Je).all() and np.isfinite(rhs).all()):
        return np.full(len(rhs), np.nan), np.inf, False
    U, s, Vt = np.linalg.svd(Je)
    keep = s * COND_MAX > s[0]
    cond = s[0] / s[-1] if s[-1] > 0 else np.inf
    inv = np.divide(1.0, s, out=np.zeros_like(s), where=keep)
    return Vt.T @ (inv * (U.T @ rhs)), cond, not keep.all()


def _newton(model, criterion, method, q, x_target, tol, max_iter):
    """Damped Newton on F(q) = [x(q) − x_target ; g(q)] = 0; returns (q, ‖F‖)."""

    def residual(q):
        return np.concatenate([model.task_coordinates(q) - x_target, optimality(model, criterion, method, q)[0]])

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
            value = float(N @ criterion.evaluate(p, zero).gradient)
            if prev is not None and np.sign(value) != np.sign(prev):
                if best is None or k < best[0]:
                    best = (k, p.copy())
                break
            prev = value
            p = p + direction * step * N
            for _ in range(3):  # minimum-norm correction back onto x_target
                p = p + closest_solution(model.jacobian(p), x_target - model.task_coordinates(p))
    return None if best is None else best[1]


def project_onto_optimality(model, criterion, method: str, q0, x_target=None, tol=1e-12, max_iter=50):
    """The configuration on the manifold g = 0 with the tool at x_target (default x(q0))
    nearest q0, where an extended-Jacobian run should start.

    Damped Newton on [x(q) − x_target ; g(q)] = 0 from q0; where that fails with one degree
    of redundancy (Newton's basin can be small: the split's g has poles where J_a is
    singular), the self-motion fibre is followed from q0 to the nearest sign change of the
    optimality residual and Newton restarts there. Raises InvalidParameter if neither converges."""
    q = np.array(q0, dtype=float)
    x_target = model.task_coordinates(q) if x_target is None else np.asarray(x_target, dtype=float)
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


#: Smallest singular value of the split's J_a, relative to ‖J‖, that counts as invertible:
#: far above round-off (≈ 1e-16) and far below any usable posture's (the PUMA's ≥ 1e-3).
SPLIT_RANK_TOL = 1e-9


class ExtendedJacobian(Resolver):
    """q̈ = J_e⁻¹([w ; g̈_d] − J̇_e q̇) (module doc).

    Args:
        method: null-space basis, "split" (any redundancy) or "minors" (n = m + 1).
        criterion: a criterion of variable "q": a registered name (default h = Σ qᵢ², the
            thesis's; built with ``criterion_params``) or a Criterion instance.
        kp_g, kv_g: gains of the g rows [1/s², 1/s]; ``None`` takes the task's kp, kv,
            so the self-motion settles onto g = 0 like the task error (with the project's
            kp = 400, kv = 40: critically damped, time constant 0.05 s).

    Subclasses choose the criterion of a run by overriding :meth:`_criterion`.
    """

    def __init__(self, method: str, criterion="joint_position_norm", kp_g=None, kv_g=None,
                 criterion_params: dict | None = None):
        if method not in NULL_SPACE_METHODS:
            raise InvalidParameter(
                f"unknown null-space method {method!r}; valid: {', '.join(NULL_SPACE_METHODS)}"
            )
        self._build_criterion = criterion_builder(criterion, criterion_params, "q", "the extended Jacobian")
        self.method = method
        self.kp_g, self.kv_g = _gain("kp_g", kp_g), _gain("kv_g", kv_g)

    def _criterion(self, model, q):
        """The criterion h of a run from q (the one given; subclasses build their own)."""
        return self._build_criterion(model)

    def reset(self, model, q0):
        super().reset(model, q0)
        q0 = np.asarray(q0, dtype=float)
        self._check_basis(model, q0)
        self.criterion = self._criterion(model, q0)

    def _check_basis(self, model, q):
        """Refuse an arm whose null-space basis does not exist: the split's leading m × m block
        J_a must be invertible somewhere (on the Panda's 3-D task its first three joints' axes
        meet at the shoulder, so J_a is singular at every q)."""
        if self.method == "minors":
            minors_null_space(model.jacobian(q))  # refuses n ≠ m + 1 in one line
            return
        rng = np.random.default_rng(0)  # a few postures: J_a may be singular at q0 alone
        postures = [q] + [rng.uniform(model.q_min, model.q_max) for _ in range(3)]
        for p in postures:
            J = model.jacobian(p)
            m = len(J)
            if np.linalg.svd(J[:, :m], compute_uv=False)[-1] > SPLIT_RANK_TOL * max(np.linalg.norm(J, 2), 1e-300):
                return
        raise InvalidParameter(
            f"extended_jacobian_split needs the first {m} columns of J independent (J_a invertible); on this "
            f"robot's task they are dependent at every posture tried (the first {m} joints cannot move the tool "
            f"in {m} directions); valid: an arm and task whose leading {m} joints span the task")

    def start_configuration(self, model, q):
        """The point of g = 0 with the tool where ``q`` puts it (Newton, see
        :func:`project_onto_optimality`), so the run starts on the optimality manifold."""
        return project_onto_optimality(model, self._criterion(model, q), self.method, q)

    def diagnostic_names(self):
        return ("h", "g", "cond_Je", "lstsq")

    def _extended(self, kin, w, kp, kv):
        """(h, out, cond, status, ‖g‖) of :func:`_extended_step` at the state of ``kin`` with
        the task's w and the g rows' gains (:func:`criterion_step`; a subclass may compute the
        same in one compiled call)."""
        return criterion_step(self.model, self.criterion, self.method, kin, w, kp, kv)

    def _diagnostics(self, kin, h, gnorm, cond, fallback) -> dict:
        """The step's diagnostics (:meth:`diagnostic_names`; a subclass adds its own)."""
        return {"h": h, "g": gnorm, "cond_Je": cond, "lstsq": float(fallback)}

    def solve(self, kin, task):
        kp = task.kp if self.kp_g is None else self.kp_g
        kv = task.kv if self.kv_g is None else self.kv_g
        try:
            h, out, cond, status, gnorm = self._extended(kin, task.w, kp, kv)
        except np.linalg.LinAlgError:  # no basis: the split's J_a exactly singular
            return ResolverOutput(np.full(len(kin.q), np.nan), self._diagnostics(kin, np.nan, np.nan, np.inf, False))
        n = len(kin.q)
        ddq, fallback = out[n + 1], status == 1
        if status == 2:  # the guard's decision too close to call: LAPACK's SVD takes it
            Je, m = out[:n], len(task.w)
            ddg = -kv * (Je[m:] @ kin.dq) - kp * out[n + 2, m:]
            ddq, cond, fallback = solve_or_lstsq(Je, np.concatenate([task.w, ddg]) - out[n])
        return ResolverOutput(ddq, self._diagnostics(kin, h, gnorm, cond, fallback))


@register_resolver("extended_jacobian_split")
def extended_jacobian_split(criterion="joint_position_norm", kp_g=None, kv_g=None, criterion_params=None):
    """Extended Jacobian (Baillieul 1985), null space by column split N = [−J_a⁻¹J_b ; I]."""
    return ExtendedJacobian("split", criterion, kp_g, kv_g, criterion_params)


@register_resolver("extended_jacobian_minors")
def extended_jacobian_minors(criterion="joint_position_norm", kp_g=None, kv_g=None, criterion_params=None):
    """Extended Jacobian (Baillieul 1985), null vector by signed minors (n = m + 1 only)."""
    return ExtendedJacobian("minors", criterion, kp_g, kv_g, criterion_params)
