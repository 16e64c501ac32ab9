r"""Bounds on the next joint velocity or on the joint acceleration from the joint limits.

Two discretisations of the same limits (q_min ≤ q ≤ q_max, |q̇| ≤ q̇_max, |q̈| ≤ q̈_max):

* :func:`velocity_step_bounds`, Cheng et al.'s bounds on the commanded velocity q̇⁺ of a
  velocity-level QP (Cheng, Chen & Sun, "Resolving manipulator redundancy under
  inequality constraints", IEEE Trans. Robotics and Automation 1994):

      lb = max( (q_min − q)/Δt, −q̇_max, q̇ − q̈_max Δt ),
      ub = min( (q_max − q)/Δt,  q̇_max, q̇ + q̈_max Δt ).

  The position term only looks one step ahead: near a limit it asks a deceleration the
  acceleration term may not allow, so it does not guarantee the limit.
* :func:`acceleration_bounds`, bounds on q̈ held over one step Δt (zero-order hold,
  q⁺ = q + Δt q̇ + ½Δt² q̈, q̇⁺ = q̇ + Δt q̈) that keep the state *viable*: after the step
  the joint can still stop before its position limit with the deceleration q̈_max
  (Del Prete, "Joint position and velocity bounds in discrete-time acceleration/torque
  control of robot manipulators", IEEE RA-L 2018). For the upper limit, at the distance
  d = q_max − q,

      q̇⁺² ≤ 2 q̈_max (q_max − q⁺)
      ⇔   Δt² q̈² + Δt (2q̇ + q̈_max Δt) q̈ + q̇² − 2 q̈_max (d − Δt q̇) ≤ 0,

  whose larger root bounds q̈ from above; in the variable q̇⁺ it reads
  q̇⁺ ≤ −h + √(h² + q̈_max (2d − Δt q̇)) with h = q̈_max Δt/2, the form computed here.
  The lower limit is the mirror image (d = q − q_min, q̇ → −q̇, the bound negated).
  Together with the one-step velocity bound and |q̈| ≤ q̈_max, a state that starts
  viable stays viable: q and q̇ never leave their limits. The one-step position bound
  q⁺ ≤ q_max needs no term of its own: at the root q̇⁺² = 2 q̈_max (q_max − q⁺) ≥ 0.

Limits are applied inside a small safety margin (:data:`POSITION_MARGIN`,
:data:`VELOCITY_MARGIN`) so that solver tolerances and the plant's integration of a
bound-riding q̈ never show as a violation. Both bounds are computed by one compiled loop over
the joints (:func:`_step_bounds`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from ..errors import InvalidParameter

#: [rad] the position limits are applied this far inside the model's: 0.0057°, far above
#: the ≈1e-9 rad by which the plant's RK4 step can differ from the zero-order-hold
#: prediction q⁺ = q + Δt q̇ + ½Δt² q̈, far below any visible loss of range.
POSITION_MARGIN = 1e-4
#: [rad/s] the velocity limits are applied this far inside the model's (same reasoning:
#: the plant's q̇⁺ differs from q̇ + Δt q̈ by O(Δt²) ≈ 1e-6 rad/s at this arm's rates).
VELOCITY_MARGIN = 1e-4


@dataclass(frozen=True)
class JointLimits:
    """Joint limits a bound is computed from; every array has one entry per joint.

    Attributes:
        q_min, q_max: position limits [rad]; qdot_max: velocity limits [rad/s] (symmetric);
        ddq_max: acceleration (braking) limits [rad/s²] (symmetric).
        lower, upper: the position limits inside :data:`POSITION_MARGIN` [rad];
        speed: the velocity limit inside :data:`VELOCITY_MARGIN` [rad/s].
    """

    q_min: np.ndarray
    q_max: np.ndarray
    qdot_max: np.ndarray
    ddq_max: np.ndarray
    lower: np.ndarray = field(init=False, repr=False)
    upper: np.ndarray = field(init=False, repr=False)
    speed: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        n = len(self.q_min)
        for name in ("q_min", "q_max", "qdot_max", "ddq_max"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise InvalidParameter(f"joint limits {name} must be {n} finite numbers, got {v.tolist()}")
            object.__setattr__(self, name, _read_only(v.copy()))
        bad = np.flatnonzero(~(self.q_min + 2 * POSITION_MARGIN < self.q_max))
        if len(bad):
            i = bad[0]
            raise InvalidParameter(
                f"joint {i + 1}: lower position limit {self.q_min[i]:.6g} rad is not below the upper "
                f"{self.q_max[i]:.6g} rad; valid: q_min < q_max (with {2 * POSITION_MARGIN:g} rad to spare)")
        for name, floor in (("qdot_max", VELOCITY_MARGIN), ("ddq_max", 0.0)):
            v = getattr(self, name)
            bad = np.flatnonzero(~(v > floor))
            if len(bad):
                raise InvalidParameter(
                    f"joint {bad[0] + 1}: {name} = {v[bad[0]]:.6g} must be > 0 (a symmetric limit)")
        lower, upper = self.q_min + POSITION_MARGIN, self.q_max - POSITION_MARGIN
        speed = self.qdot_max - VELOCITY_MARGIN
        object.__setattr__(self, "lower", _read_only(lower))
        object.__setattr__(self, "upper", _read_only(upper))
        object.__setattr__(self, "speed", _read_only(speed))

    @classmethod
    def of(cls, model, ddq_max) -> "JointLimits":
        """The model's position and velocity limits with the acceleration limits ``ddq_max``."""
        n = model.nq
        a = np.broadcast_to(np.asarray(ddq_max, dtype=float), (n,)).copy()
        return cls(model.q_min, model.q_max, model.qdot_max, a)


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def velocity_step_bounds(lim: JointLimits, q, dq, dt) -> tuple[np.ndarray, np.ndarray]:
    """Cheng et al.'s (lb, ub) on the next velocity q̇⁺ [rad/s] (module doc), inside the
    safety margins. Where they cross (a state already outside a limit) both are set to
    the bound that brings the joint back fastest the acceleration limit allows."""
    return _step_bounds(lim.upper, lim.lower, lim.speed, lim.ddq_max, _vector(q), _vector(dq), float(dt), False)


