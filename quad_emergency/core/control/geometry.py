"""Argument conversion at the boundary between the control classes and their kernels.

The frame formulas themselves (rotation matrix, cross product, quaternions) are compiled, in
:mod:`quad_emergency.core.kernels.frames`.
"""

import numpy as np


def vec(v):
    """Return ``v`` as a float64 ndarray (no copy if it is one already), for a kernel."""
    return np.asarray(v, dtype=np.float64)
