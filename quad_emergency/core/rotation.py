"""Quaternion and rotation helpers. Quaternions are scalar-first ``(w, x, y, z)``, unit norm,
and rotate body FLU vectors into the world ENU frame: ``v_w = R(q) v_b``.

ROS messages (geometry_msgs/Quaternion) order the components x, y, z, w: convert only at the
ROS boundary (``quad_emergency.ros.convert``).
"""

import math

import numpy as np

from .kernels import frames as _frames


def quat_to_rotmat(q_wxyz):
    """Return the 3x3 rotation matrix ^I R_B of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q_wxyz
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ])


def quat_multiply(a, b):
    """Return the Hamilton product a * b of two (w, x, y, z) quaternions (ndarray (4,))."""
    return np.array(_frames.quat_multiply(np.asarray(a, dtype=np.float64),
                                          np.asarray(b, dtype=np.float64)))


def quat_from_axis_angle(axis, angle):
    """Return the unit quaternion (w, x, y, z) of a rotation by ``angle`` [rad] about ``axis``."""
    axis = np.asarray(axis, dtype=float)
    norm = np.linalg.norm(axis)
    if norm == 0.0:
        raise ValueError('rotation axis must be non-zero')
    s = math.sin(angle / 2.0) / norm
    return np.array([math.cos(angle / 2.0), axis[0] * s, axis[1] * s, axis[2] * s])


def quat_normalize(q_wxyz):
    """Return q / |q|; raise ValueError for a zero or non-finite quaternion."""
    q = np.asarray(q_wxyz, dtype=float)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError(f'quaternion {q.tolist()} cannot be normalised')
    return q / n


def quat_from_two_vectors(u, v):
    """Return the shortest-arc unit quaternion rotating direction ``u`` onto ``v``."""
    u = np.asarray(u, dtype=float) / np.linalg.norm(u)
    v = np.asarray(v, dtype=float) / np.linalg.norm(v)
    c = float(np.dot(u, v))
    if c < -1.0 + 1e-12:  # opposite: any perpendicular axis
        perp = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(perp) < 1e-6:
            perp = np.cross(u, [0.0, 1.0, 0.0])
        return quat_from_axis_angle(perp, math.pi)
    axis = np.cross(u, v)
    q = np.array([1.0 + c, axis[0], axis[1], axis[2]])
    return q / np.linalg.norm(q)


def tilt_angle(q_wxyz, axis_b=(0.0, 0.0, 1.0)):
    """Return the angle [rad] between body ``axis_b`` expressed in the world and world z."""
    n_w = quat_to_rotmat(q_wxyz) @ np.asarray(axis_b, dtype=float)
    n_w = n_w / np.linalg.norm(n_w)
    return math.acos(max(-1.0, min(1.0, float(n_w[2]))))
