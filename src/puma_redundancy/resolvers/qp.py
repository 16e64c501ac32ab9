r"""Chapter III by optimisation: the task as an equality of a small QP under joint limits.

* :class:`VelocityQP`, the thesis's method (Cheng, Chen & Sun, "Resolving manipulator
  redundancy under inequality constraints", IEEE Trans. Robotics and Automation 1994):
  at each step

      min ½ ‖q̇⁺ − q̇_ref‖²   s.t.   J q̇⁺ = ẋ⁺,   lb ≤ q̇⁺ ≤ ub,

  with Cheng's combined position/velocity/acceleration bounds
  (:func:`~puma_redundancy.numerics.joint_bounds.velocity_step_bounds`), embedded in the torque
  loop as q̈ = (q̇⁺ − q̇)/Δt (:class:`~.resolver.VelocityResolver`).
* :class:`AccelerationQP`, the reference of this chapter (as TSID and OpenSoT do it):

      min ½ ‖q̈ − q̈_ref‖²   s.t.   J q̈ = w − J̇q̇,
                                  lb ≤ q̈ ≤ ub   (viability bounds from q, q̇, q̈ limits),
                                  τ_min − nle ≤ M q̈ ≤ τ_max − nle,
                                  G q̈ ≤ h       (extra constraint providers).

  The bounds (:func:`~puma_redundancy.numerics.joint_bounds.acceleration_bounds`) keep every
  joint able to stop before its position limit, so q and q̇ stay inside their limits;
  the torque rows are the computed-torque law τ = M q̈ + nle itself, so the plant never
  has to clip.

In both, the cost's reference is a low-gain posture task towards q̄, the middle of the
joint ranges: q̇_ref = k_p (q̄ − q) (velocity QP) and q̈_ref = k_p (q̄ − q) − k_d q̇
(acceleration QP, whose k_d also damps the internal motion). Only its null-space part
matters while the task holds: it chooses the self-motion the constraints leave free.
Both costs have the Hessian I (``QPProblem.P`` None).

**Steps with no active inequality** (most of them) are solved in closed form, the
minimiser on the task equality alone, which is then the QP's solution (phase 0 of
:class:`~puma_redundancy.numerics.qp_backend.TaskRelaxingQP`; diagnostic ``qp_iterations`` = 0).
**Infeasible steps** (:class:`~puma_redundancy.numerics.qp_backend.TaskRelaxingQP`): the task is
first a hard equality; when no q̈ meets it within the constraints, it becomes a slack of
high weight (diagnostic ``relaxed`` = 1). **Failures**: if even the relaxed problem has
no solution (its inequalities contradict each other, e.g. braking a joint in time needs
a torque beyond its limit, or the solver fails), ``qp_failed`` = 1 and the documented
fallback applies, each with the task relaxed: (1) drop the provider rows; with torque
rows, which it keeps to the end (the torque guarantee: no commanded torque beyond its
limit), (2) keep only the torque box, (3) the task's minimum-norm q̈ with its torque
clipped into the box, q̈ = M⁻¹(clip(τ) − nle); without torque rows, (2) the minimum-norm
solution of the task clipped into the joint bounds. ``fallback`` records the level used
(0: none). The velocity QP has one fallback, the minimum-norm velocity
clipped into Cheng's bounds (``fallback`` = 3). A run never stops on a QP.

**Extension point** (chapter V adds an obstacle velocity damper this way): an
:class:`AccelerationQP` takes ``extra_constraints``, objects following
:class:`ConstraintProvider`, whose ``rows(kin, task)`` return (G, h) with G q̈ ≤ h in
the QP's variable q̈ (n columns, any number of rows, possibly 0). E.g.
``AccelerationQP(extra_constraints=[ObstacleDamper(...)])``. A provider may also define
``reset(model, q0)``, called from the resolver's :meth:`~AccelerationQP.reset`. The
provider rows are hard constraints, like the joint bounds; the fallback drops them at
level (1).
"""

from __future__ import annotations

from typing import Protocol, Sequence, runtime_checkable

import numpy as np

