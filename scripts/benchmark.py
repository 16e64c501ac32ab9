"""Benchmark: median µs per control step of every registered resolver over a full run.

    python scripts/benchmark.py [--repeat N] [--markdown FILE] [PATTERN ...]

For each resolver the loop runs a full scenario (the first scenario that uses it, else
the nominal circle with that resolver) and the per-step wall times (Record.step_s) give
the median; the column "solve" is the median of the resolver's ``solve`` call alone
(timed inside the loop), the figure the issue's targets bound (closed-form resolvers
≤ 15 µs, QP resolvers ≤ 25 µs). Measured in the same run for comparison:

* the floor: the same loop with a trivial resolver (q̈ = 0): plant step + the Pinocchio
  terms the loop needs + recording, i.e. what no resolver can go below;
* the per-step cost of solving the same velocity-level IK problem (the tool's position,
  one step of the nominal circle) with mink and with pink (optional extra ``bench``;
  skipped with a message if they are not installed).

Figures are printed, never asserted: the machines are shared and noisy. Each figure is
the median over the run's steps; with --repeat N the best of N runs' medians, the runs
made in N rounds over all rows (a burst of load spoils one round, not one row).
"""

from __future__ import annotations

import argparse
import fnmatch
import importlib.util
import math
import sys
import time
from pathlib import Path

import numpy as np

try:
    import puma_redundancy  # noqa: F401
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from puma_redundancy.resolvers import RESOLVERS, Resolver, ResolverOutput
from puma_redundancy.app.scenarios import SCENARIOS, get_scenario, resolve_params, run_params


class ZeroAcceleration(Resolver):
    """q̈ = 0: the trivial resolver of the floor measurement (not registered)."""

    def solve(self, kin, task):
        return ResolverOutput(np.zeros(len(kin.q)))


def scenario_for(resolver: str) -> tuple[str, list[str]]:
    """A scenario that runs ``resolver``: its own if one uses it, else the nominal circle."""
    for name in SCENARIOS.names():
        if get_scenario(name).params.get("resolver") == resolver:
            return name, []
    return "pinv", [f"resolver={resolver}"]


def median_step_us(params, resolver=None) -> tuple[float, float, float]:
    """Median µs of (the whole control step, the resolver's ``solve`` alone, ``solve`` on the
    steps that ran a QP solver) over one run; the last is NaN for a resolver without the
    ``qp_iterations`` diagnostic or when no step needed the solver."""
    import puma_redundancy.app.scenarios.core as core

    if resolver is None:
        rec = run_params(params)
    else:  # the floor: same loop and plant, trivial resolver
        from puma_redundancy.control.loop import Payload, run
        from puma_redundancy.robot.model import RobotModel
        from puma_redundancy.robot.plant import Plant
        from puma_redundancy.control.trajectory import TrapezoidalCircle

        tr, sim, ctl = params["trajectory"], params["sim"], params["controller"]
        traj = TrapezoidalCircle(tuple(tr["center"]), tr["radius"], tr["period"], tr["revolutions"],
                                 tr["accel_time"], np.deg2rad(tr["start_angle_deg"]), tr["direction"])
        rec = run(RobotModel.planar_puma(), Plant(None, dt=sim["dt"]), resolver, traj,
                  np.deg2rad(params["initial"]["q0_deg"]), kp=ctl["kp"], kv=ctl["kv"], dt=sim["dt"],
                  payload=Payload(0.0, 0.0))
    del core
    return (float(np.median(rec.step_s) * 1e6), float(np.median(rec.solve_s) * 1e6),
            solver_steps_us(rec))


def solver_steps_us(rec) -> float:
    """Median µs of the solve on the steps on which a QP resolver ran its solver
    (``qp_iterations`` > 0; the others are solved in closed form,
    :func:`puma_redundancy.numerics.qp_backend._equality_minimiser`); NaN without them."""
    iters = rec.diagnostics.get("qp_iterations")
    if iters is None or not np.any(iters > 0):
        return math.nan
    return float(np.median(rec.solve_s[iters > 0]) * 1e6)


