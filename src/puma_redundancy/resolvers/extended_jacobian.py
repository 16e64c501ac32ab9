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

(d/dt ∂g/∂q) q̇ is the directional derivative of the analytic ∂g/∂q along q̇, taken by a
central difference (see :data:`FD_STEP`): an exact form would need third derivatives of
the kinematics and of h, which neither the model nor the criteria provide.

For the planar sizes (n = 3, m = 2, one degree of redundancy) the control step runs in
Python floats (:func:`_extended_terms_planar`, :func:`_solve_planar`: the same formulas,
equal to round-off, tested against the numpy path): numpy's per-call overheads on 2×3
and 3×3 arrays made the step ≈ 220 µs (split) / ≈ 420 µs (minors), it is now ≈ 40 µs, most
of it the three evaluations of the criterion and of Pinocchio's frame Jacobian.

Near a singular J_e (J singular, or the g rows in the row space of J, i.e. h degenerate
along the self-motion) the method breaks down, as the thesis finds (digest §5). Here it
does not crash: when cond(J_e) exceeds :data:`COND_MAX` q̈ is the
minimum-norm least-squares solution with singular values below ‖J_e‖/COND_MAX dropped;
the task is then no longer met exactly and the diagnostics say so ("lstsq" = 1). Where
no basis exists at all (the split's J_a exactly singular) or a term is not finite, q̈ is
NaN and the loop stops with a "non-finite torque command" status instead of an exception.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..criteria import CRITERIA, make_criterion
from ..checks import number
from ..errors import InvalidParameter
from ..nullspace import NULL_SPACE_METHODS, PLANAR_NULL_SPACE_METHODS, null_space_minors
from .base import Resolver, ResolverOutput, register_resolver

#: Joint-space step [rad] of the central difference along q̇ for (d/dt ∂g/∂q) q̇: the
#: truncation error grows as s² and the round-off as ε_mach/s, balanced near
#: s ≈ ε_mach^(1/3) ≈ 6e-6. Measured on the PUMA (10 random states, against a
#: Richardson-extrapolated reference): ≤ 5e-9 relative error for both bases at 1e-5 rad.
FD_STEP = 1e-5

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
    """g(q) = Nᵀ∇h (r,) and ∂g/∂q (r, n) for a criterion of variable "q".

    Any m, n, with numpy. The start configuration (:func:`project_onto_optimality`) is
    computed with it and is stored to the last bit in the scenario baselines, so its
    arithmetic stays as it is; the control step takes the planar fast path
    (:func:`_optimality_planar`, equal to round-off, tested)."""
    basis, dbasis = NULL_SPACE_METHODS[method]
    J = model.jacobian(q) if J is None else J
    zero = np.zeros_like(q)
    grad, hess = criterion.gradient(q, zero), criterion.hessian(q, zero)
    N = basis(J)
    dN = dbasis(J, model.jacobian_hessian(q))
    return N.T @ grad, N.T @ hess + np.einsum("i,irk->rk", grad, dN)


def _is_planar(model) -> bool:
    """The sizes of the planar fast paths: a 2-row task on 3 joints (r = 1)."""
    return model.m == 2 and model.nq == 3


def _task_hessian_planar(model, q):
    r"""(J rows, H) as nested float lists at q from one frame Jacobian: J[a][i] (2, 3) and
    H[a][i][k] = ∂J_ai/∂q_k (2, 3, 3), the values of :meth:`RobotModel.jacobian` and
    :meth:`RobotModel.jacobian_hessian` (the same revolute-joint formula, ω_min(i,k) ×
    v_max(i,k), written out: ≈ 2.8 µs with the Pinocchio call against ≈ 12 µs for
    :meth:`RobotModel.jacobian_hessian` on these sizes)."""
    v0, v1, v2, w0, w1, w2 = model._frame_jacobian(q)[0].tolist()
    v, w = (v0, v1, v2), (w0, w1, w2)
    J, H = [], []
    for c, c1, c2 in _cross_rows(model.task_axes):  # (ω × v)_c = ω_c1 v_c2 − ω_c2 v_c1
        wa, wb, va, vb = w[c1], w[c2], v[c1], v[c2]
        d00, d01 = wa[0] * vb[0] - wb[0] * va[0], wa[0] * vb[1] - wb[0] * va[1]
        d02 = wa[0] * vb[2] - wb[0] * va[2]
        d11, d12 = wa[1] * vb[1] - wb[1] * va[1], wa[1] * vb[2] - wb[1] * va[2]
        d22 = wa[2] * vb[2] - wb[2] * va[2]
        J.append(v[c])
        H.append([[d00, d01, d02], [d01, d11, d12], [d02, d12, d22]])
    return J, H


@functools.lru_cache(maxsize=None)
def _cross_rows(task_axes: tuple) -> tuple:
    """(c, c + 1, c + 2) mod 3 per task axis c: the rows of ω × v that make its component."""
    return tuple((c, (c + 1) % 3, (c + 2) % 3) for c in task_axes)


_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


def _optimality_planar(model, criterion, method, q, J=None):
    """:func:`optimality` for n = 3, m = 2 in Python floats: g (float) and ∂g/∂q (3-list).
    J (if given) supplies the task rows, the frame Jacobian at q the Hessian. It runs three
    times per control step; measured with h = Σqᵢ²: ≈ 8.5 µs per call against ≈ 50 µs
    (split) / ≈ 100 µs (minors) for :func:`optimality`."""
    Jq, H = _task_hessian_planar(model, q)
    if J is not None:
        Jq = J.tolist()
    grad = criterion.gradient(q, _ZERO3).tolist()
    hess = criterion.hessian(q, _ZERO3).tolist()
    (n0, n1, n2), gdN = PLANAR_NULL_SPACE_METHODS[method](Jq, H, grad)
    g0, g1, g2 = grad
    h0, h1, h2 = hess
    G = [n0 * h0[k] + n1 * h1[k] + n2 * h2[k] + gdN[k] for k in range(3)]
    return n0 * g0 + n1 * g1 + n2 * g2, G


def extended_terms(model, criterion, method: str, kin) -> ExtendedTerms:
    """g, ∂g/∂q, J_e and J̇_e q̇ at the state of ``kin`` (a :class:`Kinematics`)."""
    if _is_planar(model):
        h, g, G, dGdq = _extended_terms_planar(model, criterion, method, kin)
        return ExtendedTerms(h, np.array([g]), np.array([G]), np.vstack([kin.J, [G]]),
                             np.concatenate([kin.dJdq, [dGdq]]))
    return _extended_terms_general(model, criterion, method, kin)


def _extended_terms_general(model, criterion, method, kin) -> ExtendedTerms:
    """:func:`extended_terms` for any m, n with numpy."""
    q, dq = kin.q, kin.dq
    g, G = optimality(model, criterion, method, q, kin.J)
    speed = np.linalg.norm(dq)
    if speed > 0:
        u = dq / speed
        Gp = optimality(model, criterion, method, q + FD_STEP * u)[1]
        Gm = optimality(model, criterion, method, q - FD_STEP * u)[1]
        dGdq = (Gp - Gm) @ dq * (speed / (2 * FD_STEP))
    else:
        dGdq = np.zeros(len(g))
    h = criterion.value(q, np.zeros_like(q))
    return ExtendedTerms(h, g, G, np.vstack([kin.J, G]), np.concatenate([kin.dJdq, dGdq]))


def _extended_terms_planar(model, criterion, method, kin):
    """h, g, ∂g/∂q (3-list) and (d/dt ∂g/∂q) q̇ (float) for n = 3, m = 2, in floats: the
    same central difference as the general path (:data:`FD_STEP`)."""
    q, dq = kin.q, kin.dq
    g, G = _optimality_planar(model, criterion, method, q, kin.J)
    d0, d1, d2 = dq.tolist()
    speed = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if speed > 0:
        qp, qm = fd_points(q, (d0, d1, d2), speed)
        Gp = _optimality_planar(model, criterion, method, qp)[1]
        Gm = _optimality_planar(model, criterion, method, qm)[1]
        dGdq = ((Gp[0] - Gm[0]) * d0 + (Gp[1] - Gm[1]) * d1 + (Gp[2] - Gm[2]) * d2) * (speed / (2 * FD_STEP))
    else:
        dGdq = 0.0
    return criterion.value(q, _ZERO3), g, G, dGdq


def fd_points(q: np.ndarray, dq, speed: float):
    """q ± FD_STEP q̇/|q̇| [rad] (two arrays) for a 3-joint q, dq as 3 floats: the same
    IEEE operations as numpy's q ± FD_STEP * (dq / speed), in floats (≈ 1 µs cheaper)."""
    q0, q1, q2 = q.tolist()
    s0, s1, s2 = (FD_STEP * (x / speed) for x in dq)
    return np.array([q0 + s0, q1 + s1, q2 + s2]), np.array([q0 - s0, q1 - s1, q2 - s2])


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

    def reset(self, model, q0):
        super().reset(model, q0)
        self.criterion = make_criterion(self.criterion_name, model)
        if self.criterion.variable != "q":
            raise InvalidParameter(
                f"the extended Jacobian needs a criterion of q, {self.criterion_name!r} is not"
            )

    def start_configuration(self, model, q):
        """The point of g = 0 with the tool where ``q`` puts it (Newton, see
        :func:`project_onto_optimality`), so the run starts on the optimality manifold."""
        return project_onto_optimality(model, make_criterion(self.criterion_name, model), self.method, q)

    def diagnostic_names(self):
        return ("h", "g", "cond_Je", "lstsq")

    def solve(self, kin, task):
        kp = task.kp if self.kp_g is None else self.kp_g
        kv = task.kv if self.kv_g is None else self.kv_g
        planar = _is_planar(self.model)  # per call: subclasses may set self.model themselves
        try:
            if planar:
                terms = _extended_terms_planar(self.model, self.criterion, self.method, kin)
            else:
                t = _extended_terms_general(self.model, self.criterion, self.method, kin)
        except np.linalg.LinAlgError:  # no basis: the split's J_a exactly singular
            nan = np.full(len(kin.q), np.nan)
            return ResolverOutput(nan, {"h": np.nan, "g": np.nan, "cond_Je": np.inf, "lstsq": 0.0})
        if planar:
            return _solve_planar(kin, task, kp, kv, *terms)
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


def _solve_planar(kin, task, kp, kv, h, g, G, dGdq):
    """:meth:`ExtendedJacobian.solve` for n = 3, m = 2: the 3×3 J_e solved by its adjugate,
    cond(J_e) in closed form (:func:`_cond_3x3`); the least-squares fallback and the NaN
    case as the general path. Measured: the general tail (np.linalg.cond, solve,
    concatenations) costs ≈ 24 µs per control step, this one ≈ 6 µs."""
    d0, d1, d2 = kin.dq.tolist()
    (w0, w1), (a0, a1) = task.w.tolist(), kin.dJdq.tolist()
    ddg = -kv * (G[0] * d0 + G[1] * d1 + G[2] * d2) - kp * g
    rhs = [w0 - a0, w1 - a1, ddg - dGdq]
    Je = kin.J.tolist() + [G]
    finite = all(map(math.isfinite, Je[0] + Je[1] + G + rhs))
    diag = {"h": h, "g": abs(g), "cond_Je": np.inf, "lstsq": 0.0}
    if not finite:  # NaN q̈: the loop stops with a "non-finite torque command" status
        return ResolverOutput(np.full(3, np.nan), diag)
    adj, det = _adjugate_3x3(Je)
    cond = _cond_3x3(Je, adj, det)
    if not cond < COND_MAX * COND_CHECK_BAND:  # near or past the threshold: LAPACK's SVD decides
        cond = float(np.linalg.cond(np.array(Je)))
    diag["cond_Je"] = cond
    if not cond < COND_MAX:
        diag["lstsq"] = 1.0
        return ResolverOutput(np.linalg.lstsq(np.array(Je), np.array(rhs), rcond=1.0 / COND_MAX)[0], diag)
    r0, r1, r2 = rhs
    return ResolverOutput(np.array([(a[0] * r0 + a[1] * r1 + a[2] * r2) / det for a in adj]), diag)


#: Below COND_MAX × this band (1e7) the closed-form cond(J_e) is used as it is; above it
#: cond and the decision against COND_MAX are LAPACK's SVD (np.linalg.cond), as before, so
#: the least-squares fallback switches exactly where it did. Below 1e7 the closed form is
#: within 1e-16·cond² ≤ 1 % of the SVD's value, so it cannot be on the wrong side of 1e10.
COND_CHECK_BAND = 1e-3


def _adjugate_3x3(A):
    """adj(A) (nested lists, rows) and det(A) of a 3×3 nested list: A⁻¹ = adj(A)/det(A)."""
    (a, b, c), (d, e, f), (g, h, i) = A
    c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g  # cofactors of row 0
    adj = [[c00, c * h - b * i, b * f - c * e],
           [c01, a * i - c * g, c * d - a * f],
           [c02, b * g - a * h, a * e - b * d]]
    return adj, a * c00 + b * c01 + c * c02


def _cond_3x3(A, adj, det):
    """2-norm condition number σ_max(A) σ_max(A⁻¹) = σ_max(A) σ_max(adj A)/|det A| of a 3×3
    nested list, each σ_max² the largest eigenvalue of a Gram matrix (:func:`_largest_eig_sym3`);
    inf where det A = 0. Against np.linalg.cond (tested): ≤ 1e-13 relative for cond ≤ 1e3,
    ≤ 1e-16 cond² in general (the cofactors and det carry the rounding); it is only trusted
    below COND_MAX·COND_CHECK_BAND."""
    if not det != 0.0:
        return math.inf
    return math.sqrt(_largest_eig_sym3(_gram_3x3(A)) * _largest_eig_sym3(_gram_3x3(adj))) / abs(det)


def _gram_3x3(A):
    """The upper triangle (b00, b01, b02, b11, b12, b22) of A Aᵀ for a 3×3 nested list."""
    (a, b, c), (d, e, f), (g, h, i) = A
    return (a * a + b * b + c * c, a * d + b * e + c * f, a * g + b * h + c * i,
            d * d + e * e + f * f, d * g + e * h + f * i, g * g + h * h + i * i)


def _largest_eig_sym3(B):
    """Largest eigenvalue of a symmetric positive semi-definite 3×3 matrix given by its upper
    triangle (b00, b01, b02, b11, b12, b22): the trigonometric solution of the characteristic
    cubic, λ_max = m + 2p cos(acos(r)/3) (Smith 1961), a sum of non-negative terms."""
    b00, b01, b02, b11, b12, b22 = B
    off = b01 * b01 + b02 * b02 + b12 * b12
    if off == 0.0:
        return max(b00, b11, b22)
    m = (b00 + b11 + b22) / 3
    c00, c11, c22 = b00 - m, b11 - m, b22 - m
    p = math.sqrt((c00 * c00 + c11 * c11 + c22 * c22 + 2 * off) / 6)
    det = (c00 * (c11 * c22 - b12 * b12) - b01 * (b01 * c22 - b12 * b02)
           + b02 * (b01 * b12 - c11 * b02))
    p3 = p * p * p
    if not p3 > 0.0:  # off-diagonal underflow: LAPACK
        return float(np.linalg.eigvalsh(np.array([[b00, b01, b02], [b01, b11, b12], [b02, b12, b22]]))[-1])
    r = max(-1.0, min(1.0, det / (2 * p3)))
    return m + 2 * p * math.cos(math.acos(r) / 3)


@register_resolver("extended_jacobian_split")
def extended_jacobian_split(criterion: str = "joint_position_norm", kp_g=None, kv_g=None):
    """Extended Jacobian (Baillieul 1985), null space by column split N = [−J_a⁻¹J_b ; I]."""
    return ExtendedJacobian("split", criterion, kp_g, kv_g)


@register_resolver("extended_jacobian_minors")
def extended_jacobian_minors(criterion: str = "joint_position_norm", kp_g=None, kv_g=None):
    """Extended Jacobian (Baillieul 1985), null vector by signed minors (n = m + 1 only)."""
    return ExtendedJacobian("minors", criterion, kp_g, kv_g)
