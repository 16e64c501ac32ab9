"""Beyond the planar PUMA: the thesis's resolvers on the arms labs use, on the MuJoCo plant.

The most common arms are 1-redundant for the most common tasks, the thesis's own setting:
a 7-joint arm tracking a 6-D pose (the Panda), a 6-joint arm tracking its tool position and
the direction of its tool axis (5-D: the UR5, the full PUMA 560). Every run starts at the
robot's home posture (its registered ``home``), draws a horizontal circle through the tool
point there (centre null: the circle passes through it) and holds the tool's orientation
of that posture (``task.reference``). Gains are the project's (ωn = 20 rad/s, critically
damped), on the position and orientation coordinates alike (the orientation coordinates
are angles to first order: robot.task).

The ``panda_position_obstacle_*`` runs put a sphere in the way of the Panda's elbow on a
3-D position circle (four degrees of redundancy); the controller measures it on the
plant's own link geoms through the collision model (numerics/collision.py).
"""

from __future__ import annotations

from ...criteria.obstacle_penalty import SAFETY_DISTANCE
from .core import Scenario, register_scenario

#: The Panda pose circle: 10 cm radius, horizontal, 4 s per revolution, through the TCP at
#: the ready pose (0.31 m in front of the base, 0.59 m up): well inside the workspace and
#: the joint ranges (the ready pose is Franka's own default).
PANDA_POSE = {"robot": "panda", "task.kind": "pose", "trajectory.radius": 0.1}
#: The UR5's 5-D circle: 10 cm radius, horizontal, through the tool point at its home, the
#: tool's x axis held. Not its z axis: the last joint turns the tool about z, so with z held
#: the redundancy would be that joint alone (J independent of it, every criterion's
#: gradient along it zero); with x held the self-motion moves the whole arm.
UR5_AXIS = {"robot": "ur5", "task.kind": "position_axis", "task.axis": "x", "trajectory.radius": 0.1}
#: The full PUMA 560's 5-D circle: as the UR5's (tool x axis held, for the same reason).
PUMA_AXIS = {"robot": "puma560", "task.kind": "position_axis", "task.axis": "x", "trajectory.radius": 0.1}

#: The acceptance of a pose run tracked exactly: position error ≤ 0.05 mm.
_TRACKED = ("max_pos_err_mm", "<=", 0.05)
#: The cyclic schemes: drift ≤ 1e-9 rad per revolution after the first.
_CYCLIC = ("max_cycle_drift_after_first_rad", "<=", 1e-9)
_FOUR = {"trajectory.revolutions": 4}
#: The Panda's inertia-scaled compliance for the integrable inverse [rad/(N m)]: the
#: thesis's rule for the PUMA (wrist joints ten times softer than the arm's), 1e-3 for the
#: four arm joints and 1e-2 for the three wrist joints.
PANDA_COMPLIANCE = [1e-3, 1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2]


def _on(setting: dict, default_key=None):
    """A registrar of scenarios sharing ``setting`` (their own params added to it)."""
    def register(name, summary, doc, params, key=default_key):
        register_scenario(Scenario(name, summary, doc, {**setting, **params}, key))

    return register


_panda = _on(PANDA_POSE)


_panda("panda_pose_pinv", "Panda, 6-D pose circle: the pseudo-inverse (1-redundant)",
       "The Panda (7 joints) tracking a 6-D pose: the tool point on a horizontal 10 cm circle through the "
       "ready pose's TCP, its orientation held at the ready pose's. One degree of redundancy, as the "
       "thesis's planar PUMA. The pseudo-inverse tracks it on the plant; the self-motion it leaves is free "
       "(not cyclic). Key metric: the largest position error ≤ 0.05 mm.",
       {"resolver": "pinv"}, _TRACKED)
_panda("panda_pose_weighted", "Panda, 6-D pose circle: the inertia-weighted inverse",
       "The pose circle under the dynamically consistent inverse W = M (Khatib): the kinetic-energy-least "
       "acceleration for the task. Key metric: the largest position error ≤ 0.05 mm.",
       {"resolver": "weighted"}, _TRACKED)
