r"""Published PUMA 560 parameters and the planar sub-chain built from them.

Source: P. Corke and B. Armstrong-Hélouvry, "A search for consensus among model
parameters reported for the PUMA 560 robot", ICRA 1994 (standard DH, link masses,
centres of mass, inertias, motor inertias and gear ratios). Torque limits are the
thesis's (joints 2, 3, 5).

Convention of this project (the thesis's, annex A): joints 1, 4 and 6 are locked at 0;
the active joints θ2, θ3, θ5 are renamed ``q = [q1, q2, q3]`` and rotate about the
world ``+y`` axis, so that with the shoulder axis at the world origin

    x = a2 cos q1 + a3 cos(q1+q2) + d4 sin(q1+q2) + L sin(q1+q2+q3)
    z = −a2 sin q1 − a3 sin(q1+q2) + d4 cos(q1+q2) + L cos(q1+q2+q3)

Corke's DH axes of joints 2, 3, 5 point along ``−y`` at the zero pose, hence
``q = −θ_Corke`` and the published joint ranges are mirrored below.

Lateral offsets (d3 = 0.15005 m and the centres of mass' y components) do not change
motion about axes parallel to y; the models keep the centres of mass where the DH
table puts them but draw the links, the tool and the obstacle in the plane y = 0.
"""

from __future__ import annotations

import numpy as np

# Standard DH of Corke & Armstrong-Hélouvry (d, a, alpha) for joints 1..6 [m, rad].
DH = (
    (0.0, 0.0, np.pi / 2),
    (0.0, 0.4318, 0.0),
    (0.15005, 0.0203, -np.pi / 2),
    (0.4318, 0.0, np.pi / 2),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.0, 0.0),
)
A2, A3, D4 = 0.4318, 0.0203, 0.4318

#: Link masses [kg], centres of mass in the DH link frame [m], principal inertias [kg m^2].
LINK_MASS = (0.0, 17.4, 4.8, 0.82, 0.34, 0.09)
LINK_COM = (
    (0.0, 0.0, 0.0),
    (-0.3638, 0.006, 0.2275),
    (-0.0203, -0.0141, 0.070),
    (0.0, 0.019, 0.0),
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.032),
)
LINK_INERTIA = (
    (0.0, 0.35, 0.0),
    (0.13, 0.524, 0.539),
    (0.066, 0.086, 0.020),  # published Izz = 0.0125 breaks Ixx + Izz >= Iyy; see below
    (1.8e-3, 1.3e-3, 1.8e-3),
    (0.3e-3, 0.4e-3, 0.3e-3),
    (0.15e-3, 0.15e-3, 0.04e-3),
)
# Link 3's published principal inertias (0.066, 0.086, 0.0125) violate the triangle
# inequality that a rigid body must satisfy (MuJoCo refuses them). Izz (about the
# forearm's long axis, which never rotates when joint 4 is locked) is raised to 0.020,
# the least that makes the body physical; Iyy, about the joint axes, is kept, so the
# planar dynamics are the published ones.

#: Motor rotor inertia [kg m^2] and gear ratio of each joint; reflected inertia = Jm G^2.
MOTOR_INERTIA = (200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6)
GEAR_RATIO = (-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686)

#: Indices (0-based) of the active joints θ2, θ3, θ5 in the 6-joint chain.
ACTIVE = (1, 2, 4)
JOINT_NAMES = ("q1_shoulder", "q2_elbow", "q3_wrist")

#: Reflected motor inertia of the active joints [kg m^2] (≈ 2.325, 0.577, 0.171).
ARMATURE = tuple(MOTOR_INERTIA[i] * GEAR_RATIO[i] ** 2 for i in ACTIVE)

#: Torque limits of the active joints [N m] (thesis; Armstrong et al. give 186.4 for θ2).
EFFORT_LIMIT = (186.6, 89.4, 20.1)

