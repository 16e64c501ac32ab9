"""Benchmark: every registered resolver's control step and solve, as ratios measured in one run.

    python scripts/benchmark.py [--repeat N] [--markdown FILE] [--no-panda] [PATTERN ...]

Two tasks, each on the MuJoCo plant: the planar PUMA 560's 2-D circle (the thesis's), and
the Franka Panda's 6-D pose circle (example-robot-data's Panda, 7 joints, 1-redundant:
the ``panda_pose_*`` scenarios). For each resolver the loop runs a full scenario (the first
scenario of that robot and task that uses it, else the task's pinv scenario with that
resolver); the per-step wall times give the median *step* (MuJoCo RK4 step, Pinocchio
terms, solve, recording) and the median *solve* (the resolver's ``solve`` call alone,
timed inside the loop). The targets are ratios to figures measured in the same run:

* step ≤ 2 × the floor: the same loop with a trivial resolver (q̈ = 0) on the row's own
  scenario (robot, circle, payload, obstacle: what no resolver can go below there);
* solve ≤ 1/3 of one mink and of one pink ``solve_ik`` of the same task (the faster of
  the two), each measured outside the loop on the same path (:func:`ik_solver_us`; the
  optional extra ``peers``, skipped with a message where not installed).

The peers themselves are resolvers (``mink_ik``, ``pink_ik``): their rows give their
solve inside the same loop, printed beside the isolated ``solve_ik`` figure. A resolver
whose maths does not apply to a task says why in its row.

Figures are printed, never asserted: the machines are shared and noisy. Each figure is
the median over the run's steps; with --repeat N the best of N runs' medians, the runs
made in N rounds over all rows (a burst of load spoils one round, not one row).
"""

from __future__ import annotations

import argparse
import fnmatch
import importlib.util
import inspect
import json
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

try:
    import puma_redundancy  # noqa: F401
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from puma_redundancy.app.scenarios import SCENARIOS, get_scenario, resolve_params, robot_model, run_params
from puma_redundancy.app.scenarios.core import trajectory_of
from puma_redundancy.app.scenarios.robots import PANDA_CAPSULES, PANDA_POSE_OBSTACLE
from puma_redundancy.errors import InvalidParameter
from puma_redundancy.resolvers import RESOLVERS, Resolver, ResolverOutput, TaskCommand, make_resolver

class ZeroAcceleration(Resolver):
    """q̈ = 0: the trivial resolver of the floor measurement (not registered)."""

    def solve(self, kin, task):
        return ResolverOutput(np.zeros(len(kin.q)))


#: The benchmark's tasks: name → (title, the robot and task kind its scenarios have, the
#: scenario a resolver without one of its own runs).
TASKS = {
    "puma": ("Planar PUMA 560 (3 joints, 2-D task) on the MuJoCo plant", ("puma560_planar", "planar"), "pinv"),
    "panda": ("Franka Panda (7 joints, 6-D pose task) on the MuJoCo plant", ("panda", "pose"), "panda_pose_pinv"),
}

#: The peers: the resolver name and the library its isolated solve_ik runs.
PEERS = {"mink_ik": "mink", "pink_ik": "pink"}

#: What the Panda rows give a resolver whose defaults are the planar PUMA's (where its
#: factory takes them): the sphere of the Panda's obstacle scenarios, on the elbow's path
#: (PANDA_POSE_OBSTACLE), in the plant too, so that the avoiders work on the steps they
#: are timed; the capsule radii of those scenarios; one joint compliance per joint (the
#: thesis's shoulder value, 0.5e-3 rad/(N m)); the distance of the links' collision
#: geometry (the pseudo-distance is the planar capsules').
PANDA_OVERRIDES = {
    "obstacle": ("obstacle", PANDA_POSE_OBSTACLE["obstacle"]),
    "link_radius": ("resolver_params.link_radius", PANDA_CAPSULES),
    "compliance": ("resolver_params.compliance", [0.5e-3] * 7),
    "distance": ("resolver_params.distance", "euclidean_segment"),
}


def _task_of(params: dict) -> tuple[str, str]:
    return params.get("robot", "puma560_planar"), params.get("task.kind", "planar")


