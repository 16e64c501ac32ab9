r"""The QP layer of the optimisation resolvers: a small QP with a task equality that is
relaxed, not dropped, when the constraints cannot all hold.

A :class:`QPProblem` is

    min ½ xᵀPx + qᵀx   s.t.   A x = b  (the task),   lb ≤ x ≤ ub,   l ≤ C x ≤ u,

P = I when its field is None (the resolvers' cost ½‖x − x_ref‖², q = −x_ref).
:class:`TaskRelaxingQP` solves it in up to three phases:

0. for P = I, the minimiser on the task equality alone, in closed form; when it meets
   every inequality it is the QP's solution and no solver runs (the control steps on
   which no bound is active; 0 iterations);
1. the task as a hard equality (the normal case: the task is met to round-off);
2. if phase 1 fails (infeasible, or the solver gives up), the equality becomes a slack
   of high weight, the penalty ½ ρ ‖A x − b‖² added to the cost (the slack
   s = A x − b eliminated), so the task is met as closely as the inequalities allow:
   the step is counted as *relaxed*.

If phase 2 fails too (the inequalities are inconsistent among themselves, or the solver
fails), :meth:`TaskRelaxingQP.solve` returns ``x = None`` and the caller applies its
documented fallback. A solution is only accepted after its constraint residuals are
checked here (:data:`FEAS_TOL`), whatever status the solver reports.

Backends (``backend``): ``"proxsuite"`` keeps one ProxQP dense solver per problem role
and size and warm-starts it from the previous step's solution (the default, with the
proximal parameters of :data:`PROX_RHO`); ``"qpsolvers"`` goes through
``qpsolvers.solve_problem`` with ``solver="proxqp"``, warm-started by ``initvals`` (a new
solver each call with ProxQP's default proximal parameters: slower, the reference
implementation). Both use the same tolerances.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numba
import numpy as np

from ..errors import InvalidParameter
from .linalg import closest_solution

#: ProxQP absolute tolerance (primal and dual residuals, ∞-norm), relative tolerance 0:
#: far below the loop's 1e-5 m tracking error and the constraints' safety margins.
EPS_ABS = 1e-9
#: ProxQP outer-iteration cap: the warm-started problems here take 2–5 iterations; an
#: infeasible one is detected within ≈ 10. The cap only bounds a pathological step.
MAX_ITER = 200
#: A solution is accepted when every constraint holds to this [units of the row]:
#: 10 × the solver tolerance.
FEAS_TOL = 10 * EPS_ABS
#: Default slack weight ρ of the relaxed task, relative to the cost's unit weight: the
#: task's residual outweighs the regularisation a million times, yet P stays well
#: conditioned enough (cond ≈ 1e6) for ProxQP at EPS_ABS.
SLACK_WEIGHT = 1e6
#: ProxQP's proximal parameters (primal ρ, dual μ_eq and μ_in) of the ``"proxsuite"``
#: backend's *warm* steps, at the small end of ProxQP's range (it lowers μ ten-fold per
#: outer iteration, down to 1e-9 and 1e-8). Its defaults (1e-6, 1e-3, 1e-1) suit a cold
#: start from far away, and the cold solves keep them: with these small values from a far
#: iterate ProxQP often stops on a spurious infeasibility (random problems of
#: tests/test_qp.py). From the previous step's solution these small, well-scaled problems
#: take ≈ 1 outer iteration with them, 2–3 with the defaults; the solutions meet the same
#: tolerances, and along the chapter's runs both settings agree with DAQP's to ≈ 1e-8
#: (worst step) after the task projection. A failed warm step is retried cold.
PROX_RHO, PROX_MU_EQ, PROX_MU_IN = 1e-9, 1e-7, 1e-6

BACKENDS = ("proxsuite", "qpsolvers")


@numba.njit(cache=True)
def residuals(x, lb, ub, C, l, u, A, b):
    """(the largest inequality residual max(0, lb − x, x − ub, l − Cx, Cx − u), the task's
    largest |Ax − b|, the task's ‖Ax − b‖) of x, each +inf where one of its elements is
    NaN: what a QP's solution is accepted on, and its slack.

    One compiled pass without temporaries: in numpy, four differences, three products, a
    concatenation and two reductions, whose call overhead on a QP of 3 to 7 variables
    outweighs the arithmetic at every control step."""
    worst = 0.0
    n = x.shape[0]
    for i in range(n):
        low, high = lb[i] - x[i], x[i] - ub[i]
        if low != low or high != high:
            worst = np.inf
            break
        worst = max(worst, low, high)
    for k in range(C.shape[0]):
        if worst == np.inf:
            break
        s = 0.0
        for i in range(n):
            s += C[k, i] * x[i]
        low, high = l[k] - s, s - u[k]
        if low != low or high != high:
            worst = np.inf
            break
        worst = max(worst, low, high)
    task, square = 0.0, 0.0
    for k in range(A.shape[0]):
        s = -b[k]
        for i in range(n):
            s += A[k, i] * x[i]
        if s != s:
            return worst, np.inf, np.inf
        task = max(task, abs(s))
        square += s * s
    return worst, task, np.sqrt(square)


class QPProblem(NamedTuple):
    """min ½ xᵀPx + qᵀx s.t. A x = b, lb ≤ x ≤ ub, l ≤ C x ≤ u (module doc).

    Shapes: P (n, n) or None (the identity), q (n,), A (m, n), b (m,), lb, ub (n,),
    C (k, n), l, u (k,); m and k may be 0. Infinite entries of lb, ub, l, u mean "no
    bound". :meth:`check` raises InvalidParameter on a malformed problem (e.g. a lower
    bound above its upper bound).
    """

    P: np.ndarray | None
    q: np.ndarray
    A: np.ndarray
    b: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray

    @property
    def n(self) -> int:
        return len(self.q)

    def check(self) -> "QPProblem":
        """Raise InvalidParameter naming the first malformed item; return self."""
        n = self.n
        shapes = {"P": (n, n), "A": (len(self.b), n), "lb": (n,), "ub": (n,), "C": (len(self.l), n),
                  "u": (len(self.l),)}
        if self.P is None:
            del shapes["P"]
        for name, shape in shapes.items():
            got = np.shape(getattr(self, name))
            if got != shape:
                raise InvalidParameter(f"QP {name} must have shape {shape}, got {got}")
        for name in ("P", "q", "A", "b", "C"):
            value = getattr(self, name)
            if value is not None and not np.all(np.isfinite(value)):
                raise InvalidParameter(f"QP {name} must be finite, got {np.asarray(value).tolist()}")
        for lo_name, hi_name, what in (("lb", "ub", "variable"), ("l", "u", "row")):
            lo, hi = getattr(self, lo_name), getattr(self, hi_name)
            bad = np.flatnonzero(~(lo <= hi))  # NaN fails too
            if len(bad):
                i = bad[0]
                raise InvalidParameter(
                    f"QP {what} bound {i}: lower bound {lo[i]:.6g} is above the upper bound {hi[i]:.6g}; "
                    f"valid: {lo_name} <= {hi_name}")
        return self

    def residuals(self, x: np.ndarray) -> tuple[float, float, float]:
        """(largest inequality residual, largest task residual, ‖A x − b‖) of x
        (:func:`residuals`; +inf for a NaN)."""
        x = np.asarray(x, dtype=float)
        if x.shape != self.lb.shape:
            raise InvalidParameter(f"QP point must have shape {self.lb.shape}, got {x.shape}")
        return residuals(x, self.lb, self.ub, self.C, self.l, self.u, self.A, self.b)

    def violation(self, x: np.ndarray, with_task: bool) -> float:
        """Largest constraint residual of x (the task equality only if ``with_task``); +inf
        for a NaN in x."""
        inequality, task, _ = self.residuals(x)
        return max(inequality, task) if with_task else inequality


class QPSolution(NamedTuple):
    """Result of :meth:`TaskRelaxingQP.solve`.

    Attributes:
        x: the solution, or None when both phases failed.
        relaxed: the task equality is replaced by its slack (phase 2).
        slack: ‖A x − b‖ [units of b] (0 in phase 1 up to round-off; NaN without x).
        iterations: solver iterations over the phases tried.
    """

    x: np.ndarray | None
    relaxed: bool
    slack: float
    iterations: int


class QPBackend(ABC):
    """Solves one QP min ½xᵀPx + qᵀx s.t. Ax = b, lb ≤ x ≤ ub, l ≤ Cx ≤ u (P a matrix; A,
    C may have 0 rows). ``key`` names the problem's role so a backend can keep a
    warm-started solver per role."""

    @abstractmethod
    def solve(self, key, P, q, A, b, lb, ub, C, l, u) -> tuple[np.ndarray | None, int]:
        """(x, iterations), x None if the solver reports no solution."""


class ProxsuiteBackend(QPBackend):
    """ProxQP dense solvers kept between calls (one per key and size), warm-started with
    the previous solution. When a warm solve fails it is retried once from a cold start,
    and a solver that failed is dropped, so a bad iterate never seeds the next step
    (ProxQP then reports a spurious infeasibility). Warm steps use the small proximal
    parameters of :data:`PROX_RHO`, cold solves ProxQP's defaults.

    A P, q, lb or ub that is the very read-only array of the key's previous call is taken
    as unchanged and not sent again (ProxQP keeps the one it has), e.g. a constant cost
    Hessian or linear term built once per run. Whoever passes a read-only array must not
    change it through another view."""

    def __init__(self):
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        # per key: [warm ProxQP solver, view of its x, its info, the (P, q, lb, ub) of its
        # last init or update]
        self._solvers: dict = {}

    def _new(self, n, n_eq, n_in):
        px = self._proxqp
        qp = px.dense.QP(n, n_eq, n_in, True)
        qp.settings.eps_abs = EPS_ABS
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = MAX_ITER
        qp.settings.initial_guess = px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def solve(self, key, P, q, A, b, lb, ub, C, l, u):
        n_eq, n_in = len(b), len(l)
        k = (key, len(q), n_eq, n_in)
        if not n_eq:
            A = b = None
        if not n_in:
            C = l = u = None
        warm = self._solvers.get(k)
        if warm is not None:  # warm: the previous step's solution and preconditioner
            qp, x_view, info, held = warm
            held_P, held_q, held_lb, held_ub = held
            P_new = None if P is held_P and not P.flags.writeable else P
            q_new = None if q is held_q and not q.flags.writeable else q
            if lb is held_lb and ub is held_ub and not (lb.flags.writeable or ub.flags.writeable):
                qp.update(P_new, q_new, A, b, C, l, u)
            else:  # (the box by keyword: the positional form selects another overload)
                qp.update(P_new, q_new, A, b, C, l, u, l_box=lb, u_box=ub)
            warm[3] = (P, q, lb, ub)
            qp.solve()
            iters = info.iter
            if info.status == self._solved:
                return x_view.copy(), iters
            del self._solvers[k]  # a failed solver never seeds the next step
        else:
            iters = 0
        # cold: a fresh solver (first call, or the warm start failed: a warm start from a
        # far-away iterate can stall where a cold start converges, e.g. on the relaxed
        # problems of qp_acceleration_infeasible)
        qp = self._new(len(q), n_eq, n_in)
        qp.init(P, q, A, b, C, l, u, l_box=lb, u_box=ub)  # ProxQP's default proximal parameters
        qp.solve()
        iters += qp.results.info.iter
        if qp.results.info.status != self._solved:
            return None, iters
        x = qp.results.x.copy()
        qp.update(rho=PROX_RHO, mu_eq=PROX_MU_EQ, mu_in=PROX_MU_IN)  # for its warm steps
        # views of its results.x and results.info, valid while the solver lives: info is a
        # plain member, and results.x is sized when the solver is built and then only
        # written in place (proxsuite's Results never resizes it); the view is copied
        # before it is returned, so a later solve never changes a returned x
        # (tests/test_qp.py checks both).
        self._solvers[k] = [qp, qp.results.x, qp.results.info, (P, q, lb, ub)]
        return x, iters


class QpsolversBackend(QPBackend):
    """``qpsolvers.solve_problem(..., solver="proxqp")`` warm-started by ``initvals`` (the
    previous solution of the same key)."""

    def __init__(self):
        import qpsolvers

        self._qpsolvers = qpsolvers
        self._last: dict = {}

    def solve(self, key, P, q, A, b, lb, ub, C, l, u):
        finite_u, finite_l = np.isfinite(u), np.isfinite(l)
        G = np.vstack([C[finite_u], -C[finite_l]]) if len(l) else None
        h = np.concatenate([u[finite_u], -l[finite_l]]) if len(l) else None
        if G is not None and not len(h):
            G = h = None
        problem = self._qpsolvers.Problem(P, q, G, h, A if len(b) else None, b if len(b) else None, lb, ub)
        prev = self._last.get((key, len(q)))
        sol = self._qpsolvers.solve_problem(problem, solver="proxqp", initvals=prev, eps_abs=EPS_ABS,
                                            eps_rel=0.0, max_iter=MAX_ITER)
        iters = int(sol.extras["info"].iter) if "info" in sol.extras else 0
        if not sol.found or sol.x is None:
            self._last.pop((key, len(q)), None)
            return None, iters
        self._last[(key, len(q))] = sol.x.copy()
        return sol.x.copy(), iters


def make_backend(name: str) -> QPBackend:
    if name == "proxsuite":
        return ProxsuiteBackend()
    if name == "qpsolvers":
        return QpsolversBackend()
    raise InvalidParameter(f"unknown QP backend {name!r}; valid: {', '.join(BACKENDS)}")


class TaskRelaxingQP:
    """Solves :class:`QPProblem` s with the task hard, relaxed by a slack when needed
    (module doc). One object per run: its backend holds the warm starts.

    Args:
        backend: "proxsuite" or "qpsolvers".
        slack_weight: ρ of the relaxed task's penalty ½ρ‖Ax − b‖² (> 0).
    """

    def __init__(self, backend: str = "proxsuite", slack_weight: float = SLACK_WEIGHT):
        try:
            rho = float(slack_weight)
        except (TypeError, ValueError):
            rho = np.nan
        if not (np.isfinite(rho) and rho > 0):
            raise InvalidParameter(f"QP slack_weight must be a number > 0, got {slack_weight!r}")
        self.backend_name = backend
        self.backend = make_backend(backend)
        self.slack_weight = rho
        self._identity: dict[int, np.ndarray] = {}  # n -> read-only I (n, n), the P of P = None

    def _hessian(self, p: QPProblem) -> np.ndarray:
        """P as a matrix: the read-only identity of this size for P = None, built once (so
        the backend need not send it again)."""
        if p.P is not None:
            return p.P
        eye = self._identity.get(p.n)
        if eye is None:
            eye = self._identity[p.n] = np.eye(p.n)
            eye.flags.writeable = False
        return eye

    def solve(self, p: QPProblem, key: str = "qp", check: bool = True) -> QPSolution:
        """Phase 0 (:func:`_equality_minimiser`), else phase 1 (task hard), then phase 2
        (task relaxed) if needed; x None if both fail. A phase-1 solution is accepted by
        :func:`_accept_on_task` (projected exactly onto the task). ``check``: validate the
        problem first (:meth:`QPProblem.check`); a crossed bound is refused in any case
        (phase 0 never accepts one: its inequalities hold exactly, so lb ≤ x ≤ ub)."""
        if check:
            p.check()
        shortcut = _equality_minimiser(p)
        if shortcut is not None:
            return QPSolution(shortcut[0], False, shortcut[1], 0)
        if not check and _crossed(p):
            p.check()  # raises, naming the crossed bound
        P = self._hessian(p)
        x, it1 = self.backend.solve(key + ":hard", P, p.q, p.A, p.b, p.lb, p.ub, p.C, p.l, p.u)
        if x is not None:
            accepted = _accept_on_task(p, x)
            if accepted is not None:
                return QPSolution(accepted[0], False, accepted[1], it1)
        # ½xᵀPx + qᵀx + ½ρ‖Ax − b‖², divided by ρ (same minimiser): ProxQP's absolute
        # dual tolerance then applies to gradients of the task's size, not ρ times it
        # (unscaled, relaxed steps stall at the iteration cap).
        rho = self.slack_weight
        P2 = p.A.T @ p.A + P / rho
        q2 = p.q / rho - p.A.T @ p.b
        x, it2 = self.backend.solve(key + ":relaxed", P2, q2, np.zeros((0, p.n)), np.zeros(0), p.lb, p.ub,
                                    p.C, p.l, p.u)
        if x is not None and p.violation(x, with_task=False) <= FEAS_TOL:
            return QPSolution(x, True, p.residuals(x)[2], it1 + it2)
        return QPSolution(None, True, np.nan, it1 + it2)


def _crossed(p: QPProblem) -> bool:
    """A lower bound above its upper bound (lb > ub or l > u)."""
    return bool((p.lb > p.ub).any() or (p.l > p.u).any())


def _equality_minimiser(p: QPProblem) -> tuple[np.ndarray, float] | None:
    r"""Phase 0 of :meth:`TaskRelaxingQP.solve`: for P = I (``P`` None), the minimiser of
    ½‖x‖² + qᵀx on A x = b alone, x* = −q + A⁺(b + A q) (the point of the task nearest
    to −q), when it meets every box and row inequality exactly (tolerance 0) and the task
    to :data:`FEAS_TOL`. It is then the QP's solution: the KKT conditions hold with all
    inequality multipliers 0, and the problem is strictly convex. Returns
    (x*, ‖A x* − b‖), or None (another P, no task rows, an inequality x* breaks, a
    rank-deficient A), and the solver takes over."""
    if p.P is not None or not len(p.b):
        return None
    try:
        x = closest_solution(p.A, p.b, -p.q)
    except np.linalg.LinAlgError:  # a rank-deficient task: the solver decides
        return None
    inequality, _, slack = p.residuals(x)
    if not inequality <= 0.0:
        return None
    return (x, slack) if slack <= FEAS_TOL else None  # (a larger slack: A Aᵀ numerically singular)


def _accept_on_task(p: QPProblem, x) -> tuple[np.ndarray, float] | None:
    """Phase 1's acceptance of a solver's x: None if a constraint of x (the task included)
    is off by more than FEAS_TOL (or x has a NaN); else (x + A⁺(b − Ax), the slack
    ‖Ax − b‖ after that exact projection, which corrects the solver's tolerance and keeps
    x's null-space part). Raises LinAlgError where A Aᵀ is exactly singular."""
    if not p.violation(x, with_task=True) <= FEAS_TOL:
        return None
    if len(p.b):
        x = closest_solution(p.A, p.b, x)
    return x, p.residuals(x)[2]

