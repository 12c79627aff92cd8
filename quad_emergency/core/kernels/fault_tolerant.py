"""Fault-tolerant control law after a rotor failure, compiled (the one implementation).

The law and its equations are described in :mod:`quad_emergency.core.control.fault_tolerant`
(module docstring); the Python classes there build the schedule, pack it and call
:func:`update`. Everything here works on float64 vectors with named offsets:

* ``cfg`` (:data:`SIZE`): the law's configuration, :func:`pack_config`.
* ``table`` (n_r, :data:`SCH_SIZE`): the gain schedule, one row per yaw-rate node: the LQR
  gain ``K`` (2 x :data:`MAX_STATES`, row-major, zero-padded), ``zeta_bar``, ``n_bar``, the trim
  difference and opposite thrust, the thrust axes along ``n_bar`` and the second-input weight.
* ``state`` (:data:`STATE_SIZE`): the altitude integral, the held horizontal acceleration and
  the time of the last call (NaN: not set).
* ``motor``: the shared rotor-speed estimate (:mod:`.motor`).
* ``diag`` (:data:`DIAG_SIZE`): the diagnostics of the last call.
"""

import math

import numpy as np

from . import motor as _motor
from .frames import apply, apply_t, cross, quat_multiply, rotmat, unit
from .jit import borrow, njit, njit_inline
from .params import GRAVITY, MASS, SENSOR, SPEED_MAX
from .plant import CLIPPED_FRACTION
from .rigid_body import angular_acceleration, motor_rate
from .rotor import hub_air_speed_sq, max_thrust, speed_for_thrust, wrench

# configuration vector
NAT_FREQ = 0       # omega_n of eq. (acc_des) [rad/s]
DAMPING = 1        # xi of eq. (acc_des) [-]
Z_GAIN = 2         # altitude integral gain [1/s^3]
Z_LIMIT = 3        # altitude integral limit [m/s^2]
ACC_XY = 4         # |a_xy,des| at the relaxed hover [m/s^2]
ACC_XY_SPIN = 5    # |a_xy,des| while the second input is fully on [m/s^2]
ACC_Z = 6          # |a_z,des| [m/s^2]
COS_TILT = 7       # cos of the tilt beyond which thrust is not raised [-]
MIN_THRUST = 8     # per running rotor [N]
HOLD = 9           # 1: keep the take-over thrust direction during spin-up
LAG = 10           # 1: realised thrust deviations are LQR states
POSITIVE_ONLY = 11  # 1: the opposite rotor is a positive-only spin-up aid
ROTOR_A = 12       # adjacent rotor a (0-based)
ROTOR_B = 13       # adjacent rotor b (0-based)
ROTOR_O = 14       # opposite rotor (0-based), -1 if none
N_STATES = 15      # LQR states (4, or 6 with the thrust lag)
R0 = 16            # first yaw-rate node [rad/s]
DR = 17            # node spacing [rad/s]
GYRO_LIMIT = 18    # |r| [rad/s] from which the gyro is taken as saturated (inf: never)
XY_GAIN = 19       # horizontal position integral gain [1/s^3]
XY_LIMIT = 20      # horizontal position integral limit [m/s^2]
I_BAND = 21        # |error| [m] per axis within which the integrals run (anti-windup)
R_BAR = 22         # yaw rate of the relaxed hover [rad/s]
LATENCY = 23       # [s] odometry latency the law predicts the state over (0: none)
SPLIT_REALISED = 24  # 1: the pair's sum answers the opposite rotor's estimated thrust
V_CORR = 25        # [m/s] limit on the horizontal speed of the position correction (inf: none)
NAT_FREQ_Z = 26    # omega_n of eq. (acc_des) on the vertical axis [rad/s]
DAMPING_Z = 27     # xi of eq. (acc_des) on the vertical axis [-]
SIZE = 28

