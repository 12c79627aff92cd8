"""Rotor-speed estimate of the controllers (first-order motor lag + ESC telemetry), compiled.

The estimate lives in a float64 vector ``motor`` (:data:`SIZE`) with named offsets: the
estimated signed speeds [rad/s] at ``SPEEDS``, the held command [rad/s] at ``COMMAND``, the
time of the estimate [s] at ``TIME`` (NaN before the first call), the stamp of the last
sample fused (``FUSED_T``), the fusion gain ``GAIN`` (0: open loop), per rotor ``TRUSTED``
(1.0: its telemetry is fused; a failed rotor's is not), the age ``MIN_AGE`` [s] a sample
must have to be fused, and the :data:`SLOTS` newest ESC samples (``RING``: stamp [s], then
the 4 signed speeds [rad/s]; a NaN stamp: an empty slot). The Python front-end is
:class:`quad_emergency.core.control.allocation.MotorEstimate`.

Why ``MIN_AGE``: the controller fuses, at a call at ``t``, the newest sample stamped at or
before ``t - MIN_AGE`` (one control period): those samples have surely arrived. Over DDS the
samples of the last period come in the same burst as the odometry the call answers, in an
order the transport does not fix; fusing the newest of them made the flight depend on which
message a node happened to read first, and the in-process runner and the node graph flew
different estimates.
"""

import math

from .jit import njit_inline
from .params import ACC_MAX, T_MOTOR

SPEEDS = 0       # 4 values: estimated rotor speeds [rad/s]
COMMAND = 4      # 4 values: held command [rad/s]
TIME = 8         # [s] time of SPEEDS; NaN: not started
FUSED_T = 9      # [s] stamp of the last telemetry fused; NaN: none
GAIN = 10        # [-] weight of a telemetry sample in the estimate, in [0, 1]
TRUSTED = 11     # 4 values: 1.0 fuse this rotor's telemetry, 0.0 do not
MIN_AGE = 15     # [s] a sample is fused once this old (0: the newest at once)
NEWEST = 16      # slot (0 .. SLOTS - 1) of the newest sample
RING = 17        # SLOTS x (stamp [s], 4 speeds [rad/s]); a NaN stamp: empty
#: Samples kept: enough for telemetry up to (SLOTS - 1) / MIN_AGE (2.5 kHz at 500 Hz control).
SLOTS = 6
SIZE = RING + 5 * SLOTS

#: [rad/s] a rotor commanded to 0 counts as stopped below this speed.
STOP_SPEED = 5.0


@njit_inline
def advance(vp, motor, t):
    """Propagate the estimate in ``motor`` to time ``t`` [s] under the held command.

    ``w' = (w_cmd - w) / T_m`` integrated exactly over the step and slew-rate limited to
    ``ACC_MAX dt``; a rotor commanded to 0 stops below :data:`STOP_SPEED` (the exponential
    alone never reaches 0, and the rotor model would keep "making" freestream thrust at a
    vanishing speed). The first call only sets the time.

    Parameters
    ----------
    vp : float64 array
        Vehicle parameters (:func:`~.params.pack_vehicle`).
    motor : float64 array (SIZE,)
        The estimate, updated in place.
    t : float
        Time [s].
    """
    t0 = motor[TIME]
    if math.isnan(t0):
        motor[TIME] = t
        return
    dt = t - t0
    if dt > 0.0:
        gain = 1.0 - math.exp(-dt / vp[T_MOTOR])
        limit = vp[ACC_MAX] * dt
        for i in range(4):
            step = (motor[COMMAND + i] - motor[SPEEDS + i]) * gain
            w = motor[SPEEDS + i] + min(max(step, -limit), limit)
            if motor[COMMAND + i] == 0.0 and abs(w) < STOP_SPEED:
                w = 0.0
            motor[SPEEDS + i] = w
        motor[TIME] = t
    fuse(vp, motor)


@njit_inline
def fuse(vp, motor):
    """Blend the newest unfused ESC telemetry at least ``MIN_AGE`` old into the estimate.

    The sample is the newest stamped at or before ``TIME - MIN_AGE``. Its speeds are carried
    from their stamp to ``TIME`` by the motor lag under the held command (exact while the
    sample is at most one control period old, as it is at 1 kHz telemetry and 500 Hz control),
    then ``w <- w + GAIN (w_measured - w)`` for each trusted rotor: a constant gain observer
    that keeps the lag model between samples and removes its drift (a motor slower or faster
    than the vehicle file's).
    """
    gain = motor[GAIN]
    if not (gain > 0.0):
        return
    limit = motor[TIME] - motor[MIN_AGE] + 1e-9
    best = -1
    best_t = motor[FUSED_T] if motor[FUSED_T] == motor[FUSED_T] else -math.inf
    for k in range(SLOTS):
        tk = motor[RING + 5 * k]
        if tk == tk and best_t < tk <= limit:
            best, best_t = k, tk
    if best < 0:
        return
    base = RING + 5 * best
    age = motor[TIME] - best_t
    decay = math.exp(-age / vp[T_MOTOR]) if age > 0.0 else 1.0
    for i in range(4):
        if motor[TRUSTED + i] != 0.0:
            c = motor[COMMAND + i]
            w = c + (motor[base + 1 + i] - c) * decay
            motor[SPEEDS + i] += gain * (w - motor[SPEEDS + i])
    motor[FUSED_T] = best_t


@njit_inline
def measure(motor, t, speeds):
    """Record ESC telemetry ``speeds`` (4,) [rad/s] stamped ``t`` [s] (fused at a later call).

    A stamp not newer than the newest kept is ignored; the oldest slot is overwritten.
    """
    last = motor[RING + 5 * int(motor[NEWEST])]
    if t != t or (last == last and t <= last):
        return
    ring_store(motor, RING, SLOTS, NEWEST, t, speeds)


def clear(motor):
    """Forget every kept sample and the last fused stamp (Python: a reset of the estimate)."""
    ring_clear(motor, RING, SLOTS, NEWEST)
    motor[FUSED_T] = math.nan


# -- a ring of stamped rotor-speed rows in a flat state vector (here and in the detector) ----
@njit_inline
def ring_store(v, base, slots, pos, t, speeds):
    """Store the row (``t`` [s], ``speeds`` (4,) [rad/s]) in the ring of ``slots`` rows of 5
    at ``v[base]``, in the slot after ``v[pos]`` (the newest; the oldest is overwritten)."""
    k = (int(v[pos]) + 1) % slots
    row = base + 5 * k
    v[row] = t
    for i in range(4):
        v[row + 1 + i] = speeds[i]
    v[pos] = k


def ring_clear(v, base, slots, pos):
    """Empty the ring of :func:`ring_store` (NaN stamps)."""
    v[base:base + 5 * slots:5] = math.nan
    v[pos] = 0.0


@njit_inline
def set_command(motor, cmd):
    """Record the rotor-speed command ``cmd`` (4,) [rad/s], held until the next call."""
    for i in range(4):
        motor[COMMAND + i] = cmd[i]