from ..checks import number
from ..errors import InvalidParameter
from ..numerics.joint_bounds import JointLimits, acceleration_bounds, velocity_step_bounds
from ..numerics.linalg import closest_solution
from ..numerics.qp_backend import BACKENDS, SLACK_WEIGHT, QPProblem, TaskRelaxingQP
from ..robot.model import Kinematics
from .resolver import Resolver, ResolverOutput, TaskCommand, VelocityResolver, register_resolver


@runtime_checkable
class ConstraintProvider(Protocol):
    """Extra inequality rows G q̈ ≤ h for :class:`AccelerationQP` (module doc).

    ``rows`` returns G (k, n) and h (k,) at the measured state ``kin`` for the command
    ``task``; k = 0 (``np.zeros((0, n)), np.zeros(0)``) when the constraint is inactive.
    An optional ``reset(model, q0)`` is called before a run.
    """

    def rows(self, kin: Kinematics, task: TaskCommand) -> tuple[np.ndarray, np.ndarray]: ...


#: Joint acceleration (braking) limits [rad/s²] used by both QPs. The PUMA's tables give
#: none; 10 rad/s² per joint is ≈ 3× the largest |q̈| the pseudo-inverse asks on this
#: project's circles (≈ 3 rad/s², joint_limits_pinv), so the bound never limits the task
#: away from a joint limit, and it stops a joint from the 2 rad/s velocity limit within
#: 0.2 rad (11°). Without payload it is within every joint's torque (the wrist's inertia
#: ≈ 0.2 kg m² needs 2 N m of its 20.1).
ACCELERATION_LIMIT = 10.0

#: Posture-task stiffness k_p [1/s²] (acceleration QP) towards the middle of the joint
#: ranges, and the damping k_d [1/s] of the internal motion: ωn = 2 rad/s, ζ = 2 (over-
#: damped), slow against the task's 20 rad/s so the posture never competes with it, fast
#: enough to stop the undamped self-motion build-up of the plain pseudo-inverse
#: (joint_limits_pinv) within a fraction of the 4 s circle.
POSTURE_STIFFNESS = 4.0
POSTURE_DAMPING = 8.0
#: Posture-task rate k_p [1/s] of the velocity QP: q̇_ref = k_p (q̄ − q), the first-order
#: counterpart (time constant 0.5 s).
POSTURE_RATE = 2.0

#: [N m] the torque rows are applied this far inside the limits, so the solver's
#: tolerance and the exact task projection (≈ 1e-9 N m) never show as a saturated step.
TORQUE_MARGIN = 1e-6


def _nonneg(name, value):
    return number(f"QP {name}", value, minimum=0.0)


def _accel_limits(ddq_min, ddq_max):
    """ddq_max [rad/s²] as an array (length 1 or n); ddq_min, if given, must be −ddq_max."""
    try:
        hi = np.atleast_1d(np.asarray(ACCELERATION_LIMIT if ddq_max is None else ddq_max, dtype=float))
        lo = -hi if ddq_min is None else np.atleast_1d(np.asarray(ddq_min, dtype=float))
        lo, hi = np.broadcast_arrays(lo, hi)
    except (TypeError, ValueError):
        raise InvalidParameter(f"QP ddq_min and ddq_max must be numbers or lists of the same length "
                               f"[rad/s²], got {ddq_min!r} and {ddq_max!r}") from None
    for i, (a, b) in enumerate(zip(lo, hi)):
        if not (np.isfinite(a) and np.isfinite(b)):
            raise InvalidParameter(
                f"QP acceleration bounds of joint {i + 1} must be finite, got [{a:g}, {b:g}]")
        if ddq_min is None and not b > 0:
            raise InvalidParameter(f"QP ddq_max of joint {i + 1} must be > 0 [rad/s²], got {b:g}")
        if not a < b:
            raise InvalidParameter(
                f"QP acceleration bounds of joint {i + 1}: lower bound ddq_min = {a:g} is above the upper "
                f"bound ddq_max = {b:g}; valid: ddq_min < 0 < ddq_max [rad/s²]")
        if not a < 0 < b:
            raise InvalidParameter(
                f"QP acceleration bounds of joint {i + 1}: [{a:g}, {b:g}] must contain 0 (a joint must be "
                f"able to hold still); valid: ddq_min < 0 < ddq_max [rad/s²]")
    if not np.allclose(lo, -hi):
        raise InvalidParameter(
            f"QP acceleration bounds must be symmetric (the viability bound brakes with the same limit both "
            f"ways), got ddq_min = {lo.tolist()}, ddq_max = {hi.tolist()}")
    return hi.copy()