def scenario_for(resolver: str, task: str = "puma") -> tuple[str, list[str]]:
    """A scenario of ``task`` (:data:`TASKS`) that runs ``resolver``: its own if one uses it
    (one of a single revolution first: the drift scenarios run four; one with an obstacle
    first for an obstacle-aware resolver, one without for the others), else the task's
    default scenario with that resolver (and, on the Panda, the :data:`PANDA_OVERRIDES` its
    factory takes; not for the peers, whose rows run the task of their isolated solve_ik)."""
    _, kind, default = TASKS[task]
    own = [name for name in SCENARIOS.names()
           if get_scenario(name).params.get("resolver") == resolver and _task_of(get_scenario(name).params) == kind]
    if own:
        aware = "obstacle" in inspect.signature(RESOLVERS.get(resolver)).parameters

        def rank(name):  # one revolution first, and an obstacle only for a resolver that sees it
            params = get_scenario(name).params
            return params.get("trajectory.revolutions", 1) > 1, (params.get("obstacle") is not None) != aware

        return sorted(own, key=rank)[0], []
    over = [f"resolver={resolver}"]
    if task == "panda" and resolver not in PEERS:
        takes = inspect.signature(RESOLVERS.get(resolver)).parameters
        over += [f"{key}={json.dumps(value)}" for param, (key, value) in PANDA_OVERRIDES.items() if param in takes]
    return default, over


def median_step_us(params, resolver=None) -> tuple[float, float, float]:
    """Median µs of (the whole control step, the resolver's ``solve`` alone, ``solve`` on the
    steps that ran a QP solver) over one run of ``params``, with ``resolver`` (an instance)
    in place of the tree's where given; the last is NaN for a resolver without the
    ``qp_iterations`` diagnostic or when no step needed the solver."""
    rec = run_params(params, resolver)
    if rec.status != "ok":
        raise FloatingPointError(rec.status)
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


#: Steps of the isolated solve_ik figure: half a revolution of the benchmark circle at 1 kHz.
ISOLATED_STEPS = 2000


def ik_solver_us(which: str, params: dict, steps: int = ISOLATED_STEPS) -> float:
    """Median µs of one mink or pink ``solve_ik`` of the task of ``params`` (a resolved
    scenario tree), outside the loop: the peer resolver's own problem (``which`` = "mink"
    or "pink": its frame task, limits and solver, resolvers/peers.py), its target moved along
    the scenario's path from the start, q integrated kinematically; each figure the call
    that updates the library's configuration, sets the target and solves."""
    model = robot_model(params)
    path = trajectory_of(params, model.task)
    resolver = make_resolver(f"{which}_ik")
    q = np.deg2rad(params["initial"]["q0_deg"])
    resolver.reset(model, q)
    dt, kp, kv = params["sim"]["dt"], params["controller"]["kp"], params["controller"]["kv"]
    command = TaskCommand(0.0, dt, path(0.0), path(dt), np.zeros(model.m), kp, kv)
    resolver._build(command)
    times = np.zeros(steps)
    clock = time.perf_counter
    for k in range(steps):
        ref, ref_next = path(k * dt), path((k + 1) * dt)
        dx = ref_next.dx + command.kp_velocity * (ref.x - model.task_coordinates(q))
        t0 = clock()
        dq = resolver._solve(q, dx, dt)
        times[k] = clock() - t0
        q = q + dt * dq
    return float(np.median(times) * 1e6)


#: The line from which a Markdown file's hand-written analysis runs: kept when the
#: benchmark rewrites the figures above it.
ANALYSIS_MARKER = "<!-- analysis: kept by scripts/benchmark.py -->"

#: Address space [bytes] the benchmark process may use: 8 GiB, 30 times what a run takes
#: (≈ 250 MB); a resolver that asks more fails in its row with MemoryError instead of
#: calling the machine's OOM killer (the minors criteria on the 6-D pose task build an
#: m^(2m) = 6^12-entry, 16 GiB table, criteria/singularity_measures.py).
MEMORY_LIMIT = 8 * 2**30

#: Floor runs made and discarded before any figure is taken: on this machine the first two
#: runs of a process measured ≈ 58 µs per step against ≈ 39 µs from the third on (caches,
#: allocator and CPU clock warming up), which made the floor the slowest row.
WARM_UP_RUNS = 3

#: Ratio targets: a step at most this multiple of the floor step, a solve at most this
#: fraction of the faster peer's solve_ik (each measured in the same run).
STEP_RATIO_TARGET = 2.0
SOLVE_RATIO_TARGET = 1.0 / 3.0


def verdict(step: float, floor: float, solve: float, peer: float | None, is_peer: bool = False) -> str:
    """"yes" where both ratio targets hold, else what misses; a peer's own row is judged on
    its step only (its solve is the reference)."""
    missed = []
    if step > STEP_RATIO_TARGET * floor:
        missed.append(f"step {step / floor:.2f}× floor")
    if peer is not None and not is_peer and solve > SOLVE_RATIO_TARGET * peer:
        missed.append(f"solve {solve / peer:.2f}× peer")
    return ("yes" if not missed else "no: " + ", ".join(missed)) + (" (peer)" if is_peer else "")