_panda("panda_pose_extended_jacobian", "Panda, 6-D pose circle: the extended Jacobian (null vector by minors)",
       "The extended Jacobian (Baillieul 1985) on the Panda's pose task: n = m + 1 = 7, the null vector "
       "is the generalized cross product of the 6 × 7 Jacobian (its signed 6 × 6 minors), and the added "
       "row holds g = nᵀ∇h = 0 for h the squared joint-position norm, making q a function of the pose. "
       "Key metric: the largest position error ≤ 0.05 mm.",
       {"resolver": "extended_jacobian_minors"}, _TRACKED)
_panda("panda_pose_extended_jacobian_manipulability",
       "Panda, 6-D pose circle: the extended Jacobian holding the manipulability stationary",
       "The extended Jacobian (Baillieul 1985) with the thesis's singularity criterion h = √det(JJᵀ) "
       "(Yoshikawa) on the Panda's pose task: the added row holds g = nᵀ∇h = 0, so it needs the Hessian of "
       "the seven 6 × 6 minors of J and its rate along q̇, from the cofactors of each minor (the "
       "determinant's second and third derivatives by deleted rows and columns, "
       "criteria/singularity_measures.py). The run starts at the point of g = 0 nearest the ready pose. "
       "Key metric: the largest position error ≤ 0.05 mm.",
       {"resolver": "extended_jacobian_minors", "resolver_params.criterion": "manipulability"}, _TRACKED)
_panda("panda_pose_integrable_inverse", "Panda, 6-D pose circle: the integrable inverse of a joint compliance",
       "The integrable inverse (Mussa-Ivaldi & Hogan 1991) on the Panda's pose task, with the compliance "
       "of PANDA_COMPLIANCE, the springs relaxed at the start. Key metric: the largest position error "
       "≤ 0.05 mm.",
       {"resolver": "integrable_inverse", "resolver_params.compliance": PANDA_COMPLIANCE}, _TRACKED)
_panda("panda_pose_qp", "Panda, 6-D pose circle: the acceleration QP with torque and joint limits",
       "The acceleration-level QP (task as equality, viability joint bounds, torque box) on the Panda's "
       "pose task. Key metric: no commanded torque beyond its limit.",
       {"resolver": "qp_acceleration"}, ("tau_saturated_steps", "<=", 0))
_panda("panda_pose_drift_extended_jacobian", "Panda, 4 pose circles: the extended Jacobian is cyclic",
       "Four revolutions of the pose circle under the extended Jacobian: q is a function of the pose, so "
       "every revolution ends where it started. Key metric: drift ≤ 1e-9 rad per revolution after the "
       "first (the first carries the end-of-revolution lag).",
       {"resolver": "extended_jacobian_minors", **_FOUR}, _CYCLIC)
_panda("panda_pose_drift_integrable_inverse", "Panda, 4 pose circles: the integrable inverse is cyclic",
       "Four revolutions of the pose circle under the integrable inverse. Key metric: drift ≤ 1e-9 rad "
       "per revolution after the first.",
       {"resolver": "integrable_inverse", "resolver_params.compliance": PANDA_COMPLIANCE, **_FOUR}, _CYCLIC)
_panda("panda_pose_drift_pinv", "Panda, 4 pose circles: the pseudo-inverse drifts",
       "Four revolutions under the pseudo-inverse: its velocity-level self-motion is not integrable, so "
       "the posture moves from revolution to revolution (the thesis's ch. VI, on a 7-joint arm). Key "
       "metric: drift after the first revolution > 1e-6 rad.",
       {"resolver": "pinv", **_FOUR}, ("max_cycle_drift_after_first_rad", ">", 1e-6))


_ur5 = _on(UR5_AXIS)


_ur5("ur5_position_axis_pinv", "UR5, 5-D position + tool axis circle: the pseudo-inverse",
     "The UR5 (6 joints) tracking its tool point on a horizontal 10 cm circle with the tool's x axis held "
     "at its home direction, free to spin about it: 5-D, one degree of redundancy. Key metric: the "
     "largest position error ≤ 0.05 mm.",
     {"resolver": "pinv"}, _TRACKED)