class _QPResolver:
    """Shared set-up of both QP resolvers.

    ``exact = False``: the task yields to the constraints where they conflict (relaxed
    steps), e.g. at the contract test's random states with |q̇| near its limit; wherever
    it is feasible the task is met to round-off (phase 1 of the QP)."""

    exact = False

    def _setup(self, ddq_min, ddq_max, slack_weight, backend):
        if backend not in BACKENDS:
            raise InvalidParameter(f"unknown QP backend {backend!r}; valid: {', '.join(BACKENDS)}")
        self.ddq_max_param = _accel_limits(ddq_min, ddq_max)
        self.qp = TaskRelaxingQP(backend, slack_weight)
        self.backend = backend

    def _reset_common(self, model):
        """Per-run state of both QPs: the limits, q̄, a fresh TaskRelaxingQP (fresh warm
        starts) and the problem's constant parts, built once and read-only (so the backend
        need not send them again): the empty row blocks and the linear term 0 of a cost
        whose posture gains are all 0."""
        n = model.nq
        a = self.ddq_max_param
        if a.size not in (1, n):
            raise InvalidParameter(f"QP ddq_max must have 1 or {n} entries for this robot, got {a.tolist()}")
        self.limits = JointLimits.of(model, np.broadcast_to(a, (n,)))
        self.q_mid = (model.q_min + model.q_max) / 2
        self.qp = TaskRelaxingQP(self.backend, self.qp.slack_weight)
        self._no_rows, self._no_bounds, self._zero_cost = np.zeros((0, n)), np.zeros(0), np.zeros(n)
        for v in (self._no_rows, self._no_bounds, self._zero_cost):
            v.flags.writeable = False

    def diagnostic_names(self):
        return ("relaxed", "qp_failed", "fallback", "task_slack", "qp_iterations")

    @staticmethod
    def _diag(relaxed, level, slack, iters):
        return {"relaxed": float(relaxed), "qp_failed": float(level > 0), "fallback": float(level),
                "task_slack": slack, "qp_iterations": float(iters)}

    @staticmethod
    def _clipped_min_norm(p: QPProblem):
        """The last fallback: the minimum-norm solution of the task clipped into the box,
        and its task residual ‖A x − b‖."""
        x = np.clip(closest_solution(p.A, p.b), p.lb, p.ub)
        return x, float(np.linalg.norm(p.A @ x - p.b))


#: Fallback levels of :meth:`AccelerationQP.solve`: (torque rows, provider rows) kept, and
#: the warm-start key of each.
#: The acceleration QP's levels, (torque rows, provider rows, joint bounds), tried in turn
#: until one solves: the provider rows go first, then (with torque rows) the joint bounds,
#: so the torque box is the last constraint kept (the torque guarantee).
_LEVELS_WITH_TORQUE = ((True, True, True), (True, False, True), (True, False, False))
_LEVELS_WITHOUT_TORQUE = ((False, True, True), (False, False, True))
_LEVEL_KEYS = ("acc0", "acc1", "acc2")