# schedule table columns
MAX_STATES = 6
SCH_K = 0                            # 2 x MAX_STATES: LQR gain, row-major
SCH_ZETA = SCH_K + 2 * MAX_STATES    # 4: (p_bar, q_bar, n_x,bar, n_y,bar)
SCH_N = SCH_ZETA + 4                 # 3: n_bar [-; body FLU]
SCH_DIFF = SCH_N + 3                 # f_b,bar - f_a,bar [N]
SCH_OPP = SCH_DIFF + 1               # f_o,bar [N]
SCH_AXIS = SCH_OPP + 1               # 3: thrust axes of a, b, o along n_bar [-]
SCH_W = SCH_AXIS + 3                 # second-input weight w in [0, 1]
SCH_SIZE = SCH_W + 1

# controller state
Z_INTEGRAL = 0     # altitude error integral [m s]
HOLD_ACC = 1       # 2 values: held horizontal acceleration [m/s^2; world ENU]; NaN: unset
T_LAST = 3         # time of the last call [s]; NaN: none
R_HAT = 4          # yaw rate in use [rad/s] (measured, or the model's while the gyro clips)
R_DOT = 5          # the model's r' at the last call [rad/s^2]
XY_INTEGRAL = 6    # 2 values: horizontal position error integral [m s; world ENU]
STATE_SIZE = 8

# diagnostics
D_R = 0            # yaw rate [rad/s]
D_WEIGHT = 1       # second-input weight [-]
D_U = 2            # 2 values: LQR inputs (u1, u2) [N]
D_THRUSTS = 4      # 4 values: commanded thrusts [N]
D_N_DES = 8        # 3 values: n_w,des [-; world ENU]
D_TILT = 11        # angle of n_bar from world z [rad]
D_R_MODEL = 12     # 1.0: r came from the yaw model (the gyro clipped)
DIAG_SIZE = 13

# the law's working floats ``work`` (the caller keeps them: no allocation per call)
W_F_EST = 0                          # 10: the rotors' wrench at the estimated speeds
W_POS_CM = W_F_EST + 10              # 3: position at the centre of mass [m; world ENU]
W_VEL_CM = W_POS_CM + 3              # 3: its velocity [m/s; world ENU]
W_SCHEDULE = W_VEL_CM + 3            # SCH_SIZE: the schedule at r
W_X = W_SCHEDULE + SCH_SIZE          # MAX_STATES: the LQR state
W_UXY = W_X + MAX_STATES             # 4: hub air speeds squared [m^2/s^2]
W_ONES = W_UXY + 4                   # 4: full thrust efficiency (the model's)
W_RATES = W_ONES + 4                 # 4: rotor accelerations [rad/s^2]
W_TORQUE = W_RATES + 4               # 3: rotor moments [N m; body FLU]
W_ACC = W_TORQUE + 3                 # 3: angular acceleration [rad/s^2; body FLU]
WORK_SIZE = W_ACC + 3


def pack_config(config, schedule, gyro_range=0.0):
    """Return the configuration vector ``cfg`` (:data:`SIZE`) of the law.

    Parameters
    ----------
    config : FaultTolerantConfig
    schedule : GainSchedule
        Supplies the failure roles, the LQR preset and the yaw-rate grid.
    gyro_range : float
        [rad/s] where the vehicle's gyro clips (0: it never does).
    """
    roles = schedule.roles
    cfg = np.zeros(SIZE)
    cfg[NAT_FREQ] = config.natural_frequency
    cfg[DAMPING] = config.damping
    cfg[Z_GAIN] = config.altitude_integral_gain
    cfg[Z_LIMIT] = config.altitude_integral_limit
    cfg[ACC_XY] = config.max_horizontal_acceleration
    cfg[ACC_XY_SPIN] = config.spin_up_horizontal_acceleration
    cfg[ACC_Z] = config.max_vertical_acceleration
    cfg[COS_TILT] = math.cos(config.max_tilt)
    cfg[MIN_THRUST] = config.min_thrust
    cfg[HOLD] = float(config.hold_attitude_in_spin_up)
    cfg[LAG] = float(schedule.preset.thrust_lag)
    cfg[POSITIVE_ONLY] = float(schedule.positive_only)
    cfg[ROTOR_A], cfg[ROTOR_B] = roles.adjacent
    cfg[ROTOR_O] = -1 if roles.opposite is None else roles.opposite
    cfg[N_STATES] = schedule.n_states
    cfg[R0] = schedule.r0
    cfg[DR] = schedule.dr
    cfg[GYRO_LIMIT] = CLIPPED_FRACTION * gyro_range if gyro_range > 0.0 else math.inf
    cfg[XY_GAIN] = config.position_integral_gain
    cfg[XY_LIMIT] = config.position_integral_limit
    cfg[I_BAND] = config.integral_band
    cfg[R_BAR] = schedule.r_bar
    cfg[LATENCY] = config.odometry_latency
    cfg[SPLIT_REALISED] = float(config.split_on_realised_thrust)
    v = config.max_correction_speed
    cfg[V_CORR] = v if v > 0.0 else math.inf
    cfg[NAT_FREQ_Z] = config.vertical_natural_frequency or config.natural_frequency
    cfg[DAMPING_Z] = config.vertical_damping or config.damping
    return cfg


