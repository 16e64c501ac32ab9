"""Which resolver applies to which robot and task: the support matrix.

A resolver supports a robot and a task kind when its maths applies there: it is built with
its default parameters, placed at the start of the task's default circle on that robot
(the robot's home posture, a 10 cm horizontal circle through its tool point; the planar
PUMA's nominal circle) and reset, as a run does before its first step
(:func:`puma_redundancy.resolvers.support`). An obstacle-aware resolver is told there is no
obstacle, as a scenario without one tells it. Where it
does not apply it says why in one line (e.g. the extended Jacobian by minors needs one
degree of redundancy, n = m + 1). A robot with fewer joints than a task has coordinates
cannot do the task at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidParameter
from ..resolvers import RESOLVERS, support
from ..robot.description import robot_description, robot_names
from ..robot.model import RobotModel
from ..robot.task import TASK_KINDS, Task
from .scenarios.core import PLANAR_ROBOT, pass_obstacle, resolve_params, robot_model


@dataclass(frozen=True)
class SupportCell:
    """One (robot, task kind) column: None where the robot cannot do the task (``why``
    says why), else resolver name → None (supported) or the one-line reason."""

    robot: str
    kind: str
    why: str | None
    resolvers: dict[str, str | None] | None


def task_kinds(robot: str) -> tuple[str, ...]:
    """The task kinds of a robot's columns: ``planar`` for an arm whose tool moves in a
    plane (its position Jacobian at home has rank 2: the planar PUMAs), the 3-D kinds for
    every other."""
    loaded = robot_description(robot).load()
    model = RobotModel(loaded.model, loaded.tool_frame, Task("position"), deceleration=loaded.deceleration)
    planar = np.linalg.matrix_rank(model.jacobian(loaded.home), tol=1e-9) < 3
    return ("planar",) if planar else tuple(k for k in TASK_KINDS if k != "planar")


def support_cell(robot: str, kind: str, resolvers=None) -> SupportCell:
    """The support of ``resolvers`` (default every registered one) on ``robot`` with the
    task ``kind``, each with the parameters a scenario without an obstacle gives it."""
    overrides = [] if robot == PLANAR_ROBOT else [f"robot={robot}", f"task.kind={kind}"]
    try:
        params = resolve_params("pinv", overrides)
    except InvalidParameter as exc:
        return SupportCell(robot, kind, str(exc), None)
    model = robot_model(params)
    q0 = np.deg2rad(params["initial"]["q0_deg"])
    names = sorted(RESOLVERS.names()) if resolvers is None else list(resolvers)
    found = {}
    for name in names:
        tree = {**params, "resolver": name, "resolver_params": {}}
        pass_obstacle(tree)  # None: the scenario has no obstacle
        found[name] = support(name, model, q0, **tree["resolver_params"])
    return SupportCell(robot, kind, None, found)


def support_matrix(robots=None, resolvers=None) -> list[SupportCell]:
    """Every (robot, task kind) cell of the registered robots (or ``robots``)."""
    return [support_cell(r, k, resolvers) for r in (robot_names() if robots is None else robots) for k in task_kinds(r)]


def render_support(cells: list[SupportCell]) -> str:
    """The matrix as text: one row per resolver, one column per (robot, task), "yes" or a
    note number; the notes (reasons) below."""
    names = sorted({n for c in cells if c.resolvers for n in c.resolvers})
    heads = [f"{c.robot}:{c.kind}" for c in cells]
    notes: dict[str, int] = {}

    def mark(c, name):
        why = c.why if c.resolvers is None else c.resolvers.get(name)
        if why is None:
            return "yes"
        return f"[{notes.setdefault(why, len(notes) + 1)}]"

    rows = [[mark(c, n) for c in cells] for n in names]
    width = max(len(n) for n in names)
    col = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(heads)]
    lines = ["  ".join([" " * width] + [h.ljust(w) for h, w in zip(heads, col)])]
    lines += ["  ".join([n.ljust(width)] + [v.ljust(w) for v, w in zip(r, col)]) for n, r in zip(names, rows)]
    lines += [""] + [f"[{i}] {why}" for why, i in notes.items()]
    return "\n".join(lines)
