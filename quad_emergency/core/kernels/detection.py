"""Compiled per-sample kernels of the rotor-failure detector (:mod:`..detection`).

The residuals of :class:`~quad_emergency.core.detection.RotorFailureDetector` per IMU sample
(body FLU): each rotor's predicted contribution, from eqs. (prop_f), (prop_tau) and the
reaction moment (:func:`.rotor.wrench`) and its gyroscopic term in eq. (rot_motion); the
integrated angular residual ``D`` and the specific-force residual ``e`` of eq. (trans_motion);
the ring buffers the tests read; the de-rotated drag filter of the post-latch monitor; the
fixed-shape screen (one FIR filter per channel and parameter); the template and level tests
(GLR of a common loss amplitude); the motor model that predicts the rotor speeds from the
commands; and the IMU health checks.

The whole detector lives in two arrays, ``fw`` (float64) and ``iw`` (int64), built by
:func:`pack_workspace` from named blocks (``B_*``, ``I_*``; the state vector ``st`` with its
``ST_*`` offsets, the ring buffers, the filters, the metrics, the template arrays, the test
outputs), plus the pending-command queue of the motor model. :func:`imu_step` takes one IMU
sample with no Python object and returns a code (``STEP_*`` bits) that says whether Python
must look: a rejected sample, an IMU fault, a dropout (:func:`imu_resume` finishes the sample
after Python took the across-dropout reference), a decision candidate or a sample whose tests
Python runs itself. A compiled loop can call it sample after sample and return to Python only
on those codes. The compiled entry points take their array arguments without reference counts
(:func:`.jit.borrow`).
"""

import math

import numpy as np

from .jit import borrow, c_view, njit, njit_inline
from .motor import ring_store
from .params import ACC_MAX, INERTIA_INV, IPA_X, T_MOTOR, rotor_block
from .plant import CLIPPED_FRACTION, limit_command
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
ST_T_IMU = 17     # time of the last accepted IMU sample [s]; NaN: none
ST_PREV = 18      # time of the last sample in the windows [s]; NaN: the windows restart
ST_ARMED_AT = 19  # the tests run from this time [s]; NaN: no command yet
ST_SAMPLES = 20   # accepted IMU samples
ST_GAPS = 21      # IMU dropouts
ST_FILLED = 22    # samples interpolated across single lost samples
ST_MAX = 23       # largest g (or its chi^2 bound) of the last sample
ST_PEAK = 24      # largest ST_MAX since the reset
ST_MON_REF = 25   # post-latch refusals (RotorFailureDetector.monitor_refusals)
ST_GAP = 26       # 1.0: an across-dropout test is open (Python runs the tests)
ST_IMU_FAULT = 27  # 1.0: the IMU stream is not trusted
ST_FLOOR = 28     # the GLR threshold now (lowered while ESC telemetry flags an open set)
ST_SCREEN_ONLY = 29  # 1.0: after a decision with telemetry and no ESC flag: screen only
ST_NACT = 30      # rotor sets still tested (the first rows of the ``hyp`` block)
ST_PY_EVAL = 31   # 1.0: Python runs every evaluation (``record``)
ST_ROWS = 32      # rows of ``g``, ``amp``, ``fit_ok``, ``g_iso`` the last tests filled
ST_SUMS = 33      # the residual buffer's baseline sums (12, :func:`baseline_sums`)
ST_T_ESC = 45     # time of the last accepted ESC telemetry [s]; NaN: none
ST_T_CMD = 46     # time of the last accepted command [s]; NaN: none
ST_ESC_COUNT = 47  # consecutive ESC deficit samples per rotor (4)
ST_CLIPS = 51     # clipped IMU samples since the last sample in the windows
ST_ESC_NEXT = 52  # the prediction being checked (4), kept in the ring by take_telemetry
ST_ESC_POS = 56   # ring slot of the newest kept prediction
ST_ESC_RING = 57  # ESC_SLOTS x (stamp [s], the slowest prediction of the 4 rotors [rad/s])
#: Predictions kept for the delay window (at 1 kHz telemetry: 8 ms).
ESC_SLOTS = 8
ST_SIZE = ST_ESC_RING + 5 * ESC_SLOTS
# offsets in the detector parameters ``dp`` (float64, DP_SIZE)
DP_MASS = 0       # [kg]
DP_DRAG = 1       # the airspeed filter's time constant [s] and K_D / m in x, y [1/s] (3)
DP_PERIOD = 4     # nominal IMU period [s]
DP_MAX_GAP = 5    # [IMU periods]
DP_WARMUP = 6     # [s]
DP_SCREEN = 7     # 1.0: skip the tests of a sample the screen clears
DP_FIT_LEVEL = 8  # chi^2 fit threshold of the level rows
DP_FIT_ALLOW = 9  # fit_allowance [-]
DP_MIN_LOSS = 10  # min_loss_fraction [-]
DP_MAX_LOSS = 11  # max_loss_fraction [-]
DP_SIZE = 12
# offsets in the ring-buffer counters ``ring`` (int64)
RING_POS = 0      # next row of the residual buffer
RING_HPOS = 1     # next row of the contribution history
RING_FILL = 2     # samples since the windows restarted
RING_SIZE = 3


@njit_inline
def body_angular_acceleration(vp, gyro, out):
    """Fill ``out`` (3,) with eq. (rot_motion) without rotors [rad/s^2; body FLU].

    ``I^-1 (-K_d omega - omega x I omega)``: :func:`.rigid_body.angular_acceleration` with the
    rotors stopped and no rotor moment.
    """
    none = np.zeros(4)
    angular_acceleration(vp, gyro[0], gyro[1], gyro[2], none, none, none[0:3], out)


@njit_inline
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


@njit_inline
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


@njit_inline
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


@njit_inline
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
        if extra > 0:
            _interpolate(st, d, e, contrib, prev, extra, buf, hist, ring)
            filled = extra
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
def _interpolate(st, d, e, contrib, prev, extra, buf, hist, ring):
    """Push ``extra`` samples lost inside the interval, linear between the last and now."""
    st, d, e, contrib, prev = borrow(st), borrow(d), borrow(e), borrow(contrib), borrow(prev)
    buf, hist, ring = borrow(buf), borrow(hist), borrow(ring)
    dm, em, rows = np.zeros(3), np.zeros(3), np.zeros((4, FIELDS))
    for m in range(1, extra + 1):
        frac = m / (extra + 1.0)
        for k in range(3):
            dm[k] = st[ST_D + k] + frac * (d[k] - st[ST_D + k])
            em[k] = st[ST_E + k] + frac * (e[k] - st[ST_E + k])
        for i in range(4):
            for f in range(FIELDS):
                rows[i, f] = prev[i, f] + frac * (contrib[i, f] - prev[i, f])
        push(buf, hist, ring, dm, em, rows)


