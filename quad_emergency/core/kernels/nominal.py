"""Nominal cascaded law of the intact quadcopter, compiled (the one implementation).

The cascade is described in :mod:`quad_emergency.core.control.nominal` (module docstring);
:class:`~quad_emergency.core.control.nominal.NominalController` packs its configuration and
calls :func:`update`. Vectors with named offsets:

* ``cfg`` (:data:`SIZE`): gains, limits and the inverse of the wrench matrix rows
  (F_z, tau_x, tau_y, tau_z), :func:`pack_config`.
* ``state`` (:data:`STATE_SIZE`): the position integrators, the time of the last call and the
  heading setpoint (NaN: not set).
* ``motor``: the shared rotor-speed estimate (:mod:`.motor`).
* ``diag`` (:data:`DIAG_SIZE`): thrusts, moments and collective of the last call.
"""

import math

import numpy as np

from . import motor as _motor
from .frames import apply_t, cross, quat_from_b3_yaw, quat_multiply, rotmat, unit
from .jit import borrow, njit, njit_inline
from .params import GRAVITY, INERTIA, IPA_X, MASS, SPEED_MAX, rotor_block
from .rotor import hub_air_speed_sq, max_thrust, speed_for_thrust

# configuration vector (3 values per gain: world x, y, z or body p, q, r)
KP = 0             # position gain [1/s^2]
KD = 3             # velocity gain [1/s]
KI = 6             # integral gain [1/s^3]
I_LIMIT = 9        # integrator limits [m s]
K_ATT = 12         # attitude gain [1/s]
K_RATE = 15        # rate gain [1/s]
RATE_MAX = 18      # commanded body-rate limits [rad/s]
ACC_Z = 21         # |a_z,des| [m/s^2]
TAN_TILT = 22      # tan of the commanded tilt limit [-]
MIN_THRUST = 23    # per rotor [N]
MIX_INV = 24       # 16 values: inverse of the wrench rows (F_z, tau_x, tau_y, tau_z), row-major
SIZE = MIX_INV + 16

# controller state
INTEGRAL = 0       # 3 values: position error integral [m s; world ENU]
T_LAST = 3         # time of the last call [s]; NaN: none
YAW = 4            # heading setpoint [rad; world ENU]; NaN: hold the heading at the next call
STATE_SIZE = 5

# diagnostics
D_THRUSTS = 0      # 4 values: commanded thrusts [N]
D_TORQUE = 4       # 3 values: commanded moment [N m; body FLU]
D_COLLECTIVE = 7   # collective thrust along body z [N]
DIAG_SIZE = 8

# the law's working floats ``work`` (the caller keeps them: no allocation per call)
W_ACC = 0          # 3: commanded acceleration [m/s^2; world ENU]
W_E = 3            # 3: rate errors times the rate gains [rad/s^2; body FLU]
W_UXY = 6          # 4: hub air speeds squared [m^2/s^2]
W_F_HI = 10        # 4: thrust limits [N]
W_WRENCH = 14      # 4: allocation scratch
W_F0 = 18          # 4: allocation scratch
WORK_SIZE = 22


def pack_config(config, mix_inv):
    """Return ``cfg`` (:data:`SIZE`) from a :class:`NominalConfig` and the inverse mixer (4, 4)."""
    cfg = np.zeros(SIZE)
    ki = np.asarray(config.integral_gain, dtype=float)
    for offset, gain in ((KP, config.position_gain), (KD, config.velocity_gain), (KI, ki),
                         (K_ATT, config.attitude_gain), (K_RATE, config.rate_gain),
                         (RATE_MAX, config.max_rate)):
        cfg[offset:offset + 3] = gain
    cfg[I_LIMIT:I_LIMIT + 3] = np.where(
        ki > 0.0, config.integral_limit / np.maximum(ki, 1e-12), 0.0)
    cfg[ACC_Z] = config.max_vertical_acceleration
    cfg[TAN_TILT] = math.tan(config.max_tilt)
    cfg[MIN_THRUST] = config.min_thrust
    cfg[MIX_INV:MIX_INV + 16] = np.asarray(mix_inv, dtype=float).ravel()
    return cfg


