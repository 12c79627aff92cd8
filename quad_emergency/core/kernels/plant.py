"""The simulated vehicle's step and sensors, compiled (see :mod:`quad_emergency.core.sim`).

``running`` marks the rotors that have not failed completely (1.0) and those stopped (0.0);
noise rows are standard-normal draws taken by the simulator from its own generators, so the
random streams and their order are the simulator's, not numba's.
"""

import math

from .frames import apply, cross, rotmat
from .jit import njit_inline
from .params import SENSOR, SPEED_MAX, SPIN, rotor_block
from .rigid_body import rk4


@njit_inline
def limit_command(vp, cmd, running, out):
    """Fill ``out`` (4,) with ``cmd`` clipped to [0, max speed] in each spin direction.

    Stopped rotors (``running[i] == 0``) and NaN commands get 0.
    """
    wmax = vp[SPEED_MAX]
    for i in range(4):
        s = vp[rotor_block(i) + SPIN]
        c = s * cmd[i]
        out[i] = s * (c if c < wmax else wmax) if c > 0.0 and running[i] != 0.0 else 0.0


@njit_inline
def step(vp, s, dt, cmd, wind_w, eff, stop_speed, out, sf, work):
    """Advance the vehicle by one RK4 step into ``out``; return the motor energy [J].

    A motor commanded to 0 stops once it is slower than ``stop_speed`` [rad/s] (an ESC
    cut-off): the lag alone never reaches 0 and eq. (prop_f) would credit a slowly turning
    rotor with the freestream thrust. ``work``: scratch of :func:`.rigid_body.rk4`.
    """
    energy = rk4(vp, s, dt, cmd, wind_w, eff, out, sf, work)
    for i in range(4):
        if cmd[i] == 0.0 and -stop_speed < out[13 + i] < stop_speed:
            out[13 + i] = 0.0
    return energy


@njit_inline
def add_noise(values, bias, sd, noise, out):
    """Fill ``out`` with ``(values + bias) + sd * noise`` element-wise (one sensor axis set)."""
    for j in range(values.shape[0]):
        out[j] = values[j] + bias[j] + sd * noise[j]


@njit_inline
def perturb_quaternion(q, dx, dy, dz, out):
    """Fill ``out`` (4,) with unit ``q`` (w, x, y, z) rotated by the small body rotation d."""
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    hx, hy, hz = 0.5 * dx, 0.5 * dy, 0.5 * dz
    w = qw - qx * hx - qy * hy - qz * hz           # q (x) (1, d / 2)
    x = qx + qw * hx + qy * hz - qz * hy
    y = qy + qw * hy - qx * hz + qz * hx
    z = qz + qw * hz + qx * hy - qy * hx
    n = math.sqrt(w * w + x * x + y * y + z * z)
    out[0], out[1], out[2], out[3] = w / n, x / n, y / n, z / n


#: A reader (the detector, the fault-tolerant law) counts a gyro axis at or beyond this
#: fraction of its full scale as clipped: noise rides on the clip level, so an exact
#: comparison with it would miss most clipped samples.
CLIPPED_FRACTION = 0.98


@njit_inline
def saturate(values, limit, out):
    """Clip each of ``values`` to ``[-limit, limit]`` into ``out`` (a gyro's range)."""
    for j in range(values.shape[0]):
        out[j] = min(max(values[j], -limit), limit)


@njit_inline
def sense_imu(vp, s, sf_cm, gyro_bias, accel_bias, gyro_sd, accel_sd, gyro_noise, accel_noise,
              noisy, gyro_range, gyro, accel):
    """Fill ``gyro`` and ``accel`` (3,) with an IMU sample at the sensor point [body FLU].

    The gyro reads the body rates (the same at every point of a rigid body) plus bias and
    noise, clipped to ``+-gyro_range`` [rad/s] per axis. The accelerometer reads the specific
    force at the centre of mass ``sf_cm`` plus the centripetal term ``w x (w x d)`` of the
    lever arm ``d`` (``vp[SENSOR]``) plus bias and noise [m/s^2] (the angular-acceleration
    term ``w' x d`` is left out: below 0.5 m/s^2 per cm during the spin-up).
    """
    p, q, r = s[10], s[11], s[12]
    dx, dy, dz = vp[SENSOR], vp[SENSOR + 1], vp[SENSOR + 2]
    vx, vy, vz = cross(p, q, r, dx, dy, dz)
    cx, cy, cz = cross(p, q, r, vx, vy, vz)
    if noisy:
        for j in range(3):
            gyro[j] = s[10 + j] + gyro_bias[j] + gyro_sd * gyro_noise[j]
        accel[0] = sf_cm[0] + cx + accel_bias[0] + accel_sd * accel_noise[0]
        accel[1] = sf_cm[1] + cy + accel_bias[1] + accel_sd * accel_noise[1]
        accel[2] = sf_cm[2] + cz + accel_bias[2] + accel_sd * accel_noise[2]
    else:
        for j in range(3):
            gyro[j] = s[10 + j]
        accel[0], accel[1], accel[2] = sf_cm[0] + cx, sf_cm[1] + cy, sf_cm[2] + cz
    saturate(gyro, gyro_range, gyro)