def _peer(iks: dict) -> float | None:
    """The faster installed peer's isolated solve_ik [µs], None without one."""
    figures = [us for us in iks.values() if us is not None]
    return min(figures) if figures else None


def measure_round(names, tasks, ik_solvers, best: dict) -> None:
    """One round over every row of every task: each resolver's run and its floor, the
    peers' isolated solve_ik; ``best`` keeps each figure's best median (fmin skips NaN) or
    one line: why a resolver does not apply (its own refusal) or how its run failed."""
    for task in tasks:
        figures = {}
        for name in names:
            scen, over = scenario_for(name, task)
            try:
                params = resolve_params(scen, over)
                figures[(task, name)] = (scen, *median_step_us(params))
            except (InvalidParameter, FloatingPointError, ValueError, NotImplementedError, MemoryError) as exc:
                text = str(exc).splitlines()[0] if str(exc) else ""
                why = "does not apply" if isinstance(exc, InvalidParameter) else "failed"
                figures[(task, name)] = f"{why}: {type(exc).__name__}: {text}"[:180]
                continue
            figures[(task, "floor", name)] = (scen, *median_step_us(params, ZeroAcceleration()))
        default = resolve_params(TASKS[task][2])
        figures[(task, None)] = (TASKS[task][2], *median_step_us(default, ZeroAcceleration()))
        for which in ik_solvers:  # in the rounds too, so they meet the same load as the rows
            figures[(task, which)] = (TASKS[task][2], ik_solver_us(which, resolve_params(
                TASKS[task][2], [f"resolver={which}_ik"])), math.nan, math.nan)
        for key, new in figures.items():
            old = best.get(key)
            if isinstance(new, str) or old is None or isinstance(old, str):
                best[key] = new
            else:
                best[key] = (new[0], *np.fmin(old[1:], new[1:]).tolist())


def task_rows(task: str, names, best: dict, ik_solvers):
    """(floor, rows, iks) of one task from the run's best figures: rows are (name, scenario,
    own floor, step, solve, solver steps) or (name, reason); iks library → µs or None."""
    iks = {lib: (best[(task, lib)][1] if lib in ik_solvers else None) for lib in PEERS.values()}
    rows = []
    for name in names:
        fig = best[(task, name)]
        if isinstance(fig, str):
            rows.append((name, fig))
            continue
        scen, step, solve, solver = fig
        rows.append((name, scen, best[(task, "floor", name)][1], step, solve, solver))
    return best[(task, None)][1], rows, iks


def _row_cells(row, peer):
    """A row's Markdown cells after the name (scenario, floor, step, ratio, solve, ratio, met, solver steps)."""
    name, scen, own_floor, us, solve, solver = row
    ratio = "–" if peer is None else f"{solve / peer:.2f}"
    return [scen, f"{own_floor:.1f}", f"{us:.1f}", f"{us / own_floor:.2f}", f"{solve:.1f}", ratio,
            verdict(us, own_floor, solve, peer, name in PEERS), "–" if math.isnan(solver) else f"{solver:.1f}"]


def machine_line() -> str:
    """The host CPU and the CPU model numba compiles the kernels for
    (:mod:`puma_redundancy.numerics.compile_target`)."""
    import llvmlite.binding
    import numba
    return (f"Host CPU `{llvmlite.binding.get_host_cpu_name()}`, {os.cpu_count()} cores; numba compiles the "
            f"kernels for the CPU model `{numba.config.CPU_NAME or llvmlite.binding.get_host_cpu_name()}`.")


