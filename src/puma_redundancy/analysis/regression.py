r"""Regression of scenario metrics against committed baselines (``tests/baselines/``).

A baseline holds a scenario's resolved parameters and the metrics in :data:`TOLERANCES`.
:func:`compare` lists every metric that moved past its tolerance; wall times are never
compared. The tolerances are wide enough for floating-point differences between
machines (the runs themselves are deterministic) and tight enough that a real change in
behaviour — a resolver, a gain, the model — shows:

* tracking errors [mm] and torques [N m]: 5 % of the baseline + a floor (1e-4 mm, 0.01 N m);
  the commanded-torque peak of a joint whose command exceeds its limit in both runs
  (``tau_saturated_steps`` > 0) is not compared, its saturated steps are: the plant applies
  the limit, and the height of a peak beyond it is set by how near one sample falls to a
  singular point of the law, which round-off moves (the same code gives 24121 N m on one
  machine and 16507 N m on another in ``drift_integrable_inverse_thesis_c3_50``, all its
  other metrics within their tolerances);
* limit violations [rad, rad/s] and drift [rad]: 5 % + 1e-6 (1e-7 for drift);
* step counts (saturation, contacts, relaxed-task steps): 5 % of the baseline or 2 steps;
* clearance [mm]: 0.5 mm.

Regenerate baselines deliberately with ``python scripts/run_batch.py --update-baselines
[PATTERN ...]`` after a change that is meant to move the figures, and say why in the commit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

BASELINE_DIR = Path(__file__).resolve().parents[3] / "tests" / "baselines"

#: metric → (relative tolerance, absolute floor); ``"steps"`` marks step counts.
TOLERANCES: dict[str, tuple] = {
    "max_err_x_mm": (0.05, 1e-4),
    "max_err_z_mm": (0.05, 1e-4),
    "rms_err_mm": (0.05, 1e-4),
    "max_abs_tau_nm": (0.05, 0.01),
    "q_limit_violation_rad": (0.05, 1e-6),
    "qdot_limit_violation_rad_s": (0.05, 1e-6),
    "cycle_drift_rad": (0.05, 1e-7),
    "tau_saturated_steps": ("steps", 2),
    "contact_steps": ("steps", 2),
    "min_clearance_mm": (0.0, 0.5),
    "steps": ("steps", 0),
}


def baseline_of(doc: dict) -> dict:
    """The baseline record of a scenario's JSON document."""
    m = doc["metrics"]
    return {"scenario": doc["scenario"], "params": doc["params"], "status": m["status"],
            "metrics": {k: m.get(k) for k in TOLERANCES}}


def baseline_path(name: str, directory: Path = BASELINE_DIR) -> Path:
    return directory / f"{name}.json"


def load_baseline(name: str, directory: Path = BASELINE_DIR) -> dict | None:
    p = baseline_path(name, directory)
    return json.loads(p.read_text()) if p.exists() else None


def write_baseline(doc: dict, directory: Path = BASELINE_DIR) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    p = baseline_path(doc["scenario"], directory)
    p.write_text(json.dumps(baseline_of(doc), indent=2, allow_nan=False) + "\n")
    return p


def _moved(metric: str, base, new, skip=None) -> str | None:
    """Why ``metric`` moved from ``base`` to ``new`` past its tolerance, or None; entries
    where ``skip`` (a mask of the metric's shape) is set are not compared."""
    if base is None or new is None:
        return None if base is None and new is None else f"{metric}: {base} -> {new}"
    b, n = np.asarray(base, dtype=float), np.asarray(new, dtype=float)
    if b.shape != n.shape:
        return f"{metric}: shape {b.shape} -> {n.shape}"
    rel, floor = TOLERANCES[metric]
    if rel == "steps":
        tol = np.maximum(0.05 * np.abs(b), floor)
    else:
        tol = rel * np.abs(b) + floor
    bad = np.abs(n - b) > tol
    if skip is not None:
        bad &= ~skip
    if np.any(bad):
        return f"{metric}: {base} -> {new} (tolerance {np.round(tol, 8).tolist()})"
    return None


#: Relative tolerance of a float parameter between a baseline and a run: some parameters
#: are computed (the start configuration a resolver projects onto its manifold, e.g. the
#: extended Jacobian's g = 0, found by a Newton iteration), and a change of round-off in
#: that code moves them by ≈ 1e-15 relative; a deliberate change of a parameter moves it by
#: far more than this.
PARAM_RTOL = 1e-9


def same_params(a, b) -> bool:
    """Equal parameter trees, floats equal within :data:`PARAM_RTOL` (other leaves exactly)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same_params(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same_params(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        if isinstance(a, bool) or isinstance(b, bool) or not all(isinstance(v, (int, float)) for v in (a, b)):
            return False
        return abs(a - b) <= PARAM_RTOL * max(abs(a), abs(b), 1e-300) or a == b
    return a == b


def _saturated_in_both(base: dict, new: dict):
    """Per joint, whether the command exceeds its limit in both runs (None where a run has
    no count or the two differ in length)."""
    a, b = base.get("tau_saturated_steps"), new.get("tau_saturated_steps")
    if a is None or b is None or len(a) != len(b):
        return None
    return (np.asarray(a) > 0) & (np.asarray(b) > 0)


def compare(baseline: dict, doc: dict) -> list[str]:
    """What moved past its tolerance between ``baseline`` and a new document (empty: none)."""
    if not same_params(baseline["params"], doc["params"]):
        return ["the scenario's parameters changed since its baseline; if that is meant, regenerate it: "
                f"python scripts/run_batch.py --update-baselines {doc['scenario']}"]
    problems = []
    if baseline["status"] != doc["metrics"]["status"]:
        problems.append(f"status: {baseline['status']!r} -> {doc['metrics']['status']!r}")
    skip = {"max_abs_tau_nm": _saturated_in_both(baseline["metrics"], doc["metrics"])}
    for metric in TOLERANCES:
        why = _moved(metric, baseline["metrics"].get(metric), doc["metrics"].get(metric), skip.get(metric))
        if why:
            problems.append(why)
    return problems
