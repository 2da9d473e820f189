"""Small pose helpers on numpy arrays: quaternions are (w, x, y, z), Hamilton."""

from __future__ import annotations

import math

import mujoco
import numpy as np


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def quat_conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    r = np.empty(9)
    mujoco.mju_quat2Mat(r, np.asarray(q, dtype=float))
    return r.reshape(3, 3)


def mat_to_quat(mat: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(mat, dtype=float).reshape(-1))
    return q


def from_axes(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The rotation whose z axis is `z` and whose x axis is `x` made orthogonal to it."""
    z = np.asarray(z, float) / np.linalg.norm(z)
    x = np.asarray(x, float) - np.dot(x, z) * z
    x /= np.linalg.norm(x)
    return mat_to_quat(np.column_stack([x, np.cross(z, x), z]))


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def rotvec(q: np.ndarray) -> np.ndarray:
    """Axis times angle of a unit quaternion, the shorter way round."""
    q = q if q[0] >= 0 else -q
    v = np.empty(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle from a to b, radians."""
    return float(np.linalg.norm(rotvec(quat_mul(quat_conj(a), b))))


def transform(pos: np.ndarray, quat: np.ndarray, p_local: np.ndarray) -> np.ndarray:
    """A point given in the frame (pos, quat), in that frame's parent."""
    return np.asarray(pos) + quat_to_mat(quat) @ np.asarray(p_local)


def slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    if np.dot(a, b) < 0.0:
        b = -b
    d = np.empty(3)
    mujoco.mju_subQuat(d, b, a)
    out = np.array(a, dtype=float)
    mujoco.mju_quatIntegrate(out, d, s)
    return out


def least_turn(options: list[np.ndarray], current: np.ndarray) -> np.ndarray:
    """The orientation among `options` closest to `current` (largest |q . q'|)."""
    return max(options, key=lambda q: abs(float(np.dot(q, current))))
