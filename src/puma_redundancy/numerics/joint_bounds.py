r"""Bounds on the next joint velocity or on the joint acceleration from the joint limits.

Two discretisations of the same limits (q_min ≤ q ≤ q_max, |q̇| ≤ q̇_max, |q̈| ≤ q̈_max):

* :func:`velocity_step_bounds`, Cheng et al.'s bounds on the commanded velocity q̇⁺ of a
  velocity-level QP (digest §4):

      lb = max( (q_min − q)/Δt, −q̇_max, q̇ − q̈_max Δt ),
      ub = min( (q_max − q)/Δt,  q̇_max, q̇ + q̈_max Δt ).

  The position term only looks one step ahead: near a limit it asks a deceleration the
  acceleration term may not allow, so it does not guarantee the limit.
* :func:`acceleration_bounds`, bounds on q̈ held over one step Δt (zero-order hold,
  q⁺ = q + Δt q̇ + ½Δt² q̈, q̇⁺ = q̇ + Δt q̈) that keep the state *viable*: after the step
  the joint can still stop before its position limit with the deceleration q̈_max
  (Del Prete, "Joint position and velocity bounds in discrete-time acceleration/torque
  control of robot manipulators", IEEE RA-L 2018). For the upper limit,

      q̇⁺² ≤ 2 q̈_max (q_max − q⁺)
      ⇔   Δt² q̈² + Δt (2q̇ + q̈_max Δt) q̈ + q̇² − 2 q̈_max (q_max − q − Δt q̇) ≤ 0,

  whose larger root bounds q̈ from above; the lower limit is the mirror image. With the
  one-step position and velocity bounds and |q̈| ≤ q̈_max, a state that starts viable
  stays viable: q and q̇ never leave their limits.

Limits are applied inside a small safety margin (:data:`POSITION_MARGIN`,
:data:`VELOCITY_MARGIN`) so that solver tolerances and the plant's integration of a
bound-riding q̈ never show as a violation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
    """

    q_min: np.ndarray
    q_max: np.ndarray
    qdot_max: np.ndarray
    ddq_max: np.ndarray

    def __post_init__(self):
        n = len(self.q_min)
        for name in ("q_min", "q_max", "qdot_max", "ddq_max"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise InvalidParameter(f"joint limits {name} must be {n} finite numbers, got {v.tolist()}")
            v = v.copy()
            v.flags.writeable = False  # read-only: the per-joint floats below stay valid
            object.__setattr__(self, name, v)
        for i in range(n):
            if not self.q_min[i] + 2 * POSITION_MARGIN < self.q_max[i]:
                raise InvalidParameter(
                    f"joint {i + 1}: lower position limit {self.q_min[i]:.6g} rad is not below the upper "
                    f"{self.q_max[i]:.6g} rad; valid: q_min < q_max (with {2 * POSITION_MARGIN:g} rad to "
                    f"spare)")
        for name in ("qdot_max", "ddq_max"):
            v = getattr(self, name)
            bad = np.flatnonzero(~(v > (VELOCITY_MARGIN if name == "qdot_max" else 0.0)))
            if len(bad):
                raise InvalidParameter(
                    f"joint {bad[0] + 1}: {name} = {v[bad[0]]:.6g} must be > 0 (a symmetric limit)")
        # (q̈_max, q̇_max, q_max, q_min) per joint as Python floats, converted once
        object.__setattr__(self, "_floats", tuple(zip(self.ddq_max.tolist(), self.qdot_max.tolist(),
                                                      self.q_max.tolist(), self.q_min.tolist())))
        object.__setattr__(self, "_per_dt", {})  # (kind, dt) → per-joint constants (_constants)
        object.__setattr__(self, "_last_bounds", ([], [], None, None))  # _same_arrays' last result

    @classmethod
    def of(cls, model, ddq_max) -> "JointLimits":
        """The model's position and velocity limits with the acceleration limits ``ddq_max``."""
        n = model.nq
        a = np.broadcast_to(np.asarray(ddq_max, dtype=float), (n,)).copy()
        return cls(model.q_min, model.q_max, model.qdot_max, a)


def _constants(lim: JointLimits, kind: str, dt: float) -> tuple:
    """Per-joint float constants of the bounds below at step ``dt``, computed once per
    (kind, dt) and kept on ``lim``: every term that does not depend on the state, each
    the very float the formula gives (q_max − POSITION_MARGIN is the first operation of
    q_max − POSITION_MARGIN − q in Python's left-to-right order). ``kind``:

    * "velocity": (q_min + margin, q_max − margin, −v, v, q̈_max Δt) with v = q̇_max − margin;
    * "acceleration": (q̈_max, v, q_max − margin, q_min, q̇_max, far room (:func:`_far_room`))."""
    key = (kind, dt)
    c = lim._per_dt.get(key)
    if c is None:
        if kind == "velocity":
            c = tuple((q_min + POSITION_MARGIN, q_max - POSITION_MARGIN, -(qdot_max - VELOCITY_MARGIN),
                       qdot_max - VELOCITY_MARGIN, a * dt) for a, qdot_max, q_max, q_min in lim._floats)
        else:
            c = tuple((a, qdot_max - VELOCITY_MARGIN, q_max - POSITION_MARGIN, q_min, qdot_max,
                       _far_room(a, qdot_max, dt)) for a, qdot_max, q_max, q_min in lim._floats)
        lim._per_dt[key] = c
    return c


def velocity_step_bounds(lim: JointLimits, q, dq, dt) -> tuple[np.ndarray, np.ndarray]:
    """Cheng et al.'s (lb, ub) on the next velocity q̇⁺ [rad/s] (module doc), inside the
    safety margins. Where they cross (a state already outside a limit) both are set to
    the bound that brings the joint back fastest the acceleration limit allows.

    Written per joint with Python floats and the state-free terms of :func:`_constants`
    (≈ 3–5× faster than numpy on 3 joints; with the constants and the comparisons instead
    of max()/min() it went from ≈ 2.7 to ≈ 2 µs per call)."""
    lb, ub = [], []
    crossed = False
    terms, qs, dqs = _constants(lim, "velocity", dt), np.asarray(q).tolist(), np.asarray(dq).tolist()
    for (p_lo, p_hi, v_lo, v_hi, step), qi, dqi in zip(terms, qs, dqs):
        # max(position, velocity, acceleration term) and min(...) as comparisons, in the
        # builtins' order (a later item wins only if strictly greater / smaller): the same
        # result, without ≈ 0.1 µs per max()/min() call
        lo = (p_lo - qi) / dt
        if v_lo > lo:
            lo = v_lo
        if dqi - step > lo:
            lo = dqi - step
        hi = (p_hi - qi) / dt
        if v_hi < hi:
            hi = v_hi
        if dqi + step < hi:
            hi = dqi + step
        crossed = crossed or lo > hi
        lb.append(lo)
        ub.append(hi)
    if not crossed:  # the common case: no arrays of the braking bounds
        return np.array(lb), np.array(ub)
    dq = np.asarray(dq, dtype=float)
    step = lim.ddq_max * dt
    return _uncross(np.array(lb), np.array(ub), dq - step, dq + step)


#: [rad] slack added to :func:`_far_room`: far from a limit by this much more, the
#: skipped bounds exceed q̈_max by ≫ their round-off (≥ 2000 rad/s² for the position bound
#: and ≈ 5 rad/s² for the viability root at Δt = 1 ms), so the shortcut is exact.
FAR_SLACK = 1e-3


def _far_room(a: float, qdot_max: float, dt: float) -> float:
    r"""Distance to a position limit [rad] beyond which, for |q̇| ≤ q̇_max, neither the
    one-step position bound nor the viability bound can be below q̈_max = ``a``.

    The module doc's quadratic f(q̈) = Δt²q̈² + Δt(2q̇ + aΔt)q̈ + q̇² − 2a(room − Δt q̇)
    at q̈ = a is q̇² + 4aΔt q̇ + 2a²Δt² − 2a·room, negative for room > R =
    (q̇_max² + 4aΔt q̇_max + 2a²Δt²)/(2a) whatever |q̇| ≤ q̇_max: the larger root then
    exceeds a. R also exceeds Δt q̇ + aΔt²/2, where the position bound 2(room − Δt q̇)/Δt²
    reaches a. Plus :data:`FAR_SLACK`."""
    return (qdot_max**2 + 4 * a * dt * qdot_max + 2 * a**2 * dt**2) / (2 * a) + FAR_SLACK


def acceleration_bounds(lim: JointLimits, q, dq, dt) -> tuple[np.ndarray, np.ndarray]:
    r"""(lb, ub) on q̈ [rad/s²] for one zero-order-hold step (module doc): the acceleration
    limits, the one-step velocity and position limits and the viability bound.

    Where the state is no longer viable (past a limit, or too fast to stop before it,
    e.g. a start outside the limits) the bounds would cross; they are then set to full
    braking away from the violated limit (see :func:`_uncross`). Uncrossed bounds come as
    read-only arrays, the previous call's while the floats repeat (:func:`_same_arrays`).

    Written per joint with floats: for 3 joints this is ≈ 5× faster than the same
    formulas on numpy arrays (it runs at every control step). A joint farther than
    :func:`_far_room` from both limits, at most at its velocity limit, skips the position
    and viability terms, which cannot bind there (the same floats: min() picks q̈_max or
    the velocity term either way); most joints are far most of the time, and the
    shortcut took the planar arm's bounds from ≈ 6 to ≈ 3 µs, the state-free terms of
    :func:`_constants` and min() as a comparison to ≈ 2 µs."""
    lb, ub = [], []
    crossed = False
    terms, qs, dqs = _constants(lim, "acceleration", dt), np.asarray(q).tolist(), np.asarray(dq).tolist()
    for (a, v, p_hi, q_min, qdot_max, far_room), qi, dqi in zip(terms, qs, dqs):
        room_hi = p_hi - qi
        room_lo = qi - q_min - POSITION_MARGIN
        if room_hi > far_room and room_lo > far_room and abs(dqi) <= qdot_max:
            # min(a, velocity term) as a comparison (min()'s result, ≈ 0.1 µs less each)
            hi, lo = (v - dqi) / dt, (v + dqi) / dt
            if not hi < a:
                hi = a
            lo = -a if not lo < a else -lo
        else:
            hi, lo = _near_limit_bounds(a, v, room_hi, room_lo, dqi, dt)
        crossed = crossed or lo > hi
        lb.append(lo)
        ub.append(hi)
    if not crossed:  # the common case: no array work for the braking bounds
        return _same_arrays(lim, lb, ub)
    return _uncross(np.array(lb), np.array(ub), -lim.ddq_max, lim.ddq_max)


def _same_arrays(lim: JointLimits, lb: list, ub: list) -> tuple[np.ndarray, np.ndarray]:
    """(lb, ub) as read-only arrays: the very arrays of the previous call on ``lim`` when
    the floats are the same (away from the limits the bounds are ±q̈_max step after step),
    else new ones. The QP backend then need not send the box again (it sends an array only
    when it is not the one it sent last: :class:`~.qp_solver.ProxsuiteBackend`); the list
    comparison costs ≈ 0.05 µs, the two arrays it saves ≈ 0.4 µs."""
    last_lb, last_ub, lb_arr, ub_arr = lim._last_bounds
    if lb == last_lb and ub == last_ub:
        return lb_arr, ub_arr
    lb_arr, ub_arr = np.array(lb), np.array(ub)
    lb_arr.flags.writeable = ub_arr.flags.writeable = False
    object.__setattr__(lim, "_last_bounds", (lb, ub, lb_arr, ub_arr))
    return lb_arr, ub_arr


def _viable_upper(a: float, room: float, v: float, dt: float) -> float:
    """Largest q̈ after which a joint at distance ``room`` [rad] below its limit, moving at
    ``v`` [rad/s] towards it, can still stop with deceleration ``a`` (larger root of the
    module doc's quadratic; −a where there is no root: not viable any more)."""
    b = dt * (2 * v + a * dt)
    disc = b**2 - 4 * dt**2 * (v**2 - 2 * a * (room - dt * v))
    if disc < 0:
        return -a
    return max((-b + math.sqrt(disc)) / (2 * dt**2), -a)


def _near_limit_bounds(a, v, room_hi, room_lo, dqi, dt) -> tuple[float, float]:
    """(ub, lb) of one joint [rad/s²]: q̈_max = ``a``, the velocity limit ``v``, the one-step
    position bounds (``room_hi``, ``room_lo`` [rad] to the limits) and the viability
    bounds (:func:`_viable_upper` for the upper limit, moving at q̇ = ``dqi`` towards it,
    and for the lower one, at −q̇)."""
    dt2, ddt = dt**2, dt * dqi
    hi = min(a, (v - dqi) / dt, 2 * (room_hi - ddt) / dt2, _viable_upper(a, room_hi, dqi, dt))
    lo = -min(a, (v + dqi) / dt, 2 * (room_lo + ddt) / dt2, _viable_upper(a, room_lo, -dqi, dt))
    return hi, lo


def _uncross(lb, ub, lo_brake, hi_brake):
    """Where lb > ub the state is past a limit or can no longer avoid it: brake away from
    the side that is violated (ub pushed below the braking floor: the upper limit; lb
    above the braking ceiling: the lower one); a crossing of neither kind (a range too
    narrow for one step) takes the middle."""
    crossed = lb > ub
    if not crossed.any():
        return lb, ub
    upper = crossed & (ub <= lo_brake)
    lower = crossed & (lb >= hi_brake) & ~upper
    middle = crossed & ~upper & ~lower
    value = np.where(upper, lo_brake, np.where(lower, hi_brake, (lb + ub) / 2))
    fix = upper | lower | middle
    return np.where(fix, value, lb), np.where(fix, value, ub)
