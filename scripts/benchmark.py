"""Benchmark: every registered resolver's control step and solve, as ratios measured in one run.

    python scripts/benchmark.py [--repeat N] [--markdown FILE] [--no-panda] [PATTERN ...]

PUMA rows: for each resolver the loop runs a full scenario on the MuJoCo plant (the first
scenario that uses it, else the nominal circle with that resolver); the per-step wall
times give the median *step* (MuJoCo RK4 step, Pinocchio terms, solve, recording) and
the median *solve* (the resolver's ``solve`` call alone, timed inside the loop). The
targets are ratios to figures measured in the same run:

* step ≤ 2 × the floor: the same loop with a trivial resolver (q̈ = 0) on the row's own
  scenario (circle, payload, obstacle: what no resolver can go below there);
* solve ≤ 1/3 of one mink and of one pink ``solve_ik`` of the same velocity-level task
  (the tool's position, one step of the nominal circle; optional extra ``bench``, skipped
  with a message where not installed).

Panda rows (example-robot-data's Franka Panda, fingers locked, 3-D position task at the
TCP, a 5 cm circle): no MuJoCo model of the Panda is in the project yet, so its loop is
kinematic (the model's terms, the solve, the state integrated over the step), its floor
the same loop with q̈ = 0, and its IK reference pink on the same Pinocchio model. A
resolver whose maths does not apply to the Panda task says why in its row.

Figures are printed, never asserted: the machines are shared and noisy. Each figure is
the median over the run's steps; with --repeat N the best of N runs' medians, the runs
made in N rounds over all rows (a burst of load spoils one round, not one row).
"""

from __future__ import annotations

import argparse
import fnmatch
import importlib.util
import inspect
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
    steps that ran a QP solver) over one run of ``params``, with ``resolver`` (an instance)
    in place of the tree's where given; the last is NaN for a resolver without the
    ``qp_iterations`` diagnostic or when no step needed the solver."""
    rec = run_params(params, resolver)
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

#: Ratio targets: a step at most this multiple of the floor step, a solve at most this
#: fraction of the faster peer's solve_ik (each measured in the same run).
STEP_RATIO_TARGET = 2.0
SOLVE_RATIO_TARGET = 1.0 / 3.0


def verdict(step: float, floor: float, solve: float, peer: float | None) -> str:
    """"yes" where both ratio targets hold, else what misses."""
    missed = []
    if step > STEP_RATIO_TARGET * floor:
        missed.append(f"step {step / floor:.2f}× floor")
    if peer is not None and solve > SOLVE_RATIO_TARGET * peer:
        missed.append(f"solve {solve / peer:.2f}× peer")
    return "yes" if not missed else "no: " + ", ".join(missed)


def _peer(iks) -> float | None:
    """The faster installed peer's solve_ik [µs], None without one."""
    figures = [us for _, us in iks if us is not None]
    return min(figures) if figures else None