class AccelerationQP(_QPResolver, Resolver):
    r"""Acceleration-level QP under joint position/velocity/acceleration bounds and torque
    limits (module doc).

    Args:
        ddq_min, ddq_max: acceleration limits [rad/s²] (scalar or one per joint;
            symmetric; default ±:data:`ACCELERATION_LIMIT`).
        posture_stiffness, damping: k_p [1/s²] and k_d [1/s] of q̈_ref.
        torque_limits: include the rows τ_min ≤ M q̈ + nle ≤ τ_max.
        slack_weight: ρ of the relaxed task.
        backend: "proxsuite" (persistent, warm-started) or "qpsolvers".
        extra_constraints: :class:`ConstraintProvider` objects (code only, not JSON).
    """

    def __init__(self, ddq_min=None, ddq_max=None, posture_stiffness: float = POSTURE_STIFFNESS,
                 damping: float = POSTURE_DAMPING, torque_limits: bool = True,
                 slack_weight: float = SLACK_WEIGHT, backend: str = "proxsuite",
                 extra_constraints: Sequence[ConstraintProvider] = ()):
        self._setup(ddq_min, ddq_max, slack_weight, backend)
        self.kp_posture = _nonneg("posture_stiffness", posture_stiffness)
        self.kd_posture = _nonneg("damping", damping)
        if not isinstance(torque_limits, bool):
            raise InvalidParameter(f"QP torque_limits must be true or false, got {torque_limits!r}")
        self.torque_limits = torque_limits
        self.extra_constraints = list(extra_constraints)
        for c in self.extra_constraints:
            if not isinstance(c, ConstraintProvider):
                raise InvalidParameter(
                    f"extra constraint {c!r} has no rows(kin, task) method; valid: a ConstraintProvider")

    def reset(self, model, q0):
        super().reset(model, q0)
        self._reset_common(model)
        self.tau_max = np.asarray(model.tau_max, dtype=float)
        room = self.tau_max - TORQUE_MARGIN
        self._tau_lo, self._tau_hi = -room, room  # τ bounds of the torque rows, before − nle
        self._free = np.full(model.nq, -np.inf)  # no joint bounds (the torque-box level)
        for c in self.extra_constraints:
            if hasattr(c, "reset"):
                c.reset(model, q0)

    def problem(self, kin: Kinematics, task: TaskCommand, torque: bool = True,
                extra: bool = True, bounds: bool = True) -> QPProblem:
        """The QP of one step (rows of the torque limits and providers, and the joint
        bounds, as asked)."""
        if bounds:
            lb, ub = acceleration_bounds(self.limits, kin.q, kin.dq, task.dt)
        else:
            lb, ub = self._free, -self._free
        if self.kd_posture == 0.0 and self.kp_posture == 0.0:
            g = self._zero_cost
        else:  # the cost's linear term −q̈_ref = k_d q̇ + k_p (q − q̄)
            g = self.kd_posture * kin.dq + self.kp_posture * (kin.q - self.q_mid)
        if torque and self.torque_limits:
            C, lo, hi = kin.M, self._tau_lo - kin.nle, self._tau_hi - kin.nle
        else:
            C, lo, hi = self._no_rows, self._no_bounds, self._no_bounds
        if extra and self.extra_constraints:
            C, lo, hi = self._with_provider_rows(kin, task, C, lo, hi)
        return QPProblem(None, g, kin.J, task.w - kin.dJdq, lb, ub, C, lo, hi)

    def _with_provider_rows(self, kin, task, C, lo, hi):
        """(C, l, u) with the rows G q̈ ≤ h of every provider stacked below (l = −∞); the
        very (C, l, u) given when no provider has a row."""
        n = len(kin.q)
        Cs, los, his = [C], [lo], [hi]
        for c in self.extra_constraints:
            G, h = c.rows(kin, task)
            h = np.asarray(h, dtype=float).ravel()
            if not h.size:
                continue
            Cs.append(np.asarray(G, dtype=float).reshape(-1, n))
            los.append(np.full(h.size, -np.inf))
            his.append(h)
        if len(Cs) == 1:
            return C, lo, hi
        return np.concatenate(Cs), np.concatenate(los), np.concatenate(his)

    def solve(self, kin, task):
        iters = 0
        levels = _LEVELS_WITH_TORQUE if self.torque_limits else _LEVELS_WITHOUT_TORQUE
        for level, (torque, extra, bounds) in enumerate(levels):
            p = self.problem(kin, task, torque, extra, bounds)
            sol = self.qp.solve(p, key=_LEVEL_KEYS[level], check=False)
            iters += sol.iterations
            if sol.x is not None:
                return ResolverOutput(sol.x, self._diag(sol.relaxed, level, sol.slack, iters))
        if self.torque_limits:  # the task's minimum-norm q̈, its torque clipped into the box
            ddq = self._torque_clipped(kin, closest_solution(p.A, p.b))
            slack = float(np.linalg.norm(p.A @ ddq - p.b))
        else:  # the minimum-norm task solution clipped into the joint bounds
            ddq, slack = self._clipped_min_norm(p)
        return ResolverOutput(ddq, self._diag(True, len(levels), slack, iters))

    def _torque_clipped(self, kin, ddq):
        """q̈ = M⁻¹(clip(M q̈ + nle, ±τ_max') − nle): the command whose torque is the given
        one's clipped into the torque rows' box, so no commanded torque leaves its limits."""
        tau = np.clip(kin.M @ ddq + kin.nle, self._tau_lo, self._tau_hi)
        return np.linalg.solve(kin.M, tau - kin.nle)


