r"""A run's verdict: did it finish, and does its scenario's claim hold?

Every run is checked for the ways a run can fail on the plant, whatever its scenario:

* ``diverged``: the run stopped early (its ``status``);
* ``lost_task``: the tool left the path by more than :data:`LOST_TASK_MM`;
* ``saturated``: a torque command was clipped at the actuator limit on some step;
* ``left_limits``: a joint left its position or velocity range;
* ``contact``: MuJoCo reported a link touching the obstacle;
* ``inside_safety``: a link came closer to the obstacle than the resolver's safety
  distance.

A scenario's claim holds when its key metric shows what it claims and every failure found
is one the scenario shows or tolerates on purpose (its ``allowed`` kinds, e.g. the
pseudo-inverse's contact in ``obstacle_pinv``).
"""

from __future__ import annotations

from dataclasses import dataclass

#: Tracking error [mm] above which a run has lost its task: 20 times the worst error of the
#: resolvers that track (≤ 0.05 mm on the plant), half the thesis's 1.7–1.9 mm.
LOST_TASK_MM = 1.0

KINDS = ("diverged", "lost_task", "saturated", "left_limits", "contact", "inside_safety")


@dataclass(frozen=True)
class Verdict:
    """``verdict`` ("claim holds", "claim does not hold" or "diverged"), ``reasons`` (one
    line per failure found, "(expected)" where the scenario allows it) and ``exit_code``
    (0 where the claim holds, 1 otherwise)."""

    verdict: str
    reasons: tuple[str, ...]
    exit_code: int


def failures(metrics: dict, params: dict) -> dict[str, str]:
    """kind → one line for each failure of :data:`KINDS` the run's metrics show."""
    m = metrics
    found = {}
    if m["status"] != "ok":
        found["diverged"] = m["status"]
    err = m.get("max_err_mm")
    if err is None or err > LOST_TASK_MM:
        found["lost_task"] = (f"lost the task: max tracking error {err:.3g} mm > {LOST_TASK_MM:g} mm"
                              if err is not None else "lost the task: no finite tracking error")
    sat = m.get("tau_saturated_steps") or []
    if any(s > 0 for s in sat):
        found["saturated"] = f"saturated: torque clipped on {list(sat)} steps of {m['steps']} (per joint)"
    q_out, dq_out = m.get("q_limit_violation_rad") or 0.0, m.get("qdot_limit_violation_rad_s") or 0.0
    if q_out > 0 or dq_out > 0:
        found["left_limits"] = (f"left its joint limits: by up to {q_out:.3g} rad in position, "
                                f"{dq_out:.3g} rad/s in velocity")
    if (m.get("contact_steps") or 0) > 0:
        found["contact"] = f"touched the obstacle on {m['contact_steps']} steps (MuJoCo contacts)"
    ds = (params.get("resolver_params") or {}).get("safety_distance")
    clear = m.get("min_clearance_mm")
    if isinstance(ds, (int, float)) and clear is not None and clear < 1e3 * ds:
        found["inside_safety"] = (f"came within {clear:.1f} mm of the obstacle, inside its "
                                  f"{1e3 * ds:g} mm safety distance")
    return found


def assess(metrics: dict, params: dict, claim_shown: bool, claim_text: str, allowed=()) -> Verdict:
    """The verdict of a run whose scenario's key metric is ``claim_shown`` (described by
    ``claim_text``) and which shows or tolerates the failure kinds ``allowed``."""
    found = failures(metrics, params)
    reasons = [f"{text} (expected)" if kind in allowed else text for kind, text in found.items()]
    if "diverged" in found:
        return Verdict("diverged", tuple(reasons), 1)
    holds = claim_shown and all(kind in allowed for kind in found)
    if not claim_shown:
        reasons.insert(0, f"claim not shown: {claim_text}")
    return Verdict("claim holds" if holds else "claim does not hold", tuple(reasons), 0 if holds else 1)