def ik_solver_us(which: str, steps: int = 2000) -> float:
    """Median µs of one velocity-level IK solve (tool position task) with mink or pink."""
    from puma_redundancy.robot.model import MJCF_PATH, RobotModel
    from puma_redundancy.app.scenarios import NOMINAL_CENTER, NOMINAL_RADIUS, NOMINAL_SEED_DEG

    q = np.deg2rad(NOMINAL_SEED_DEG)
    th = np.linspace(0, 2 * np.pi, steps)
    targets = np.column_stack([NOMINAL_CENTER[0] + NOMINAL_RADIUS * np.cos(th), np.zeros(steps),
                               NOMINAL_CENTER[1] + NOMINAL_RADIUS * np.sin(th)])
    times = []
    if which == "mink":
        import mujoco
        import mink

        conf = mink.Configuration(mujoco.MjModel.from_xml_path(str(MJCF_PATH)), q)
        task = mink.FrameTask("tool", "site", position_cost=1.0, orientation_cost=0.0)
        for p in targets:
            t0 = time.perf_counter()
            task.set_target(mink.SE3.from_translation(p))
            v = mink.solve_ik(conf, [task], 1e-3, solver="proxqp", damping=1e-9)
            conf.integrate_inplace(v, 1e-3)
            times.append(time.perf_counter() - t0)
    else:
        import pink
        import pinocchio as pin

        model = RobotModel.planar_puma().model
        conf = pink.Configuration(model, model.createData(), q)
        task = pink.tasks.FrameTask("tool", position_cost=1.0, orientation_cost=0.0)
        for p in targets:
            t0 = time.perf_counter()
            task.set_target(pin.SE3(np.eye(3), p))
            v = pink.solve_ik(conf, [task], 1e-3, solver="proxqp", damping=1e-9, safety_break=False)
            conf.integrate_inplace(v, 1e-3)
            times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


#: Floor runs made and discarded before any figure is taken: on this machine the first two
#: runs of a process measured ≈ 58 µs per step against ≈ 39 µs from the third on (caches,
#: allocator and CPU clock warming up), which made the floor the slowest row.
WARM_UP_RUNS = 3

#: Issue 7's targets for the resolver's solve alone [µs per control step].
TARGET_CLOSED_FORM_US = 15.0
TARGET_QP_US = 25.0


def target_us(name: str) -> float:
    """The target of a resolver: QP resolvers (those solving a TaskRelaxingQP) 25 µs,
    closed-form ones 15 µs."""
    from puma_redundancy.numerics.qp_backend import TaskRelaxingQP
    from puma_redundancy.resolvers import make_resolver

    is_qp = isinstance(getattr(make_resolver(name), "qp", None), TaskRelaxingQP)
    return TARGET_QP_US if is_qp else TARGET_CLOSED_FORM_US