@njit_inline
def _mix(cfg, wrench, out):
    """Fill ``out`` (4,) with the thrusts [N] of ``wrench`` (F_z, tau_x, tau_y, tau_z)."""
    for i in range(4):
        s = 0.0
        for j in range(4):
            s += cfg[MIX_INV + 4 * i + j] * wrench[j]
        out[i] = s


@njit_inline
def allocate(cfg, collective, tau_x, tau_y, tau_z, f_lo, f_hi, out, wrench, f0):
    """Fill ``out`` (4,) with rotor thrusts [N] for a collective [N] and moment [N m; body FLU].

    Solves the wrench matrix; if a thrust leaves ``[f_lo, f_hi[i]]`` the yaw moment is scaled
    down first (as far as it takes, to zero), then the thrusts are clipped. ``wrench``,
    ``f0``: scratch (4,) each.
    """
    wrench[0], wrench[1], wrench[2], wrench[3] = collective, tau_x, tau_y, tau_z
    _mix(cfg, wrench, out)
    inside = True
    for i in range(4):
        if not (f_lo <= out[i] <= f_hi[i]):
            inside = False
    if inside:
        return
    wrench[3] = 0.0
    _mix(cfg, wrench, f0)
    scale = 1.0
    for i in range(4):
        df = out[i] - f0[i]                     # the yaw part, linear in tau_z
        if df > 0.0 and out[i] > f_hi[i]:
            scale = min(scale, max(0.0, (f_hi[i] - f0[i]) / df))
        elif df < 0.0 and out[i] < f_lo:
            scale = min(scale, max(0.0, (f_lo - f0[i]) / df))
    for i in range(4):
        out[i] = min(max(f0[i] + scale * (out[i] - f0[i]), f_lo), f_hi[i])


