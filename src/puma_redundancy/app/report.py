r"""The thesis-vs-ours report: every result table of the thesis (chapters II–VI) with our
plant figures on the same rows, our rows beyond the thesis, and the key figures.

    python scripts/make_report.py [--out docs] [--workers N]

runs every scenario (the batch runner), draws the figures of :data:`FIGURE_SCENARIOS`
and writes ``docs/results.md`` and ``docs/figures/*.png``. Our torques are the largest
|τ| commanded per joint (the thesis prints signed peaks); our obstacle distance is the
smallest link-surface-to-obstacle-surface clearance measured by MuJoCo; our drift is
the largest |Δq| per joint between consecutive revolution starts over the revolutions
after the first (the first includes the settling from the start), in 1e-3 rad (the thesis's table prints "likely 1e-3 rad" units).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

from ..analysis.verdict import assess, failures
from ..resolvers import peers as peer_resolvers
from ..robot import puma560 as P
from .thesis import TABLES
from .batch import run_batch, select
from ..control.trajectory import TrapezoidalCircle
from .plots import PNG_DPI, pyplot, figure_singular_set, figure_velocity_law, plot_run
from .scenarios import SCENARIOS, run_scenario
from .scenarios import get_scenario
from .scenarios.core import check_phenomenon
from .scenarios.expected import allowed_failures

#: Scenarios whose figures the report embeds, when registered, with the figures that show
#: their phenomenon and its fix: the baselines and the main scenario of each chapter.
FIGURE_SCENARIOS = {
    "pinv": ("path.png", "errors.png"),
    "joint_limits_pinv": ("joints.png",), "qp_acceleration_joint_limits": ("joints.png",),
    "payload_pinv": ("torques.png",), "qp_acceleration_payload": ("torques.png",),
    "singularity_pinv": ("path.png", "torques.png"), "singularity_manipulability_gp": ("path.png", "torques.png"),
    "obstacle_pinv": ("path.png", "clearance.png"), "obstacle_pseudo": ("path.png", "clearance.png"),
    # the thesis's figs. 5.6 (Euclidean distance) and 5.8 (pseudo-distance), same internal penalty
    "obstacle_euclidean_line": ("path.png", "torques.png"), "obstacle_pseudo_internal": ("path.png", "torques.png"),
    "drift_pinv": ("revolutions.png",), "drift_integrable_inverse": ("revolutions.png",),
    # chapter II beyond pinv, the torque schemes, the extended-Jacobian breakdowns, the z-level fix
    "transpose": ("errors.png",), "weighted": ("joints.png",), "extended_jacobian_split": ("joints.png",),
    "torque_self_motion_payload": ("torques.png", "joints.png"), "torque_weighted_payload": ("torques.png",),
    "torque_weighted_payload_thesis_geometry": ("torques.png", "joints.png"),
    "singularity_manipulability_ej": ("path.png", "torques.png"), "singularity_trace_ej": ("torques.png",),
    "drift_z_h1": ("revolutions.png",),
}

#: The thesis figure each embedded run answers (the caption under its heading).
FIGURE_CAPTIONS = {
    "pinv": "thesis ch. II, the pseudo-inverse's tracking (figs. 2.x)",
    "transpose": "thesis ch. II, the transpose's larger tracking error",
    "weighted": "thesis ch. II, the weighted inverse (W = A)",
    "extended_jacobian_split": "thesis ch. II, the extended Jacobian (its two N formulas)",
    "torque_self_motion_payload": "thesis fig. 3.9, torque optimisation by self-motion (our geometry, payload at "
                                  "the tool)",
    "torque_weighted_payload": "thesis fig. 3.10, the weighted inverse + self-motion (our geometry, payload at the "
                               "tool)",
    "torque_weighted_payload_thesis_geometry": "thesis fig. 3.10 on the thesis's geometry (payload at its 0.0563 m "
                                               "tool)",
    "singularity_manipulability_ej": "thesis fig. 4.3, the extended Jacobian (manipulability) breaking down",
    "singularity_trace_ej": "thesis fig. 4.7, the extended Jacobian (trace criterion) breaking down",
    "obstacle_euclidean_line": "thesis fig. 5.6, the Euclidean distance",
    "obstacle_pseudo_internal": "thesis fig. 5.8, the pseudo-distance",
    "drift_pinv": "thesis ch. VI, no improvement",
    "drift_z_h1": "thesis fig. 6.1, the improvement at the z level",
}

#: Figures that are not a scenario's run: name → (file, the table they sit beside).
THESIS_FIGURES = {"singular set": ("thesis/singular_set.png", "4.1"),
                  "velocity law": ("thesis/velocity_law.png", "2.1")}
FIGURE_TABLES = {name: table for name, (_, table) in THESIS_FIGURES.items()}
FIGURE_CAPTIONS.update({
    "singular set": "thesis fig. 4.1, the singular set and the avoidability type of each of its points",
    "velocity law": "thesis fig. A.2, the trapezoidal velocity law of the circle's angle (4 s, ramps of 1 s)",
})

#: The planar PUMA's registered geometries: Corke's with the 0.20 m tool, the thesis's own.
PLANAR_ROBOTS = {"puma560_planar": "ours", "puma560_planar_thesis": "thesis"}


#: Notes printed under a table: what its rows leave open, said where the reader sees them.
TABLE_NOTES = {
    "2.1": ["The extended-Jacobian rows (`extended_jacobian_split`, `extended_jacobian_minors`, h = Σqᵢ² as in "
            "the thesis) pass the wrist's −100° stop (the q-limit excursion column); the thesis says nothing "
            "of joint limits for this run. With Liégeois' joint-range criterion h1 instead, the same law on "
            "the same circle keeps every joint inside its range: `drift_extended_jacobian` (four revolutions, "
            "table 6.1's setting) and, on chapter III's circle, `ej_h1_joint_limits`.",
            "The thesis's two rows are identical because its formula 1, N = [adj(J_a) J_b ; −det(J_a) I], is "
            "exactly minus its formula 2 (the signed minors): g changes sign, the extended Jacobian's solution "
            "does not. Ours are [−J_a⁻¹J_b ; I] = minors / Mn3 and the minors: the same manifold g = 0 and, "
            "on it, parallel g-rows; only the g-row feedback sees the scale, and our two rows agree to "
            "about 7 significant digits (docs/thesis.md, ch. II)."],
    "4.1": ["Rows marked “thesis geometry” run `puma560_planar_thesis` (a3 = −0.0203 m, d4 = 0.4331 m, "
            "L = 0.0563 m) on the singularity circle from its own folded-wrist start; unmarked rows run ours "
            "(a3 = +0.0203 m, d4 = 0.4318 m, L = 0.20 m). The thesis's worked singular example is recomputed "
            "on its geometry in docs/thesis.md (ch. IV).",
            "The trace rows: `singularity_trace_thesis_gp` / `_ej` run the thesis's criterion h = 1/tr(JJᵀ); "
            "`singularity_trace_gp` / `_ej` run 1/tr((JJᵀ)⁻¹), which vanishes at the singularities where "
            "the thesis's does not (docs/thesis.md, ch. IV)."],
    "5.1": ["Distance column: the thesis's “minimum robot–obstacle distance” is not defined in its text; "
            "its 90–136 mm exceed every surface clearance here and match neither radius-free quantity "
            "exactly. Ours is MuJoCo's capsule-surface-to-cylinder-surface clearance; in brackets the "
            "centre-to-link-axis distance d (the quantity the thesis's constraint D = D_s² − d² uses) and "
            "d − r (link axis to the cylinder's surface), the likeliest reading of the thesis's figure.",
            "The Euclidean rows run the thesis's distance to each link's supporting line "
            "(`obstacle_euclidean_line`, `_ej`, internal penalty); the point-to-segment distance "
            "(`obstacle_euclidean`, `_ej`) coincides with the pseudo-distance for a disc and is listed with "
            "the methods beyond the thesis. Penalty comparison, pseudo-distance gradient projection: "
            "`obstacle_pseudo_external`, `obstacle_pseudo_internal` (the thesis's), `obstacle_pseudo` "
            "(bounded)."],
    "3.1": ["Geometry and payload placement: rows marked “thesis geometry” run `puma560_planar_thesis` (the "
            "thesis's a3 = −0.0203 m, d4 = 0.4331 m, L = 0.0563 m), rows marked “payload at the wrist” put the "
            "27 kg 2.9 mm from the wrist centre (`payload.offset`, the thesis's ΔA terms); unmarked rows run "
            "ours (Corke's a3 = +0.0203 m, d4 = 0.4318 m, L = 0.20 m, the payload at the tool point). With "
            "either of the thesis's choices the pseudo-inverse no longer saturates the wrist "
            "(`payload_pinv_thesis*`, below); the self-motion torque scheme blows up on every setting; the "
            "weighted scheme keeps the torques and the task on the thesis's geometry with the payload at its "
            "tool (the thesis's finding), but turns the wrist past its stop."],
    "6.1": ["The J# rows `drift_integrable_inverse_thesis*` run the thesis's law as written, q̈ = G(w − J̇q̇), "
            "with each reading of its garbled C; `drift_integrable_inverse` adds the return to the springs' "
            "equilibrium and is exactly cyclic (docs/thesis.md, ch. VI)."],
}


#: Row by row, for the rows of the thesis-completion scenarios: reproduced, reproduced
#: differently (how) or not reproduced (why), from their measured runs.
ROW_VERDICTS = {
    "singularity_trace_thesis_gp": "reproduced: the thesis's 1/tr(JJᵀ) tracks through the singular region "
                                   "(≈ 0.01 mm against its ≈ 1 mm), with less margin to the singular set "
                                   "than the manipulability",
    "singularity_trace_thesis_ej": "reproduced: breaks down, every joint saturated (≈ 38 / 35 mm against "
                                   "49.5 / 47.0 mm)",
    "obstacle_euclidean_line": "reproduced differently: the line distance saturates every joint as in the "
                               "thesis, and costs more task here (15.5 / 20.0 mm against 2.5 / 0.6 mm; the "
                               "thesis's runs are clipped by its torque limiter)",
    "obstacle_euclidean_line_ej": "not reproduced: tracks to 0.006 mm with 69 mm clearance; the line "
                                  "distance is smooth and the internal penalty C², so g = 0 stays smooth",
    "obstacle_pseudo_internal": "reproduced: the thesis's internal penalty with the pseudo-distance tracks "
                                "(0.007 mm) and keeps the safety distance",
    "drift_integrable_inverse_thesis": "not reproduced: with C = 1e-3 diag(0.5, 0.5, 5) the thesis's law "
                                       "does not hold the arm (rad-level drift, limits left, saturation)",
    "drift_integrable_inverse_thesis_c3_50": "not reproduced: with C = 1e-3 diag(0.5, 0.5, 50) the drift "
                                             "is larger still",
    "drift_integrable_inverse_thesis_c2_005": "reproduced: with C = 1e-3 diag(0.5, 0.05, 5) the wrist drifts "
                                              "≈ 0.1 rad a revolution, alternating, recovered at the fourth "
                                              "start (thesis: −100.22 in q3, \"recovered at the next one\")",
}


def obstacle_distances(record, params) -> dict | None:
    """The smallest centre-to-link-axis distance d [mm] and d − r [mm] of a run (None
    without an obstacle): MuJoCo's capsule clearances plus the capsule radius rᵢ and the
    obstacle's radius r, per link and step."""
    obstacle = params.get("obstacle")
    clear = np.asarray(record.clearance, dtype=float)
    if obstacle is None or not np.isfinite(clear).any():
        return None
    axis = clear + np.asarray(P.LINK_RADIUS)[None, :]  # link axis to the cylinder's surface [m]
    d_minus_r = float(np.nanmin(axis)) * 1e3
    return {"center_mm": d_minus_r + obstacle["radius"] * 1e3, "axis_to_surface_mm": d_minus_r}


