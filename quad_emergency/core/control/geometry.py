"""Argument conversion at the boundary between the control classes and their kernels.

The frame formulas themselves (rotation matrix, cross product, quaternions) are compiled, in
:mod:`quad_emergency.core.kernels.frames`.
"""

import math

import numpy as np


class OptionalSlot:
    """A float of a law's state vector ``self.state[index]`` read as None while NaN.

    The kernels keep "not set yet" as NaN (the time of the last update, a held heading); the
    classes show it as None. Assigning None stores NaN.
    """

    def __init__(self, index, doc):
        self.index = index
        self.__doc__ = doc

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        value = float(obj.state[self.index])
        return None if math.isnan(value) else value

    def __set__(self, obj, value):
        obj.state[self.index] = np.nan if value is None else value


def vec(v):
    """Return ``v`` as a float64 ndarray (no copy if it is one already), for a kernel."""
    return np.asarray(v, dtype=np.float64)
