"""Fault-tolerant control after a rotor failure: reduced-attitude LQR + position loop.

Paper sec. III-B and V, extended to the spin-up from ordinary flight (docs/control.md):

* **Position loop**, eq. (acc_des) (with the paper's typo corrected: the second term is
  ``omega_n^2`` times the position error), ``a_des = -2 xi omega_n e_v - omega_n^2 e_d``
  (+ an altitude integral), limited in norm. Beyond the paper: z may have its own ``xi``,
  ``omega_n`` (``vertical_*``; off by default, the paper's), and far from the setpoint the
  correction velocity ``(omega_n / 2 xi) e_d`` is held to ``max_correction_speed``
  horizontally; then eq. (n_des):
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
  :func:`~quad_emergency.core.kernels.fault_tolerant.split_thrust`) and the opposite rotor's
  thrust as its motor has realised it (the ESC-fused estimate; ``split_on_realised_thrust``),
  not as commanded; each thrust is turned into
  a rotor speed by inverting eq. (prop_f) at the measured yaw rate.

The law itself is compiled, :func:`quad_emergency.core.kernels.fault_tolerant.update` (the one
implementation); the classes here design and pack the schedule, own the state vectors and
call it.
"""

from dataclasses import dataclass, replace
import math

import numpy as np

from ..dynamics import QuadrotorModel
from ..kernels import fault_tolerant as _law
from .allocation import MotorEstimate
from .config import FaultTolerantConfig
from .geometry import OptionalSlot, vec
from .linearize import ControlDesignError, failure_roles, linearize, quasi_trim, relaxed_hover_trim
from .lqr import design


def fade_weight(abs_r, start, end):
    """Return the second-input weight w in [0, 1]: 1 below ``start``, 0 above ``end`` [rad/s]."""
    if abs_r <= start:
        return 1.0
    if abs_r >= end:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * (abs_r - start) / (end - start)))