_ur5("ur5_position_axis_extended_jacobian", "UR5, 5-D circle: the extended Jacobian",
     "The extended Jacobian on the UR5's 5-D task (null vector by the signed 5 × 5 minors, h the squared "
     "joint-position norm). Key metric: the largest position error ≤ 0.05 mm.",
     {"resolver": "extended_jacobian_minors"}, _TRACKED)
_ur5("ur5_position_axis_qp", "UR5, 5-D circle: the acceleration QP with torque and joint limits",
     "The acceleration QP on the UR5's 5-D task, with its joint and torque limits. Key metric: no "
     "joint-limit excursion.",
     {"resolver": "qp_acceleration"}, ("q_limit_violation_rad", "<=", 0.0))


_puma = _on(PUMA_AXIS)


_puma("puma560_position_axis_pinv", "Full PUMA 560, 5-D circle: the pseudo-inverse",
      "The full 6-joint PUMA 560 (the same Corke & Armstrong-Hélouvry parameters as the planar arm) on the "
      "5-D task: tool point on a horizontal 10 cm circle, the tool's x axis held. Key metric: the largest position "
      "error ≤ 0.05 mm.",
      {"resolver": "pinv"}, _TRACKED)
_puma("puma560_position_axis_joint_limits", "Full PUMA 560, 5-D circle: gradient projection of the thesis's h1",
      "The 5-D task with the self-motion driven by the thesis's joint-limit criterion h1 (Liégeois' "
      "mid-range), velocity-level gradient projection. Key metric: no joint-limit excursion.",
      {"resolver": "gradient_projection"}, ("q_limit_violation_rad", "<=", 0.0))
_puma("puma560_position_axis_manipulability", "Full PUMA 560, 5-D circle: gradient projection of the manipulability",
      "The 5-D task with the self-motion climbing the manipulability √det(JJᵀ) (Yoshikawa), the thesis's "
      "singularity criterion of ch. IV. Key metric: the largest position error ≤ 0.05 mm.",
      {"resolver": "pinv_manipulability"}, _TRACKED)


#: The Panda's obstacle circle: the 3-D position of the TCP (m = 3, four degrees of
#: redundancy) on a horizontal 15 cm circle through the ready pose's TCP, so that the
#: elbow sweeps some 25 cm (from (−0.17, 0, 0.62) to (−0.30, −0.10, 0.42) m at half-way
#: under the pseudo-inverse) while the tool stays in front of the base.
#: The sphere (radius 5 cm) sits behind and below the elbow's start, on the path the elbow
#: takes under the pseudo-inverse and under the damped minimum-norm motion alike (the
#: link4 geom, the elbow, would go 63 mm and 19 mm into it): 144 mm of clearance at the
#: start, more than the safety distance and the penalties' band (80 mm), and 0.3 m behind
#: the tool's circle, so only the arm's links can meet it.
PANDA_OBSTACLE = {"robot": "panda", "task.kind": "position", "trajectory.radius": 0.15,
                  "obstacle": {"center": [-0.33, -0.14, 0.38], "radius": 0.05}}
#: The avoiders' claim: the plant's minimum clearance at or above the safety distance
#: (and, beyond the key metric, no contact and tracking within 0.1 mm: tests/test_collision.py).
_KEEPS_DS = ("min_clearance_mm", ">=", SAFETY_DISTANCE * 1e3)


_obstacle = _on(PANDA_OBSTACLE, _KEEPS_DS)


_obstacle("panda_position_obstacle_pinv", "Panda, 3-D circle, a sphere at the elbow: the pseudo-inverse hits it",
          "The Panda's TCP on a horizontal 15 cm circle (3-D position, four degrees of redundancy) with a 5 cm "
          "sphere on the elbow's path (PANDA_OBSTACLE). The pseudo-inverse ignores it: the elbow meets the "
          "sphere and the contact pushes the tool off the path. Key metric: contact steps > 0.",
          {"resolver": "pinv"}, ("contact_steps", ">", 0))