def pack_schedule(gains, zeta_bar, n_bar, diff, opposite, axis_dot, weight):
    """Return the schedule table (n_r, :data:`SCH_SIZE`) from per-node values.

    Parameters
    ----------
    gains : array (n_r, 2, n)
        LQR gains, ``n`` = 4 or 6 states.
    zeta_bar : array (n_r, 4)
        ``(p_bar, q_bar, n_x,bar, n_y,bar)`` [rad/s, rad/s, -, -; body FLU].
    n_bar : array (n_r, 3)
        Spin axes [-; body FLU].
    diff, opposite : array (n_r,)
        ``f_b,bar - f_a,bar`` and ``f_o,bar`` [N].
    axis_dot : array (n_r, 3)
        Thrust axes of a, b, o along ``n_bar`` [-].
    weight : array (n_r,)
        Second-input weight [-].
    """
    gains = np.asarray(gains, dtype=float)
    n_r, _, n = gains.shape
    table = np.zeros((n_r, SCH_SIZE))
    k = np.zeros((n_r, 2, MAX_STATES))
    k[:, :, :n] = gains
    table[:, SCH_K:SCH_K + 2 * MAX_STATES] = k.reshape(n_r, -1)
    table[:, SCH_ZETA:SCH_ZETA + 4] = zeta_bar
    table[:, SCH_N:SCH_N + 3] = n_bar
    table[:, SCH_DIFF] = diff
    table[:, SCH_OPP] = opposite
    table[:, SCH_AXIS:SCH_AXIS + 3] = axis_dot
    table[:, SCH_W] = weight
    return table


@njit_inline
def lookup(table, r0, dr, r, out):
    """Fill ``out`` (:data:`SCH_SIZE`,) with the schedule interpolated at yaw rate ``r``.

    Linear interpolation over the uniform grid ``r0 + dr j`` [rad/s], clamped to its ends.
    """
    x = (r - r0) / dr
    n = table.shape[0] - 1
    if x <= 0.0:
        i, f = 0, 0.0
    elif x >= n:
        i, f = n - 1, 1.0
    else:
        i = int(x)
        f = x - i
    g = 1.0 - f
    for j in range(table.shape[1]):
        out[j] = g * table[i, j] + f * table[i + 1, j]


@njit_inline
def split_thrust(total, diff, f_opp, c_a, c_b, c_o):
    """Return (f_a, f_b) [N] with ``f_b - f_a = diff`` and the thrust along n_bar ``total``.

    Eq. (balance_constraint_hover) generalised: ``c_a f_a + c_b f_b + c_o f_opp = total``
    where ``(c_a, c_b, c_o)`` are the thrust axes' components along ``n_bar``.
    """
    f_a = (total - c_o * f_opp - c_b * diff) / (c_a + c_b)
    return f_a, f_a + diff


#: [m/s] the setpoint counts as steady on an axis while its velocity feed-forward is below this
STEADY_SPEED = 0.05