def hub_centred(vehicle):
    """Return ``vehicle`` with its centre of mass at the hub centre (the sensor kept in place).

    The model :class:`GainSchedule` designs on. With the centre of mass off the hub centre
    the quasi-trims exist only far from level at low ``|r|``: at 1 cm, ``n_bar`` tilts 0.1
    deg from the body z axis at r_bar, 4.8 deg at r = -12.8 rad/s and 87 deg at r = 0, since
    below the hold nothing but the spin's gyroscopic coupling can carry the moment that no
    remaining rotor opposes. A schedule on them commanded those tilts in the spin-up and
    flipped the vehicle; the hub-centred one leaves the offset to the loop (docs/control.md
    "Robustness": a centre of mass towards the failed rotor).
    """
    com = tuple(float(c) for c in vehicle.center_of_mass)
    if not any(com):
        return vehicle
    return replace(vehicle, center_of_mass=(0.0, 0.0, 0.0),
                   sensor_position=tuple(float(c) for c in vehicle.sensor_pos_b))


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
        Designed on with its centre of mass at the hub centre (:func:`hub_centred`).
    failed_rotors : sequence of int
        1-based failed rotor(s).
    config : FaultTolerantConfig, optional
    preset : str, optional
        LQR preset name (default ``config.preset``, blended into ``config.hover_preset`` at
        the hold); given, it is flown throughout.

    Raises
    ------
    ControlDesignError
        If the relaxed hover or a quasi-trim does not exist or a design fails.
    """

    def __init__(self, vehicle, failed_rotors, config=None, preset=None):
        self.config = config = config or FaultTolerantConfig()
        self.preset = config.preset_named(preset)
        self.hover_preset = self.preset if preset is not None or not config.hover_preset \
            else config.preset_named(config.hover_preset)
        if self.hover_preset.thrust_lag != self.preset.thrust_lag:
            raise ControlDesignError(
                f'hover_preset {self.hover_preset.name!r} and preset {self.preset.name!r} must '
                f'agree on thrust_lag (the schedule interpolates gains of one state vector)')
        self.roles = roles = failure_roles(failed_rotors)
        self.file_lag = vehicle.motor_time_constant
        vehicle = hub_centred(vehicle)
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
            lin = self.design_model(linearize(vehicle, roles, tr, model=model), tr.r)
            w = self.weight(tr.r)
            if roles.opposite is None or (self.positive_only and (
                    not config.second_input or w < 1e-3)):
                u2 = None
            elif self.positive_only:
                u2 = config.second_input_weight / (w * w)
            else:
                u2 = self.preset.r[1]
            self.models.append(lin)
            preset = self.preset_at(tr.r)
            self.designs.append(design(lin, roles, preset, self.design_lag(preset), u2))
        self.table = _law.pack_schedule(
            [d.k for d in self.designs],
            [[t.omega_body[0], t.omega_body[1], t.n[0], t.n[1]] for t in trims],
            [t.n for t in trims], [t.diff for t in trims], [t.opposite_thrust for t in trims],
            [t.axis_dot for t in trims], [self.weight(t.r) for t in trims])
        self.n_states = int(self.designs[0].k.shape[1])      # 4, or 6 with the thrust lag
        self.r0 = float(self.r_grid[0])                       # [rad/s] first node
        self.dr = float(self.r_grid[1] - self.r_grid[0])      # [rad/s] node spacing

    def preset_at(self, r):
        """Return the LQR weights at yaw rate ``r`` [rad/s].

        ``preset`` while the vehicle spins up (|r| <= fade_end), ``hover_preset`` from
        ``hover_blend_end`` r_bar on (the hold), geometric interpolation of every weight in
        between (raised cosine in |r|).
        """
        a, b = self.preset, self.hover_preset
        if a is b:
            return a
        lo = self.config.fade_end
        hi = max(lo + 1e-9, self.config.hover_blend_end * abs(self.r_bar))
        x = min(1.0, max(0.0, (abs(r) - lo) / (hi - lo)))
        w = 0.5 * (1.0 - math.cos(math.pi * x))
        if w <= 0.0:
            return a
        if w >= 1.0:
            return b

        def mix(u, v):
            return tuple(float(p ** (1.0 - w) * q ** w) if p > 0.0 and q > 0.0 else
                         (1.0 - w) * p + w * q for p, q in zip(u, v))
        lag, = mix((self.design_lag(a),), (self.design_lag(b),))
        return replace(a, name=f'{a.name}~{b.name}', q=mix(a.q, b.q), r=mix(a.r, b.r),
                       q_lag=mix(a.q_lag, b.q_lag), design_lag=lag)

    def design_lag(self, preset):
        """Return the motor lag T_m [s] ``preset`` is designed for (the file's if it says 0)."""
        return preset.design_lag or self.file_lag

    def design_model(self, lin, r):
        """Return the linearisation ``lin`` at yaw rate ``r`` as the design sees it.

        Where the positive-only opposite rotor has faded out (w < 1e-3) it stays off: its
        B and E columns are zeroed (it is not part of the design model there).
        """
        if not (self.positive_only and self.weight(r) < 1e-3):
            return lin
        b, e = lin.b.copy(), lin.e.copy()
        b[:, 1] = 0.0
        e[:, 1] = 0.0
        return replace(lin, b=b, e=e)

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
        out = np.empty(_law.SCH_SIZE)
        _law.lookup(self.table, self.r0, self.dr, float(r), out)
        k = out[_law.SCH_K:_law.SCH_K + 2 * _law.MAX_STATES].reshape(2, _law.MAX_STATES)
        return ScheduledPoint(
            k=k[:, :self.n_states].copy(), zeta_bar=out[_law.SCH_ZETA:_law.SCH_ZETA + 4],
            n_bar=out[_law.SCH_N:_law.SCH_N + 3], diff=float(out[_law.SCH_DIFF]),
            opposite=float(out[_law.SCH_OPP]), axis_dot=out[_law.SCH_AXIS:_law.SCH_AXIS + 3],
            weight=float(out[_law.SCH_W]))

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
    gyro_range : float
        [rad/s] where the vehicle's gyro clips (0: never); beyond it the law carries the yaw
        rate on with its model (:func:`quad_emergency.core.kernels.fault_tolerant.yaw_rate`).
    """

    def __init__(self, vehicle, failed_rotors, config=None, schedule=None, motor=None,
                 gyro_range=0.0):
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
        self.vp = self.rotors.vp                         # kernel parameter vector
        self.cfg = _law.pack_config(config, self.schedule, gyro_range)
        self.state = np.full(_law.STATE_SIZE, np.nan)   # layout in kernels.fault_tolerant
        self.state[_law.Z_INTEGRAL] = 0.0
        self.state[_law.XY_INTEGRAL:_law.XY_INTEGRAL + 2] = 0.0
        self._diag = np.zeros(_law.DIAG_SIZE)
        self._work = np.empty(_law.WORK_SIZE)        # the kernel's scratch
        self._has_status = False
        self._zero3 = np.zeros(3)

    @property
    def z_integral(self):
        """Altitude error integral [m s]."""
        return float(self.state[_law.Z_INTEGRAL])

    @z_integral.setter
    def z_integral(self, value):
        self.state[_law.Z_INTEGRAL] = value

    @property
    def hold_acc(self):
        """Horizontal thrust acceleration held from the take-over (2,) [m/s^2; world], or None."""
        hold = self.state[_law.HOLD_ACC:_law.HOLD_ACC + 2]
        return None if np.isnan(hold[0]) else hold.copy()

    @hold_acc.setter
    def hold_acc(self, value):
        self.state[_law.HOLD_ACC:_law.HOLD_ACC + 2] = np.nan if value is None else value

    t_last = OptionalSlot(_law.T_LAST, 'Time [s] of the last :meth:`update`, or None.')

    @property
    def status(self):
        """Return the diagnostics of the last :meth:`update` (dict; empty before the first).

        ``r`` [rad/s] (the yaw rate in use), ``r_modelled`` (True while the gyro clips and
        ``r`` comes from the yaw model), ``weight`` [-], ``u`` (u1, u2) [N], ``thrusts`` (4)
        [N], ``n_w_des`` [-; world ENU], ``tilt_n`` [rad] (angle of n_bar from world z).
        """
        if not self._has_status:
            return {}
        d = self._diag
        return {'r': float(d[_law.D_R]), 'r_modelled': bool(d[_law.D_R_MODEL]),
                'weight': float(d[_law.D_WEIGHT]),
                'u': d[_law.D_U:_law.D_U + 2].copy(),
                'thrusts': d[_law.D_THRUSTS:_law.D_THRUSTS + 4].tolist(),
                'n_w_des': d[_law.D_N_DES:_law.D_N_DES + 3].copy(),
                'tilt_n': float(d[_law.D_TILT])}

    def _running(self):
        out = list(self.roles.adjacent)
        if self.roles.opposite is not None:
            out.append(self.roles.opposite)
        return out

    def reset(self, t=None, motor_speeds=None):
        """Clear the integrator; optionally set the rotor-speed estimate at time ``t``."""
        self.z_integral = 0.0
        self.state[_law.XY_INTEGRAL:_law.XY_INTEGRAL + 2] = 0.0
        self.hold_acc = None
        self.t_last = t
        self.state[_law.R_HAT] = self.state[_law.R_DOT] = np.nan
        if motor_speeds is not None:
            self.motor.reset(t, motor_speeds)

    def take_over_integrals(self, acc_w):
        """Start the integrals where the nominal law's were (a bumpless take-over).

        ``acc_w`` (3,) [m/s^2; world ENU] is the acceleration the nominal integrators added
        (:attr:`NominalController.integral_acceleration`): a thrust deficit the model does not
        have is carried over instead of being found again while the vehicle sinks. Each axis
        is clamped to its limit; an axis whose integral is off stays 0.
        """
        c = self.config
        for j, gain, limit in ((0, c.position_integral_gain, c.position_integral_limit),
                               (1, c.position_integral_gain, c.position_integral_limit),
                               (2, c.altitude_integral_gain, c.altitude_integral_limit)):
            if gain > 0.0:
                a = min(limit, max(-limit, float(acc_w[j])))
                k = _law.Z_INTEGRAL if j == 2 else _law.XY_INTEGRAL + j
                self.state[k] = -a / gain

    def update(self, t, odom, setpoint_w, velocity_w=None):
        """Return signed rotor-speed commands (4,) [rad/s] for odometry ``odom`` at ``t`` [s].

        Runs :func:`quad_emergency.core.kernels.fault_tolerant.update`: eqs. (acc_des),
        (n_des), (reduced_atti), (balance_constraint_hover) and (prop_f) inverted.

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
        cmd = np.empty(4)
        _law.update(self.vp, self.cfg, self.schedule.table, self.state, self.motor.state,
                    float(t), vec(odom.pos_w), vec(odom.vel_w), vec(odom.quat_wxyz),
                    vec(odom.omega_b), vec(setpoint_w),
                    self._zero3 if velocity_w is None else vec(velocity_w), cmd, self._diag,
                    self._work)
        self._has_status = True
        return cmd