@njit
def channel_filters(base, taps, first, lanes, trend, buf, pos, out):
    """Fill ``out`` (F,) with FIR filters over the buffer ``buf[pos:pos + B]`` (6 channels).

    Filter ``k`` on channel ``c`` is a baseline ``base[k, 0] + base[k, 1] trend_j`` over the
    whole buffer (``trend`` (B,)) plus taps on its row's window: the filters are in lane
    groups ``g`` (``lanes`` (G, 6): the filter of lane ``c``, which reads channel ``c``, or
    -1) with the taps ``taps[g, :B - first[g], c]`` on the samples ``first[g]..B-1``:
    ``out[k] = sum_j filter_k[j] buf[pos + j, c]``.
    """
    base, taps, first, lanes = borrow(base), borrow(taps), borrow(first), borrow(lanes)
    trend, buf, out = borrow(trend), borrow(buf), borrow(out)
    sums = np.zeros(12)
    baseline_sums(trend, buf, pos, sums)
    window_filters(base, taps, first, lanes, sums, buf, pos, trend.shape[0], out)


@njit_inline
def baseline_sums(trend, buf, pos, sums):
    """Fill ``sums`` (12,) with each channel's ``sum_j y_j`` (6), then ``sum_j trend_j y_j``.

    ``y_j = buf[pos + j, c]`` over the buffer (B samples, ``trend`` (B,)).
    """
    size = trend.shape[0]
    for c in range(6):
        s0 = 0.0
        s1 = 0.0
        for j in range(size):
            y = buf[pos + j, c]
            s0 += y
            s1 += trend[j] * y
        sums[c] = s0
        sums[6 + c] = s1


@njit_inline
def slide_sums(trend, sums, old, new):
    """Move :func:`baseline_sums` one sample on: ``old`` (6,) left the buffer, ``new`` came.

    With ``y'_j = y_{j+1}`` and ``trend_{j-1} = trend_j - 1/B``:
    ``s1' = s1 - trend_0 old + trend_B new - s0' / B``, ``s0' = s0 - old + new``.
    """
    size = trend.shape[0]
    step = trend[1] - trend[0]
    last = trend[size - 1] + step               # trend_B, one past the newest
    for c in range(6):
        s0 = sums[c] - old[c] + new[c]
        sums[6 + c] = sums[6 + c] - trend[0] * old[c] + last * new[c] - step * s0
        sums[c] = s0


@njit_inline
def window_filters(base, taps, first, lanes, sums, buf, pos, size, out):
    """Fill ``out`` with :func:`channel_filters` given the buffer's baseline ``sums``.

    ``size`` is the buffer length B. A group's six lanes are summed side by side (independent
    sums, each in sample order).
    """
    acc = np.empty(6)
    for g in range(first.shape[0]):
        f = first[g]
        a0 = a1 = a2 = a3 = a4 = a5 = 0.0
        for j in range(f, size):
            t = taps[g, j - f]
            y = buf[pos + j]
            a0 += t[0] * y[0]
            a1 += t[1] * y[1]
            a2 += t[2] * y[2]
            a3 += t[3] * y[3]
            a4 += t[4] * y[4]
            a5 += t[5] * y[5]
        acc[0], acc[1], acc[2], acc[3], acc[4], acc[5] = a0, a1, a2, a3, a4, a5
        for c in range(6):
            k = lanes[g, c]
            if k >= 0:
                out[k] = base[k, 0] * sums[c] + base[k, 1] * sums[6 + c] + acc[c]


@njit_inline
def row_norms(vals, slot, out):
    """Fill ``out`` (rows,) with ``sum_p vals[slot[r, p]]^2`` over the slots ``>= 0``."""
    for r in range(slot.shape[0]):
        acc = 0.0
        for p in range(slot.shape[1]):
            s = slot[r, p]
            if s >= 0:
                acc += vals[s] * vals[s]
        out[r] = acc


@njit_inline
def screen(base, taps, first, lanes, slot, required, sums, buf, pos, size, fill, vals, chi):
    """Return the largest fixed-shape chi^2 of the rows ready at ``fill`` samples.

    ``chi`` (rows,) is filled with ``|w|^2`` of each row (:func:`window_filters` with the
    whitened filters and the baseline ``sums`` of ``buf[pos:pos + size]``, :func:`row_norms`),
    0 for a row needing more than ``fill`` samples.
    """
    window_filters(base, taps, first, lanes, sums, buf, pos, size, vals)
    row_norms(vals, slot, chi)
    top = 0.0
    for r in range(chi.shape[0]):
        if required[r] > fill:
            chi[r] = 0.0
        elif chi[r] > top:
            top = chi[r]
    return top


# -- the hypothesis tests -------------------------------------------------------------------------
TINY = 1e-12      # energies and weights below this count as 0
MODE_INSTANT = 0  # template modes (TemplateBank.modes)
MODE_LAG = 1


@njit
def glr_metric(chol, z, sig, g, amp, fit):
    """Fill ``g``, ``amp``, ``fit`` (H,) of one row's parameters ``z`` (P,), signatures (H, P).

    ``chol`` (P, P) whitens the parameters (``V^-1 = L L'``); the GLR of a common amplitude
    ``g = (s' V^-1 z)^2 / (s' V^-1 s)`` for ``A = s' V^-1 z / s' V^-1 s > 0`` (else 0) and
    ``fit = z' V^-1 z - g``.
    """
    chol, z, sig, g, amp = borrow(chol), borrow(z), borrow(sig), borrow(g), borrow(amp)
    fit = borrow(fit)
    n_p = z.shape[0]
    w = np.zeros(n_p)
    chi = 0.0
    for q in range(n_p):
        acc = 0.0
        for p in range(n_p):
            acc += chol[p, q] * z[p]
        w[q] = acc
        chi += acc * acc
    for h in range(sig.shape[0]):
        num = 0.0
        den = 0.0
        for q in range(n_p):
            sw = 0.0
            for p in range(n_p):
                sw += chol[p, q] * sig[h, p]
            num += w[q] * sw
            den += sw * sw
        ok = den > TINY
        safe = den if ok else 1.0
        a = num / safe if ok else 0.0
        amp[h] = a
        g[h] = num * num / safe if ok and a > 0.0 else 0.0
        fit[h] = chi - g[h]


@njit
def hypothesis_rows(hyp, hist, hh):
    """Fill ``hh`` (T, H, FIELDS) with each hypothesis's summed contributions per sample.

    ``hyp`` (H, 4) selects the rotors of each rotor set, ``hist`` (T, 4, FIELDS) the rows.
    """
    hyp, hist, hh = borrow(hyp), borrow(hist), borrow(hh)
    for t in range(hist.shape[0]):
        for h in range(hyp.shape[0]):
            for f in range(FIELDS):
                acc = 0.0
                for i in range(4):
                    acc += hyp[h, i] * hist[t, i, f]
                hh[t, h, f] = acc