@njit_inline
def integral(state, j, error, feed_forward, dt, gain, limit, band):
    """Advance the integral ``state[j]`` of a position error [m]; return its acceleration.

    Added to eq. (acc_des) as ``- gain * integral`` [m/s^2]. Anti-windup three ways: the
    integral runs only while ``|error| <= band`` [m] (a large step or the spin-up's drift
    does not charge it) and while the setpoint is steady on the axis (``|feed_forward|``
    [m/s] below :data:`STEADY_SPEED`: the tracking lag of a descent along a path is no thrust
    deficit, and an integral charged by it and frozen outside the band held the vehicle
    2.5 m below a descending setpoint), and its acceleration is clamped to ``+-limit``
    [m/s^2]. ``gain`` 0: off (returns 0).
    """
    if not gain > 0.0:
        return 0.0
    if abs(error) <= band and abs(feed_forward) < STEADY_SPEED:
        lim = limit / gain
        state[j] = min(lim, max(-lim, state[j] + error * dt))
    return gain * state[j]


@njit_inline
def yaw_rate(vp, cfg, state, dt, p, q, r_measured, vx_b, vy_b, motor, f_est, work):
    """Return the yaw rate [rad/s] the law uses, and 1.0 if it came from the model.

    Below the gyro's range (``cfg[GYRO_LIMIT]``) it is the measurement. Beyond it the gyro
    clips (about 35 rad/s for +-2000 deg/s, the relaxed hover spins near 95), and ``r`` is
    carried on by eq. (rot_motion)'s yaw row: ``r' `` from the rotor moments at the
    estimated rotor speeds (ESC telemetry fused, :mod:`.motor`), the yaw drag, the rotor
    reaction and the gyroscopic terms (:func:`.rigid_body.angular_acceleration` of the
    controller's vehicle; the rotor moments scaled by the thrust efficiency the altitude
    integral has found, ``g / (g + a_I)``: a rotor 5 % weak makes 5 % less yaw moment, and
    the model would spin 10 % faster than the vehicle), integrated over the call interval
    ``dt`` [s] from the last unclipped reading (from the relaxed hover's ``r_bar`` if the
    law starts with the gyro clipped). ``f_est`` (10,) gets the rotors' wrench at the
    returned rate; ``work``: :func:`update`'s (``W_ONES`` set to 1.0).
    """
    model = 0.0
    r_prev = state[R_HAT]
    if abs(r_measured) < cfg[GYRO_LIMIT]:
        r = r_measured
    else:
        model = 1.0
        if r_prev != r_prev:
            r_prev = cfg[R_BAR]         # clipped from the start: the spin it settles into
            state[R_DOT] = 0.0
        r = r_prev + dt * state[R_DOT]
        if r * r_measured < 0.0 or abs(r) < abs(r_measured):
            r = r_measured              # a clipped gyro still bounds |r| from below
    speeds = motor[_motor.SPEEDS:_motor.SPEEDS + 4]
    wrench(vp, speeds, r, vx_b, vy_b, work[W_ONES:W_ONES + 4], f_est)
    rates = work[W_RATES:W_RATES + 4]
    for i in range(4):
        rates[i] = motor_rate(vp, speeds[i], motor[_motor.COMMAND + i])
    # the rotors make eta times the model's thrust and moments, eta = g / (g + a_I) from the
    # altitude integral's share a_I of the demand (in steady flight it holds the deficit)
    a_i = -cfg[Z_GAIN] * state[Z_INTEGRAL] if cfg[Z_GAIN] > 0.0 else 0.0
    eta = vp[GRAVITY] / max(vp[GRAVITY] + a_i, 0.5 * vp[GRAVITY])
    torque = work[W_TORQUE:W_TORQUE + 3]
    for j in range(3):
        torque[j] = eta * f_est[3 + j]
    acc = work[W_ACC:W_ACC + 3]
    angular_acceleration(vp, p, q, r, speeds, rates, torque, acc)
    state[R_HAT] = r
    state[R_DOT] = acc[2]
    return r, model


