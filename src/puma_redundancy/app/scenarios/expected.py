"""The failures each scenario shows or tolerates on purpose (beyond its key metric), and why.

A run's verdict (:mod:`puma_redundancy.analysis.verdict`) counts every failure it finds
against its scenario's claim except these. Scenarios not named here claim a clean run:
tracking within 1 mm, no saturation, every joint in range, no contact, the safety distance
kept.
"""

from __future__ import annotations

from ...analysis.verdict import KINDS

_SINGULAR_START = ("the folded-wrist singular region lies outside q3's range (q3 ≈ 183° > 100°), so "
                   "these runs start and stay outside it by design")
_EJ_STOP = "the extended Jacobian's law has no joint-limit term: on the nominal circle it passes the wrist's stop"
_TORQUE = "the local torque optimisation goes unstable on the plant: its point"
_FREE_SELF_MOTION = ("the thesis's J#-level law leaves the self-motion free: the arm drifts off the springs' "
                     "equilibrium, and how far decides which limits it meets")

#: scenario → (failure kinds it shows or tolerates, why).
EXPECTED_FAILURES: dict[str, tuple[tuple[str, ...], str]] = {
    "joint_limits_pinv": (("left_limits",), "the phenomenon: the pseudo-inverse drives q3 and q̇3 out of range"),
    "payload_pinv": (("saturated", "lost_task"), "the phenomenon: the payload saturates τ3, costing ≈ 3 mm"),
    "singularity_pinv": (("saturated", "lost_task", "left_limits"),
                         "the phenomenon: torques blow up at the singularity; " + _SINGULAR_START),
    "obstacle_pinv": (("contact", "lost_task"), "the phenomenon: the links hit the cylinder, which pushes the tool"),
    "transpose": (("lost_task",), "the Jacobian transpose is not exact: ≈ 18 mm off, the point of its row"),
    "transpose_self_motion": (("lost_task",), "the Jacobian transpose is not exact: ≈ 18 mm off"),
    "extended_jacobian_minors": (("left_limits",), _EJ_STOP),
    "extended_jacobian_split": (("left_limits",), _EJ_STOP),
    "qp_acceleration_infeasible": (("lost_task",), "the limits make the circle infeasible: the QP relaxes the task"),
    "singularity_dls": (("lost_task", "left_limits"),
                        "damped least squares gives up the task near the singularity; " + _SINGULAR_START),
    "singularity_manipulability_ej": (("saturated", "lost_task", "left_limits"),
                                      "the extended Jacobian breaks down near the singularity; " + _SINGULAR_START),
    "singularity_trace_ej": (("saturated", "lost_task", "left_limits"),
                             "the extended Jacobian breaks down near the singularity; " + _SINGULAR_START),
    "singularity_manipulability_gp": (("left_limits",), _SINGULAR_START),
    "singularity_minors_gp": (("left_limits",), _SINGULAR_START),
    "singularity_minors_ej": (("left_limits",), _SINGULAR_START),
    "singularity_trace_gp": (("left_limits",), _SINGULAR_START),
    "singularity_trace_thesis_gp": (("left_limits",), _SINGULAR_START),
    "singularity_trace_thesis_ej": (("saturated", "lost_task", "left_limits"),
                                    "the extended Jacobian breaks down near the singularity; " + _SINGULAR_START),
    "obstacle_euclidean_line": (("saturated", "lost_task", "left_limits"),
                                "the thesis's finding: its Euclidean distance to the links' lines saturates the "
                                "torques, which costs the task and throws the joints past their speed limits "
                                "(2.6 rad/s over)"),
    "panda_position_obstacle_pinv": (("contact", "lost_task", "left_limits"),
                                     "the phenomenon: the elbow hits the sphere, whose contact pushes the tool; the "
                                     "pseudo-inverse's free self-motion also leaves the joint ranges"),
    "panda_pose_obstacle_pinv": (("contact", "lost_task"),
                                 "the phenomenon: the elbow hits the sphere, whose contact pushes the tool off the "
                                 "pose circle (1.7 mm)"),
    "obstacle_pseudo_internal": (("left_limits",),
                                 "the internal penalty's steep rise as the links near the safety circle turns the "
                                 "self-motion hard: q̇ passes its 2 rad/s limit by 0.13 rad/s (gradient projection "
                                 "has no velocity-limit term)"),
    "obstacle_pseudo_external": (("inside_safety",),
                                 "the phenomenon: the external penalty acts only inside the safety circle"),
    "drift_integrable_inverse_thesis": (("saturated", "lost_task", "left_limits"), _FREE_SELF_MOTION),
    "drift_integrable_inverse_thesis_c3_50": (("saturated", "lost_task", "left_limits"), _FREE_SELF_MOTION),
    "drift_integrable_inverse_thesis_c2_005": (("left_limits",), _FREE_SELF_MOTION),
    "torque_self_motion_payload": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "torque_self_motion_payload_long": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "torque_weighted_payload": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "torque_weighted_payload_long": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "torque_self_motion_payload_thesis_placement": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "torque_weighted_payload_thesis_placement": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "torque_self_motion_payload_thesis_geometry": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "torque_weighted_payload_thesis_geometry": (("left_limits",), "the local torque optimum turns the wrist past "
                                                "its stop (it has no term that keeps q in range)"),
    "torque_self_motion_payload_thesis": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "torque_weighted_payload_thesis": (("saturated", "lost_task", "left_limits"), _TORQUE),
    "singularity_pinv_thesis_geometry": (("saturated", "lost_task", "left_limits"),
                                         "the phenomenon: torques blow up near the singularity; " + _SINGULAR_START),
    "singularity_manipulability_gp_thesis_geometry": (("left_limits",), _SINGULAR_START),
}

for _name, (_kinds, _) in EXPECTED_FAILURES.items():
    assert set(_kinds) <= set(KINDS), f"{_name}: unknown failure kinds {set(_kinds) - set(KINDS)}"


def allowed_failures(name: str) -> tuple[str, ...]:
    """The failure kinds scenario ``name`` shows or tolerates on purpose (none by default)."""
    return EXPECTED_FAILURES.get(name, ((), ""))[0]