def acceleration_bounds(lim: JointLimits, q, dq, dt) -> tuple[np.ndarray, np.ndarray]:
    r"""(lb, ub) on q̈ [rad/s²] for one zero-order-hold step (module doc), both sides at
    once: the next velocity towards a limit may reach neither the velocity limit nor the
    largest viable one, q̇⁺ ≤ min(q̇_max, −h + √(h² + q̈_max (2d − Δt q̇))), and
    q̈ = (q̇⁺ − q̇)/Δt stays within ±q̈_max (at worst, full braking).

    Where the state is no longer viable (past a limit, or too fast to stop before it,
    e.g. a start outside the limits) the bounds would cross; they are then set to full
    braking away from the violated limit (see :func:`_step_bounds`)."""
    return _step_bounds(lim.upper, lim.lower, lim.speed, lim.ddq_max, _vector(q), _vector(dq), float(dt), True)


def _vector(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


@numba.njit(cache=True)
def _step_bounds(upper, lower, speed, ddq_max, q, dq, dt, viable):
    r"""(lb, ub) (n,) of :func:`acceleration_bounds` (``viable``) or of
    :func:`velocity_step_bounds`, joint by joint, from the limits inside their margins.

    Viability, per side (upper: d = upper − q, v = q̇; lower: d = q − lower, v = −q̇, the
    bound negated), h = q̈_max Δt/2: the bound
    min(max((min(q̇_max, √(h² + q̈_max (2d − Δt v)) − h) − v)/Δt, −q̈_max), q̈_max), the root
    −∞ where its argument is negative (NaN propagates through min and max, as numpy's).

    Where lb > ub the state is past a limit or can no longer avoid it: brake away from
    the side that is violated (ub at or below the braking floor, −q̈_max or q̇ − q̈_max Δt:
    the upper limit; lb at or above the braking ceiling: the lower one); a crossing of
    neither kind (a range too narrow for one step) takes the middle.

    Compiled: a dozen operations per joint and side, where numpy's per-call overhead on
    arrays of n entries outweighs the arithmetic at every control step;
    tests/test_qp.py checks it against its numpy form."""
    n = q.shape[0]
    lb, ub = np.empty(n), np.empty(n)
    for i in range(n):
        a = ddq_max[i]
        if viable:
            lo_brake, hi_brake = -a, a
            h = a * (dt / 2)
            for side in range(2):
                if side == 0:
                    room, vel = upper[i] - q[i], dq[i]
                else:
                    room, vel = -(lower[i] - q[i]), -dq[i]
                disc = h * h + a * (2 * room - dt * vel)
                top = np.sqrt(disc) if disc >= 0 else -np.inf
                bound = np.minimum(np.maximum((np.minimum(speed[i], top - h) - vel) / dt, -a), a)
                if side == 0:
                    hi = bound
                else:
                    lo = -bound
        else:
            step = a * dt
            lo_brake, hi_brake = dq[i] - step, dq[i] + step
            lo = np.maximum(np.maximum((lower[i] - q[i]) / dt, -speed[i]), lo_brake)
            hi = np.minimum(np.minimum((upper[i] - q[i]) / dt, speed[i]), hi_brake)
        if lo > hi:
            if hi <= lo_brake:
                lo = hi = lo_brake
            elif lo >= hi_brake:
                lo = hi = hi_brake
            else:
                lo = hi = (lo + hi) / 2
        lb[i], ub[i] = lo, hi
    return lb, ub
