r"""Metrics of a recorded run: pure functions of a loop Record and the resolved parameters.

All numbers come from the plant: the tracking error is MuJoCo's tool site minus xd at
the same instant, clearances and contacts are MuJoCo's. Results are JSON-friendly
(floats, ints, lists, None); a non-finite value becomes None. Units are in the names.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidParameter
from ..robot.task import orientation_angle
from .singular_set import run_singularity_metrics  # chapter IV: min √det(JJᵀ), min |Mn_i|
from .static_payload import payload_static_bound

#: Every key :func:`compute_metrics` returns, in order.
METRIC_KEYS = (
    "status", "steps", "wall_s", "steps_per_s",
    "max_err_mm", "max_pos_err_mm", "max_err_x_mm", "max_err_y_mm", "max_err_z_mm", "rms_err_mm",
    "max_orient_err_mrad",
    "max_abs_tau_nm", "max_abs_tau_applied_nm", "tau_saturated_steps", "tau_saturated_steps_after_payload",
    "q_limit_violation_rad", "q_limit_violation_per_joint_rad",
    "qdot_limit_violation_rad_s", "qdot_limit_violation_per_joint_rad_s",
    "max_ddq_norm_rad_s2", "min_clearance_mm", "contact_steps", "cycle_drift_rad",
    "max_cycle_drift_after_first_rad",
    "max_abs_ddq_rad_s2", "min_manipulability_m2", "min_abs_minor_m2",
    "relaxed_steps", "qp_failed_steps", "min_q_margin_per_joint_rad", "min_qdot_margin_per_joint_rad_s",
    "max_tau_ratio_per_joint",
    "payload_static_bound_kg",  # None without a payload, like tau_saturated_steps_after_payload
)


def _clean(v):
    """Floats for numbers, lists for arrays, None for non-finite values."""
    if isinstance(v, np.ndarray):
        return [_clean(a) for a in v.tolist()]
    if isinstance(v, (list, tuple)):
        return [_clean(a) for a in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def position_dims(params: dict) -> int:
    """The number of position coordinates of the run's task: 2 for the planar task (x, z),
    3 for every other kind."""
    return 2 if (params.get("task") or {}).get("kind", "planar") == "planar" else 3


def tracking_error_mm(record, dims: int = 2) -> np.ndarray:
    """Position part of x − xd per step [mm] (N, dims), the plant's tool site against the
    reference at t_k."""
    return (record.x[:, :dims] - record.xd[:, :dims]) * 1e3


def orientation_error_mrad(record, dims: int) -> np.ndarray:
    """Angle between the plant's tool orientation and the desired one per step [mrad]:
    :func:`..robot.task.orientation_angle` (exact for the held orientation); zeros for a
    task without orientation."""
    return orientation_angle(record.x, record.xd, dims) * 1e3


def max_abs(a: np.ndarray, axis=0):
    """Column-wise max |a| (zeros for an empty record)."""
    a = np.asarray(a, dtype=float)
    return np.abs(a).max(axis=axis) if len(a) else np.zeros(a.shape[1:])


def excursion(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per column, the largest distance by which ``a`` leaves [lo, hi] (0 if never)."""
    a = np.asarray(a, dtype=float)
    if not len(a):
        return np.zeros(len(lo))
    return np.maximum(np.maximum(a - hi, lo - a), 0.0).max(axis=0)


