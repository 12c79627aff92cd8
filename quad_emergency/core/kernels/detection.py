"""Compiled per-sample kernels of the rotor-failure detector (:mod:`..detection`).

The residuals of :class:`~quad_emergency.core.detection.RotorFailureDetector` per IMU sample
(body FLU): each rotor's predicted contribution, from eqs. (prop_f), (prop_tau) and the
reaction moment (:func:`.rotor.wrench`) and its gyroscopic term in eq. (rot_motion); the
integrated angular residual ``D`` and the specific-force residual ``e`` of eq. (trans_motion);
the ring buffers the tests read; the de-rotated drag filter of the post-latch monitor; and the
fixed-shape screen (one FIR filter per channel and parameter). The detector's state lives in
float64 arrays (offsets ``ST_*`` of the vector ``st``, ``RING_*`` of the int64 vector
``ring``) so that a compiled loop can call these kernels sample after sample.
"""

import math

import numpy as np

from .jit import njit
from .params import INERTIA_INV, IPA_X, rotor_block
from .rigid_body import angular_acceleration
from .rotor import wrench

#: fields per rotor and sample in the contribution rows: C (3), c (3), L (3), M (3)
FIELDS = 12
# offsets in the state vector ``st`` (float64, ST_SIZE)
ST_D = 0          # integrated angular residual D (3) [rad/s]
ST_E = 3          # specific-force residual e (3) [m/s^2]
ST_GYRO = 6       # the previous sample's gyro (3) [rad/s]
ST_B = 9          # the previous sample's model angular acceleration b (3) [rad/s^2]
ST_YAW = 12       # integrated gyro z [rad]
ST_DRAG = 13      # filtered drag residual (2), frame that does not spin [m/s^2]
ST_AIRSPEED = 15  # de-rotated, filtered drag airspeed [m/s]
ST_TURN = 16      # airspeed x |yaw rate| [m/s^2]
ST_SIZE = 17
# offsets in the ring-buffer counters ``ring`` (int64)
RING_POS = 0      # next row of the residual buffer
RING_HPOS = 1     # next row of the contribution history
RING_FILL = 2     # samples since the windows restarted
RING_SIZE = 3


@njit
def body_angular_acceleration(vp, gyro, out):
    """Fill ``out`` (3,) with eq. (rot_motion) without rotors [rad/s^2; body FLU].

    ``I^-1 (-K_d omega - omega x I omega)``: :func:`.rigid_body.angular_acceleration` with the
    rotors stopped and no rotor moment.
    """
    none = np.zeros(4)
    angular_acceleration(vp, gyro[0], gyro[1], gyro[2], none, none, none[0:3], out)


@njit
def contributions(vp, jrot, mass, gyro, w, out):
    """Fill ``out`` (4, FIELDS) with each rotor's predicted part [C = 0, c, L, M].

    ``c = I^-1 (tau_i - omega x I_p w_i a_i)`` [rad/s^2] (rotor i's wrench, eqs. (prop_f),
    (prop_tau) and the reaction moment, and its gyroscopic term in eq. (rot_motion)),
    ``L = f_i a_i / m`` [m/s^2] (its specific force, eq. (trans_motion)) and ``M = J_i w_i``
    [rad/s] with ``J = jrot`` (3, 4) = ``I^-1 I_p a_i`` (its momentum as body rate). ``gyro``
    [rad/s; body FLU], ``w`` (4,) the predicted signed rotor speeds [rad/s]. The integral ``C``
    is left at 0 (:func:`residual_step` fills it). A stopped rotor's row is all 0.
    """
    p, q, r = gyro[0], gyro[1], gyro[2]
    speeds = np.zeros(4)
    eff = np.ones(4)
    wr = np.zeros(10)
    for i in range(4):
        for f in range(FIELDS):
            out[i, f] = 0.0
        wi = w[i]
        if wi == 0.0:
            continue
        speeds[i] = wi
        wrench(vp, speeds, r, 0.0, 0.0, eff, wr)
        speeds[i] = 0.0
        b = rotor_block(i)
        hx, hy, hz = vp[b + IPA_X] * wi, vp[b + IPA_X + 1] * wi, vp[b + IPA_X + 2] * wi
        mx = wr[3] - (q * hz - r * hy)
        my = wr[4] - (r * hx - p * hz)
        mz = wr[5] - (p * hy - q * hx)
        for k in range(3):
            j = INERTIA_INV + 3 * k
            out[i, 3 + k] = vp[j] * mx + vp[j + 1] * my + vp[j + 2] * mz
            out[i, 6 + k] = wr[k] / mass
            out[i, 9 + k] = jrot[k, i] * wi


