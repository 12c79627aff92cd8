"""Rotor-speed estimate of the controllers (first-order motor lag + ESC telemetry), compiled.

The estimate lives in a float64 vector ``motor`` (:data:`SIZE`) with named offsets: the
estimated signed speeds [rad/s] at ``SPEEDS``, the held command [rad/s] at ``COMMAND``, the
time of the estimate [s] at ``TIME`` (NaN before the first call), the newest ESC telemetry
(``MEASURED`` speeds at ``MEASURED_T``; NaN: none), the stamp of the last sample fused
(``FUSED_T``), the fusion gain ``GAIN`` (0: open loop) and per rotor ``TRUSTED`` (1.0: its
telemetry is fused; a failed rotor's is not). The Python front-end is
:class:`quad_emergency.core.control.allocation.MotorEstimate`.
"""

import math

from .jit import njit_inline
from .params import ACC_MAX, T_MOTOR

SPEEDS = 0       # 4 values: estimated rotor speeds [rad/s]
COMMAND = 4      # 4 values: held command [rad/s]
TIME = 8         # [s] time of SPEEDS; NaN: not started
MEASURED = 9     # 4 values: the newest ESC telemetry [rad/s]
MEASURED_T = 13  # [s] its stamp; NaN: none
FUSED_T = 14     # [s] stamp of the last telemetry fused; NaN: none
GAIN = 15        # [-] weight of a telemetry sample in the estimate, in [0, 1]
TRUSTED = 16     # 4 values: 1.0 fuse this rotor's telemetry, 0.0 do not
SIZE = 20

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
    """Blend the newest unfused ESC telemetry into the estimate (at its time ``TIME``).

    The measured speeds are carried from their stamp to ``TIME`` by the motor lag under the
    held command, then ``w <- w + GAIN (w_measured - w)`` for each trusted rotor: a constant
    gain observer that keeps the lag model between samples and removes its drift (a motor
    slower or faster than the vehicle file's).
    """
    tm = motor[MEASURED_T]
    gain = motor[GAIN]
    if not (gain > 0.0) or tm != tm or tm <= motor[FUSED_T]:
        return
    age = motor[TIME] - tm
    decay = math.exp(-age / vp[T_MOTOR]) if age > 0.0 else 1.0
    for i in range(4):
        if motor[TRUSTED + i] != 0.0:
            c = motor[COMMAND + i]
            w = c + (motor[MEASURED + i] - c) * decay
            motor[SPEEDS + i] += gain * (w - motor[SPEEDS + i])
    motor[FUSED_T] = tm


@njit_inline
def measure(motor, t, speeds):
    """Record ESC telemetry ``speeds`` (4,) [rad/s] stamped ``t`` [s] (fused at the next call)."""
    if t != t or t <= motor[MEASURED_T]:
        return
    for i in range(4):
        motor[MEASURED + i] = speeds[i]
    motor[MEASURED_T] = t


@njit_inline
def set_command(motor, cmd):
    """Record the rotor-speed command ``cmd`` (4,) [rad/s], held until the next call."""
    for i in range(4):
        motor[COMMAND + i] = cmd[i]
