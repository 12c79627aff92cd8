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


#: [rad/s] a rotor commanded to 0 counts as stopped below this speed.
STOP_SPEED = 5.0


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
    """Open-loop estimate of the rotor speeds from the commands (first-order motor lag).

    The controller does not measure rotor speeds (odometry carries none); it runs the motor
    model ``omega' = (omega_cmd - omega) / T_m`` (slew-rate limited) on its own commands, held
    between updates. Used for the thrust-lag states of the fault-tolerant LQR and for the
    rotor angular momentum.

    Parameters
    ----------
    vehicle : Vehicle
    speeds : sequence of 4 floats, optional
        Initial rotor speeds [rad/s].
    """

    def __init__(self, vehicle, speeds=(0.0, 0.0, 0.0, 0.0)):
        self.tm = vehicle.motor_time_constant
        self.max_accel = vehicle.max_rotor_acceleration
        self.speeds = np.array(speeds, dtype=float)       # [rad/s] estimate
        self.command = self.speeds.copy()                  # [rad/s] held command
        self.t = None                                      # [s] time of ``speeds``

    def reset(self, t, speeds):
        """Set the estimate (and the held command) to ``speeds`` at time ``t``."""
        self.speeds = np.array(speeds, dtype=float)
        self.command = self.speeds.copy()
        self.t = t

    def advance(self, t):
        """Propagate the estimate to time ``t`` [s] under the held command."""
        if self.t is None:
            self.t = t
            return self.speeds
        dt = t - self.t
        if dt > 0.0:
            step = (self.command - self.speeds) * (1.0 - math.exp(-dt / self.tm))
            limit = self.max_accel * dt
            self.speeds = self.speeds + np.clip(step, -limit, limit)
            # A motor told to stop does stop; the exponential alone never reaches 0 and the
            # rotor model would keep "making" freestream thrust at a vanishing speed.
            self.speeds[(self.command == 0.0) & (np.abs(self.speeds) < STOP_SPEED)] = 0.0
            self.t = t
        return self.speeds

    def set_command(self, command):
        """Record the command sent at the current time (held until the next call)."""
        self.command = np.array(command, dtype=float)
