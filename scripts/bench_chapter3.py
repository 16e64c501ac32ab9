"""Chapter III benchmark: µs per control step for each resolver of the chapter.

For each scenario below, one full run; printed are the medians over its steps of

* step: the whole control step (model terms, resolver, plant step), from Record.step_s;
* resolver: the resolver's ``solve`` alone;
* QP: one QP solver call alone (ProxQP update + solve, or qpsolvers), for the QP resolvers,
  and the number of calls per step.

The plain pseudo-inverse on the same circle is the reference. Timings depend on the
machine and its load; they are printed, never asserted (tests/ hold no timed checks).

    python scripts/bench_chapter3.py [NAME ...]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

try:
    import puma_redundancy  # noqa: F401
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import numpy as np

from puma_redundancy.numerics import qp_backend as qp_solver
from puma_redundancy.resolvers.resolver import Resolver
from puma_redundancy.app.scenarios import run_scenario

SCENARIOS = (
    "joint_limits_pinv", "qp_velocity_joint_limits", "gp_h1_joint_limits", "gp_h2_joint_limits",
    "gp_h3_joint_limits",
    "ej_h1_joint_limits", "ej_h2_joint_limits", "ej_h3_joint_limits", "dynamic_alpha_joint_limits",
    "qp_acceleration_joint_limits", "payload_pinv", "torque_self_motion_payload", "torque_weighted_payload",
    "qp_acceleration_payload",
)


class _Timer:
    """Wraps a callable and keeps the duration [s] of every call."""

    def __init__(self, fn):
        self.fn, self.times = fn, []

    def __call__(self, *args, **kw):
        t0 = time.perf_counter()
        out = self.fn(*args, **kw)
        self.times.append(time.perf_counter() - t0)
        return out


def bench(name: str) -> dict:
    solve_timers, qp_timers = [], []
    orig_reset = Resolver.reset

    def reset(self, model, q0):  # wrap the resolver's solve and its QP backend on every reset
        orig_reset(self, model, q0)
        if "solve" not in self.__dict__:
            timer = _Timer(self.solve)
            self.solve = timer
            solve_timers.append(timer)

    orig_backend = qp_solver.make_backend

    def make_backend(backend_name):
        backend = orig_backend(backend_name)
        timer = _Timer(backend.solve)
        backend.solve = timer
        qp_timers.append(timer)
        return backend

    Resolver.reset, qp_solver.make_backend = reset, make_backend
    try:
        result = run_scenario(name)
    finally:
        Resolver.reset, qp_solver.make_backend = orig_reset, orig_backend
    rec = result.record
    solve = solve_timers[-1].times if solve_timers else []
    # QP calls per step: 1 (task hard), more on relaxed or fallback steps
    qp_times = [x for t in qp_timers for x in t.times]
    return {
        "name": name, "resolver": result.params["resolver"], "steps": rec.steps, "status": rec.status,
        "step_us": float(np.median(rec.step_s) * 1e6),
        "resolver_us": float(np.median(solve[-rec.steps:]) * 1e6) if solve else float("nan"),
        "qp_us": float(np.median(qp_times) * 1e6) if qp_times else None,
        "qp_calls_per_step": len(qp_times) / rec.steps if qp_times else None,
    }


def main(names) -> int:
    print(f"{'scenario':32s} {'resolver':26s} {'step µs':>8s} {'resolver µs':>11s} {'QP µs':>10s} "
          f"{'QP calls/step':>13s}")
    for name in names:
        b = bench(name)
        qp = f"{b['qp_us']:10.1f}" if b["qp_us"] is not None else f"{'-':>10s}"
        calls = f"{b['qp_calls_per_step']:13.2f}" if b["qp_calls_per_step"] is not None else f"{'-':>13s}"
        print(f"{b['name']:32s} {b['resolver']:26s} {b['step_us']:8.1f} {b['resolver_us']:11.1f} {qp} {calls}"
              + ("" if b["status"] == "ok" else f"  ({b['status']})"), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:] or SCENARIOS))