@njit
def track_airspeed(st, dt, yaw_rate, ex, ey, gain, kx, ky):
    """Update the monitor's de-rotated drag filter in ``st`` from the lateral residual.

    The drag ``-K_D v_air / m`` of eq. (trans_motion) is what the lateral specific-force
    residual ``(ex, ey)`` [m/s^2; body FLU] holds; rotated by the integrated yaw (``dt`` [s],
    ``yaw_rate`` [rad/s]) into a frame that does not spin and filtered (``gain``), divided by
    ``K_D / m`` (``kx``, ``ky`` [1/s]) it gives ``st[ST_AIRSPEED]`` [m/s]; times ``|yaw_rate|``
    ``st[ST_TURN]`` [m/s^2].
    """
    yaw = (st[ST_YAW] + yaw_rate * dt) % (2.0 * math.pi)
    st[ST_YAW] = yaw
    cy, sy = math.cos(yaw), math.sin(yaw)
    st[ST_DRAG] += gain * (cy * ex - sy * ey - st[ST_DRAG])
    st[ST_DRAG + 1] += gain * (sy * ex + cy * ey - st[ST_DRAG + 1])
    vx = st[ST_DRAG] / kx if kx > 0.0 else 0.0
    vy = st[ST_DRAG + 1] / ky if ky > 0.0 else 0.0
    st[ST_AIRSPEED] = math.hypot(vx, vy)
    st[ST_TURN] = st[ST_AIRSPEED] * abs(yaw_rate)


@njit
def push(buf, hist, ring, d, e, rows):
    """Append one sample: residuals ``d`` (3), ``e`` (3) and contributions ``rows`` (4, 12).

    ``buf`` (2 B, 6) and ``hist`` (2 n, 4, 12) are written twice, so that
    ``buf[pos:pos + B]`` and ``hist[hpos:hpos + n]`` are the windows, oldest first.
    """
    size, n = buf.shape[0] // 2, hist.shape[0] // 2
    p, q = ring[RING_POS], ring[RING_HPOS]
    for k in range(3):
        buf[p, k] = buf[p + size, k] = d[k]
        buf[p, 3 + k] = buf[p + size, 3 + k] = e[k]
    for i in range(4):
        for f in range(FIELDS):
            hist[q, i, f] = hist[q + n, i, f] = rows[i, f]
    ring[RING_POS] = (p + 1) % size
    ring[RING_HPOS] = (q + 1) % n
    ring[RING_FILL] += 1