def _f(v, digits=3) -> str:
    if v is None:
        return "–"
    if isinstance(v, str):
        return v
    return f"{v:.{digits}g}"


def _ours_by_row(docs: dict) -> dict:

    out: dict = {}
    for name, doc in docs.items():
        row = get_scenario(name).thesis_row
        if row is not None:
            out.setdefault(row, []).append(doc)
    return out


def _ours_cells(table: str, doc: dict | None, distances: dict | None = None) -> list[str]:
    if doc is None:
        return ["not implemented yet"] + ["–"] * (4 if table == "6.1" else 6 + (table == "5.1"))
    if "error" in doc:
        return [f"{doc['scenario']}: error"] + ["–"] * (4 if table == "6.1" else 6 + (table == "5.1"))
    m = doc["metrics"]
    name = f"`{doc['scenario']}`" + _setting(doc) + ("" if m["status"] == "ok" else " (diverged)")
    if table == "6.1":
        drift = (m.get("cycle_drift_rad") or [])[1:]  # revolutions after the first (the settling)
        if not drift:
            return [name, "–", "–", "–", "–"]
        worst = [max(abs(r[j]) for r in drift) * 1e3 for j in range(3)]
        return [name, *[_f(w) for w in worst], _f(max(abs(v) for v in drift[-1]) * 1e3)]
    sat = m["tau_saturated_steps"]
    tau = [_f(t, 4) + (" (sat.)" if s else "") for t, s in zip(m["max_abs_tau_nm"], sat)]
    cells = [name, _f(m["max_err_x_mm"]), _f(m["max_err_z_mm"]), *tau]
    if table == "5.1":
        extra = (distances or {}).get(doc["scenario"])
        far = "" if extra is None else (f"; d = {_f(extra['center_mm'], 4)}, d − r = "
                                        f"{_f(extra['axis_to_surface_mm'], 4)}")
        cells.append(f"{_f(m['min_clearance_mm'], 4)} ({m['contact_steps']} contact steps{far})")
    cells.append(_f(m["q_limit_violation_rad"]))
    return cells


