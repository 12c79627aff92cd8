"""Nominal cascaded controller for the intact quadcopter (4 rotors).

Position PID -> desired thrust vector -> attitude (quaternion error) -> body rates -> moments
-> rotor thrusts (inverse of the geometric wrench matrix, :func:`wrench_matrix`) -> rotor
speeds (eq. (prop_f) inverted at the current yaw rate and hub air speed).

* Position: ``a_des = a_ff - K_p e - K_d e_v - K_i int(e)``, tilt and vertical limits;
  thrust vector ``F_w = m (a_des - g)``; collective ``T = F_w . b3`` (the current body z).
* Attitude: desired ``R_des`` from ``b3,des = F_w / |F_w|`` and the yaw setpoint; error
  quaternion ``q_e = q^-1 q_des`` (shortest way), rate command ``omega_des = 2 K_att vec(q_e)``.
* Rates: ``tau = I K_rate (omega_des - omega) + omega x (I omega + h_rotors)`` with the rotors'
  angular momentum ``h = sum I_p omega_i a_i`` from the motor estimate.
* Allocation: rows (F_z, tau_x, tau_y, tau_z) of the wrench matrix inverted; if a rotor would
  leave its thrust range the yaw moment is given up first, then thrust is clipped.
"""

import math

import numpy as np

from ..dynamics import QuadrotorModel
from ..rotation import quat_multiply
from .allocation import MotorEstimate, hub_air_speed_sq, max_thrust, wrench_matrix
from .config import NominalConfig
from .geometry import cross, rotmat, unit


