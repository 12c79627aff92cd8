"""Small 3-vector helpers for the control loops (plain floats: numpy's cross is ~10 us a call)."""

import math

import numpy as np


def cross(a, b):
    """Return a x b as an ndarray (3,)."""
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]))


def rotmat(q_wxyz):
    """Return ^I R_B (3x3) of a (w, x, y, z) quaternion, normalised first."""
    w, x, y, z = (float(c) for c in q_wxyz)
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * s, x * s, y * s, z * s
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)]])


def unit(v):
    """Return v / |v| for a non-zero 3-vector."""
    n = math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
    return np.asarray(v, dtype=float) / n
