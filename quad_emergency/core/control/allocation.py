"""Thrust allocation: geometry -> wrench matrix, thrust -> rotor speed, and a motor estimate.

The wrench of rotor ``i`` per newton of thrust follows from the vehicle geometry
(``Vehicle.rotor_pos_b``, ``thrust_axis_b``, ``spin``; see vehicle.py): the force is the tilted
thrust axis ``a_i`` and the moment ``p_i x a_i - spin_i k_tau z_b`` (lever arm plus the reaction
moment along body z, conventions.md). With the shipped tilts (+-0.4 rad) the yaw column is
``+-(l sin(alpha) - k_tau)``, about three times the reaction moment alone.

Rotor speeds come from inverting eq. (prop_f) per rotor at the current yaw rate and the hub's
edgewise air speed (``RotorModel.speed_for_thrust``), so that the model's thrust at the
commanded speed equals the requested thrust exactly.
"""

import math

import numpy as np

from ..kernels import motor as _motor
from ..kernels.params import pack_vehicle


def wrench_matrix(vehicle):
    """Return the 6x4 matrix mapping rotor thrusts [N] to (force [N], moment [N m]), body FLU.

    Column ``i`` is ``(a_i, p_i x a_i - spin_i k_tau e_z)``; the asymmetric-lift moment
    eq. (prop_tau) is left out (it vanishes without freestream and cancels between
    counter-rotating rotors in edgewise flight).
    """
    out = np.zeros((6, 4))
    ez = np.array([0.0, 0.0, 1.0])
    for i in range(4):
        a = vehicle.thrust_axis_b[i]
        out[:3, i] = a
        out[3:, i] = np.cross(vehicle.rotor_pos_b[i], a) \
            - vehicle.spin[i] * vehicle.reaction_torque_coefficient * ez
    return out


def hub_air_speed_sq(rotors, omega_b, v_air_b):
    """Return |u_i,xy|^2 for the four hubs [m^2/s^2] (edgewise air speed, see aero.py)."""
    return rotors.hub_air_speed_sq(omega_b, v_air_b)


def max_thrust(rotors, i, max_speed, yaw_rate, uxy_sq):
    """Return the thrust [N] of rotor ``i`` (0-based) at ``|omega| = max_speed``, eq. (prop_f)."""
    return rotors.max_thrust(i, max_speed, yaw_rate, uxy_sq)


def speeds_for_thrusts(rotors, thrusts, omega_b, v_air_b, max_speed, active=(True,) * 4):
    """Invert eq. (prop_f) for each rotor: signed speeds [rad/s] that give ``thrusts`` [N].

    Inactive (failed or switched-off) rotors and rotors asked for less thrust than the
    freestream alone gives get 0; speeds are limited to ``max_speed``.
    """
    uxy = hub_air_speed_sq(rotors, omega_b, v_air_b)
    r = omega_b[2]
    out = np.zeros(4)
    for i in range(4):
        if not active[i]:
            continue
        w = rotors.speed_for_thrust(thrusts[i], i, r, uxy[i])
        out[i] = max(-max_speed, min(max_speed, w))
    return out


class MotorEstimate:
    """Estimate of the rotor speeds: the motor lag on the commands, corrected by ESC telemetry.

    The motor model ``omega' = (omega_cmd - omega) / T_m`` (slew-rate limited) runs on the
    controller's own commands, held between updates
    (:func:`quad_emergency.core.kernels.motor.advance`); each ESC telemetry sample
    (:meth:`measure`) is blended in with the weight ``gain`` (:func:`~quad_emergency.core.
    kernels.motor.fuse`; 0: open loop). Used for the thrust-lag states of the fault-tolerant
    LQR, its yaw-rate model and the rotor angular momentum.

    The estimate is one float64 vector, :attr:`state` (layout in :mod:`..kernels.motor`),
    shared with the compiled laws; :attr:`speeds` and :attr:`command` are views into it.

    Parameters
    ----------
    vehicle : Vehicle
    speeds : sequence of 4 floats, optional
        Initial rotor speeds [rad/s].
    gain : float
        Weight of a telemetry sample in [0, 1] (0: the motor model alone).
    min_age : float
        [s] a sample is fused once this old (:mod:`..kernels.motor`: the controller's period,
        so that what it fuses has surely arrived; 0: the newest at once).
    """

    def __init__(self, vehicle, speeds=(0.0, 0.0, 0.0, 0.0), gain=0.0, min_age=0.0):
        self.vp = pack_vehicle(vehicle)                    # kernel parameter vector
        self.tm = vehicle.motor_time_constant              # [s]
        self.max_accel = vehicle.max_rotor_acceleration    # [rad/s^2]
        if not 0.0 <= gain <= 1.0:
            raise ValueError(f'rotor-speed gain must lie in [0, 1], got {gain!r}')
        self.state = np.full(_motor.SIZE, np.nan)
        self.state[_motor.GAIN] = gain
        if not (math.isfinite(min_age) and min_age >= 0.0):
            raise ValueError(f'telemetry min_age must be a finite number >= 0 s, got '
                             f'{min_age!r}')
        self.state[_motor.MIN_AGE] = min_age
        self.state[_motor.TRUSTED:_motor.TRUSTED + 4] = 1.0
        self.reset(None, speeds)

    @property
    def speeds(self):
        """Estimated signed rotor speeds (4,) [rad/s] (a view: writes go to the estimate)."""
        return self.state[_motor.SPEEDS:_motor.SPEEDS + 4]

    @speeds.setter
    def speeds(self, value):
        self.speeds[:] = value

    @property
    def command(self):
        """Held rotor-speed command (4,) [rad/s] (a view: writes go to the estimate)."""
        return self.state[_motor.COMMAND:_motor.COMMAND + 4]

    @command.setter
    def command(self, value):
        self.command[:] = value

    @property
    def t(self):
        """Time [s] of :attr:`speeds`, or None before the first :meth:`advance`."""
        t = float(self.state[_motor.TIME])
        return None if math.isnan(t) else t

    @t.setter
    def t(self, value):
        self.state[_motor.TIME] = np.nan if value is None else value

    @property
    def measured_t(self):
        """Stamp [s] of the newest ESC telemetry kept, or None."""
        t = float(self.state[_motor.RING + 5 * int(self.state[_motor.NEWEST])])
        return None if math.isnan(t) else t

    @property
    def fused_t(self):
        """Stamp [s] of the last ESC telemetry fused, or None."""
        t = float(self.state[_motor.FUSED_T])
        return None if math.isnan(t) else t

    def reset(self, t, speeds):
        """Set the estimate (and the held command) to ``speeds`` [rad/s] at time ``t`` [s]."""
        self.speeds = speeds
        self.command = speeds
        self.t = t
        _motor.clear(self.state)

    def measure(self, t, speeds):
        """Take ESC telemetry: measured signed speeds (4,) [rad/s] stamped ``t`` [s].

        Fused at the first :meth:`advance` to a time at least ``min_age`` later (the newest
        such sample); an older or repeated stamp is ignored.
        """
        _motor.measure(self.state, float(t), np.asarray(speeds, dtype=float))

    def distrust(self, rotor):
        """Stop fusing the telemetry of ``rotor`` (0-based; e.g. it has failed)."""
        self.state[_motor.TRUSTED + rotor] = 0.0

    def advance(self, t):
        """Propagate the estimate to time ``t`` [s] under the held command; return the speeds."""
        _motor.advance(self.vp, self.state, float(t))
        return self.speeds

    def set_command(self, command):
        """Record the command [rad/s] sent at the current time (held until the next call)."""
        self.command = command