def markdown(rows, floor, iks, repeat, panda=None) -> str:
    """The run's figures as a Markdown table (docs/benchmark.md)."""
    peer = _peer(iks)
    out = [f"# Benchmark: µs per 1 kHz control step (best of {repeat} rounds' medians)", "",
           "Written by `python scripts/benchmark.py --repeat %d --markdown docs/benchmark.md`; every figure "
           "below comes from that one run on the machine it ran on (shared: repeat runs move by 5–30 %%; "
           "each figure is the best median of its row over the run's rounds, every round timing every row). "
           "*step*: the whole control step (MuJoCo RK4 step, Pinocchio terms, solve, recording); the floor "
           "is the step with a trivial resolver (q̈ = 0) on the row's own scenario (its circle, payload and "
           "obstacle: the plant's contacts and the recorded clearances cost the same for every resolver). *solve*: the resolver's `solve` call alone. "
           "Targets, as ratios of figures of the same run: step ≤ %g × floor, solve ≤ 1/%g of the faster "
           "peer's `solve_ik` of the same velocity-level task. *solver steps*, for the QP resolvers: the "
           "median solve over the steps that ran ProxQP (an inequality active); the others take the closed "
           "form of the task-only minimiser."
           % (repeat, STEP_RATIO_TARGET, 1 / SOLVE_RATIO_TARGET), "",
           "## Planar PUMA 560 on the MuJoCo plant", "",
           "| resolver | scenario | floor | step | step / floor | solve | solve / peer | met | solver steps |",
           "|---|---|---|---|---|---|---|---|---|",
           f"| (floor: q̈ = 0) | pinv | {floor:.1f} | {floor:.1f} | 1.00 | – | – | – | – |"]
    for name, scen, us, solve, solver, own_floor in rows:
        ratio = "–" if peer is None else f"{solve / peer:.2f}"
        out.append(f"| `{name}` | {scen} | {own_floor:.1f} | {us:.1f} | {us / own_floor:.2f} | {solve:.1f} | {ratio} "
                   f"| {verdict(us, own_floor, solve, peer)} | {'–' if math.isnan(solver) else f'{solver:.1f}'} |")
    out += ["", "| velocity-level IK of the same task, one `solve_ik` | µs |", "|---|---|"]
    out += [f"| {which} | {us:.1f} |" if us is not None else f"| {which} | not installed |" for which, us in iks]
    if panda is not None:
        pfloor, prow, ppeer = panda
        out += ["", "## Franka Panda (7 joints, 3-D position task), kinematic loop", "",
                "| resolver | step | step / floor | solve | solve / pink | met |", "|---|---|---|---|---|---|",
                f"| (floor: q̈ = 0) | {pfloor:.1f} | 1.00 | – | – | – |"]
        for name, fig in prow.items():
            if isinstance(fig, str):
                out.append(f"| `{name}` | – | – | – | – | does not apply: {fig} |")
                continue
            us, solve = fig
            ratio = "–" if ppeer is None else f"{solve / ppeer:.2f}"
            out.append(f"| `{name}` | {us:.1f} | {us / pfloor:.2f} | {solve:.1f} | {ratio} "
                       f"| {verdict(us, pfloor, solve, ppeer)} |")
        out += ["", f"pink `solve_ik` of the same Panda task: "
                f"{'not installed' if ppeer is None else f'{ppeer:.1f} µs'}."]
    return "\n".join(out) + "\n"


