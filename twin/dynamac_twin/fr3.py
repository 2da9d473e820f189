"""The FR3's and the Franka Hand's published parameters, as numbers.

Kinematics are Franka's modified (Craig) DH table from the FR3 documentation; joint limits
are the FR3 datasheet's; masses, centres of mass, inertias, armature and joint friction are
the identified values published for the FR3. They are facts about the robot, written here
as data; the model built from them (`scene.py`) is ours.
"""

from __future__ import annotations

import math

import numpy as np

#: Modified DH rows (a_{i-1}, d_i, alpha_{i-1}) for joints 1..7, metres and radians.
DH = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
)
#: Flange: a = 0, d = 0.107, alpha = 0 after joint 7.
FLANGE_D = 0.107
#: The Franka Hand's TCP: 0.1034 m along the flange's z, turned -45 deg about it.
TCP_D = 0.1034
HAND_YAW = -math.pi / 4

JOINT_NAMES = tuple(f"fr3_joint{i}" for i in range(1, 8))
FINGER_NAMES = ("fr3_finger_joint1", "fr3_finger_joint2")

Q_MIN = np.array([-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159])
Q_MAX = np.array([2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159])
DQ_MAX = np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26])
TAU_MAX = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
#: libfranka's torque-rate limit, Nm/s.
DTAU_MAX = 1000.0

#: A comfortable posture with the hand pointing down in front of the base (franka's
#: "ready" pose); the null-space pull and every episode start use it.
Q_READY = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])

#: Identified link inertials, each in its DH link frame: mass kg, centre of mass m,
#: principal-axes orientation (w, x, y, z) and principal inertias kg m^2.
LINK_INERTIA = (
    (2.92747, (4.128e-07, -0.0181251, -0.0386036), (0.998098, -0.0605364, 0.00380499, 0.0110109),
     (0.0239286, 0.0227246, 0.00610634)),
    (2.93554, (0.00318289, -0.0743222, 0.00881461), (0.502599, 0.584437, -0.465998, 0.434366),
     (0.0629567, 0.0411924, 0.0246371)),
    (2.2449, (0.0407016, -0.00482006, -0.0289731), (0.921025, -0.244161, 0.155272, 0.260745),
     (0.0267409, 0.0189869, 0.0171587)),
    (2.6156, (-0.0459101, 0.0630493, -0.00851879), (0.438018, 0.803311, 0.00937812, 0.403414),
     (0.05139, 0.0372717, 0.0160047)),
    (2.32712, (-0.00160396, 0.0292536, -0.0972966), (0.919031, 0.125604, 0.0751531, -0.366003),
     (0.0579335, 0.0449144, 0.0130634)),
    (1.81704, (0.0597131, -0.0410295, -0.0101693), (0.621301, 0.552665, 0.510011, 0.220081),
     (0.0175039, 0.0161123, 0.00193529)),
    (0.627143, (0.00452258, 0.00862619, -0.0161633), (0.727579, 0.0978688, -0.24906, 0.63168),
     (0.000223836, 0.000223642, 5.64132e-07)),
)
#: Identified joint viscous damping (Nm s/rad), armature (kg m^2) and Coulomb friction (Nm).
DAMPING = (0.21,) * 7
ARMATURE = (0.195, 0.195, 0.195, 0.195, 0.074, 0.074, 0.074)
FRICTION = (1.137, 1.137, 1.137, 1.137, 0.763, 0.44, 0.248)

#: Franka Hand: 0.73 kg, fingers 0-40 mm each, 70 N continuous force, 0.05 m/s per finger.
HAND_MASS = 0.73
FINGER_MASS = 0.015
FINGER_TRAVEL = 0.04
MAX_WIDTH = 2 * FINGER_TRAVEL
GRASP_FORCE_MAX = 70.0
FINGER_SPEED_MAX = 0.05


def dh_transform(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """Link i in link i-1, modified DH: Rot_x(alpha) Trans_x(a) Rot_z(theta) Trans_z(d)."""
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -d * sa],
        [st * sa, ct * sa, ca, d * ca],
        [0.0, 0.0, 0.0, 1.0],
    ])


def forward_kinematics(q: np.ndarray) -> np.ndarray:
    """The TCP in the base frame (4x4) from the DH table alone, for checking the model."""
    t = np.eye(4)
    for (a, d, alpha), qi in zip(DH, q, strict=True):
        t = t @ dh_transform(a, d, alpha, float(qi))
    t = t @ dh_transform(0.0, FLANGE_D + TCP_D, 0.0, HAND_YAW)
    return t