@njit_inline
def template_value(mode, c, seg, base, lift_lag, e1, e2):
    """Return one template entry (channel ``c``: D_p, D_q, D_r, e_x, e_y, e_z) in its window.

    ``seg`` and ``base`` (FIELDS,) are the rotor set's [C, c, L, M] at the sample and at the
    onset; ``lift_lag = T/2 (1 - e2)``, ``e1 = exp(-t/T)``, ``e2 = exp(-2t/T)`` at the time
    ``t`` since the onset (:class:`~quad_emergency.core.detection.TemplateBank` has the forms).
    """
    if c < 3:
        d_c = seg[c] - base[c]
        if mode == MODE_INSTANT:
            return -d_c + (seg[9 + c] - base[9 + c])
        return -d_c + base[3 + c] * lift_lag + seg[9 + c] - base[9 + c] * e1
    k = c - 3
    if mode == MODE_INSTANT:
        return -seg[6 + k]
    return -(seg[6 + k] - base[6 + k] * e2)


@njit
def template_glr(modes, windows, lift_lag, e1, e2, x0, gram_inv, ramp_p, step_p, noise_var,
                 floor_ramp, floor_step, fit_dof, fit_allowance, buf, pos, hh,
                 g, amp, fit_ok, g_noise):
    """Fill the template tests (modes x windows, H) of the buffer ``buf[pos:pos + B]``.

    Each channel's template ``T`` (:func:`template_value`, from the hypothesis rows ``hh``
    (n_max + 1, H, FIELDS), oldest first) gives, with the baseline (offset + trend, ``x0``
    (B, 2), ``gram_inv = (x0' x0)^-1``) projected out, the amplitude ``a = T'P y / T'P T``
    with variance ``sigma^2 / T'P T`` plus the floors' projected ramp and step terms; the
    channels combine into the GLR ``g`` of a common amplitude ``A`` (``amp``), ``fit_ok``
    (1.0 if their disagreement is within the chi^2 tail ``fit_dof[dof]`` plus
    ``fit_allowance g``) and ``g_noise``, the data-space likelihood ratio with the sensor noise
    alone. Row ``m * len(windows) + n`` is mode ``modes[m]``, window ``windows[n]``.
    """
    modes, windows, lift_lag, e1 = borrow(modes), borrow(windows), borrow(lift_lag), borrow(e1)
    e2, x0, gram_inv, ramp_p = borrow(e2), borrow(x0), borrow(gram_inv), borrow(ramp_p)
    step_p, noise_var, floor_ramp = borrow(step_p), borrow(noise_var), borrow(floor_ramp)
    floor_step, fit_dof, buf, hh = borrow(floor_step), borrow(fit_dof), borrow(buf), borrow(hh)
    g, amp, fit_ok, g_noise = borrow(g), borrow(amp), borrow(fit_ok), borrow(g_noise)
    size = x0.shape[0]
    n_max = hh.shape[0] - 1
    tail = size - n_max
    s = np.zeros((2, 6))
    for j in range(size):
        for c in range(6):
            y = buf[pos + j, c]
            s[0, c] += x0[j, 0] * y
            s[1, c] += x0[j, 1] * y
    py = np.zeros((n_max, 6))
    for c in range(6):
        b0 = gram_inv[0, 0] * s[0, c] + gram_inv[0, 1] * s[1, c]
        b1 = gram_inv[1, 0] * s[0, c] + gram_inv[1, 1] * s[1, c]
        for j in range(n_max):
            py[j, c] = buf[pos + tail + j, c] - (x0[tail + j, 0] * b0 + x0[tail + j, 1] * b1)
    n_fit = fit_dof.shape[0]
    n_w = windows.shape[0]
    u = np.zeros(6)
    energy = np.zeros(6)
    pr = np.zeros(6)
    ps = np.zeros(6)
    weight = np.zeros(6)
    est = np.zeros(6)
    for m in range(modes.shape[0]):
        for n in range(n_w):
            first = n_max - windows[n]              # hist row of the onset sample
            for h in range(hh.shape[1]):
                base = hh[first, h]
                for c in range(6):
                    su = 0.0
                    q0 = 0.0
                    q1 = 0.0
                    tt = 0.0
                    sr = 0.0
                    ss = 0.0
                    for j in range(first, n_max):
                        v = template_value(modes[m], c, hh[j + 1, h], base, lift_lag[n, j],
                                           e1[n, j], e2[n, j])
                        su += v * py[j, c]
                        q0 += x0[tail + j, 0] * v
                        q1 += x0[tail + j, 1] * v
                        tt += v * v
                        sr += v * ramp_p[n, j]
                        ss += v * step_p[n, j]
                    u[c] = su
                    energy[c] = tt - (q0 * (gram_inv[0, 0] * q0 + gram_inv[0, 1] * q1)
                                      + q1 * (gram_inv[1, 0] * q0 + gram_inv[1, 1] * q1))
                    pr[c] = sr
                    ps[c] = ss
                wsum = 0.0
                wa = 0.0
                un = 0.0
                en = 0.0
                active = 0
                for c in range(6):
                    info = energy[c] / noise_var[c]
                    if info > 1.0:
                        active += 1
                    un += u[c] / noise_var[c]
                    en += info
                    weight[c] = 0.0
                    est[c] = u[c]
                    if energy[c] > TINY:
                        safe = energy[c]
                        weight[c] = 1.0 / (noise_var[c] / safe
                                           + (floor_ramp[c] * pr[c] / safe) ** 2
                                           + (floor_step[c] * ps[c] / safe) ** 2)
                        est[c] = u[c] / safe
                        wsum += weight[c]
                        wa += weight[c] * est[c]
                ok = wsum > TINY
                a = wa / wsum if ok else 0.0
                r = m * n_w + n
                amp[r, h] = a
                g[r, h] = wa * a if ok and a > 0.0 else 0.0
                fit = 0.0
                for c in range(6):
                    fit += weight[c] * (est[c] - a) ** 2
                dof = max(active - 1, 1)
                fit_ok[r, h] = 1.0 if fit <= fit_dof[min(dof, n_fit - 1)] \
                    + fit_allowance * g[r, h] else 0.0
                g_noise[r, h] = un * un / en if un > 0.0 and en > TINY else 0.0


@njit
def level_tests(base, taps, first, lanes, trend, slot, required, vals, chol, fill, buf, pos,
                now, fit_level, fit_allowance, z, sig, g, amp, fit_ok):
    """Fill rows ``0..`` of ``g``, ``amp``, ``fit_ok`` (rows, H) with the ready level tests.

    The level rows' parameters (the slope of ``D`` [rad/s^2] and the mean of ``e`` [m/s^2]
    over the newest samples, :func:`channel_filters` on ``buf[pos:pos + B]``) against each rotor
    set's level signature: minus its current contributions ``now`` (H, FIELDS) ``c``, ``L``.
    ``chol`` (levels, P, P) is each row's floored metric; a row needing more than ``fill``
    samples is left out. ``z`` (P,) and ``sig`` (H, P) are scratch. Return the rows filled.
    """
    base, taps, first, lanes = borrow(base), borrow(taps), borrow(first), borrow(lanes)
    trend, slot, required, vals = borrow(trend), borrow(slot), borrow(required), borrow(vals)
    chol, buf, now, z, sig = borrow(chol), borrow(buf), borrow(now), borrow(z), borrow(sig)
    g, amp, fit_ok = borrow(g), borrow(amp), borrow(fit_ok)
    channel_filters(base, taps, first, lanes, trend, buf, pos, vals)
    n_h = now.shape[0]
    n_p = z.shape[0]
    sig[:, :] = 0.0
    for h in range(n_h):
        for k in range(3):
            sig[h, k] = -now[h, 3 + k]
            sig[h, 3 + k] = -now[h, 6 + k]
    rows = 0
    for r in range(slot.shape[0]):
        if required[r] > fill:
            continue
        for p in range(n_p):
            z[p] = vals[slot[r, p]] if slot[r, p] >= 0 else 0.0
        glr_metric(chol[r], z, sig, g[rows], amp[rows], fit_ok[rows])
        for h in range(n_h):
            fit_ok[rows, h] = 1.0 if fit_ok[rows, h] <= fit_level + fit_allowance * g[rows, h] \
                else 0.0
        rows += 1
    return rows


