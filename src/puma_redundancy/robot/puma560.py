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