def markdown(tables: dict, repeat: int) -> str:
    """The run's figures as Markdown (docs/benchmark.md): one table per task, then the
    peers' solve inside the loop beside their isolated solve_ik."""
    out = [f"# Benchmark: µs per 1 kHz control step (best of {repeat} rounds' medians)", "",
           "Written by `python scripts/benchmark.py --repeat %d --markdown docs/benchmark.md`; every figure "
           "below comes from that one run on the machine it ran on (shared: repeat runs move by 5–30 %%; "
           "each figure is the best median of its row over the run's rounds, every round timing every row). "
           "*step*: the whole control step (MuJoCo RK4 step, Pinocchio terms, solve, recording); the floor "
           "is the step with a trivial resolver (q̈ = 0) on the row's own scenario (its robot, circle, payload "
           "and obstacle: the plant's contacts and the recorded clearances cost the same for every resolver). "
           "*solve*: the resolver's `solve` call alone. Targets, as ratios of figures of the same run: step ≤ "
           "%g × floor, solve ≤ 1/%g of the faster peer's `solve_ik` of the same task (one mink and one pink "
           "call, outside the loop, on the same path). *solver steps*, for the QP resolvers: the median solve "
           "over the steps that ran ProxQP (an inequality active); the others take the closed form of the "
           "task-only minimiser. The peers' own rows (`mink_ik`, `pink_ik`, marked *(peer)*) are judged on "
           "their step only." % (repeat, STEP_RATIO_TARGET, 1 / SOLVE_RATIO_TARGET), "", machine_line(), ""]
    for task, (floor, rows, iks) in tables.items():
        peer = _peer(iks)
        out += [f"## {TASKS[task][0]}", "",
                "| resolver | scenario | floor | step | step / floor | solve | solve / peer | met | solver steps |",
                "|---|---|---|---|---|---|---|---|---|",
                f"| (floor: q̈ = 0) | {TASKS[task][2]} | {floor:.1f} | {floor:.1f} | 1.00 | – | – | – | – |"]
        for row in rows:
            if len(row) == 2:
                out.append(f"| `{row[0]}` | – | – | – | – | – | – | {row[1]} | – |")
            else:
                out.append(f"| `{row[0]}` | " + " | ".join(_row_cells(row, peer)) + " |")
        out += ["", "| one `solve_ik` of the same task, outside the loop | µs |", "|---|---|"]
        out += [f"| {lib} | {us:.1f} |" if us is not None else f"| {lib} | not installed |" for lib, us in iks.items()]
        out += [""]
    out += ["## The peers' solve inside the loop and outside it", "",
            "| task | peer | solve in the loop (its row) | one `solve_ik` outside the loop | in / out |",
            "|---|---|---|---|---|"]
    for task, (_, rows, iks) in tables.items():
        for row in rows:
            if row[0] in PEERS and len(row) > 2 and iks[PEERS[row[0]]] is not None:
                out.append(f"| {task} | `{row[0]}` | {row[4]:.1f} | {iks[PEERS[row[0]]]:.1f} | "
                           f"{row[4] / iks[PEERS[row[0]]]:.2f} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("patterns", nargs="*", help="resolver name patterns (default: all)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="rounds over all rows; each figure keeps its best median")
    ap.add_argument("--markdown", type=Path, help="also write the table to this Markdown file")
    ap.add_argument("--no-panda", action="store_true", help="skip the Panda pose rows")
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
    tasks = ["puma"] if args.no_panda else ["puma", "panda"]
    ik_solvers = [lib for lib in PEERS.values() if importlib.util.find_spec(lib) is not None]
    best: dict = {}
    for k in range(args.repeat):
        if args.repeat > 1:
            print(f"round {k + 1}/{args.repeat}", file=sys.stderr, flush=True)
        measure_round(names, tasks, ik_solvers, best)
    tables = {task: task_rows(task, names, best, ik_solvers) for task in tasks}
    print(machine_line())
    for task, (floor, rows, iks) in tables.items():
        peer = _peer(iks)
        print(f"\n{TASKS[task][0]}: floor {floor:.1f} µs/step; one solve_ik outside the loop: " + ", ".join(
            f"{lib} {'not installed (pip install -e .[peers])' if us is None else f'{us:.1f} µs'}"
            for lib, us in iks.items()))
        print(f"{'resolver':<32} {'scenario':<30} {'floor':>7} {'µs/step':>8} {'/floor':>7} {'solve':>8} "
              f"{'/peer':>6}  met")
        for row in rows:
            if len(row) == 2:
                print(f"{row[0]:<32} {row[1]}")
                continue
            cells = _row_cells(row, peer)
            print(f"{row[0]:<32} {cells[0]:<30} {cells[1]:>7} {cells[2]:>8} {cells[3]:>7} {cells[4]:>8} "
                  f"{cells[5]:>6}  {cells[6]}", flush=True)
    if args.markdown is not None:  # written at the end only: no partial file
        old = args.markdown.read_text(encoding="utf-8") if args.markdown.is_file() else ""
        kept = old[old.index(ANALYSIS_MARKER):] if ANALYSIS_MARKER in old else ""
        args.markdown.write_text(markdown(tables, args.repeat) + ("\n" + kept if kept else ""), encoding="utf-8")
        print(f"wrote {args.markdown}")
    return 0


def limit_memory(limit: int = MEMORY_LIMIT) -> None:
    """Cap this process's address space at ``limit`` bytes (or the hard limit, if lower)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = limit if hard == resource.RLIM_INFINITY else min(limit, hard)
    if soft == resource.RLIM_INFINITY or soft > cap:
        resource.setrlimit(resource.RLIMIT_AS, (cap, hard))


if __name__ == "__main__":
    limit_memory()  # the command line only: a test calling main() keeps its own process's limits
    sys.exit(main())