# -- the motor model ------------------------------------------------------------------------------
# offsets in the motor-model vector ``ms`` (float64, MS_SIZE); pending commands are the rows
# ``head..head + count - 1`` of ``queue`` (cap, 5): the time [s] from which each holds, then
# the limited command (4) [rad/s]
MS_T = 0          # model time [s]; NaN: no command yet
MS_W = 1          # predicted signed rotor speeds (4) [rad/s]
MS_CMD = 5        # the command held now (4) [rad/s], limited
MS_RUN = 9        # 1.0 for a rotor still turning, 0.0 for one declared lost (4)
MS_HEAD = 13      # first pending row of ``queue``
MS_COUNT = 14     # pending commands
MS_ENV = 15       # the same commands through a faster, then a slower motor (4 + 4) [rad/s]
MS_TAU_ENV = 23   # their lags (2) [s]; 0: no envelope (the model's own lag)
MS_SIZE = 25
QUEUE_FULL = 2    # :func:`motor_command`: the queue needs more rows
EPS_T = 1e-9      # [s] time tolerance


@njit_inline
def _propagate(ms, base, tau, a, h):
    """Advance the 4 speeds at ``ms[base]`` by ``h`` [s] under the held command (lag ``tau``)."""
    for i in range(4):
        c = ms[MS_CMD + i]
        w = ms[base + i]
        d = c - w
        step = h
        if abs(d) > a * tau:                    # slew-rate limited part
            t1 = (abs(d) - a * tau) / a
            if step <= t1:
                ms[base + i] = w + math.copysign(a * step, d)
                continue
            w += math.copysign(a * t1, d)
            step -= t1
            d = c - w
        ms[base + i] = c - d * math.exp(-step / tau)


@njit
def motor_propagate(vp, ms, h):
    """Advance the predicted speeds in ``ms`` by ``h`` [s] under the held command.

    The exact solution of the motor ODE ``w' = (w_cmd - w) / T_m`` with the slew-rate limit
    ``|w'| <= a_max`` (the simulator's motors, :func:`.rigid_body.motor_rate`) for a held
    command: a ramp at the limit while ``|w_cmd - w| > a_max T_m``, then the exponential.
    The envelope models (``MS_ENV``) follow the same commands with their own lags.
    """
    vp, ms = borrow(vp), borrow(ms)
    if h <= 0.0:
        return
    a = vp[ACC_MAX]
    _propagate(ms, MS_W, vp[T_MOTOR], a, h)
    for k in range(2):
        tau = ms[MS_TAU_ENV + k]
        if tau > 0.0:
            _propagate(ms, MS_ENV + 4 * k, tau, a, h)


def envelope_lags(tau, uncertainty):
    """Return the lags [s] of the envelope models for a model lag ``tau`` [s] off by up to
    ``uncertainty`` [s] either way: ``(max(tau - uncertainty, tau / 4), tau + uncertainty)``
    (a quarter of the lag at least: a motor cannot be arbitrarily fast); (0, 0) for none."""
    if not uncertainty > 0.0:
        return 0.0, 0.0
    return max(tau - uncertainty, 0.25 * tau), tau + uncertainty


@njit
def motor_advance(vp, ms, queue, t):
    """Propagate the predicted speeds in ``ms`` to time ``t`` [s] through the pending commands.

    The commands are taken off ``queue`` (the rows stay; only ``ms[MS_HEAD]`` moves).
    """
    vp, ms, queue = borrow(vp), borrow(ms), borrow(queue)
    head, count = int(ms[MS_HEAD]), int(ms[MS_COUNT])
    while count > 0 and queue[head, 0] <= t + EPS_T:
        tc = queue[head, 0]
        motor_propagate(vp, ms, tc - ms[MS_T])
        ms[MS_T] = tc
        for i in range(4):
            ms[MS_CMD + i] = queue[head, 1 + i]
        head += 1
        count -= 1
    ms[MS_HEAD] = head if count else 0
    ms[MS_COUNT] = count
    motor_propagate(vp, ms, t - ms[MS_T])
    ms[MS_T] = t


@njit
def motor_command(vp, ms, queue, t, cmd, w0, start_at_w0):
    """Take the command ``cmd`` (4,) [rad/s] valid from ``t`` [s] into ``ms`` and ``queue``.

    The command is limited like the motors limit it (:func:`.plant.limit_command`, rotors lost
    follow none); the first one starts the model at ``w0`` (measured speeds, if
    ``start_at_w0``) or at the command. Return 1 (taken), 0 (it came late: it holds from the
    model time) or :data:`QUEUE_FULL` (nothing taken; give ``queue`` more rows).
    """
    vp, ms, queue, cmd, w0 = borrow(vp), borrow(ms), borrow(queue), borrow(cmd), borrow(w0)
    lim = np.zeros(4)
    limit_command(vp, cmd, ms[MS_RUN:MS_RUN + 4], lim)
    t0 = ms[MS_T]
    if math.isnan(t0) or t <= t0 + EPS_T:
        for i in range(4):
            ms[MS_CMD + i] = lim[i]
        if not math.isnan(t0):
            return 1 if t >= t0 - EPS_T else 0
        ms[MS_T] = t
        for i in range(4):
            ms[MS_W + i] = w0[i] if start_at_w0 else lim[i]
            ms[MS_ENV + i] = ms[MS_ENV + 4 + i] = ms[MS_W + i]
        return 1
    head, count = int(ms[MS_HEAD]), int(ms[MS_COUNT])
    if head + count >= queue.shape[0]:
        if head == 0:
            return QUEUE_FULL
        for k in range(count):
            for j in range(5):
                queue[k, j] = queue[head + k, j]
        head = 0
        ms[MS_HEAD] = 0
    queue[head + count, 0] = t
    for i in range(4):
        queue[head + count, 1 + i] = lim[i]
    ms[MS_COUNT] = count + 1
    return 1


