"""
Rotations by roll, pitch and yaw: the one convention of every mounting in gyro_sim.

``R = Rz(yaw) Ry(pitch) Rx(roll)``, a URDF joint from the outer frame to the inner one: the
columns of ``R`` are the inner frame's axes in the outer frame, and ``v_inner = R^T v_outer``.
The node's ``mounting_rpy`` (the sensor frame E in the input frame) and an assembly's part
mountings (E in the board frame) use it; :func:`matrix_rpy` is its inverse, so that a chain
of mountings composes into one ``mounting_rpy``.
"""

import math

import numpy as np


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Return ``Rz(yaw) Ry(pitch) Rx(roll)``: the columns are the inner frame's axes."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def matrix_rpy(r: np.ndarray) -> tuple[float, float, float]:
    """
    Return ``(roll, pitch, yaw)`` (rad) whose :func:`rpy_matrix` is the rotation ``r``.

    Pitch in [-pi/2, pi/2]; at pitch +-pi/2 (gimbal lock: only roll -+ yaw is defined)
    roll is 0 and yaw takes the whole rotation about the vertical.
    """
    r = np.asarray(r, dtype=float)
    sp = min(1.0, max(-1.0, -float(r[2, 0])))
    pitch = math.asin(sp)
    if math.hypot(r[0, 0], r[1, 0]) < 1e-12:  # pitch +-pi/2
        return 0.0, pitch, math.atan2(-float(r[0, 1]), float(r[1, 1]))
    return (math.atan2(float(r[2, 1]), float(r[2, 2])), pitch,
            math.atan2(float(r[1, 0]), float(r[0, 0])))


def angle(r: np.ndarray) -> float:
    """Return the angle (rad, 0 to pi) of the rotation ``r``."""
    return math.acos(min(1.0, max(-1.0, (float(np.trace(r)) - 1.0) / 2.0)))