def panda_model():
    """example-robot-data's Panda with its fingers locked, 3-D position task at the TCP."""
    import example_robot_data
    import pinocchio as pin

    from puma_redundancy.robot.model import RobotModel

    full = example_robot_data.load("panda").model
    fingers = [full.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    return RobotModel(pin.buildReducedModel(full, fingers, pin.neutral(full)), "panda_hand_tcp", (0, 1, 2))


#: The Panda's start pose [rad] (Franka's "ready" pose) and the benchmark circle on it:
#: 5 cm radius in the x-y plane through the start point, 2 s per revolution.
PANDA_Q0 = (0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4)
PANDA_RADIUS, PANDA_PERIOD, PANDA_ACCEL = 0.05, 2.0, 0.5


def panda_step_us(model, resolver, dt: float = 1e-3, kp: float = 400.0, kv: float = 40.0):
    """Median µs of (the kinematic control step, the solve) of ``resolver`` over one
    revolution on the Panda; the state is integrated at constant q̈ over each step."""
    from puma_redundancy.control.trajectory import TrapezoidalCircle
    from puma_redundancy.resolvers import TaskCommand
    from puma_redundancy.resolvers.resolver import Reference

    q = np.array(PANDA_Q0)
    dq = np.zeros_like(q)
    x0 = model.tool_position(q)
    circle = TrapezoidalCircle(center=(x0[0] - PANDA_RADIUS, x0[1]), radius=PANDA_RADIUS,
                               period=PANDA_PERIOD, accel_time=PANDA_ACCEL)

    def ref(t):  # the planar circle lifted into the x-y plane at the start height
        r = circle(t)
        return Reference(np.array([r.x[0], r.x[1], x0[2]]), np.array([r.dx[0], r.dx[1], 0.0]),
                         np.array([r.ddx[0], r.ddx[1], 0.0]))

    resolver.reset(model, q)
    steps = int(round(circle.duration / dt))
    step_s, solve_s = np.zeros(steps), np.zeros(steps)
    clock = time.perf_counter
    r0 = ref(0.0)
    for k in range(steps):
        t0 = clock()
        kin = model.compute(q, dq)
        r1 = ref((k + 1) * dt)
        w = r0.ddx + kv * (r0.dx - kin.J @ dq) + kp * (r0.x - kin.x)
        t1 = clock()
        ddq = resolver.solve(kin, TaskCommand(k * dt, dt, r0, r1, w, kp, kv)).ddq
        solve_s[k] = clock() - t1
        q = q + dt * dq + 0.5 * dt * dt * ddq
        dq = dq + dt * ddq
        r0 = r1
        step_s[k] = clock() - t0
    if not np.all(np.isfinite(q)):
        raise FloatingPointError("the Panda run diverged")
    return float(np.median(step_s) * 1e6), float(np.median(solve_s) * 1e6)


def panda_pink_us(model, steps: int = 2000) -> float:
    """Median µs of one pink solve_ik of the Panda's 3-D position task (the benchmark circle)."""
    import pink
    import pinocchio as pin

    q = np.array(PANDA_Q0)
    conf = pink.Configuration(model.model, model.model.createData(), q)
    task = pink.tasks.FrameTask(model.tool_frame, position_cost=1.0, orientation_cost=0.0)
    x0 = model.tool_position(q)
    th = np.linspace(0, 2 * np.pi, steps)
    times = []
    for a in th:
        p = x0 + PANDA_RADIUS * np.array([np.cos(a) - 1.0, np.sin(a), 0.0])
        t0 = time.perf_counter()
        task.set_target(pin.SE3(conf.get_transform_frame_to_world(model.tool_frame).rotation, p))
        v = pink.solve_ik(conf, [task], 1e-3, solver="proxqp", damping=1e-9, safety_break=False)
        conf.integrate_inplace(v, 1e-3)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


#: Parameters the Panda rows give a resolver whose defaults are the planar PUMA's: a ball
#: obstacle beside the arm [m] (the task is 3-D) with one capsule radius per link, and one
#: joint compliance per joint (the thesis's shoulder value, 0.5e-3 rad/(N m)).
PANDA_PARAMS = {
    "obstacle": {"center": [0.45, 0.25, 0.30], "radius": 0.05},
    "link_radius": (0.06,) * 7,
    "compliance": (0.5e-3,) * 7,
}


def panda_resolver(name):
    """The resolver ``name`` with the :data:`PANDA_PARAMS` its factory takes."""
    from puma_redundancy.resolvers import RESOLVERS, make_resolver

    takes = inspect.signature(RESOLVERS.get(name)).parameters
    return make_resolver(name, **{k: v for k, v in PANDA_PARAMS.items() if k in takes})


def panda_rows(names, model):
    """name → (step µs, solve µs), or the one-line reason the resolver does not apply."""
    rows = {}
    for name in names:
        try:
            rows[name] = panda_step_us(model, panda_resolver(name))
        except Exception as exc:  # the resolver's own refusal or its maths failing on n = 7, m = 3
            rows[name] = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"[:160]
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("patterns", nargs="*", help="resolver name patterns (default: all)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="rounds over all rows; each figure keeps its best median")
    ap.add_argument("--markdown", type=Path, help="also write the table to this Markdown file")
    ap.add_argument("--no-panda", action="store_true", help="skip the Panda rows")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat must be >= 1, got {args.repeat}")
    names = [n for n in RESOLVERS.names() if not args.patterns or any(fnmatch.fnmatch(n, p) for p in args.patterns)]
    if not names:
        ap.error(f"no resolver matches {' '.join(args.patterns)}; valid: {', '.join(RESOLVERS.names())}")
    if args.markdown is not None and not args.markdown.parent.is_dir():
        ap.error(f"--markdown: folder {args.markdown.parent} does not exist")

    for _ in range(WARM_UP_RUNS):  # discarded: the first runs of a process are slower
        median_step_us(resolve_params("pinv"), ZeroAcceleration())
    runs = {name: scenario_for(name) for name in names}
    ik_solvers = [which for which in ("mink", "pink") if importlib.util.find_spec(which) is not None]
    panda = None if args.no_panda else panda_model()
    best: dict = {}
    panda_best: dict = {}
    for k in range(args.repeat):
        if args.repeat > 1:
            print(f"round {k + 1}/{args.repeat}", file=sys.stderr, flush=True)
        figures = {None: median_step_us(resolve_params("pinv"), ZeroAcceleration())}
        for name, (scen, over) in runs.items():
            params = resolve_params(scen, over)
            figures[name] = median_step_us(params)
            figures[("floor", name)] = median_step_us(params, ZeroAcceleration())
        for which in ik_solvers:  # in the rounds too, so they meet the same load as the rows
            figures[which] = (ik_solver_us(which), math.nan, math.nan)
        for key, new in figures.items():
            best[key] = tuple(np.fmin(best.get(key, (math.nan,) * 3), new).tolist())  # fmin skips NaN
        if panda is not None:
            pfig = {None: panda_step_us(panda, ZeroAcceleration()), **panda_rows(names, panda)}
            if "pink" in ik_solvers:
                pfig["pink"] = (panda_pink_us(panda), math.nan)
            for key, new in pfig.items():
                old = panda_best.get(key)
                panda_best[key] = new if isinstance(new, str) or old is None else tuple(np.fmin(old, new).tolist())
    floor = best[None][0]
    iks = [(which, best[which][0] if which in ik_solvers else None) for which in ("mink", "pink")]
    peer = _peer(iks)
    print(f"{'resolver':<32} {'scenario':<30} {'µs/step':>8} {'/floor':>7} {'solve':>8} {'/peer':>6}  met")
    print(f"{'(floor: q̈ = 0)':<32} {'pinv (nominal circle)':<30} {floor:8.1f} {1.0:7.2f}")
    rows = []
    for name, (scen, _) in runs.items():
        us, solve, solver = best[name]
        own_floor = best[("floor", name)][0]
        rows.append((name, scen, us, solve, solver, own_floor))
        ratio = math.nan if peer is None else solve / peer
        print(f"{name:<32} {scen:<30} {us:8.1f} {us / own_floor:7.2f} {solve:8.1f} {ratio:6.2f}  "
              f"{verdict(us, own_floor, solve, peer)}", flush=True)
    for which, us in iks:
        if us is None:
            print(f"{which}: not installed (pip install -e '.[bench]'); skipped")
        else:
            print(f"{which + ' solve_ik (velocity IK only)':<32} {'nominal circle':<30} {us:8.1f}")
    panda_table = None
    if panda is not None:
        pfloor = panda_best.pop(None)[0]
        ppeer = panda_best.pop("pink")[0] if "pink" in panda_best else None
        print(f"\nPanda (kinematic loop): floor {pfloor:.1f} µs/step, pink solve_ik "
              f"{'not installed' if ppeer is None else f'{ppeer:.1f} µs'}")
        for name, fig in panda_best.items():
            if isinstance(fig, str):
                print(f"{name:<32} does not apply: {fig}")
            else:
                us, solve = fig
                print(f"{name:<32} {us:8.1f} {us / pfloor:7.2f} {solve:8.1f} "
                      f"{math.nan if ppeer is None else solve / ppeer:6.2f}  {verdict(us, pfloor, solve, ppeer)}")
        panda_table = (pfloor, panda_best, ppeer)
    if args.markdown is not None:  # written at the end only: no partial file
        args.markdown.write_text(markdown(rows, floor, iks, args.repeat, panda_table), encoding="utf-8")
        print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