@njit
def motor_kill(ms, queue, rotor):
    """Mark ``rotor`` (0-based) lost: speed and commands 0 from now on, whatever is commanded."""
    ms, queue = borrow(ms), borrow(queue)
    ms[MS_RUN + rotor] = 0.0
    if math.isnan(ms[MS_T]):
        return
    ms[MS_W + rotor] = 0.0
    ms[MS_ENV + rotor] = ms[MS_ENV + 4 + rotor] = 0.0
    ms[MS_CMD + rotor] = 0.0
    head, count = int(ms[MS_HEAD]), int(ms[MS_COUNT])
    for k in range(head, head + count):
        queue[k, 1 + rotor] = 0.0


# -- IMU health -----------------------------------------------------------------------------------
# offsets in the health parameters ``hp`` (float64, HP_SIZE)
HP_GYRO_RANGE = 0     # [rad/s]
HP_ACCEL_LIMIT = 1    # [m/s^2] largest plausible |accel_b|
HP_MARGIN = 2         # [m/s^2] specific_force_margin
HP_IMPLAUSIBLE = 3    # implausible_samples
HP_STUCK = 4          # stuck_samples (0: off)
HP_EVIDENCE = 5       # noise_evidence
HP_CLIP = 6           # [rad/s] the gyro's full scale, where it clips (0: never)
HP_SIZE = 7
# offsets in the health state ``hs`` (float64, HS_SIZE)
HS_LAST = 0           # the previous sample: gyro (3), accel (3)
HS_HAS_LAST = 6
HS_REPEATS = 7        # gyro, accel: samples equal to the one before (2)
HS_CHANGING = 9       # samples in a row that changed both vectors
HS_NOISY = 10         # 1.0: the stream has shown its noise (stuck check armed)
HS_BAD = 11           # implausible samples in a row
# the latest sample: 0 plausible, 1 gyro at its range, 2 specific force, 3 gyro clipped at
# its full scale (not used, not implausible)
HS_WHY = 12
HS_CODE = 13          # the latest verdict (IMU_*_CODE)
HS_SIZE = 14
IMU_OK, IMU_STUCK_CODE, IMU_IMPLAUSIBLE_CODE = 0, 1, 2


@njit_inline
def health_check(hp, hs, gyro, accel):
    """Take one IMU sample into the health state ``hs``; return an ``IMU_*_CODE``.

    ``gyro`` [rad/s] and ``accel`` [m/s^2] (3,) (body FLU) are compared bit for bit with the
    previous sample's (stuck), against the gyro range and the specific force the rotors can
    make (eq. (trans_motion), implausible), and against the gyro's full scale (clipped: the
    sample is not used, but it is no sign of a bad sensor):
    :class:`~quad_emergency.core.detection.ImuHealth`.
    """
    if hs[HS_HAS_LAST] != 0.0:
        same_g = gyro[0] == hs[HS_LAST] and gyro[1] == hs[HS_LAST + 1] \
            and gyro[2] == hs[HS_LAST + 2]
        same_a = accel[0] == hs[HS_LAST + 3] and accel[1] == hs[HS_LAST + 4] \
            and accel[2] == hs[HS_LAST + 5]
        hs[HS_REPEATS] = hs[HS_REPEATS] + 1.0 if same_g else 0.0
        hs[HS_REPEATS + 1] = hs[HS_REPEATS + 1] + 1.0 if same_a else 0.0
    for k in range(3):
        hs[HS_LAST + k] = gyro[k]
        hs[HS_LAST + 3 + k] = accel[k]
    hs[HS_HAS_LAST] = 1.0
    rep = max(hs[HS_REPEATS], hs[HS_REPEATS + 1])
    hs[HS_CHANGING] = 0.0 if rep > 0.0 else hs[HS_CHANGING] + 1.0
    if hs[HS_CHANGING] >= hp[HP_EVIDENCE]:
        hs[HS_NOISY] = 1.0
    ax, ay, az = accel[0], accel[1], accel[2]
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    rng = hp[HP_GYRO_RANGE]
    g_max = max(abs(gyro[0]), abs(gyro[1]), abs(gyro[2]))
    clip = hp[HP_CLIP]
    why = 0.0
    if g_max >= rng:
        why = 1.0
    elif clip > 0.0 and g_max >= CLIPPED_FRACTION * clip:
        why = 3.0            # clipped: the rates (and a lever arm's centripetal term) unknown
    elif norm > hp[HP_ACCEL_LIMIT] or az < -hp[HP_MARGIN]:
        why = 2.0
    hs[HS_WHY] = why
    bad = why == 1.0 or why == 2.0
    hs[HS_BAD] = hs[HS_BAD] + 1.0 if bad else 0.0
    code = IMU_OK
    if bad and hs[HS_BAD] >= hp[HP_IMPLAUSIBLE]:
        code = IMU_IMPLAUSIBLE_CODE
    elif hp[HP_STUCK] != 0.0 and hs[HS_NOISY] != 0.0 and rep + 1.0 >= hp[HP_STUCK]:
        code = IMU_STUCK_CODE
    hs[HS_CODE] = code
    return code


# -- the workspace: the whole detector in two arrays ----------------------------------------------
#: float64 blocks of the workspace ``fw``, in id order (:func:`pack_workspace`)
FLOAT_BLOCKS = ('st', 'dp', 'hp', 'hs', 'ms', 'buf', 'hist', 'contrib', 'contrib_prev', 'w',
                'jrot', 'trend', 's_base', 's_taps', 's_vals', 'chi', 'l_base', 'l_taps',
                'l_vals', 'l_chol', 't_lift', 't_e1', 't_e2', 't_x0', 't_gram', 't_ramp',
                't_step', 't_noise', 't_floor_ramp', 't_floor_step', 'fit_dof', 'hyp', 'hh',
                'z', 'sig', 'g', 'amp', 'fit_ok', 'g_iso')
#: int64 blocks of the workspace ``iw`` (ids continue after the float blocks)
INT_BLOCKS = ('ring', 's_first', 's_lanes', 's_slot', 'required', 'l_first', 'l_lanes',
              'l_slot', 'l_required', 't_modes', 't_windows')
(B_ST, B_DP, B_HP, B_HS, B_MS, B_BUF, B_HIST, B_CONTRIB, B_PREV, B_W, B_JROT, B_TREND,
 B_S_BASE, B_S_TAPS, B_S_VALS, B_CHI, B_L_BASE, B_L_TAPS, B_L_VALS, B_L_CHOL, B_T_LIFT, B_T_E1,
 B_T_E2, B_T_X0, B_T_GRAM, B_T_RAMP, B_T_STEP, B_T_NOISE, B_T_FLOOR_RAMP, B_T_FLOOR_STEP,
 B_FIT_DOF, B_HYP, B_HH, B_Z, B_SIG, B_G, B_AMP, B_FIT_OK, B_G_ISO) = range(len(FLOAT_BLOCKS))
_N_FLOAT = len(FLOAT_BLOCKS)
(I_RING, I_S_FIRST, I_S_LANES, I_S_SLOT, I_REQUIRED, I_L_FIRST, I_L_LANES, I_L_SLOT,
 I_L_REQUIRED, I_T_MODES, I_T_WINDOWS) = range(_N_FLOAT, _N_FLOAT + len(INT_BLOCKS))
