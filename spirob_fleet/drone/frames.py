"""NED/FRD (MAVLink) ↔ ENU/FLU (Zenoh pose, MuJoCo, rerun) conversions."""

from __future__ import annotations

import math

import numpy as np

NED_TO_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])


def ned_to_enu(v: tuple[float, float, float]) -> list[float]:
    """A NED vector (north, east, down) as ENU (east, north, up)."""
    return [float(v[1]), float(v[0]), -float(v[2])]


def rotation_ned_frd(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Body FRD → world NED rotation from ZYX Euler angles (MAVLink ATTITUDE)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def quat_wxyz_from_matrix(r: np.ndarray) -> list[float]:
    """Unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix."""
    t = float(np.trace(r))
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    n = math.sqrt(sum(c * c for c in q))
    q = [float(c) / n for c in q]
    return q if q[0] >= 0 else [-c for c in q]


def tilt_deg(quat_wxyz) -> float:
    """The angle (°) of a body's up axis from the world's vertical, from its orientation (w, x, y, z;
    any norm). 0 for a quaternion that is zero or not finite: it tells no orientation."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    norm = w * w + x * x + y * y + z * z
    if not math.isfinite(norm) or norm <= 0:
        return 0.0
    up_z = 1.0 - 2.0 * (x * x + y * y) / norm
    return math.degrees(math.acos(max(-1.0, min(1.0, up_z))))


def attitude_enu_quat(roll: float, pitch: float, yaw: float) -> list[float]:
    """The body's orientation as an ENU/FLU quaternion (w, x, y, z) from NED/FRD Euler angles."""
    return quat_wxyz_from_matrix(NED_TO_ENU @ rotation_ned_frd(roll, pitch, yaw) @ FRD_TO_FLU)
