"""Fault-tolerant control after a rotor failure: reduced-attitude LQR + position loop.

Paper sec. III-B and V, extended to the spin-up from ordinary flight (docs/control.md):

* **Position loop**, eq. (acc_des) (with the paper's typo corrected: the second term is
  ``omega_n^2`` times the position error), ``a_des = -2 xi omega_n e_v - omega_n^2 e_d``
  (+ a small altitude integral), limited in norm; then eq. (n_des):
  ``n_w,des = (a_des - g) / |a_des - g|`` and the thrust along ``n_bar``
  ``T = m (a_des,z + g) / n_w,z`` (eq. (weight_balance) with the tilt compensated).
* **Reduced attitude**, eq. (reduced_atti): ``zeta = (p, q, n_x, n_y)`` with
  ``n_B = R^T n_w,des`` (see linearize.py), ``u = -K(r) (zeta - zeta_bar(r), phi)``.
* **Gain schedule over the yaw rate** (beyond the paper): trims at fixed ``r`` and LQR gains on
  a grid from ``r = span[0] r_bar`` to ``span[1] r_bar``, linearly interpolated at the measured
  ``r``. While ``|r|`` is small the opposite rotor is a second, positive-only input (u1 alone is
  uncontrollable at ``r = 0`` and near ``r = -19.7`` rad/s); its R weight grows as
  ``R_2 / w(r)^2`` with ``w`` fading from 1 at ``|r| = fade_start`` to 0 at ``fade_end``.
* **Allocation**: ``u1`` is the adjacent pair's thrust difference, ``u2`` the opposite rotor's
  thrust; the pair's sum follows from ``T`` (eq. (balance_constraint_hover),
  :func:`split_thrust`); each thrust is turned into a rotor speed by inverting eq. (prop_f) at
  the measured yaw rate.
"""

from dataclasses import dataclass, replace
import math

import numpy as np

from ..dynamics import QuadrotorModel
from .allocation import MotorEstimate, hub_air_speed_sq, max_thrust
from .config import FaultTolerantConfig
from .geometry import rotmat, unit
from .linearize import (ControlDesignError, failure_roles, linearize, quasi_trim,
                        relaxed_hover_trim, split_thrust)
from .lqr import design


def fade_weight(abs_r, start, end):
    """Return the second-input weight w in [0, 1]: 1 below ``start``, 0 above ``end`` [rad/s]."""
    if abs_r <= start:
        return 1.0
    if abs_r >= end:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * (abs_r - start) / (end - start)))


@dataclass(frozen=True)
class ScheduledPoint:
    """Interpolated operating point and gain at one yaw rate (see :class:`GainSchedule`)."""

    k: np.ndarray          # (2, n) LQR gain
    zeta_bar: np.ndarray   # (p_bar, q_bar, n_x,bar, n_y,bar)
    n_bar: np.ndarray      # (3,) spin axis [-; body FLU]
    diff: float            # f_b,bar - f_a,bar [N]
    opposite: float        # f_o,bar [N]
    axis_dot: np.ndarray   # (3,) thrust axes of a, b, o along n_bar
    weight: float          # second-input weight w in [0, 1]