_HEADER = 4 * (len(FLOAT_BLOCKS) + len(INT_BLOCKS))    # (offset, 3 dims) per block


def pack_workspace(blocks):
    """Return (fw, iw, views): every block of ``blocks`` (name -> array) in two arrays.

    ``fw`` (float64) holds :data:`FLOAT_BLOCKS`, ``iw`` (int64) a header (each block's offset
    and up to three dimensions) and :data:`INT_BLOCKS`; ``views`` maps each name to a numpy
    view of its block, through which Python reads and writes what the kernels use.
    """
    sizes = [np.asarray(blocks[n]).size for n in FLOAT_BLOCKS]
    isizes = [np.asarray(blocks[n]).size for n in INT_BLOCKS]
    fw = np.zeros(sum(sizes))
    iw = np.zeros(_HEADER + sum(isizes), dtype=np.int64)
    views = {}
    offsets = (np.cumsum([0] + sizes[:-1]).tolist()
               + (_HEADER + np.cumsum([0] + isizes[:-1])).tolist())
    for k, name in enumerate(FLOAT_BLOCKS + INT_BLOCKS):
        arr = np.asarray(blocks[name])
        shape = arr.shape + (1,) * (3 - arr.ndim)
        iw[4 * k] = offsets[k]
        iw[4 * k + 1:4 * k + 4] = shape
        store = fw if k < len(FLOAT_BLOCKS) else iw
        view = store[offsets[k]:offsets[k] + arr.size].reshape(arr.shape)
        view[...] = arr
        views[name] = view
    return fw, iw, views


@njit_inline
def block1(a, iw, k):
    """Return block ``k`` of the workspace array ``a`` (``fw`` or ``iw``) as a vector."""
    o = iw[4 * k]
    return a[o:o + iw[4 * k + 1] * iw[4 * k + 2] * iw[4 * k + 3]]


@njit_inline
def block2(a, iw, k):
    """Return block ``k`` of ``a`` as a matrix."""
    o = iw[4 * k]
    n0, n1 = iw[4 * k + 1], iw[4 * k + 2]
    return c_view(a[o:o + n0 * n1], (n0, n1))


@njit_inline
def block3(a, iw, k):
    """Return block ``k`` of ``a`` as a 3-d array."""
    o = iw[4 * k]
    n0, n1, n2 = iw[4 * k + 1], iw[4 * k + 2], iw[4 * k + 3]
    return c_view(a[o:o + n0 * n1 * n2], (n0, n1, n2))


# codes returned by :func:`imu_step` (bits): what Python must do with the sample
STEP_REJECT = 1       # bad input (NaN/inf, not newer than the last): nothing was taken
STEP_IMU_FAULT = 2    # the health check distrusts the stream (``hs``, HS_WHY say why)
STEP_DROPOUT = 4      # a dropout ended: Python takes the gap reference, then imu_resume
STEP_TRUSTED = 8      # a warm-up of trusted samples since an IMU fault: clear it
STEP_EVALUATE = 16    # Python runs the tests (an across-dropout test is open, or ``record``)
STEP_CANDIDATE = 32   # a test is plausible: the decision logic reads ``g``, ``amp``, ...
STEP_RUN_BANK = 64    # with STEP_EVALUATE: the screen did not clear the sample


@njit_inline
def screen_ws(fw, iw, fill):
    """Return the screen's largest chi^2 over the rows ready at ``fill`` (:func:`screen`)."""
    ring = block1(iw, iw, I_RING)
    st = block1(fw, iw, B_ST)
    return screen(block2(fw, iw, B_S_BASE), block3(fw, iw, B_S_TAPS), block1(iw, iw, I_S_FIRST),
                  block2(iw, iw, I_S_LANES), block2(iw, iw, I_S_SLOT),
                  block1(iw, iw, I_REQUIRED), st[ST_SUMS:ST_SUMS + 12], block2(fw, iw, B_BUF),
                  ring[RING_POS], block1(fw, iw, B_TREND).shape[0], fill,
                  block1(fw, iw, B_S_VALS), block1(fw, iw, B_CHI))


@njit
def bank_tests(fw, iw):
    """Fill ``g``, ``amp``, ``fit_ok``, ``g_iso`` (rows, H) with the tests of the open sets.

    Rows: the ready level rows (:func:`level_tests`), then, once the buffer is full, the
    template rows (:func:`template_glr`; their ``g_iso`` is ``g_noise``). The open rotor sets
    are the first ``st[ST_NACT]`` rows of the ``hyp`` block. Return the rows filled.
    """
    fw, iw = borrow(fw), borrow(iw)
    st, dp = block1(fw, iw, B_ST), block1(fw, iw, B_DP)
    ring = block1(iw, iw, I_RING)
    n_h = int(st[ST_NACT])
    pos, hpos, fill = ring[RING_POS], ring[RING_HPOS], ring[RING_FILL]
    buf = block2(fw, iw, B_BUF)
    hist = block3(fw, iw, B_HIST)
    size, n = buf.shape[0] // 2, hist.shape[0] // 2
    full = fill >= size
    hyp = block2(fw, iw, B_HYP)[:n_h]
    hh = block3(fw, iw, B_HH)[:, :n_h]
    lo = 0 if full else n - 1                   # the level rows need only the newest sample
    hypothesis_rows(hyp, hist[hpos + lo:hpos + n], hh[lo:])
    g, amp = block2(fw, iw, B_G)[:, :n_h], block2(fw, iw, B_AMP)[:, :n_h]
    fit_ok, g_iso = block2(fw, iw, B_FIT_OK)[:, :n_h], block2(fw, iw, B_G_ISO)[:, :n_h]
    rows = level_tests(block2(fw, iw, B_L_BASE), block3(fw, iw, B_L_TAPS),
                       block1(iw, iw, I_L_FIRST), block2(iw, iw, I_L_LANES),
                       block1(fw, iw, B_TREND), block2(iw, iw, I_L_SLOT),
                       block1(iw, iw, I_L_REQUIRED), block1(fw, iw, B_L_VALS),
                       block3(fw, iw, B_L_CHOL), fill, buf, pos, hh[n - 1], dp[DP_FIT_LEVEL],
                       dp[DP_FIT_ALLOW], block1(fw, iw, B_Z), block2(fw, iw, B_SIG)[:n_h],
                       g, amp, fit_ok)
    g_iso[:rows] = g[:rows]
    if not full:
        return rows
    modes = block1(iw, iw, I_T_MODES)
    n_t = modes.shape[0] * block1(iw, iw, I_T_WINDOWS).shape[0]
    template_glr(modes, block1(iw, iw, I_T_WINDOWS), block2(fw, iw, B_T_LIFT),
                 block2(fw, iw, B_T_E1), block2(fw, iw, B_T_E2), block2(fw, iw, B_T_X0),
                 block2(fw, iw, B_T_GRAM), block2(fw, iw, B_T_RAMP), block2(fw, iw, B_T_STEP),
                 block1(fw, iw, B_T_NOISE), block1(fw, iw, B_T_FLOOR_RAMP),
                 block1(fw, iw, B_T_FLOOR_STEP), block1(fw, iw, B_FIT_DOF), dp[DP_FIT_ALLOW],
                 buf, pos, hh, g[rows:rows + n_t], amp[rows:rows + n_t],
                 fit_ok[rows:rows + n_t], g_iso[rows:rows + n_t])
    return rows + n_t