class VelocityQP(_QPResolver, VelocityResolver):
    r"""Cheng et al.'s velocity-level QP (module doc), min ½‖q̇⁺ − q̇_ref‖² s.t. J q̇⁺ = ẋ⁺
    and Cheng's bounds; embedded as q̈ = (q̇⁺ − q̇)/Δt.

    Args:
        ddq_min, ddq_max: acceleration limits [rad/s²] of the bounds (symmetric).
        posture_rate: k_p [1/s] of q̇_ref = k_p (q̄ − q) (0: the minimum-norm velocity).
        slack_weight, backend: as :class:`AccelerationQP`.
    """

    def __init__(self, ddq_min=None, ddq_max=None, posture_rate: float = POSTURE_RATE,
                 slack_weight: float = SLACK_WEIGHT, backend: str = "proxsuite"):
        self._setup(ddq_min, ddq_max, slack_weight, backend)
        self.kp_posture = _nonneg("posture_rate", posture_rate)

    def reset(self, model, q0):
        super().reset(model, q0)
        self._reset_common(model)

    def problem(self, kin, task, dx_cmd) -> QPProblem:
        lb, ub = velocity_step_bounds(self.limits, kin.q, kin.dq, task.dt)
        # the cost's linear term −q̇_ref = k_p (q − q̄)
        g = self._zero_cost if self.kp_posture == 0.0 else self.kp_posture * (kin.q - self.q_mid)
        return QPProblem(None, g, kin.J, np.asarray(dx_cmd, dtype=float), lb, ub, self._no_rows,
                         self._no_bounds, self._no_bounds)

    def solve_velocity(self, kin, task, dx_cmd):
        p = self.problem(kin, task, dx_cmd)
        sol = self.qp.solve(p, key="vel", check=False)
        if sol.x is not None:
            return sol.x, self._diag(sol.relaxed, 0, sol.slack, sol.iterations)
        dq, slack = self._clipped_min_norm(p)  # the fallback
        return dq, self._diag(True, 3, slack, sol.iterations)


@register_resolver("qp_acceleration")
def qp_acceleration(ddq_min=None, ddq_max=None, posture_stiffness: float = POSTURE_STIFFNESS,
                    damping: float = POSTURE_DAMPING, torque_limits: bool = True,
                    slack_weight: float = SLACK_WEIGHT, backend: str = "proxsuite"):
    """Acceleration-level QP: task equality, viability joint bounds, torque limits."""
    return AccelerationQP(ddq_min, ddq_max, posture_stiffness, damping, torque_limits, slack_weight, backend)


@register_resolver("qp_velocity")
def qp_velocity(ddq_min=None, ddq_max=None, posture_rate: float = POSTURE_RATE,
                slack_weight: float = SLACK_WEIGHT, backend: str = "proxsuite"):
    """Cheng et al.'s velocity-level QP with combined joint bounds (the thesis's QP)."""
    return VelocityQP(ddq_min, ddq_max, posture_rate, slack_weight, backend)