def _table(table: str, ours: dict, distances: dict | None = None) -> list[str]:
    spec = TABLES[table]
    if table == "6.1":
        head = ["row (thesis)", "thesis Δq1", "Δq2", "Δq3", "ours: scenario", "max |Δq1|", "|Δq2|", "|Δq3|",
                "last revolution max |Δq|"]
    else:
        head = ["row (thesis)", "thesis e_x", "e_z", "τ1", "τ2", "τ3"]
        head += ["min dist"] if table == "5.1" else []
        head += ["ours: scenario", "e_x [mm]", "e_z [mm]", "max|τ1| [N m]", "max|τ2|", "max|τ3|"]
        head += ["min clearance [mm]"] if table == "5.1" else []
        head += ["q-limit excursion [rad]"]
    head = [h.replace("|", "\\|") for h in head]
    lines = [f"### Table {table}: {spec['title']}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row, th in spec["rows"].items():
        if table == "6.1":
            thesis = [_f(v) for v in th["drift"]]
        else:
            thesis = [_f(th["e_x"]), _f(th["e_z"]), *[_f(t, 5) for t in th["tau"]]]
            thesis += [_f(th.get("min_dist_mm"), 5)] if table == "5.1" else []
        docs = ours.get((table, row)) or [None]
        for doc in docs:
            lines.append("| " + " | ".join([row, *thesis, *_ours_cells(table, doc, distances)]) + " |")
    notes = list(TABLE_NOTES.get(table, []))
    verdicts = [f"- `{name}`: {text}" for name, text in ROW_VERDICTS.items()
                if any(d is not None and d.get("scenario") == name for docs in ours.values() for d in docs)
                and get_scenario(name).thesis_row is not None and get_scenario(name).thesis_row[0] == table]
    if verdicts:
        notes.append("Row by row, for the rows added with the thesis's own choices:\n\n" + "\n".join(verdicts))
    return lines + [""] + [line for note in notes for line in (note, "")]


def _extra(docs: dict) -> list[str]:

    head = ["scenario", "what it shows", "e_x [mm]", "e_z [mm]", "max \\|τ\\| [N m]", "saturated steps",
            "q / q̇ excursion", "min clearance [mm]", "contacts", "phenomenon"]
    lines = ["### Baselines and methods beyond the thesis", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    for name, doc in docs.items():
        s = get_scenario(name)
        if s.thesis_row is not None or "error" in doc or _robot(doc) not in PLANAR_ROBOTS:
            continue
        m = doc["metrics"]
        lines.append("| " + " | ".join([
            f"`{name}`" + _setting(doc), s.summary, _f(m["max_err_x_mm"]), _f(m["max_err_z_mm"]),
            "[" + ", ".join(_f(t, 4) for t in m["max_abs_tau_nm"]) + "]", str(m["tau_saturated_steps"]),
            f"{_f(m['q_limit_violation_rad'])} / {_f(m['qdot_limit_violation_rad_s'])}",
            _f(m["min_clearance_mm"], 4), str(m["contact_steps"]),
            "shown" if doc["phenomenon"]["shown"] else "**not shown**"]) + " |")
    return lines + [""]


def _robot(doc: dict) -> str:
    return doc.get("params", {}).get("robot", "puma560_planar")


def _setting(doc: dict) -> str:
    """The geometry and payload placement of a planar-PUMA row: nothing for ours (Corke's
    a3, d4, L = 0.20 m, payload at the tool point), a mark for the thesis's choices."""
    marks = []
    if _robot(doc) == "puma560_planar_thesis":
        marks.append("thesis geometry")
    if (doc.get("params", {}).get("payload") or {}).get("offset") is not None:
        marks.append("payload at the wrist")
    return f" ({', '.join(marks)})" if marks else ""


def _other_robots(docs: dict) -> list[str]:
    """The thesis's resolvers on other arms and tasks (scenarios/robots.py): position error
    as a norm, orientation error, drift, limits, and the plant's clearance and contacts
    where the run has an obstacle."""
    head = ["scenario", "robot", "task (m)", "what it shows", "max position error [mm]",
            "max orientation error [mrad]", "drift after 1st rev. [rad]", "saturated steps",
            "q excursion [rad]", "min clearance [mm]", "contact steps", "phenomenon"]
    lines = ["### Beyond the planar PUMA: other arms, other tasks", "",
             "Each robot's home posture, a horizontal 10 cm circle through its tool point, the tool's "
             "orientation held (pose) or one tool axis held (position + axis): 1-redundant, the thesis's "
             "setting, on the MuJoCo plant. The obstacle rows: the Panda's 3-D position circle (15 cm, four "
             "degrees of redundancy) with a sphere on the elbow's path; clearance and contacts are the plant's "
             "(MuJoCo's link geoms), the safety distance 40 mm.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, doc in docs.items():
        if "error" in doc or _robot(doc) in PLANAR_ROBOTS:
            continue
        m, p = doc["metrics"], doc["params"]
        m_task = {"planar": 2, "position": 3, "pose": 6, "position_axis": 5}[p["task"]["kind"]]
        obstacle = p.get("obstacle") is not None
        lines.append("| " + " | ".join([
            f"`{name}`", p["robot"], f"{p['task']['kind']} ({m_task})", get_scenario(name).summary,
            _f(m["max_pos_err_mm"]), _f(m["max_orient_err_mrad"]), _f(m["max_cycle_drift_after_first_rad"]),
            str(sum(m["tau_saturated_steps"])), _f(m["q_limit_violation_rad"]),
            _f(m["min_clearance_mm"]) if obstacle else "–", str(m["contact_steps"]) if obstacle else "–",
            "shown" if doc["phenomenon"]["shown"] else "**not shown**"]) + " |")
    return lines + [""]


#: The peers table's scenarios (what each shows) and the project's resolver there: the
#: scenario's own.
PEER_SCENARIOS = {
    "pinv": "nominal circle",
    "qp_velocity_joint_limits": "joint-limit circle",
    "obstacle_pseudo": "obstacle circle",
    "payload_pinv": "27 kg payload",
    "singularity_pinv": "singular circle, folded wrist outside its range",
}
#: The peers and their settings (resolvers/peers.py): each library's own gains, and ours.
PEER_RESOLVERS = ("mink_ik", "pink_ik")
PEER_SETTINGS = ("defaults", "tuned")

#: Under the peers table: why the library defaults fail where they do.
PEER_NOTES = [
    "Peers: mink's and pink's differential IK (`mink_ik`, `pink_ik`, resolvers/peers.py) in the same "
    "1 kHz loop on the same plant: a frame task on the tool with the target moved by dt times the "
    "project's velocity command, DAQP; mink on the plant's MjModel, pink on the controller's Pinocchio "
    "model; the joint ranges, velocity limits, obstacle and safety distance of the scenario. *defaults*: "
    "the libraries' own gains; *tuned*: the joint-limit and collision rates at the task's Kp/Kv = 10 1/s "
    "and no pink backup cost. Their time per solve beside ours is in docs/benchmark.md.",
    "Why the defaults fail: the configuration-limit gains (mink 0.95, pink 0.5 per step, i.e. 950 and "
    "500 1/s at 1 kHz) stop a joint at its range within a step or two, a braking torque beyond the motors "
    "(saturated steps on the joint-limit circle); mink's collision bound divides a displacement by dt "
    "(rate gain/dt²), a hard stop reached at full speed, so the link lands a fraction of a millimetre inside "
    "the safety distance and the computed torque saturates; pink's barrier adds a backup cost "
    "r/‖∂h/∂q‖² ‖Δq‖² that damps the whole task as the barrier's gradient shrinks: the tool leaves the path.",
    "Both peers refuse a start outside their joint ranges (the singular circle's folded wrist): the position "
    "rows then ask more than the velocity rows allow, the QP is infeasible and the library raises "
    "(NoSolutionFound), where the project's QPs relax the task.",
]


def peer_runs(progress=None, scenarios=tuple(PEER_SCENARIOS), overrides=()) -> list[dict]:
    """The peers table's measured runs: for each of ``scenarios`` (default
    :data:`PEER_SCENARIOS`, each run with ``overrides`` too) its own resolver, then each peer with each setting (the scenario's safety distance passed on);
    one dict per run (scenario, resolver, settings, metrics, verdict with the failure kinds
    found on the plant). Empty when the peers are not installed."""
    if peer_resolvers.mink is None or peer_resolvers.pink is None:
        return []
    rows = []
    for name in scenarios:
        scenario = get_scenario(name)
        own = scenario.params.get("resolver_params", {})
        runs = [(scenario.params.get("resolver", "pinv"), "–", list(overrides))]
        for peer in PEER_RESOLVERS:
            for settings in PEER_SETTINGS:
                over = [*overrides, f"resolver={peer}", f"resolver_params.settings={settings}"]
                if "safety_distance" in own:
                    over.append(f"resolver_params.safety_distance={own['safety_distance']}")
                runs.append((peer, settings, over))
        for resolver, settings, over in runs:
            if progress is not None:
                progress.write(f"peers {name} {resolver} {settings}")
            r = run_scenario(name, over)
            shown, text = check_phenomenon(scenario, r.metrics)
            allowed = allowed_failures(name)
            verdict = assess(r.metrics, r.params, shown, text, allowed).verdict
            kinds = [k + (" (expected)" if k in allowed else "") for k in failures(r.metrics, r.params)
                     if k != "diverged"]
            if verdict == "diverged":
                kinds = [r.metrics["status"].replace("|", "/")]
            elif not shown:
                kinds.insert(0, "claim not shown")
            rows.append({"scenario": name, "resolver": resolver, "settings": settings, "metrics": r.metrics,
                         "verdict": verdict + (": " + ", ".join(kinds) if kinds else "")})
    return rows


def _peers_table(rows: list[dict]) -> list[str]:
    """The peers table (:func:`peer_runs`): the project's resolver beside mink and pink."""
    head = ["scenario", "resolver", "settings", "max error [mm]", "q / q̇ excursion", "saturated steps",
            "min clearance [mm]", "contacts", "verdict"]
    lines = ["### Peers: mink and pink in the same loop", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    for row in rows:
        m = row["metrics"]
        lines.append("| " + " | ".join([
            f"`{row['scenario']}` ({PEER_SCENARIOS[row['scenario']]})", f"`{row['resolver']}`", row["settings"],
            _f(m["max_err_mm"]), f"{_f(m['q_limit_violation_rad'])} / {_f(m['qdot_limit_violation_rad_s'])}",
            str(sum(m["tau_saturated_steps"])), _f(m["min_clearance_mm"], 4), str(m["contact_steps"]),
            row["verdict"]]) + " |")
    return lines + [""] + [line for note in PEER_NOTES for line in (note, "")]


def render(docs: dict, figures: dict[str, list[str]], distances: dict | None = None,
           peers: list[dict] | None = None) -> str:
    """The Markdown of the report from the batch documents and figure paths (and, for table
    5.1, each obstacle run's :func:`obstacle_distances` by scenario name; the peers table
    from :func:`peer_runs`, when given)."""
    failed = [n for n, d in docs.items() if "error" in d]
    out = [
        "# Results: the thesis's tables beside ours",
        "",
        "Generated by `python scripts/make_report.py`; do not edit by hand. Every figure of ours is "
        "measured on the MuJoCo plant (tracking error from the tool site, clearance and contacts from "
        "MuJoCo's geometry, torques as commanded). Thesis figures are transcribed from its result tables.",
        "Where our scenario differs from the thesis's (circle, start, tool length, gains are not in the "
        "thesis), the scenario's documentation says how and why (`python scripts/run_scenario.py "
        "--describe NAME`).",
        "",
    ]
    if failed:
        out += [f"**Scenarios that failed to run:** {', '.join(failed)}", ""]
    ours = _ours_by_row(docs)
    placed = set()
    for table in TABLES:
        out += _table(table, ours, distances)
        # the figures of this table's rows, beside it
        here = [n for n in figures if n in SCENARIOS and (get_scenario(n).thesis_row or ("",))[0] == table]
        here += [n for n in figures if FIGURE_TABLES.get(n) == table]
        out += _figure_lines(here, figures, "####")
        placed.update(here)
    out += _extra(docs)
    out += _other_robots(docs)
    if peers:
        out += _peers_table(peers)
    out += _atlases()
    rest = [n for n in figures if n not in placed]
    if rest:
        out += ["## Figures of the baselines", ""] + _figure_lines(rest, figures, "###")
    return "\n".join(out)


#: The committed robustness atlases (docs/atlas/NAME/atlas.md, made by puma-sweep: README).
ATLASES = {"obstacle": "obstacle placement × the avoidance resolvers: where each stays contact-free and "
                       "outside its safety distance with ≤ 0.1 mm tracking",
           "payload": "payload mass 0–60 kg × the payload and torque schemes: the largest mass each tracks "
                      "without saturation, beside the static bound",
           "circle": "circle centre × the chapter II and joint-limit resolvers: where each keeps its joint and "
                     "velocity limits",
           "obstacle_mink": "the obstacle atlas's grid with mink_ik (tuned) in obstacle_pseudo's place",
           "obstacle_pink": "the obstacle atlas's grid with pink_ik (tuned) in obstacle_pseudo's place",
           "circle_mink": "the circle atlas's grid with mink_ik (tuned) in qp_velocity_joint_limits' place",
           "circle_pink": "the circle atlas's grid with pink_ik (tuned) in qp_velocity_joint_limits' place"}


def _atlases() -> list[str]:
    lines = ["### Robustness atlases: where each resolver keeps its promise", ""]
    lines += [f"- [{name}](atlas/{name}/atlas.md): {what}" for name, what in ATLASES.items()]
    return lines + [""]


def _figure_lines(names, figures: dict, level: str) -> list[str]:
    out = []
    for name in names:
        caption = FIGURE_CAPTIONS.get(name)
        title = f"`{name}`" if name in SCENARIOS else name
        out += [f"{level} {title}", ""] + ([f"*Answers {caption}.*", ""] if caption else []) + \
            [f"![{name} {Path(p).stem}]({p})" for p in figures[name]] + [""]
    return out


class _Lines:
    """A progress stream for the batch runner's updates: each update on a line of its own,
    with the seconds elapsed since the report started (a log shows every step)."""

    def __init__(self, stream, start: float):
        self.stream, self.start = stream, start

    def write(self, text: str) -> None:
        text = text.strip("\r\n").rstrip()
        if text:
            self.stream.write(f"{text}  ({time.perf_counter() - self.start:.0f} s)\n")

    def flush(self) -> None:
        self.stream.flush()


def _thesis_figures(out_dir: Path) -> dict[str, list[str]]:
    """Draw :data:`THESIS_FIGURES` under ``out_dir/figures``; name → [path relative to out_dir]."""
    plt = pyplot()
    sp = get_scenario("singularity_pinv").params
    runs = [(label, color, run_scenario(name).record) for name, label, color in
            (("singularity_pinv", "pinv", "tab:red"), ("singularity_manipulability_gp", "gradient projection of w",
                                                         "tab:green"))]
    made = {"singular set": figure_singular_set(plt, (sp["trajectory.center"], sp["trajectory.radius"]), runs),
            "velocity law": figure_velocity_law(TrapezoidalCircle((0.0, 0.0), 0.1), plt)}
    out = {}
    for name, fig in made.items():
        path = out_dir / "figures" / THESIS_FIGURES[name][0]
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=PNG_DPI)
        plt.close(fig)
        out[name] = [str(path.relative_to(out_dir))]
    return out


def make_report(out_dir: Path = Path("docs"), workers=None, progress=sys.stderr) -> Path:
    """Run every scenario, draw the key figures, write ``out_dir/results.md``; one line per
    scenario on ``progress`` (k/N and the seconds elapsed; None: quiet)."""

    start = time.perf_counter()
    lines = None if progress is None else _Lines(progress, start)
    names = select()
    if lines is not None:
        lines.write(f"report: {len(names)} scenarios in {workers or os.cpu_count() or 1} processes")
    docs = run_batch(names, workers, lines)
    distances = {}
    for name in SCENARIOS.names():  # table 5.1's distance column in the thesis's quantities
        s = get_scenario(name)
        if s.thesis_row is not None and s.thesis_row[0] == "5.1":
            r = run_scenario(name)
            distances[name] = obstacle_distances(r.record, r.params)
    peers = peer_runs(lines)
    fig_dir = out_dir / "figures"
    figures = {}
    drawn = [name for name in FIGURE_SCENARIOS if name in SCENARIOS]
    for i, name in enumerate(drawn, 1):
        wanted = FIGURE_SCENARIOS[name]
        if lines is not None:
            lines.write(f"figures {i}/{len(drawn)} {name}")
        r = run_scenario(name)
        (fig_dir / name).mkdir(parents=True, exist_ok=True)
        keep = []
        for p in plot_run(r.record, r.params, fig_dir / name, scenario=name):
            if p.name in wanted:
                keep.append(str(p.relative_to(out_dir)))
            else:
                p.unlink()  # the report embeds the telling figures; the CLI draws them all
        figures[name] = sorted(keep, key=lambda f: wanted.index(Path(f).name))
    figures.update(_thesis_figures(out_dir))
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "results.md"
    path.write_text(render(docs, figures, distances, peers) + "\n")
    return path