_obstacle("panda_position_obstacle_gradient_projection",
          "Panda, 3-D circle, a sphere at the elbow: gradient projection of the bounded penalty",
          "Gradient projection (Liégeois 1977) of the bounded external penalty on every link geom's clearance, "
          "measured by the collision model on the plant's own geoms (D = 1 − ((c + r)/(d_s + r))², the planar "
          "arm's euclidean_segment constraint written on the clearance). Key metric: the plant's minimum "
          "clearance ≥ the 40 mm safety distance.",
          {"resolver": "obstacle_gradient_projection", "resolver_params.distance": "euclidean_segment"})
_obstacle("panda_position_obstacle_task_priority",
          "Panda, 3-D circle, a sphere at the elbow: task priority with the escape velocity",
          "Task priority (Nakamura 1987) with the critical point's escape velocity (Maciejewski & Klein 1985), "
          "the critical point the nearest witness point of the link geoms, its clearance's rate and curvature "
          "from the collision model. Key metric: the plant's minimum clearance ≥ the 40 mm safety distance.",
          {"resolver": "obstacle_task_priority"})
_obstacle("panda_position_obstacle_damper_qp",
          "Panda, 3-D circle, a sphere at the elbow: the velocity damper in the acceleration QP",
          "The acceleration QP with the velocity damper (Faverjon & Tournassoud 1987) on every link geom's "
          "clearance from the collision model, with the joint and torque limits. Key metric: the plant's "
          "minimum clearance ≥ the 40 mm safety distance.",
          {"resolver": "obstacle_damper_qp"})


#: The Panda's pose circle (PANDA_POSE, one degree of redundancy) with PANDA_OBSTACLE's
#: sphere: the elbow's path under the pseudo-inverse crosses it here too.
PANDA_POSE_OBSTACLE = {**PANDA_POSE, "obstacle": PANDA_OBSTACLE["obstacle"]}
#: The capsule model of the Panda for a criterion with Hessians [m]: one capsule per joint
#: along the segment from its origin to the next joint's (the last to the TCP), all of
#: radius 0.08 m, about the half-width of the Panda's link shells around those segments.
PANDA_CAPSULES = [0.08] * 7

_pose_obstacle = _on(PANDA_POSE_OBSTACLE, _KEEPS_DS)

_pose_obstacle("panda_pose_obstacle_pinv", "Panda, 6-D pose circle, a sphere at the elbow: the pseudo-inverse hits it",
               "The Panda's pose circle (PANDA_POSE) with the 5 cm sphere of PANDA_OBSTACLE on the elbow's path. "
               "The pseudo-inverse ignores it: the elbow meets the sphere. Key metric: contact steps > 0.",
               {"resolver": "pinv"}, ("contact_steps", ">", 0))
_pose_obstacle("panda_pose_obstacle_extended_jacobian",
               "Panda, 6-D pose circle, a sphere at the elbow: the extended Jacobian of the anti-collision criterion",
               "The extended Jacobian (null vector by the signed 6 × 6 minors) holding the optimality of the thesis's "
               "anti-collision criterion (ch. V: the posture term plus a penalty of the pseudo-distance) along the "
               "self-motion. The penalty is the bounded external one, which acts only within its band about the "
               "safety distance: away from the sphere g = 0 is the posture's optimum, so the run starts at the "
               "ready pose itself (with the internal penalty, which acts at every distance, the nearest point of "
               "g = 0 is 73° away in joint 1 and the self-motion leaves joint 1's velocity limit by 0.9 rad/s). "
               "The criterion's Hessian and its rate are not given by the collision model's distances, so the "
               "controller measures the links as capsules (PANDA_CAPSULES, resolver_params.robot null); the plant "
               "measures the clearance on the link meshes. Key metric: the plant's minimum clearance ≥ the 40 mm "
               "safety distance.",
               {"resolver": "obstacle_extended_jacobian", "resolver_params.robot": None,
                "resolver_params.link_radius": PANDA_CAPSULES, "resolver_params.penalty": "bounded_external"})