#: Joint ranges [rad] in this project's convention (q = −θ_Corke): θ2 ∈ [−45°, 225°],
#: θ3 ∈ [−225°, 45°], θ5 ∈ [−100°, 100°].
Q_MIN = tuple(np.deg2rad((-225.0, -45.0, -100.0)))
Q_MAX = tuple(np.deg2rad((45.0, 225.0, 100.0)))

#: Joint velocity limits [rad/s]. Not in the consensus table; a round 2 rad/s per joint,
#: about half the joints' no-load speed, so that a fast circle can exceed it (the joint-limit phenomenon of
#: the thesis's chapter III).
QDOT_MAX = (2.0, 2.0, 2.0)

#: Tool length L [m] from the wrist centre to the controlled point, along the last link.
#: The thesis does not give it. The PUMA flange is 56.25 mm; 0.20 m (a flange plus a
#: gripper-sized tool) gives the self-motion room (the last link's orientation is the
#: redundant freedom) and makes the 27 kg payload load the wrist beyond its 20.1 N m
#: whenever the last link is more than ~22° from the vertical (the payload phenomenon of
#: the thesis's chapter III).
TOOL_LENGTH = 0.20

#: Capsule radii of the links [m] (collision and drawing): upper arm, forearm, wrist+tool.
LINK_RADIUS = (0.06, 0.05, 0.03)


#: The thesis's own geometry (its table A.1, modified DH): a3 = −0.0203 m (the sign its
#: ΔA terms and its worked singular example also use) and d4 = 0.4331 m, against Corke's
#: +0.0203 and 0.4318.
THESIS_A3, THESIS_D4 = -0.0203, 0.4331
#: The thesis's tool length [m]. Its text gives none, but its worked singular example
#: (ch. IV) fixes it: the Hessian entry Θ12 = −L cos(q1+q2+q3) = 0.0270 at q1+q2+q3 =
#: 0.5 + π/2 gives L = 0.0270 / sin 0.5 = 0.0563 m (about the PUMA's 56.25 mm flange), and
#: its χ = 0.4054 and −1.6856 need L ≥ 0.05627 m to print so (0.05625 m gives 0.4053).
THESIS_TOOL_LENGTH = 0.0563
#: Distance [m] of the thesis's payload from the wrist centre along the last link: its ΔA
#: terms ΔI15 = Δm d4 r6 = 0.0338 and ΔI16 = Δm a2 r6 = 0.0335 with Δm = 27 kg give
#: r6 = 0.0338 / (27 · 0.4331) = 2.89 mm and 0.0335 / (27 · 0.4318) = 2.87 mm.
THESIS_PAYLOAD_R6 = 0.0029


def dh_frames(theta=(0.0,) * 6) -> list[np.ndarray]:
    """World poses (4×4) of the six standard-DH link frames for joint angles ``theta``."""
    T = np.eye(4)
    out = []
    for (d, a, alpha), th in zip(DH, theta):
        ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(alpha), np.sin(alpha)
        A = np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]]
        )
        T = T @ A
        out.append(T.copy())
    return out