@njit
def update(vp, cfg, state, motor, t, pos_w, vel_w, quat_wxyz, omega_b, setpoint_w,
           velocity_w, accel_w, cmd, diag, work):
    """Run the cascade once: fill ``cmd`` (4,) with signed rotor-speed commands [rad/s].

    Position PID -> thrust vector -> quaternion error -> body rates -> moments -> thrusts
    (:func:`allocate`) -> rotor speeds (eq. (prop_f) inverted at the measured yaw rate and hub
    air speed). Updates ``state`` and ``motor`` (advanced to ``t``, then holding ``cmd``) and
    fills ``diag``.

    Parameters
    ----------
    vp, cfg : float64 arrays
        Vehicle parameters and :func:`pack_config`.
    state, motor : float64 arrays
        Controller state and the rotor-speed estimate (in place).
    t : float
        Time [s].
    pos_w, vel_w : float64 arrays (3,)
        Position [m] and velocity [m/s] (world ENU).
    quat_wxyz : float64 array (4,)
        Attitude (body FLU -> world ENU).
    omega_b : float64 array (3,)
        Body rates [rad/s; body FLU].
    setpoint_w, velocity_w, accel_w : float64 arrays (3,)
        Desired position [m], velocity [m/s] and acceleration [m/s^2] feed-forward (world ENU).
    cmd, diag : float64 arrays (4,), (DIAG_SIZE,)
        Outputs.
    work : float64 array (WORK_SIZE,)
        Scratch (``W_*``), kept by the caller.
    """
    # the arrays without reference counts (:func:`.jit.borrow`): the caller holds them
    vp, cfg, state, motor = borrow(vp), borrow(cfg), borrow(state), borrow(motor)
    pos_w, vel_w, quat_wxyz, omega_b = borrow(pos_w), borrow(vel_w), borrow(quat_wxyz), \
        borrow(omega_b)
    setpoint_w, velocity_w, accel_w = borrow(setpoint_w), borrow(velocity_w), borrow(accel_w)
    cmd, diag, work = borrow(cmd), borrow(diag), borrow(work)
    t_last = state[T_LAST]
    dt = 0.0 if math.isnan(t_last) else max(0.0, t - t_last)
    state[T_LAST] = t
    _motor.advance(vp, motor, t)
    rot = rotmat(quat_wxyz)
    if math.isnan(state[YAW]):
        state[YAW] = math.atan2(rot[3], rot[0])
    gravity = vp[GRAVITY]

    # position PID -> thrust vector
    acc = work[W_ACC:W_ACC + 3]
    for j in range(3):
        err = pos_w[j] - setpoint_w[j]
        lim = cfg[I_LIMIT + j]
        state[INTEGRAL + j] = min(max(state[INTEGRAL + j] + err * dt, -lim), lim)
        acc[j] = -cfg[KP + j] * err - cfg[KD + j] * (vel_w[j] - velocity_w[j]) \
            - cfg[KI + j] * state[INTEGRAL + j] + accel_w[j]
    acc[2] = min(cfg[ACC_Z], max(-cfg[ACC_Z], acc[2]))
    az = acc[2] + gravity
    az_min = max(az, 0.1 * gravity)
    h_max = az_min * cfg[TAN_TILT]
    h = math.hypot(acc[0], acc[1])
    if h > h_max:
        s = h_max / h
        acc[0] *= s
        acc[1] *= s
    mass = vp[MASS]
    fx, fy, fz = mass * acc[0], mass * acc[1], mass * az_min
    b3x, b3y, b3z = unit(fx, fy, fz)
    collective = fx * rot[2] + fy * rot[5] + fz * rot[8]      # F_w . b3

    # attitude: quaternion error -> rate command
    q_des = quat_from_b3_yaw(b3x, b3y, b3z, state[YAW])
    q_err = quat_multiply((quat_wxyz[0], -quat_wxyz[1], -quat_wxyz[2], -quat_wxyz[3]), q_des)
    sign = -1.0 if q_err[0] < 0.0 else 1.0

    # rates -> moments: I K_rate (omega_des - omega) + omega x (I omega + h_rotors)
    inertia = vp[INERTIA:INERTIA + 9]
    e = work[W_E:W_E + 3]
    for j in range(3):
        lim = cfg[RATE_MAX + j]
        rate_des = min(max(2.0 * cfg[K_ATT + j] * (sign * q_err[1 + j]), -lim), lim)
        e[j] = cfg[K_RATE + j] * (rate_des - omega_b[j])
    p, q, r = omega_b[0], omega_b[1], omega_b[2]
    hx = hy = hz = 0.0
    for i in range(4):
        blk = rotor_block(i)
        w = motor[_motor.SPEEDS + i]
        hx += vp[blk + IPA_X] * w
        hy += vp[blk + IPA_X + 1] * w
        hz += vp[blk + IPA_X + 2] * w
    lx = inertia[0] * p + inertia[1] * q + inertia[2] * r + hx
    ly = inertia[3] * p + inertia[4] * q + inertia[5] * r + hy
    lz = inertia[6] * p + inertia[7] * q + inertia[8] * r + hz
    gx, gy, gz = cross(p, q, r, lx, ly, lz)
    torque = diag[D_TORQUE:D_TORQUE + 3]
    for j in range(3):
        torque[j] = inertia[3 * j] * e[0] + inertia[3 * j + 1] * e[1] \
            + inertia[3 * j + 2] * e[2]
    torque[0] += gx
    torque[1] += gy
    torque[2] += gz

    # allocation -> thrusts -> rotor speeds
    vx_b, vy_b, _ = apply_t(rot, vel_w[0], vel_w[1], vel_w[2])
    uxy = work[W_UXY:W_UXY + 4]
    hub_air_speed_sq(vp, r, vx_b, vy_b, uxy)
    vmax = vp[SPEED_MAX]
    f_hi = work[W_F_HI:W_F_HI + 4]
    for i in range(4):
        f_hi[i] = max_thrust(vp, i, vmax, r, uxy[i])
    thrusts = diag[D_THRUSTS:D_THRUSTS + 4]
    allocate(cfg, collective, torque[0], torque[1], torque[2], cfg[MIN_THRUST], f_hi, thrusts,
             work[W_WRENCH:W_WRENCH + 4], work[W_F0:W_F0 + 4])
    for i in range(4):
        w = speed_for_thrust(vp, thrusts[i], i, r, uxy[i])
        cmd[i] = max(-vmax, min(vmax, w))
    _motor.set_command(motor, cmd)
    diag[D_COLLECTIVE] = collective