@njit_inline
def at_centre_of_mass(vp, rot, pos_w, vel_w, p, q, r, pos_cm, vel_cm):
    """Move odometry from the sensor point to the centre of mass (the vehicle file's arm).

    ``pos - R d`` and ``vel - R (w x d)`` with ``d = vp[SENSOR]`` [m; body FLU] and the body
    rates in use (the modelled ``r`` where the gyro clips) [m, m/s; world ENU].
    """
    dx, dy, dz = vp[SENSOR], vp[SENSOR + 1], vp[SENSOR + 2]
    ox, oy, oz = apply(rot, dx, dy, dz)
    wx, wy, wz = cross(p, q, r, dx, dy, dz)
    vx, vy, vz = apply(rot, wx, wy, wz)
    pos_cm[0], pos_cm[1], pos_cm[2] = pos_w[0] - ox, pos_w[1] - oy, pos_w[2] - oz
    vel_cm[0], vel_cm[1], vel_cm[2] = vel_w[0] - vx, vel_w[1] - vy, vel_w[2] - vz


@njit_inline
def predict(quat_wxyz, p, q, r, latency, pos_w, vel_w):
    """Carry an odometry sample ``latency`` [s] forward; return the attitude's ``^I R_B``.

    ``pos_w += vel_w latency`` in place [m; world ENU], and the attitude turned by the body
    rates in use (the modelled ``r`` where the gyro clips) held over the latency:
    ``q (x) exp(w latency / 2)``. At 95 rad/s a 5 ms old attitude is 27 deg behind in yaw;
    without this the reduced attitude ``n_B`` is read in a body frame that has turned on.
    """
    for i in range(3):
        pos_w[i] += vel_w[i] * latency
    w = math.sqrt(p * p + q * q + r * r)
    if w == 0.0:
        return rotmat(quat_wxyz)
    half = 0.5 * w * latency
    s = math.sin(half) / w
    return rotmat(quat_multiply(quat_wxyz, (math.cos(half), s * p, s * q, s * r)))


