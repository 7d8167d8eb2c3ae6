"""UR5e Denavit-Hartenberg parameters (standard DH, Universal Robots' published values).

Frame i is attached to link i; ``X_{i-1,i}(q_i) = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.
Frame 0 is the arm's base frame (z up, on the mounting plate); frame 6 is the tool flange
(z out of the flange). The SDF model ``models/sdf/ur5e.sdf`` is built from these numbers, so its
forward kinematics equals this DH chain exactly.
"""

from __future__ import annotations

import numpy as np

D = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])
A = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])
ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
LINK_NAMES = (
    "ur_base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)
#: Position limits (rad); the elbow is limited to +-pi as on the real arm.
Q_LOWER = np.array([-2 * np.pi, -2 * np.pi, -np.pi, -2 * np.pi, -2 * np.pi, -2 * np.pi])
Q_UPPER = -Q_LOWER
#: Velocity limits (rad/s): 180 deg/s on every UR5e joint.
V_MAX = np.full(6, np.pi)
#: Link masses (kg) from the UR5e datasheet / URDF.
MASSES = np.array([3.761, 8.058, 2.846, 1.37, 1.3, 0.365])