@njit
def residual_step(vp, jrot, mass, gyro, accel, w, w_old, dt, extra, restart, drag,
                  st, contrib, prev, buf, hist, ring):
    """Take one IMU sample into the residuals and the buffers (``st``, ``contrib``, ``ring``).

    Parameters
    ----------
    vp : float64 array
        Vehicle parameters (:func:`~.params.pack_vehicle`).
    jrot : float64 array (3, 4)
        ``I^-1 I_p a_i`` [body rate per rad/s of rotor speed].
    mass : float
        [kg]
    gyro, accel : float64 arrays (3,)
        The sample [rad/s], [m/s^2] (body FLU).
    w, w_old : float64 arrays (4,)
        Predicted rotor speeds now and at the previous sample [rad/s].
    dt : float
        Time since the previous sample [s] (unused on a restart).
    extra : int
        Samples lost inside the interval: interpolated into the buffers.
    restart : bool
        The windows restart (first sample, dropout): ``D = 0``, ``C = 0``, fill 0.
    drag : float64 array (3,)
        The airspeed filter's time constant [s] and ``K_D / m`` in x, y [1/s].
    st : float64 array (ST_SIZE,)
        Detector state (``ST_*``), updated.
    contrib, prev : float64 arrays (4, FIELDS)
        Filled with this sample's contributions; ``prev`` holds the previous sample's and is
        overwritten with this one's.
    buf, hist, ring
        The ring buffers (:func:`push`).

    The integrated angular residual (docs/detection.md):
    ``D_k = D_{k-1} + (y_k - y_{k-1}) - (b_{k-1} + b_k) dt / 2 + J (w_k - w_{k-1})`` with ``b``
    the model's angular acceleration without the rotor-reaction term (eq. (rot_motion) is
    additive over the rotors), ``e_k = accel_k - sum_i f_i a_i / m`` (eq. (trans_motion)
    without drag) and ``C`` the trapezoid integral of each rotor's ``c``.

    Returns
    -------
    int
        Samples interpolated (``extra``, or 0 on a restart).
    """
    contributions(vp, jrot, mass, gyro, w, contrib)
    b = np.zeros(3)
    body_angular_acceleration(vp, gyro, b)
    e = np.zeros(3)
    for k in range(3):
        b[k] = b[k] + contrib[0, 3 + k] + contrib[1, 3 + k] + contrib[2, 3 + k] \
            + contrib[3, 3 + k]
        e[k] = accel[k] - contrib[0, 6 + k] - contrib[1, 6 + k] - contrib[2, 6 + k] \
            - contrib[3, 6 + k]
    filled = 0
    d = np.zeros(3)
    if restart:
        ring[RING_FILL] = 0
    else:
        for k in range(3):
            acc = 0.0
            for i in range(4):
                acc += jrot[k, i] * (w[i] - w_old[i])
            d[k] = st[ST_D + k] + (gyro[k] - st[ST_GYRO + k]
                                   - 0.5 * (st[ST_B + k] + b[k]) * dt + acc)
        for i in range(4):                      # C = integral of c (trapezoid)
            for k in range(3):
                contrib[i, k] = prev[i, k] + 0.5 * (prev[i, 3 + k] + contrib[i, 3 + k]) * dt
        dm, em, rows = np.zeros(3), np.zeros(3), np.zeros((4, FIELDS))
        for m in range(1, extra + 1):           # lost samples inside the interval
            frac = m / (extra + 1.0)
            for k in range(3):
                dm[k] = st[ST_D + k] + frac * (d[k] - st[ST_D + k])
                em[k] = st[ST_E + k] + frac * (e[k] - st[ST_E + k])
            for i in range(4):
                for f in range(FIELDS):
                    rows[i, f] = prev[i, f] + frac * (contrib[i, f] - prev[i, f])
            push(buf, hist, ring, dm, em, rows)
            filled += 1
        track_airspeed(st, dt, gyro[2], e[0], e[1], min(1.0, dt / drag[0]), drag[1], drag[2])
    push(buf, hist, ring, d, e, contrib)
    for k in range(3):
        st[ST_D + k] = d[k]
        st[ST_E + k] = e[k]
        st[ST_GYRO + k] = gyro[k]
        st[ST_B + k] = b[k]
    for i in range(4):
        for f in range(FIELDS):
            prev[i, f] = contrib[i, f]
    return filled


@njit
def channel_filters(base, taps, first, trend, starts, buf, pos, out):
    """Fill ``out`` (F,) with FIR filters over the buffer ``buf[pos:pos + B]`` (6 channels).

    Filter ``i`` is a baseline ``base[i, 0] + base[i, 1] trend_j`` over the whole buffer
    (``trend`` (B,)) plus the taps ``taps[i, :B - first[i]]`` on the samples
    ``first[i]..B-1`` (its fault window); the filters of channel ``c`` are
    ``starts[c]:starts[c + 1]``: ``out[i] = sum_j filter_i[j] buf[pos + j, c]``.
    """
    size = trend.shape[0]
    for c in range(6):
        s0 = 0.0
        s1 = 0.0
        for j in range(size):
            y = buf[pos + j, c]
            s0 += y
            s1 += trend[j] * y
        for i in range(starts[c], starts[c + 1]):
            acc = 0.0
            f = first[i]
            for j in range(f, size):
                acc += taps[i, j - f] * buf[pos + j, c]
            out[i] = base[i, 0] * s0 + base[i, 1] * s1 + acc


@njit
def row_norms(vals, slot, out):
    """Fill ``out`` (rows,) with ``sum_p vals[slot[r, p]]^2`` over the slots ``>= 0``."""
    for r in range(slot.shape[0]):
        acc = 0.0
        for p in range(slot.shape[1]):
            s = slot[r, p]
            if s >= 0:
                acc += vals[s] * vals[s]
        out[r] = acc


@njit
def screen(base, taps, first, trend, starts, slot, required, buf, pos, fill, vals, chi):
    """Return the largest fixed-shape chi^2 of the rows ready at ``fill`` samples.

    ``chi`` (rows,) is filled with ``|w|^2`` of each row (:func:`channel_filters` with the
    whitened filters, :func:`row_norms`), 0 for a row needing more than ``fill`` samples.
    """
    channel_filters(base, taps, first, trend, starts, buf, pos, vals)
    row_norms(vals, slot, chi)
    top = 0.0
    for r in range(chi.shape[0]):
        if required[r] > fill:
            chi[r] = 0.0
        elif chi[r] > top:
            top = chi[r]
    return top
