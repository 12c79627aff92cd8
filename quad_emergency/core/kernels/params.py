"""The vehicle as one float64 vector for the kernels, with named offsets.

Kernels take ``vp`` (this vector) instead of a :class:`~quad_emergency.core.vehicle.Vehicle`:
numba compiles over arrays, not Python objects. :func:`pack_vehicle` is the only place that
builds it. Per-rotor blocks start at ``ROTOR + ROTOR_STRIDE * i`` (0-based ``i``) and hold the
spin sign, the hub position, the thrust axis and ``I_p a_i``.
"""

import functools

import numpy as np

from .jit import njit_inline

# scalars
K = 0            # rho_a c C_L [kg/m^2] (two blades, see docs/model.md)
R3 = 1           # R^3 / 3 [m^3]
R_HALF = 2       # R / 2 [m]
K_TAU = 3        # reaction-torque coefficient k_tau [m]
MASS = 4         # [kg]
GRAVITY = 5      # [m/s^2]
T_MOTOR = 6      # motor time constant T_m [s]
ACC_MAX = 7      # motor slew-rate limit [rad/s^2]
SPEED_MAX = 8    # max rotor speed [rad/s]
INERTIA = 9      # 9 values: I = I_B + sum I_p,i, row-major [kg m^2; body FLU]
INERTIA_INV = 18  # 9 values: I^-1, row-major
DRAG_ROT = 27    # 3 values: K_d diagonal [N m s]
DRAG_TRANS = 30  # 3 values: K_D diagonal [N s/m; body axes]
ROTOR = 33       # first per-rotor block
# per-rotor block
SPIN, POS_X, POS_Y, AXIS_X, AXIS_Y, AXIS_Z, IPA_X, IPA_Y, IPA_Z = range(9)
ROTOR_STRIDE = 9
SENSOR = ROTOR + 4 * ROTOR_STRIDE   # 3 values: sensor lever arm about the CoM [m; body FLU]
SIZE = SENSOR + 3


@njit_inline
def rotor_block(i):
    """Return the offset of rotor ``i``'s block (0-based)."""
    return ROTOR + ROTOR_STRIDE * i


def pack_vehicle(vehicle):
    """Return the parameter vector ``vp`` (float64, :data:`SIZE`) of ``vehicle``.

    The inertia is the total one of eq. (rot_motion): the body plus the rotor discs
    ``I_p,i = (I_p,zz / 2) (E + a_i a_i^T)`` (conventions.md). The hubs lie in the body x-y
    plane (``p_z = 0`` for the "+" layout): the kernels rely on it. A fresh array each call;
    the packing of a (frozen, hashable) vehicle is kept: a campaign builds the simulator,
    the controller and the detector of one vehicle for every run.
    """
    try:
        return _packed(vehicle).copy()
    except TypeError:                      # a vehicle that cannot be hashed: pack it anew
        return _pack(vehicle)


@functools.lru_cache(maxsize=8)
def _packed(vehicle):
    return _pack(vehicle)


def _pack(vehicle):
    ip = vehicle.rotor_inertia_zz
    axes = np.asarray(vehicle.thrust_axis_b, dtype=float)
    pos = np.asarray(vehicle.rotor_pos_b, dtype=float)
    if np.any(pos[:, 2] != 0.0):
        raise ValueError('the kernels assume rotor hubs in the body x-y plane (p_z = 0)')
    inertia = vehicle.inertia_b + sum(ip / 2.0 * (np.eye(3) + np.outer(a, a)) for a in axes)
    vp = np.zeros(SIZE)
    vp[K] = vehicle.bet_constant
    vp[R3] = vehicle.blade_radius ** 3 / 3.0
    vp[R_HALF] = vehicle.blade_radius / 2.0
    vp[K_TAU] = vehicle.reaction_torque_coefficient
    vp[MASS] = vehicle.mass
    vp[GRAVITY] = vehicle.gravity
    vp[T_MOTOR] = vehicle.motor_time_constant
    vp[ACC_MAX] = vehicle.max_rotor_acceleration
    vp[SPEED_MAX] = vehicle.max_rotor_speed
    vp[INERTIA:INERTIA + 9] = inertia.ravel()
    vp[INERTIA_INV:INERTIA_INV + 9] = np.linalg.inv(inertia).ravel()
    vp[DRAG_ROT:DRAG_ROT + 3] = vehicle.rotational_drag
    vp[DRAG_TRANS:DRAG_TRANS + 3] = vehicle.translational_drag
    for i in range(4):
        b = rotor_block(i)
        vp[b + SPIN] = float(vehicle.spin[i])
        vp[b + POS_X], vp[b + POS_Y] = pos[i, 0], pos[i, 1]
        vp[b + AXIS_X:b + AXIS_Z + 1] = axes[i]
        vp[b + IPA_X:b + IPA_Z + 1] = ip * axes[i]
    vp[SENSOR:SENSOR + 3] = vehicle.sensor_pos_b
    return vp


def total_inertia(vp):
    """Return the total inertia (3, 3) [kg m^2; body FLU] stored in ``vp``."""
    return vp[INERTIA:INERTIA + 9].reshape(3, 3).copy()