@njit_inline
def sense_odometry(vp, s, sd, noise, noisy, gyro_range, out):
    """Fill ``out`` (13,) with an odometry sample: pos, vel [world ENU], quat, body rates.

    The state estimate at the sensor point (``d = vp[SENSOR]``): ``pos + R d`` and
    ``vel + R (w x d)``, plus white noise of the standard deviations ``sd`` (position,
    velocity, attitude, rate); the attitude is perturbed by a small body rotation; the rates
    are a filtered gyro: noisy and clipped to ``+-gyro_range`` [rad/s] like the gyro.
    """
    rot = rotmat(s[6:10])
    dx, dy, dz = vp[SENSOR], vp[SENSOR + 1], vp[SENSOR + 2]
    ox, oy, oz = apply(rot, dx, dy, dz)
    wx, wy, wz = cross(s[10], s[11], s[12], dx, dy, dz)
    vx, vy, vz = apply(rot, wx, wy, wz)
    out[0], out[1], out[2] = s[0] + ox, s[1] + oy, s[2] + oz
    out[3], out[4], out[5] = s[3] + vx, s[4] + vy, s[5] + vz
    if noisy:
        for i in range(3):
            out[i] += sd[0] * noise[i]
            out[3 + i] += sd[1] * noise[3 + i]
            out[10 + i] = s[10 + i] + sd[3] * noise[9 + i]
        sa = sd[2]
        perturb_quaternion(s[6:10], sa * noise[6], sa * noise[7], sa * noise[8], out[6:10])
    else:
        for i in range(7):
            out[6 + i] = s[6 + i]
    saturate(out[10:13], gyro_range, out[10:13])


# -- odometry latency: a ring of measured samples (stamp + 13 values) ------------------------
RING_HEAD, RING_COUNT = 0, 1                  # ``ring_idx``: int64 array (2,)


@njit_inline
def ring_push(ring, ring_idx, t, row):
    """Append the sample ``row`` (13,) measured at ``t`` [s] to the ring (full: drop oldest)."""
    n = ring.shape[0]
    if ring_idx[RING_COUNT] == n:
        ring_idx[RING_HEAD] = (ring_idx[RING_HEAD] + 1) % n
        ring_idx[RING_COUNT] -= 1
    k = (ring_idx[RING_HEAD] + ring_idx[RING_COUNT]) % n
    ring[k, 0] = t
    ring[k, 1:14] = row
    ring_idx[RING_COUNT] += 1


@njit_inline
def ring_deliver(ring, ring_idx, t, latency, out):
    """Copy into ``out`` (14,) the newest sample measured ``latency`` [s] before ``t`` or
    earlier, dropping it and the older ones from the ring; return True if one was due."""
    due = False
    n = ring.shape[0]
    while ring_idx[RING_COUNT] > 0:
        k = ring_idx[RING_HEAD]
        if ring[k, 0] + latency > t + EPS_T:
            break
        out[:] = ring[k]
        ring_idx[RING_HEAD] = (k + 1) % n
        ring_idx[RING_COUNT] -= 1
        due = True
    return due


# -- sample instants -------------------------------------------------------------------------
TICK_T0, TICK_PERIOD, TICK_NEXT = 0, 1, 2     # a ticker: float64 array (3,)
EPS_T = 1e-9                                  # [s] tolerance when comparing times


@njit_inline
def ticker_due(tick, t):
    """Return True (and move ``tick`` on to the following instant) if ``t`` reached the next.

    Sample instants are ``t0 + j period``; ``tick`` holds (t0, period, next) [s].
    """
    if t < tick[TICK_NEXT] - EPS_T:
        return False
    j = math.floor((t - tick[TICK_T0]) / tick[TICK_PERIOD] + 1e-6) + 1
    tick[TICK_NEXT] = tick[TICK_T0] + j * tick[TICK_PERIOD]
    return True


# -- wind ------------------------------------------------------------------------------------
# wind parameters ``wv``: constant part, turbulence std and time constants, 1-cosine gust
WIND, TURB_STD, TURB_TAU, GUST_AMP, GUST_START, GUST_DURATION = 0, 3, 6, 9, 12, 13
WIND_SIZE = 14


@njit_inline
def turbulent(wv):
    """Return True if the wind has a turbulent part (a draw per step)."""
    return wv[TURB_STD] != 0.0 or wv[TURB_STD + 1] != 0.0 or wv[TURB_STD + 2] != 0.0


@njit_inline
def wind_at(wv, turb, t, dt, noise, out):
    """Fill ``out`` (3,) with the wind at ``t`` [s] after advancing the turbulence by ``dt``.

    Constant part + first-order Gauss-Markov turbulence per axis (``turb`` (3,), advanced in
    place with the standard-normal ``noise`` row when ``dt > 0``: ``a = exp(-dt / tau)``,
    ``x <- a x + std sqrt(1 - a^2) n``) + the 1-cosine gust ``amp (1 - cos(2 pi (t - t0) /
    T)) / 2`` while ``t0 <= t <= t0 + T`` [m/s; world ENU].
    """
    if dt > 0.0 and turbulent(wv):
        for i in range(3):
            a = math.exp(-dt / wv[TURB_TAU + i])
            turb[i] = a * turb[i] + wv[TURB_STD + i] * math.sqrt(1 - a * a) * noise[i]
    for i in range(3):
        out[i] = wv[WIND + i] + turb[i]
    t0, length = wv[GUST_START], wv[GUST_DURATION]
    gusty = wv[GUST_AMP] != 0.0 or wv[GUST_AMP + 1] != 0.0 or wv[GUST_AMP + 2] != 0.0
    if gusty and t0 <= t <= t0 + length:
        shape = 0.5 * (1.0 - math.cos(2.0 * math.pi * (t - t0) / length))
        for i in range(3):
            out[i] += wv[GUST_AMP + i] * shape