def link_inertial_world(i: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of mass [m] and inertia about it [kg m^2] of DH link ``i``
    (0-based), expressed in world axes at the zero pose."""
    T = dh_frames()[i]
    R, p = T[:3, :3], T[:3, 3]
    com = p + R @ np.asarray(LINK_COM[i])
    inertia = R @ np.diag(LINK_INERTIA[i]) @ R.T
    return LINK_MASS[i], com, inertia


# -- the full six-joint arm (Corke's DH convention, joint angles θ1..θ6 as published) ------

#: Joint names of the full arm, θ1..θ6 of the standard DH table.
FULL_JOINT_NAMES = ("theta1_waist", "theta2_shoulder", "theta3_elbow", "theta4_wrist_roll",
                    "theta5_wrist_bend", "theta6_flange")

#: Reflected motor inertia Jm G² of the six joints [kg m^2] (≈ 0.784, 2.325, 0.577, 0.191,
#: 0.171, 0.194); the active joints of the planar chain take the same values (:data:`ARMATURE`).
FULL_ARMATURE = tuple(jm * g**2 for jm, g in zip(MOTOR_INERTIA, GEAR_RATIO))

#: Torque limits of the six joints [N m]: the thesis's for θ2, θ3, θ5 (:data:`EFFORT_LIMIT`),
#: the maximum joint torques of B. Armstrong, O. Khatib and J. Burdick, "The explicit dynamic
#: model and inertial parameters of the PUMA 560 arm", ICRA 1986, for θ1, θ4, θ6.
FULL_EFFORT_LIMIT = (97.6, EFFORT_LIMIT[0], EFFORT_LIMIT[1], 24.2, EFFORT_LIMIT[2], 21.3)

#: Joint ranges [rad] in Corke's convention (the Robotics Toolbox's PUMA 560 model):
#: θ1 ∈ [−160°, 160°], θ2 ∈ [−45°, 225°], θ3 ∈ [−225°, 45°], θ4 ∈ [−110°, 170°],
#: θ5 ∈ [−100°, 100°], θ6 ∈ [−266°, 266°]. θ2, θ3, θ5 are the planar chain's ranges mirrored
#: (q = −θ): the same published ranges.
FULL_Q_MIN = tuple(np.deg2rad((-160.0, -45.0, -225.0, -110.0, -100.0, -266.0)))
FULL_Q_MAX = tuple(np.deg2rad((160.0, 225.0, 45.0, 170.0, 100.0, 266.0)))

#: Joint velocity limits [rad/s]: the planar chain's round 2 rad/s (:data:`QDOT_MAX`) for
#: every joint, for the same reason.
FULL_QDOT_MAX = (2.0,) * 6

#: Capsule radii [m] of the full arm's drawn links: upper arm, forearm, wrist + tool (the
#: planar chain's), and the waist column about joint 1.
FULL_WAIST_RADIUS = 0.08

#: Link 1's principal inertias [kg m^2] in the full arm. The published (0, 0.35, 0) has only
#: the moment about joint 1's axis (y of DH frame 1) and breaks Ixx + Izz >= Iyy, which a
#: rigid body must satisfy (MuJoCo refuses it). Ixx and Izz are set to 0.175, the least that
#: makes the body physical; link 1 turns about y1 alone, so they never enter the dynamics.
FULL_LINK1_INERTIA = (0.175, 0.35, 0.175)

#: Home posture of the planar chain [rad]: the nominal circle's start seed (−30°, 165°, −5°),
#: elbow bent, wrist near the vertical, inside every range.
HOME = tuple(np.deg2rad((-30.0, 165.0, -5.0)))

#: Deceleration coefficients β [1/s] of the planar chain's joints 2, 3, 5 (the thesis's h3
#: run, ch. III: β at the middle of the interval it gives): the rate at which a joint's
#: admissible speed falls to zero at its position limit, half as fast for the shoulder, the
#: heaviest joint (:class:`..criteria.joint_range.VelocityRoom`).
DECELERATION = (1.06, 2.12, 2.12)

#: β [1/s] of the full arm's six joints: :data:`DECELERATION` on joints 2, 3, 5, and on
#: joints 1, 4, 6 (the thesis gives none) the elbow's and wrist's 2.12 1/s.
FULL_DECELERATION = (2.12, DECELERATION[0], DECELERATION[1], 2.12, DECELERATION[2], 2.12)

#: Home posture of the full arm [rad]: :data:`HOME` in Corke's convention (θ = −q for θ2, θ3,
#: θ5), joints 1, 4, 6 at 0, the planar chain's locked values.
FULL_HOME = (0.0, -HOME[0], -HOME[1], 0.0, -HOME[2], 0.0)

#: Link 1's mass [kg] in the full arm. The consensus table gives none (0): link 1 turns
#: about joint 1's axis alone and its centre of mass is on that axis, so its mass enters
#: neither the mass matrix nor the bias torques, whatever its value. MuJoCo refuses a moving
#: body without mass; 1 g satisfies it and says plainly that the value is not a measurement.
FULL_LINK1_MASS = 1e-3
