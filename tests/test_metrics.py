"""Metrics on synthetic Records built here with known answers (no simulation)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from puma_redundancy.control.loop import Record
from puma_redundancy.analysis.metrics import METRIC_KEYS, compute_metrics, cycle_drift

TAU_MAX = np.array([186.6, 89.4, 20.1])
Q_MIN, Q_MAX = np.deg2rad([-225.0, -45.0, -100.0]), np.deg2rad([45.0, 225.0, 100.0])
QDOT_MAX = np.array([2.0, 2.0, 2.0])


def make_record(N=8, dt=0.25, **fields) -> Record:
    """A Record at rest at q = 0 with zero error and torques; ``fields`` replace arrays."""
    base = dict(
        t=np.arange(N) * dt, q=np.zeros((N, 3)), dq=np.zeros((N, 3)), x=np.zeros((N, 2)), xd=np.zeros((N, 2)),
        ddq=np.zeros((N, 3)), tau_cmd=np.zeros((N, 3)), tau_applied=np.zeros((N, 3)),
        contacts=np.zeros(N, dtype=int), clearance=np.full((N, 3), np.nan), diagnostics={},
        q_end=np.zeros(3), dq_end=np.zeros(3), tau_max=TAU_MAX, q_min=Q_MIN, q_max=Q_MAX, qdot_max=QDOT_MAX,
        dt=dt, status="ok", wall_s=0.5,
    )
    base.update(fields)
    return Record(**base)


def params(period=2.0, revolutions=1, obstacle=None, mass=0.0, time=2.0):
    return {"trajectory": {"period": period, "revolutions": revolutions}, "obstacle": obstacle,
            "payload": {"mass": mass, "time": time}}


def test_all_keys_json_friendly():
    m = compute_metrics(make_record(), params())
    assert tuple(m) == METRIC_KEYS
    json.dumps(m, allow_nan=False)
    assert m["steps"] == 8 and m["status"] == "ok" and m["steps_per_s"] == pytest.approx(16.0)


def test_tracking_errors_known():
    x = np.zeros((4, 2))
    x[0] = [0.003, 0.0]  # 3 mm in x
    x[1] = [0.0, -0.004]  # 4 mm in z
    xd = np.full((4, 2), 0.5)
    m = compute_metrics(make_record(N=4, x=x + xd, xd=xd), params())
    assert m["max_err_x_mm"] == pytest.approx(3.0)
    assert m["max_err_z_mm"] == pytest.approx(4.0)
    assert m["max_err_mm"] == pytest.approx(4.0)
    assert m["rms_err_mm"] == pytest.approx(np.sqrt((9 + 16) / 4))


def test_limit_excursions_known():
    q = np.zeros((5, 3))
    q[2, 2] = Q_MAX[2] + 0.1  # wrist 0.1 rad beyond its upper limit
    q[3, 0] = Q_MIN[0] - 0.05  # shoulder 0.05 rad below its lower limit
    q[4, 1] = Q_MAX[1]  # exactly at the limit: no excursion
    dq = np.zeros((5, 3))
    dq[1, 1] = -2.5
    m = compute_metrics(make_record(N=5, q=q, dq=dq), params())
    assert m["q_limit_violation_per_joint_rad"] == pytest.approx([0.05, 0.0, 0.1])
    assert m["q_limit_violation_rad"] == pytest.approx(0.1)
    assert m["qdot_limit_violation_per_joint_rad_s"] == pytest.approx([0.0, 0.5, 0.0])
    assert m["qdot_limit_violation_rad_s"] == pytest.approx(0.5)


def test_no_excursion_is_zero():
    m = compute_metrics(make_record(), params())
    assert m["q_limit_violation_rad"] == 0.0 and m["qdot_limit_violation_rad_s"] == 0.0


def test_torque_saturation_and_payload_window():
    N, dt = 8, 0.5  # t = 0, 0.5, ..., 3.5; payload at t = 2 s -> steps 4..7
    tau = np.zeros((N, 3))
    tau[1, 2] = 25.0  # before the payload
    tau[5, 2] = -30.0
    tau[6, 2] = 20.1  # exactly at the limit: not saturated
    tau[7, 0] = 200.0
    applied = np.clip(tau, -TAU_MAX, TAU_MAX)
    rec = make_record(N=N, dt=dt, tau_cmd=tau, tau_applied=applied)
    m = compute_metrics(rec, params(mass=27.0, time=2.0))
    assert m["tau_saturated_steps"] == [1, 0, 2]
    assert m["tau_saturated_steps_after_payload"] == [1, 0, 1]
    assert m["max_abs_tau_nm"] == pytest.approx([200.0, 0.0, 30.0])
    assert m["max_abs_tau_applied_nm"] == pytest.approx([186.6, 0.0, 20.1])
    assert compute_metrics(rec, params())["tau_saturated_steps_after_payload"] is None


def test_cycle_drift_known():
    T, dt, R = 1.0, 0.25, 3  # 3 revolutions, 4 steps each; starts at steps 0, 4, 8, end = q_end
    N = int(R * T / dt)
    q = np.zeros((N, 3))
    q[1:4] = 9.0  # inside a revolution: not read
    q[4] = [0.01, 0.02, 0.03]
    q[8] = [0.015, 0.02, 0.0]
    q_end = np.array([0.015, 0.025, -0.04])
    rec = make_record(N=N, dt=dt, q=q, q_end=q_end)
    m = compute_metrics(rec, params(period=T, revolutions=R))
    # one row per revolution: q(start of k+1) − q(start of k), the last one ending at q_end
    assert np.allclose(m["cycle_drift_rad"], [[0.01, 0.02, 0.03], [0.005, 0.0, -0.03], [0.0, 0.005, -0.04]])
    assert m["max_cycle_drift_after_first_rad"] == pytest.approx(0.04)  # rows 2..R only
    one = compute_metrics(rec, params(period=T, revolutions=1))
    assert one["cycle_drift_rad"] is None and one["max_cycle_drift_after_first_rad"] is None


def test_cycle_drift_cut_short():
    q = np.zeros((6, 3))
    q[4] = [0.0, 0.0, 0.002]
    rec = make_record(N=6, dt=0.25, q=q)  # a run that stopped inside revolution 2 of 3
    assert np.allclose(cycle_drift(rec, 1.0, 3), [[0.0, 0.0, 0.002]])  # revolution 1 only
    m = compute_metrics(rec, params(period=1.0, revolutions=3))
    assert m["max_cycle_drift_after_first_rad"] is None  # no revolution after the first ended


def test_clearance_and_contacts():
    clearance = np.array([[0.1, 0.05, 0.2], [0.02, -0.002, 0.1], [0.03, 0.01, 0.2]])
    contacts = np.array([0, 2, 0])
    rec = make_record(N=3, clearance=clearance, contacts=contacts)
    m = compute_metrics(rec, params(obstacle={"center": [0.5, 0.1], "radius": 0.05}))
    assert m["min_clearance_mm"] == pytest.approx(-2.0)
    assert m["contact_steps"] == 1
    assert compute_metrics(make_record(N=3), params())["min_clearance_mm"] is None


def test_non_finite_and_empty_records():
    ddq = np.zeros((3, 3))
    ddq[2] = np.nan  # a diverged last step
    m = compute_metrics(make_record(N=3, ddq=ddq, status="diverged at step 2"), params())
    assert m["max_ddq_norm_rad_s2"] is None and m["status"] == "diverged at step 2"
    json.dumps(m, allow_nan=False)
    empty = compute_metrics(make_record(N=0, status="diverged at step 0"), params(revolutions=2))
    assert empty["steps"] == 0 and empty["max_err_mm"] is None and empty["cycle_drift_rad"] == []
    json.dumps(empty, allow_nan=False)


def test_max_ddq_norm_known():
    ddq = np.zeros((2, 3))
    ddq[1] = [3.0, 0.0, 4.0]
    assert compute_metrics(make_record(N=2, ddq=ddq), params())["max_ddq_norm_rad_s2"] == pytest.approx(5.0)