class NominalController:
    """Cascaded position/attitude/rate controller of the intact vehicle.

    Parameters
    ----------
    vehicle : Vehicle
    config : NominalConfig, optional
    motor : MotorEstimate, optional
        Shared rotor-speed estimate (the supervisor's); a new one if None.
    yaw_w : float, optional
        Heading setpoint [rad; world ENU, about z]; None holds the heading at the first update.
    """

    def __init__(self, vehicle, config=None, motor=None, yaw_w=None):
        self.vehicle = vehicle
        self.config = config or NominalConfig()
        self.motor = motor or MotorEstimate(vehicle)
        model = QuadrotorModel(vehicle)
        self.rotors = model.rotors
        self.inertia = model.inertia_total_b
        w = wrench_matrix(vehicle)
        self.mix = w[2:, :]                       # rows F_z, tau_x, tau_y, tau_z
        self.mix_inv = np.linalg.inv(self.mix)
        self.ip_axes = vehicle.rotor_inertia_zz * vehicle.thrust_axis_b   # (4, 3)
        c = self.config
        self._kp, self._kd, self._ki = (np.asarray(g, dtype=float) for g in (
            c.position_gain, c.velocity_gain, c.integral_gain))
        self._ilim = np.where(self._ki > 0.0, c.integral_limit / np.maximum(self._ki, 1e-12),
                              0.0)
        self._katt, self._krate, self._rate_max = (np.asarray(g, dtype=float) for g in (
            c.attitude_gain, c.rate_gain, c.max_rate))
        self.yaw_w = yaw_w
        self.integral = np.zeros(3)               # [m s]
        self.t_last = None
        self.status = {}

    def reset(self, t=None):
        """Clear the integrators (and the held heading if it was not given)."""
        self.integral[:] = 0.0
        self.t_last = t

    def update(self, t, odom, setpoint_w, velocity_w=None, accel_w=None):
        """Return signed rotor-speed commands (4,) [rad/s].

        Parameters
        ----------
        t : float
            Time [s].
        odom : OdometrySample
        setpoint_w : array (3,)
            Desired position [m; world ENU].
        velocity_w, accel_w : array (3,), optional
            Velocity [m/s] and acceleration [m/s^2] feed-forward (world ENU).
        """
        cfg = self.config
        veh = self.vehicle
        dt = 0.0 if self.t_last is None else max(0.0, t - self.t_last)
        self.t_last = t
        speeds_est = self.motor.advance(t)
        rot = rotmat(odom.quat_wxyz)
        if self.yaw_w is None:
            self.yaw_w = math.atan2(rot[1, 0], rot[0, 0])
        omega = np.asarray(odom.omega_b, dtype=float)
        vel = np.asarray(odom.vel_w, dtype=float)

        # position PID -> thrust vector
        err = np.asarray(odom.pos_w, dtype=float) - np.asarray(setpoint_w, dtype=float)
        err_v = vel if velocity_w is None else vel - np.asarray(velocity_w, dtype=float)
        self.integral = np.clip(self.integral + err * dt, -self._ilim, self._ilim)
        acc = -self._kp * err - self._kd * err_v - self._ki * self.integral
        if accel_w is not None:
            acc = acc + np.asarray(accel_w, dtype=float)
        acc[2] = min(cfg.max_vertical_acceleration, max(-cfg.max_vertical_acceleration,
                                                        acc[2]))
        az = acc[2] + veh.gravity
        h_max = max(az, 0.1 * veh.gravity) * math.tan(cfg.max_tilt)
        h = math.hypot(acc[0], acc[1])
        if h > h_max:
            acc[:2] *= h_max / h
        force_w = veh.mass * np.array([acc[0], acc[1], max(az, 0.1 * veh.gravity)])
        b3 = unit(force_w)
        collective = float(force_w @ rot[:, 2])

        # attitude: quaternion error -> rate command
        q_des = _quat_from_b3_yaw(b3, self.yaw_w)
        q = np.asarray(odom.quat_wxyz, dtype=float)
        q_err = quat_multiply(np.array([q[0], -q[1], -q[2], -q[3]]), q_des)
        if q_err[0] < 0.0:
            q_err = -q_err
        rate_des = np.clip(2.0 * self._katt * q_err[1:], -self._rate_max, self._rate_max)

        # rates -> moments
        h_rot = self.ip_axes.T @ speeds_est
        torque = self.inertia @ (self._krate * (rate_des - omega)) \
            + cross(omega, self.inertia @ omega + h_rot)

        # allocation -> thrusts -> rotor speeds
        v_b = rot.T @ vel
        uxy = hub_air_speed_sq(self.rotors, omega, v_b)
        r = float(omega[2])
        f_hi = [max_thrust(self.rotors, i, veh.max_rotor_speed, r, uxy[i]) for i in range(4)]
        thrusts = self._allocate(collective, torque, cfg.min_thrust, f_hi)
        cmd = np.zeros(4)
        for i in range(4):
            w = self.rotors.speed_for_thrust(thrusts[i], i, r, uxy[i])
            cmd[i] = max(-veh.max_rotor_speed, min(veh.max_rotor_speed, w))
        self.motor.set_command(cmd)
        self.status = {'thrusts': thrusts, 'torque': torque, 'collective': collective}
        return cmd

    def _allocate(self, collective, torque, f_lo, f_hi):
        """Solve the wrench matrix for thrusts; give up yaw, then clip, to stay in range."""
        wrench = np.array([collective, torque[0], torque[1], torque[2]])
        f = self.mix_inv @ wrench
        lo = np.full(4, f_lo)
        hi = np.asarray(f_hi)
        if np.all(f >= lo) and np.all(f <= hi):
            return f
        f0 = self.mix_inv @ np.array([collective, torque[0], torque[1], 0.0])
        df = f - f0                                # the yaw part, linear in tau_z
        scale = 1.0
        for i in range(4):
            if df[i] > 0.0 and f[i] > hi[i]:
                scale = min(scale, max(0.0, (hi[i] - f0[i]) / df[i]))
            elif df[i] < 0.0 and f[i] < lo[i]:
                scale = min(scale, max(0.0, (lo[i] - f0[i]) / df[i]))
        return np.clip(f0 + scale * df, lo, hi)


def _quat_from_b3_yaw(b3, yaw):
    """Return q_wxyz of the attitude with body z along ``b3`` and heading ``yaw`` [rad]."""
    c = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    b2 = cross(b3, c)
    n = math.sqrt(float(b2 @ b2))
    if n < 1e-6:
        b2 = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    else:
        b2 = b2 / n
    b1 = cross(b2, b3)
    return _quat_from_rotmat(np.column_stack([b1, b2, b3]))


def _quat_from_rotmat(m):
    """Return the unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd)."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
             (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s,
             (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s,
             (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s,
             0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q