@njit
def _evaluate(fw, iw, armed):
    """Run the screen and the tests of one sample; return 0 or STEP_* bits for Python.

    :meth:`~quad_emergency.core.detection.RotorFailureDetector._evaluate` up to the decision
    logic: after a decision with telemetry and no ESC flag only the screen runs (a statistic
    at the threshold counts as a monitor refusal); a sample the screen clears (below half the
    threshold) is not tested; otherwise the bank runs and a plausible test (``A`` in range,
    the fit passes, ``g`` at the threshold) makes the sample a candidate. With an
    across-dropout test open or ``record``, Python runs the tests (STEP_EVALUATE, with
    STEP_RUN_BANK unless the screen cleared the sample).
    """
    fw, iw = borrow(fw), borrow(iw)
    st, dp = block1(fw, iw, B_ST), block1(fw, iw, B_DP)
    ring = block1(iw, iw, I_RING)
    size = block2(fw, iw, B_BUF).shape[0] // 2
    floor = st[ST_FLOOR]
    gap = st[ST_GAP] != 0.0
    if st[ST_SCREEN_ONLY] != 0.0:
        if armed:
            top = screen_ws(fw, iw, size)
            st[ST_MAX] = top
            if top >= floor:
                st[ST_MON_REF] += 1.0
        return 0
    run_bank = armed
    if run_bank and dp[DP_SCREEN] != 0.0:
        top = screen_ws(fw, iw, ring[RING_FILL])
        if top < 0.5 * floor:                   # nothing near a decision: skip the tests
            st[ST_MAX] = top
            st[ST_PEAK] = max(st[ST_PEAK], top)
            run_bank = False
            if not gap:
                return 0
    if gap or st[ST_PY_EVAL] != 0.0:
        return STEP_EVALUATE | (STEP_RUN_BANK if run_bank else 0)
    rows = bank_tests(fw, iw)
    st[ST_ROWS] = rows
    if rows == 0:
        return 0
    n_h = int(st[ST_NACT])
    g, amp = block2(fw, iw, B_G), block2(fw, iw, B_AMP)
    fit_ok = block2(fw, iw, B_FIT_OK)
    top = g[0, 0]
    plausible = False
    for r in range(rows):
        for h in range(n_h):
            top = max(top, g[r, h])
            plausible = plausible or (amp[r, h] >= dp[DP_MIN_LOSS] and amp[r, h] <= dp[
                DP_MAX_LOSS] and fit_ok[r, h] != 0.0 and g[r, h] >= floor)
    st[ST_MAX] = top
    st[ST_PEAK] = max(st[ST_PEAK], top)
    return STEP_CANDIDATE if plausible else 0


@njit
def imu_step(vp, fw, iw, queue, t, gyro, accel):
    """Take one IMU sample at ``t`` [s] (``gyro`` [rad/s], ``accel`` [m/s^2], body FLU).

    The input checks, the IMU health (:func:`health_check`), the motor model
    (:func:`motor_advance` through the commands in ``queue``), the residuals
    (:func:`residual_step`), the screen and the tests (:func:`bank_tests`), all on the
    workspace ``fw``, ``iw`` (:func:`pack_workspace`). Return 0 when Python has nothing to do,
    else ``STEP_*`` bits: STEP_REJECT (nothing taken), STEP_IMU_FAULT, STEP_DROPOUT (call
    :func:`imu_resume` after the gap reference) or those of :func:`imu_resume`.
    """
    vp, fw, iw, queue, gyro = borrow(vp), borrow(fw), borrow(iw), borrow(queue), borrow(gyro)
    accel = borrow(accel)
    st, dp = block1(fw, iw, B_ST), block1(fw, iw, B_DP)
    for k in range(3):
        if not (math.isfinite(gyro[k]) and math.isfinite(accel[k])):
            return STEP_REJECT
    if not math.isfinite(t) or (not math.isnan(st[ST_T_IMU]) and t <= st[ST_T_IMU] + EPS_T):
        return STEP_REJECT
    st[ST_SAMPLES] += 1.0
    st[ST_T_IMU] = t
    hs = block1(fw, iw, B_HS)
    if health_check(block1(fw, iw, B_HP), hs, gyro, accel) != IMU_OK:
        return STEP_IMU_FAULT
    ms = block1(fw, iw, B_MS)
    if hs[HS_WHY] != 0.0:                       # implausible or clipped: treated as lost
        if hs[HS_WHY] == 3.0:
            st[ST_CLIPS] += 1.0                 # received, not lost: Python tells them apart
            if not math.isnan(ms[MS_T]):
                motor_advance(vp, ms, queue, t)  # a clipped stream lasts: take the commands
        return 0
    if math.isnan(ms[MS_T]):                    # no command yet: nothing to predict
        st[ST_PREV] = np.nan
        return 0
    w = block2(fw, iw, B_W)
    for i in range(4):
        w[0, i] = ms[MS_W + i]
    motor_advance(vp, ms, queue, t)
    for i in range(4):
        w[1, i] = ms[MS_W + i]
    prev = st[ST_PREV]
    if math.isnan(prev):
        st[ST_GAP] = 0.0
    elif (t - prev) / dp[DP_PERIOD] > dp[DP_MAX_GAP]:
        return STEP_DROPOUT
    return imu_resume(vp, fw, iw, t, gyro, accel)