def saturated_steps(tau_cmd: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    """Per joint, the number of steps where |τ commanded| exceeds the limit."""
    return (np.abs(tau_cmd) > tau_max).sum(axis=0)


def cycle_drift(record, period: float, revolutions: int):
    r"""Drift of every revolution [rad]: row j − 1 (revolution j = 1..R) is
    q(j T) − q((j−1) T), the start of revolution j + 1 minus the start of revolution j,
    from the plant's state recorded at t = k T and, at t = R T, its final state. Row 0
    also holds the transient from the start configuration (see
    :func:`max_drift_after_first`). None for one revolution; rows whose end was not
    reached are omitted."""
    if revolutions <= 1:
        return None
    N = record.steps

    def q_at(k):
        i = int(round(k * period / record.dt))
        return record.q[i] if i < N else (record.q_end if i == N else None)

    rows = []
    for j in range(1, revolutions + 1):
        a, b = q_at(j - 1), q_at(j)
        if a is None or b is None:
            break
        rows.append(np.asarray(b) - np.asarray(a))
    return rows


def max_drift_after_first(rows) -> float | None:
    """Largest |Δq| [rad] over the joints and the revolutions after the first (None if
    there are none): the first revolution starts from rest exactly on the start point,
    the later ones from where the previous ended, so only they compare like with like."""
    return float(np.abs(np.asarray(rows[1:])).max()) if rows is not None and len(rows) > 1 else None


def constraint_metrics(record) -> dict:
    """Chapter III: steps where the resolver relaxed its task or its QP failed (counts of
    the ``relaxed`` / ``qp_failed`` diagnostics; None for resolvers without them), the
    smallest margin to each joint's position limits [rad] and velocity limit [rad/s] over
    the run (negative: violated) and each joint's largest |τ commanded| / τ_max."""
    def count(name):
        d = record.diagnostics.get(name)
        return int(np.count_nonzero(np.nan_to_num(d) > 0.5)) if d is not None else None

    q, dq = np.asarray(record.q, dtype=float), np.asarray(record.dq, dtype=float)
    n = len(record.q_min)
    has = len(q) > 0
    return {
        "relaxed_steps": count("relaxed"),
        "qp_failed_steps": count("qp_failed"),
        "min_q_margin_per_joint_rad": (np.minimum(q - record.q_min, record.q_max - q).min(axis=0) if has
                                       else np.full(n, np.nan)),
        "min_qdot_margin_per_joint_rad_s": ((record.qdot_max - np.abs(dq)).min(axis=0) if has
                                            else np.full(n, np.nan)),
        "max_tau_ratio_per_joint": max_abs(record.tau_cmd) / record.tau_max,
    }


def compute_metrics(record, params: dict, model=None) -> dict:
    """All metrics of :data:`METRIC_KEYS` for a Record and its resolved parameter tree
    (needed: payload, obstacle, trajectory.period and revolutions; task.kind, default
    planar). ``model``: the run's RobotModel, for the singularity metrics (None without
    it).

    Position errors are per world axis of the task (``max_err_y_mm`` None for the planar
    task) and as a norm (``max_err_mm`` = ``max_pos_err_mm``, the largest norm over the
    run); ``max_orient_err_mrad`` is 0 for a task without orientation.
    ``payload_static_bound_kg`` (:mod:`.static_payload`) only for a run with a payload, None
    otherwise."""
    if not isinstance(params.get("trajectory"), dict) or not {"period", "revolutions"} <= set(params["trajectory"]):
        raise InvalidParameter("compute_metrics needs the run's parameters with trajectory.period and "
                               "trajectory.revolutions (a resolved tree: resolve_params, or the Result's params)")
    dims = position_dims(params)
    e = tracking_error_mm(record, dims)
    err_axes = dict(zip(("x", "z") if dims == 2 else ("x", "y", "z"), max_abs(e)))
    N = record.steps
    payload = params.get("payload") or {}
    tr = params["trajectory"]
    has_payload = payload.get("mass", 0.0) > 0
    after = record.t >= payload.get("time", 0.0) - 1e-12
    q_exc = excursion(record.q, record.q_min, record.q_max)
    dq_exc = excursion(record.dq, -record.qdot_max, record.qdot_max)
    has_obstacle = params.get("obstacle") is not None
    clear = record.clearance[np.isfinite(record.clearance)]
    m = {
        "status": record.status,
        "steps": N,
        "wall_s": record.wall_s,
        "steps_per_s": N / record.wall_s if record.wall_s > 0 else None,
        "max_err_mm": float(np.linalg.norm(e, axis=1).max()) if N else None,
        "max_err_x_mm": float(err_axes["x"]) if N else None,
        "max_err_y_mm": float(err_axes["y"]) if N and "y" in err_axes else None,
        "max_err_z_mm": float(err_axes["z"]) if N else None,
        "rms_err_mm": float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if N else None,
        "max_orient_err_mrad": float(orientation_error_mrad(record, dims).max()) if N else None,
        "max_abs_tau_nm": max_abs(record.tau_cmd),
        "max_abs_tau_applied_nm": max_abs(record.tau_applied),
        "tau_saturated_steps": saturated_steps(record.tau_cmd, record.tau_max),
        "tau_saturated_steps_after_payload": (saturated_steps(record.tau_cmd[after], record.tau_max)
                                              if has_payload else None),
        "q_limit_violation_rad": float(q_exc.max()),
        "q_limit_violation_per_joint_rad": q_exc,
        "qdot_limit_violation_rad_s": float(dq_exc.max()),
        "qdot_limit_violation_per_joint_rad_s": dq_exc,
        "max_ddq_norm_rad_s2": float(np.linalg.norm(record.ddq, axis=1).max()) if N else None,
        "min_clearance_mm": (float(clear.min() * 1e3) if len(clear) else None) if has_obstacle else None,
        "contact_steps": int(np.count_nonzero(record.contacts)),
        "cycle_drift_rad": cycle_drift(record, tr["period"], tr["revolutions"]),
    }
    m["max_cycle_drift_after_first_rad"] = max_drift_after_first(m["cycle_drift_rad"])
    m.update(constraint_metrics(record))  # chapter III
    m["max_abs_ddq_rad_s2"] = max_abs(record.ddq[np.all(np.isfinite(record.ddq), axis=1)])  # per joint

    m["max_pos_err_mm"] = m["max_err_mm"]
    m.update(run_singularity_metrics(record.q, model))
    # the heaviest payload a recorded in-range posture holds at rest (static_payload)
    m["payload_static_bound_kg"] = payload_static_bound(record, model) if has_payload else None
    return {k: _clean(m[k]) for k in METRIC_KEYS}