class GainSchedule:
    """Trims and LQR gains over the yaw rate for one failure (see module docstring).

    Parameters
    ----------
    vehicle : Vehicle
    failed_rotors : sequence of int
        1-based failed rotor(s).
    config : FaultTolerantConfig, optional
    preset : str, optional
        LQR preset name (default ``config.preset``).

    Raises
    ------
    ControlDesignError
        If the relaxed hover or a quasi-trim does not exist or a design fails.
    """

    def __init__(self, vehicle, failed_rotors, config=None, preset=None):
        self.config = config = config or FaultTolerantConfig()
        self.preset = config.preset_named(preset)
        self.roles = roles = failure_roles(failed_rotors)
        model = QuadrotorModel(vehicle)
        self.hover = relaxed_hover_trim(vehicle, roles, config.rho, model=model)
        self.r_bar = self.hover.r
        #: the opposite rotor is off in the trim: u2 is positive-only and faded out
        self.positive_only = roles.opposite is not None and (
            config.rho == 0.0 or self.hover.opposite_thrust <= 0.0)
        lo, hi = config.schedule_span
        n = config.schedule_points
        # uniform grid from lo r_bar to about hi r_bar with r_bar itself on a node
        nodes = max(1, round((1.0 - lo) / (hi - lo) * (n - 1)))
        self.r_grid = self.r_bar * (lo + (1.0 - lo) / nodes * np.arange(n))
        if self.r_bar < 0.0:
            self.r_grid = self.r_grid[::-1]          # increasing r
        trims = self._trims(vehicle, roles, model)
        self.trims = trims
        self.designs = []
        self.models = []
        for tr in trims:
            lin = linearize(vehicle, roles, tr, model=model)
            w = self.weight(tr.r)
            if self.positive_only and w < 1e-3:
                # the opposite rotor stays off here: it is not part of the design model
                b, e = lin.b.copy(), lin.e.copy()
                b[:, 1] = 0.0
                e[:, 1] = 0.0
                lin = replace(lin, b=b, e=e)
            if roles.opposite is None or (self.positive_only and (
                    not config.second_input or w < 1e-3)):
                u2 = None
            elif self.positive_only:
                u2 = config.second_input_weight / (w * w)
            else:
                u2 = self.preset.r[1]
            self.models.append(lin)
            self.designs.append(design(lin, roles, self.preset, vehicle.motor_time_constant, u2))
        self._k = np.array([d.k for d in self.designs])
        self._zeta = np.array([[t.omega_body[0], t.omega_body[1], t.n[0], t.n[1]]
                               for t in trims])
        self._n = np.array([t.n for t in trims])
        self._diff = np.array([t.diff for t in trims])
        self._opp = np.array([t.opposite_thrust for t in trims])
        self._axis = np.array([t.axis_dot for t in trims])
        self._w = np.array([self.weight(t.r) for t in trims])
        self._r0 = float(self.r_grid[0])
        self._dr = float(self.r_grid[1] - self.r_grid[0])

    def weight(self, r):
        """Return the second-input weight w(r) (0 when u2 is not a spin-up aid)."""
        if not (self.positive_only and self.config.second_input):
            return 0.0
        return fade_weight(abs(r), self.config.fade_start, self.config.fade_end)

    def _trims(self, vehicle, roles, model):
        """Solve the quasi-trims by continuation outward from the relaxed hover."""
        rho = self.config.rho
        i0 = int(np.argmin(np.abs(self.r_grid - self.r_bar)))
        out = [None] * len(self.r_grid)
        h = self.hover
        start = (h.omega_body[0], h.omega_body[1], abs(h.rotor_speeds[roles.adjacent[0]]))
        for order in (range(i0, len(self.r_grid)), range(i0, -1, -1)):
            guess = start
            for i in order:
                r = float(self.r_grid[i])
                if abs(r) < 1e-3:
                    r = math.copysign(1e-3, self.r_bar)   # n_bar = omega / |omega| needs r != 0
                tr = quasi_trim(vehicle, roles, r, rho, guess=guess, model=model)
                out[i] = tr
                guess = (tr.omega_body[0], tr.omega_body[1],
                         abs(tr.rotor_speeds[roles.adjacent[0]]))
        return out

    def lookup(self, r):
        """Return the :class:`ScheduledPoint` at yaw rate ``r`` [rad/s] (clamped to the grid)."""
        x = (r - self._r0) / self._dr
        n = len(self.r_grid) - 1
        if x <= 0.0:
            i, f = 0, 0.0
        elif x >= n:
            i, f = n - 1, 1.0
        else:
            i = int(x)
            f = x - i
        g = 1.0 - f
        return ScheduledPoint(
            k=g * self._k[i] + f * self._k[i + 1],
            zeta_bar=g * self._zeta[i] + f * self._zeta[i + 1],
            n_bar=g * self._n[i] + f * self._n[i + 1],
            diff=g * self._diff[i] + f * self._diff[i + 1],
            opposite=g * self._opp[i] + f * self._opp[i + 1],
            axis_dot=g * self._axis[i] + f * self._axis[i + 1],
            weight=g * self._w[i] + f * self._w[i + 1])

    def design_at_hover(self):
        """Return (ReducedAttitudeModel, LqrDesign) at the grid point nearest to r_bar."""
        i = int(np.argmin(np.abs(self.r_grid - self.r_bar)))
        return self.models[i], self.designs[i]