@njit
def imu_resume(vp, fw, iw, t, gyro, accel):
    """Take the sample into the residuals and run the tests (after :func:`imu_step`).

    Return 0 or the bits STEP_TRUSTED, STEP_EVALUATE (and STEP_RUN_BANK), STEP_CANDIDATE.
    """
    vp, fw, iw, gyro, accel = borrow(vp), borrow(fw), borrow(iw), borrow(gyro), borrow(accel)
    st, dp = block1(fw, iw, B_ST), block1(fw, iw, B_DP)
    prev = st[ST_PREV]
    periods = (t - prev) / dp[DP_PERIOD] if not math.isnan(prev) else np.inf
    restart = math.isnan(prev) or periods > dp[DP_MAX_GAP]
    if restart:                                 # re-arm after the warm-up (start, dropout)
        armed_at = st[ST_ARMED_AT] if not math.isnan(st[ST_ARMED_AT]) else t
        st[ST_ARMED_AT] = max(armed_at, t + dp[DP_WARMUP])
        st[ST_MAX] = 0.0
    w = block2(fw, iw, B_W)
    buf, ring = block2(fw, iw, B_BUF), block1(iw, iw, I_RING)
    pos = ring[RING_POS]
    old = np.empty(6)
    for c in range(6):
        old[c] = buf[pos, c]
    filled = residual_step(
        vp, block2(fw, iw, B_JROT), dp[DP_MASS], gyro, accel, w[1], w[0],
        0.0 if restart else t - prev, 0 if restart else int(np.rint(periods)) - 1, restart,
        dp[DP_DRAG:DP_DRAG + 3], st, block2(fw, iw, B_CONTRIB), block2(fw, iw, B_PREV), buf,
        block3(fw, iw, B_HIST), ring)
    st[ST_FILLED] += filled
    # the screen's baseline sums: slid by the sample, summed afresh once per buffer length
    sums, trend = st[ST_SUMS:ST_SUMS + 12], block1(fw, iw, B_TREND)
    if filled or ring[RING_POS] == 0:
        baseline_sums(trend, buf, ring[RING_POS], sums)
    else:
        slide_sums(trend, sums, old, buf[pos])
    st[ST_PREV] = t
    st[ST_CLIPS] = 0.0
    code = 0
    armed = not math.isnan(st[ST_ARMED_AT]) and t >= st[ST_ARMED_AT] - EPS_T
    if st[ST_IMU_FAULT] != 0.0 and armed:      # a warm-up of trusted samples since the fault
        st[ST_IMU_FAULT] = 0.0
        code |= STEP_TRUSTED
    # a sample repeating the last one of a noisy stream may be the start of a freeze
    hs = block1(fw, iw, B_HS)
    held = hs[HS_NOISY] != 0.0 and max(hs[HS_REPEATS], hs[HS_REPEATS + 1]) > 0.0
    if st[ST_NACT] > 0.0 and not held and (armed or st[ST_GAP] != 0.0):
        code |= _evaluate(fw, iw, armed)
    return code


@njit_inline
def esc_deficit(spin, predicted, measured, floor, relative):
    """Return True if ESC telemetry shows a rotor slower than the motor model predicts.

    The signed deficit ``spin (w_pred - w_meas)`` [rad/s] counts when it exceeds both the
    noise floor ``floor`` [rad/s] and ``relative |w_pred|`` (one sample; the caller counts
    consecutive ones against ``esc_samples``). ``predicted`` is the slowest of the model and
    its envelope (:func:`telemetry_step`).
    """
    return spin * (predicted - measured) > max(floor, relative * abs(predicted))


# -- the detector's input bookkeeping (RotorFailureDetector and the compiled loop) --------------
CMD_OUT_OF_ORDER = -1  # :func:`command_step`: older than the last command (nothing taken)
TEL_OUT_OF_ORDER = -1  # :func:`telemetry_step`: not newer than the last telemetry
TEL_NO_MODEL = -2      # :func:`telemetry_step`: the motor model has not started


@njit_inline
def command_step(vp, st, ms, queue, t, cmd, w0, start_at_w0, warmup):
    """Take a command (4,) [rad/s] valid from ``t`` [s]: the order check, the motor model.

    RotorFailureDetector.update_command: a command older than the last one (``st[ST_T_CMD]``)
    is refused; else it goes to :func:`motor_command` (``w0``, ``start_at_w0`` start the model
    at measured speeds), its time is kept and the first one arms the tests ``warmup`` [s]
    later. Return 1 (taken), 0 (taken, but it came late: counted as ``late_command``),
    :data:`CMD_OUT_OF_ORDER` or :data:`QUEUE_FULL` (nothing changed in either case).
    """
    tc = st[ST_T_CMD]
    if tc == tc and t < tc - EPS_T:
        return CMD_OUT_OF_ORDER
    done = motor_command(vp, ms, queue, t, cmd, w0, start_at_w0)
    if done == QUEUE_FULL:
        return QUEUE_FULL
    st[ST_T_CMD] = t
    if st[ST_ARMED_AT] != st[ST_ARMED_AT]:
        st[ST_ARMED_AT] = t + warmup
    return done


@njit_inline
def telemetry_step(vp, st, ms, queue, t, speeds, spin, floor, relative, delay, counts):
    """Check ESC telemetry ``speeds`` (4,) [rad/s] at ``t`` [s]; fill the deficit ``counts``.

    RotorFailureDetector.update_telemetry up to its flags: telemetry not newer than the last
    (``st[ST_T_ESC]``) is refused; before the motor model starts nothing is counted; else
    ``counts[i]`` is rotor i's run of consecutive deficits (:func:`esc_deficit` against the
    speeds predicted at ``t``, ``spin`` (4,) the spin directions, ``floor`` [rad/s] and
    ``relative`` its thresholds), 0 for a rotor known lost.

    The prediction allows the motor's real timing: it is the slowest, in each rotor's spin
    direction, of the motor model and its two envelope models (the same commands through a
    faster and a slower motor, ``esc_lag_uncertainty``), now and at the telemetry samples of
    the last ``delay`` [s] (``esc_delay_uncertainty``: a command that acts, or telemetry that
    reports, that much late). At a steady command they all agree. The prediction now waits
    in ``st[ST_ESC_NEXT]`` for :func:`take_telemetry`; nothing else is changed. Return the
    largest count, :data:`TEL_OUT_OF_ORDER` or :data:`TEL_NO_MODEL`.
    """
    te = st[ST_T_ESC]
    if te == te and t <= te + EPS_T:
        return TEL_OUT_OF_ORDER
    if ms[MS_T] != ms[MS_T]:
        for i in range(4):
            st[ST_ESC_NEXT + i] = np.nan         # nothing predicted: nothing kept
        return TEL_NO_MODEL
    if t >= ms[MS_T]:
        ahead = ms.copy()                       # the prediction does not move the model
        motor_advance(vp, ahead, queue, t)
    else:
        ahead = ms
    top = 0
    for i in range(4):
        w = ahead[MS_W + i]
        for k in range(2):
            if ms[MS_TAU_ENV + k] > 0.0 and spin[i] * ahead[MS_ENV + 4 * k + i] < spin[i] * w:
                w = ahead[MS_ENV + 4 * k + i]
        st[ST_ESC_NEXT + i] = w
        for k in range(ESC_SLOTS):
            base = ST_ESC_RING + 5 * k
            old = st[base + 1 + i]
            if st[base] >= t - delay - EPS_T and old == old and spin[i] * old < spin[i] * w:
                w = old
        k = 0
        if ms[MS_RUN + i] != 0.0 and esc_deficit(spin[i], w, speeds[i], floor, relative):
            k = int(st[ST_ESC_COUNT + i]) + 1
        counts[i] = k
        top = max(top, k)
    return top


@njit_inline
def take_telemetry(st, t, counts):
    """Keep telemetry at ``t`` [s] as the last one, with the deficit ``counts`` (4,) if any.

    ``counts`` None: the motor model had not started (:data:`TEL_NO_MODEL`), the counts stay.
    """
    st[ST_T_ESC] = t
    ring_store(st, ST_ESC_RING, ESC_SLOTS, ST_ESC_POS, t,   # the prediction (telemetry_step)
               st[ST_ESC_NEXT:ST_ESC_NEXT + 4])
    if counts is not None:
        for i in range(4):
            st[ST_ESC_COUNT + i] = counts[i]