@njit
def update(vp, cfg, table, state, motor, t, pos_w, vel_w, quat_wxyz, omega_b, setpoint_w,
           velocity_w, cmd, diag, work):
    """Run the law once: fill ``cmd`` (4,) with signed rotor-speed commands [rad/s].

    Position loop eq. (acc_des) and eq. (n_des), reduced-attitude LQR eq. (reduced_atti) with
    the scheduled gain, allocation by eq. (balance_constraint_hover) and eq. (prop_f)
    inverted at the measured yaw rate. Updates ``state`` and ``motor`` (advanced to ``t``,
    then holding ``cmd``) and fills ``diag``.

    Parameters
    ----------
    vp, cfg, table : float64 arrays
        Vehicle parameters, :func:`pack_config`, :func:`pack_schedule`.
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
    setpoint_w, velocity_w : float64 arrays (3,)
        Desired position [m] and velocity feed-forward [m/s] (world ENU).
    cmd, diag : float64 arrays (4,), (DIAG_SIZE,)
        Outputs.
    work : float64 array (WORK_SIZE,)
        Scratch (``W_*``), kept by the caller.
    """
    # the arrays without reference counts (:func:`.jit.borrow`): the caller holds them
    vp, cfg, table, state, motor = borrow(vp), borrow(cfg), borrow(table), borrow(state), \
        borrow(motor)
    pos_w, vel_w, quat_wxyz, omega_b = borrow(pos_w), borrow(vel_w), borrow(quat_wxyz), \
        borrow(omega_b)
    setpoint_w, velocity_w, cmd, diag = borrow(setpoint_w), borrow(velocity_w), borrow(cmd), \
        borrow(diag)
    work = borrow(work)
    ones = work[W_ONES:W_ONES + 4]
    ones[:] = 1.0
    t_last = state[T_LAST]
    dt = 0.0 if math.isnan(t_last) else max(0.0, t - t_last)
    state[T_LAST] = t
    _motor.advance(vp, motor, t)
    rot = rotmat(quat_wxyz)
    p, q = omega_b[0], omega_b[1]
    vx_s, vy_s, _ = apply_t(rot, vel_w[0], vel_w[1], vel_w[2])      # at the sensor
    f_est = work[W_F_EST:W_F_EST + 10]
    r, modelled = yaw_rate(vp, cfg, state, dt, p, q, omega_b[2], vx_s, vy_s, motor, f_est,
                           work)
    pos_cm, vel_cm = work[W_POS_CM:W_POS_CM + 3], work[W_VEL_CM:W_VEL_CM + 3]
    at_centre_of_mass(vp, rot, pos_w, vel_w, p, q, r, pos_cm, vel_cm)
    pos_w, vel_w = pos_cm, vel_cm
    if cfg[LATENCY] > 0.0:
        rot = predict(quat_wxyz, p, q, r, cfg[LATENCY], pos_w, vel_w)
    vx_b, vy_b, _ = apply_t(rot, vel_w[0], vel_w[1], vel_w[2])
    sp = work[W_SCHEDULE:W_SCHEDULE + SCH_SIZE]
    lookup(table, cfg[R0], cfg[DR], r, sp)
    weight = sp[SCH_W]
    gravity = vp[GRAVITY]

    # position loop, eq. (acc_des) + eq. (n_des)
    wn, xi = cfg[NAT_FREQ], cfg[DAMPING]
    c_v = -2.0 * xi * wn
    c_p = wn * wn
    e_x, e_y = pos_w[0] - setpoint_w[0], pos_w[1] - setpoint_w[1]
    # eq. (acc_des) is c_v (v - v_ff - v_c) with the correction velocity v_c = (c_p / c_v) e;
    # far from the setpoint |v_c,xy| is held to V_CORR (the way back is flown at that speed)
    v_c = c_p / -c_v * math.hypot(e_x, e_y)
    k_p = c_p * (cfg[V_CORR] / v_c) if v_c > cfg[V_CORR] else c_p
    acc_x = c_v * (vel_w[0] - velocity_w[0]) - k_p * e_x
    acc_y = c_v * (vel_w[1] - velocity_w[1]) - k_p * e_y
    err_z = pos_w[2] - setpoint_w[2]
    wn, xi = cfg[NAT_FREQ_Z], cfg[DAMPING_Z]
    acc_z = -2.0 * xi * wn * (vel_w[2] - velocity_w[2]) - wn * wn * err_z
    band = cfg[I_BAND]
    acc_z -= integral(state, Z_INTEGRAL, err_z, velocity_w[2], dt, cfg[Z_GAIN], cfg[Z_LIMIT],
                      band)
    acc_x -= integral(state, XY_INTEGRAL, pos_w[0] - setpoint_w[0], velocity_w[0], dt,
                      cfg[XY_GAIN], cfg[XY_LIMIT], band)
    acc_y -= integral(state, XY_INTEGRAL + 1, pos_w[1] - setpoint_w[1], velocity_w[1], dt,
                      cfg[XY_GAIN], cfg[XY_LIMIT], band)
    a_xy = cfg[ACC_XY] + weight * (cfg[ACC_XY_SPIN] - cfg[ACC_XY])
    h = math.hypot(acc_x, acc_y)
    if h > a_xy:
        s = a_xy / h
        acc_x *= s
        acc_y *= s
    nb_x, nb_y, nb_z = sp[SCH_N], sp[SCH_N + 1], sp[SCH_N + 2]
    n_act_x, n_act_y, n_act_z = apply(rot, nb_x, nb_y, nb_z)     # n_bar in the world
    if math.isnan(state[HOLD_ACC]):
        d = max(n_act_z, 0.5)
        state[HOLD_ACC] = gravity * n_act_x / d
        state[HOLD_ACC + 1] = gravity * n_act_y / d
    if cfg[HOLD] != 0.0:
        acc_x += weight * state[HOLD_ACC]
        acc_y += weight * state[HOLD_ACC + 1]
    acc_z = min(cfg[ACC_Z], max(-cfg[ACC_Z], acc_z))
    thrust_x, thrust_y, thrust_z = acc_x + 0.0, acc_y + 0.0, acc_z + gravity
    n_des_x, n_des_y, n_des_z = unit(thrust_x, thrust_y, thrust_z)
    n_b = apply_t(rot, n_des_x, n_des_y, n_des_z)               # n_B = R^T n_w,des
    total = vp[MASS] * thrust_z / max(n_act_z, cfg[COS_TILT])

    # reduced-attitude LQR, eq. (reduced_atti)
    a, b, o = int(cfg[ROTOR_A]), int(cfg[ROTOR_B]), int(cfg[ROTOR_O])
    n_x = int(cfg[N_STATES])
    x = work[W_X:W_X + MAX_STATES]
    x[:] = 0.0
    x[0] = p - sp[SCH_ZETA]
    x[1] = q - sp[SCH_ZETA + 1]
    x[2] = n_b[0] - sp[SCH_ZETA + 2]
    x[3] = n_b[1] - sp[SCH_ZETA + 3]
    if cfg[LAG] != 0.0:
        wrench(vp, motor[_motor.SPEEDS:_motor.SPEEDS + 4], r, vx_b, vy_b, ones, f_est)
        x[4] = f_est[6 + b] - f_est[6 + a] - sp[SCH_DIFF]
        x[5] = (f_est[6 + o] - sp[SCH_OPP]) if o >= 0 else 0.0
    u1 = 0.0
    u2 = 0.0
    for j in range(n_x):
        u1 += sp[SCH_K + j] * x[j]
        u2 += sp[SCH_K + MAX_STATES + j] * x[j]
    u1, u2 = -u1, -u2

    # allocation: thrusts -> rotor speeds (eq. (prop_f) inverted at the measured r)
    uxy = work[W_UXY:W_UXY + 4]
    hub_air_speed_sq(vp, r, vx_b, vy_b, uxy)
    vmax = vp[SPEED_MAX]
    f_opp = 0.0
    if o >= 0:
        f_opp = sp[SCH_OPP] + u2
        if cfg[POSITIVE_ONLY] != 0.0 and weight <= 0.0:
            f_opp = 0.0
        f_opp = min(max(f_opp, 0.0), max_thrust(vp, o, vmax, r, uxy[o]))
    f_lo = cfg[MIN_THRUST]
    f_hi = min(max_thrust(vp, a, vmax, r, uxy[a]), max_thrust(vp, b, vmax, r, uxy[b]))
    diff = min(max(sp[SCH_DIFF] + u1, f_lo - f_hi), f_hi - f_lo)
    f_split = f_opp
    if o >= 0 and cfg[SPLIT_REALISED] != 0.0:
        # the opposite rotor's thrust as its motor has realised it (the estimate, ESC-fused),
        # not as commanded: its motor lags, the pair makes up the difference
        if cfg[LAG] == 0.0:
            wrench(vp, motor[_motor.SPEEDS:_motor.SPEEDS + 4], r, vx_b, vy_b, ones, f_est)
        f_split = f_est[6 + o]
    f_a, f_b = split_thrust(total, diff, f_split, sp[SCH_AXIS], sp[SCH_AXIS + 1],
                            sp[SCH_AXIS + 2])
    shift = max(0.0, f_lo - min(f_a, f_b)) - max(0.0, max(f_a, f_b) - f_hi)
    f_a += shift                                            # keep the difference
    f_b += shift
    thrusts = diag[D_THRUSTS:D_THRUSTS + 4]
    thrusts[:] = 0.0
    thrusts[a] = f_a
    thrusts[b] = f_b
    if o >= 0:
        thrusts[o] = f_opp
    for i in range(4):
        cmd[i] = 0.0
        if (i == a or i == b or i == o) and thrusts[i] > 0.0:
            w = speed_for_thrust(vp, thrusts[i], i, r, uxy[i])
            cmd[i] = max(-vmax, min(vmax, w))
    _motor.set_command(motor, cmd)
    diag[D_R] = r
    diag[D_WEIGHT] = weight
    diag[D_U] = u1
    diag[D_U + 1] = u2
    diag[D_N_DES] = n_des_x
    diag[D_N_DES + 1] = n_des_y
    diag[D_N_DES + 2] = n_des_z
    diag[D_TILT] = math.acos(max(-1.0, min(1.0, n_act_z)))
    diag[D_R_MODEL] = modelled