def markdown(rows, floor, iks, repeat) -> str:
    """The run's figures as a Markdown table (docs/benchmark.md)."""
    out = [f"# Benchmark: µs per 1 kHz control step (best of {repeat} rounds' medians)", "",
           "Written by `python scripts/benchmark.py --repeat %d --markdown docs/benchmark.md`; every figure "
           "below comes from that one run on the machine it ran on (shared: repeat runs move by 5–30 %%; "
           "each figure is the best median of its row over the run's rounds, every round timing every row). "
           "*solve*: the resolver's `solve` call alone, what the targets bound (closed-form ≤ %g µs, "
           "QP ≤ %g µs); *step*: the whole control step (MuJoCo RK4 step, Pinocchio terms, solve, "
           "recording); the floor is the step with a trivial resolver (q̈ = 0). *solver steps*, for the "
           "QP resolvers: the median solve over the steps that ran ProxQP (an inequality active); the "
           "others take the closed form of the task-only minimiser."
           % (repeat, TARGET_CLOSED_FORM_US, TARGET_QP_US), "",
           "| resolver | scenario | solve | target | met | step | step − floor | solver steps |",
           "|---|---|---|---|---|---|---|---|",
           f"| (floor: q̈ = 0) | pinv | – | – | – | {floor:.1f} | 0.0 | – |"]
    for name, scen, us, solve, target, solver in rows:
        out.append(f"| `{name}` | {scen} | {solve:.1f} | {target:g} | {'yes' if solve <= target else 'no'} "
                   f"| {us:.1f} | {us - floor:.1f} | {'–' if math.isnan(solver) else f'{solver:.1f}'} |")
    out += ["", "| velocity-level IK of the same task, one `solve_ik` | µs |", "|---|---|"]
    out += [f"| {which} | {us:.1f} |" if us is not None else f"| {which} | not installed |" for which, us in iks]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("patterns", nargs="*", help="resolver name patterns (default: all)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="rounds over all rows; each figure keeps its best median")
    ap.add_argument("--markdown", type=Path, help="also write the table to this Markdown file")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat must be >= 1, got {args.repeat}")
    names = [n for n in RESOLVERS.names() if not args.patterns or any(fnmatch.fnmatch(n, p) for p in args.patterns)]
    if not names:
        ap.error(f"no resolver matches {' '.join(args.patterns)}; valid: {', '.join(RESOLVERS.names())}")
    if args.markdown is not None and not args.markdown.parent.is_dir():
        ap.error(f"--markdown: folder {args.markdown.parent} does not exist")

    # --repeat rounds over every resolver (and the floor), each figure the best of its
    # rounds: a burst of load on the shared machine then spoils one round of every row
    # rather than every run of one row
    for _ in range(WARM_UP_RUNS):  # discarded: the first runs of a process are slower
        median_step_us(resolve_params("pinv"), ZeroAcceleration())
    runs = {name: scenario_for(name) for name in names}
    ik_solvers = [which for which in ("mink", "pink") if importlib.util.find_spec(which) is not None]
    best: dict = {}
    for k in range(args.repeat):
        if args.repeat > 1:
            print(f"round {k + 1}/{args.repeat}", file=sys.stderr, flush=True)
        figures = {None: median_step_us(resolve_params("pinv"), ZeroAcceleration())}
        for name, (scen, over) in runs.items():
            figures[name] = median_step_us(resolve_params(scen, over))
        for which in ik_solvers:  # in the rounds too, so they meet the same load as the rows
            figures[which] = (ik_solver_us(which), math.nan, math.nan)
        for key, new in figures.items():
            best[key] = tuple(np.fmin(best.get(key, (math.nan,) * 3), new).tolist())  # fmin skips NaN
    floor = best[None][0]
    print(f"{'resolver':<32} {'scenario':<30} {'µs/step':>8} {'- floor':>8} {'solve':>8} {'target':>7}"
          f"       {'solver steps':>12}")
    print(f"{'(floor: q̈ = 0)':<32} {'pinv (nominal circle)':<30} {floor:8.1f} {0.0:8.1f}")
    rows = []
    for name, (scen, _) in runs.items():
        (us, solve, solver), target = best[name], target_us(name)
        rows.append((name, scen, us, solve, target, solver))
        mark = "ok" if solve <= target else "MISSED"
        extra = "" if math.isnan(solver) else f"{solver:12.1f}"
        print(f"{name:<32} {scen:<30} {us:8.1f} {us - floor:8.1f} {solve:8.1f} {target:5g} {mark:<6} {extra}",
              flush=True)
    iks = []
    for which in ("mink", "pink"):
        if which in ik_solvers:
            us = best[which][0]
            print(f"{which + ' solve_ik (velocity IK only)':<32} {'nominal circle':<30} {us:8.1f}")
        else:
            us = None
            print(f"{which}: not installed (pip install -e '.[bench]'); skipped")
        iks.append((which, us))
    if args.markdown is not None:  # written at the end only: no partial file
        args.markdown.write_text(markdown(rows, floor, iks, args.repeat), encoding="utf-8")
        print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