class FaultTolerantController:
    """Reduced-attitude LQR with a position loop for a vehicle with failed rotor(s).

    Parameters
    ----------
    vehicle : Vehicle
    failed_rotors : sequence of int
        1-based failed rotor(s).
    config : FaultTolerantConfig, optional
    schedule : GainSchedule, optional
        Precomputed schedule for this vehicle, failure and preset (built if None).
    motor : MotorEstimate, optional
        Shared rotor-speed estimate (the supervisor's); a new one if None.
    """

    def __init__(self, vehicle, failed_rotors, config=None, schedule=None, motor=None):
        self.vehicle = vehicle
        self.config = config = config or FaultTolerantConfig()
        self.schedule = schedule or GainSchedule(vehicle, failed_rotors, config)
        if tuple(self.schedule.roles.failed) != tuple(int(k) for k in failed_rotors):
            raise ControlDesignError(f'schedule is for rotors {self.schedule.roles.failed}, '
                                     f'not {list(failed_rotors)}')
        self.roles = self.schedule.roles
        self.lag = self.schedule.preset.thrust_lag
        self.motor = motor or MotorEstimate(vehicle)
        self.rotors = QuadrotorModel(vehicle).rotors
        self.active = [False] * 4
        for i in self._running():
            self.active[i] = True
        self.z_integral = 0.0            # [m s] altitude error integral
        self.hold_acc = None             # [m/s^2] horizontal thrust acceleration at take-over
        self.t_last = None
        self.status = {}

    def _running(self):
        out = list(self.roles.adjacent)
        if self.roles.opposite is not None:
            out.append(self.roles.opposite)
        return out

    def reset(self, t=None, motor_speeds=None):
        """Clear the integrator; optionally set the rotor-speed estimate at time ``t``."""
        self.z_integral = 0.0
        self.hold_acc = None
        self.t_last = t
        if motor_speeds is not None:
            self.motor.reset(t, motor_speeds)

    def update(self, t, odom, setpoint_w, velocity_w=None):
        """Return signed rotor-speed commands (4,) [rad/s] for odometry ``odom`` at ``t`` [s].

        Parameters
        ----------
        t : float
            Time [s].
        odom : OdometrySample
        setpoint_w : array (3,)
            Desired position [m; world ENU].
        velocity_w : array (3,), optional
            Velocity feed-forward [m/s; world ENU] (default zero).
        """
        cfg = self.config
        veh = self.vehicle
        dt = 0.0 if self.t_last is None else max(0.0, t - self.t_last)
        self.t_last = t
        speeds_est = self.motor.advance(t)
        rot = rotmat(odom.quat_wxyz)
        omega = np.asarray(odom.omega_b, dtype=float)
        vel = np.asarray(odom.vel_w, dtype=float)
        v_b = rot.T @ vel
        r = float(omega[2])
        sp = self.schedule.lookup(r)

        # position loop, eq. (acc_des) + eq. (n_des)
        err = np.asarray(odom.pos_w, dtype=float) - np.asarray(setpoint_w, dtype=float)
        err_v = vel if velocity_w is None else vel - np.asarray(velocity_w, dtype=float)
        wn, xi = cfg.natural_frequency, cfg.damping
        acc = -2.0 * xi * wn * err_v - wn * wn * err
        if cfg.altitude_integral_gain > 0.0:
            lim = cfg.altitude_integral_limit / cfg.altitude_integral_gain
            self.z_integral = min(lim, max(-lim, self.z_integral + err[2] * dt))
            acc[2] -= cfg.altitude_integral_gain * self.z_integral
        a_xy = cfg.max_horizontal_acceleration + sp.weight * (
            cfg.spin_up_horizontal_acceleration - cfg.max_horizontal_acceleration)
        h = math.hypot(acc[0], acc[1])
        if h > a_xy:
            acc[:2] *= a_xy / h
        if self.hold_acc is None:
            n0 = rot @ sp.n_bar
            self.hold_acc = veh.gravity * n0[:2] / max(n0[2], 0.5)
        if cfg.hold_attitude_in_spin_up:
            acc[:2] += sp.weight * self.hold_acc
        acc[2] = min(cfg.max_vertical_acceleration, max(-cfg.max_vertical_acceleration,
                                                        acc[2]))
        thrust_w = acc + np.array([0.0, 0.0, veh.gravity])
        n_w_des = unit(thrust_w)
        n_b = rot.T @ n_w_des                                   # n_B = R^T n_w,des
        n_w_act = rot @ sp.n_bar
        total = veh.mass * thrust_w[2] / max(n_w_act[2], math.cos(cfg.max_tilt))

        # reduced-attitude LQR, eq. (reduced_atti)
        a, b = self.roles.adjacent
        o = self.roles.opposite
        x = np.empty(sp.k.shape[1])
        x[0] = omega[0] - sp.zeta_bar[0]
        x[1] = omega[1] - sp.zeta_bar[1]
        x[2] = n_b[0] - sp.zeta_bar[2]
        x[3] = n_b[1] - sp.zeta_bar[3]
        if self.lag:
            _, _, f_est = self.rotors.wrench(speeds_est, omega, v_b)
            x[4] = f_est[b] - f_est[a] - sp.diff
            x[5] = (f_est[o] - sp.opposite) if o is not None else 0.0
        u = -sp.k @ x

        # allocation: thrusts -> rotor speeds (eq. (prop_f) inverted at the measured r)
        uxy = hub_air_speed_sq(self.rotors, omega, v_b)
        vmax = veh.max_rotor_speed
        f_opp = 0.0
        if o is not None:
            f_opp = sp.opposite + u[1]
            if self.schedule.positive_only and sp.weight <= 0.0:
                f_opp = 0.0
            f_opp = min(max(f_opp, 0.0), max_thrust(self.rotors, o, vmax, r, uxy[o]))
        f_lo = cfg.min_thrust
        f_hi = min(max_thrust(self.rotors, a, vmax, r, uxy[a]),
                   max_thrust(self.rotors, b, vmax, r, uxy[b]))
        diff = min(max(sp.diff + u[0], f_lo - f_hi), f_hi - f_lo)
        f_a, f_b = split_thrust(total, diff, f_opp, sp.axis_dot)
        shift = max(0.0, f_lo - min(f_a, f_b)) - max(0.0, max(f_a, f_b) - f_hi)
        f_a += shift                                            # keep the difference
        f_b += shift
        thrusts = [0.0] * 4
        thrusts[a], thrusts[b] = f_a, f_b
        if o is not None:
            thrusts[o] = f_opp
        cmd = np.zeros(4)
        for i in self._running():
            if thrusts[i] > 0.0:
                w = self.rotors.speed_for_thrust(thrusts[i], i, r, uxy[i])
                cmd[i] = max(-vmax, min(vmax, w))
        self.motor.set_command(cmd)
        tilt = math.acos(max(-1.0, min(1.0, float(n_w_act[2]))))
        self.status = {'r': r, 'weight': sp.weight, 'u': u, 'thrusts': thrusts,
                       'n_w_des': n_w_des, 'tilt_n': tilt}
        return cmd
