"""Step-driven nonlinear simulator: rigid body, motors, sensors, wind, ground and failures.

:class:`Simulator` owns the truth state (the 17-state layout of :mod:`.dynamics`) and the
simulated time; a caller (the scenario runner, a ROS node, a test) drives it with
:meth:`Simulator.step` or :meth:`Simulator.advance_to` and reads the sensors in between. Nothing
is global: the time is an argument or the simulator's own, and every random draw comes from
numpy Generators seeded from :attr:`SimConfig.seed` or spawned from a Generator passed in, so a
run is reproducible.

Models (docs/simulator.md has the equations and numbers):

* Rigid body: eqs. (rot_motion), (trans_motion) with the rotor model of eqs. (prop_f),
  (prop_tau), integrated by fixed-step RK4 (:meth:`QuadrotorModel.rk4`, 1 kHz by default) with
  the inputs (rotor commands, wind) held over a step.
* Motors: first-order lag with the slew-rate limit (in the dynamics); commands are clipped to
  ``[0, max_rotor_speed]`` in each rotor's spin direction before they reach the motor. A motor
  commanded to 0 stops once it is slower than ``motor_stop_speed`` (an ESC cut-off): the lag
  alone never reaches 0 (it sticks at the smallest denormal float), and eq. (prop_f) would give
  a rotor turning slowly forwards the freestream thrust ``K R |u_xy|^2 / 2``.
* Failures: a rotor (or two) stops at a time (its command is forced to 0 and its speed decays
  with the motor lag or drops to 0 at once) or loses a fraction of its thrust (efficiency).
* Sensors, each sampled at its own rate on multiples of its period: IMU (gyro, accelerometer
  specific force, body FLU) and odometry (the truth plus white noise), ESC telemetry (measured
  rotor speeds). White noise is given as a standard deviation per sample; biases are constant.
* Wind: constant + first-order Gauss-Markov turbulence per axis (a Dryden-like low-pass noise)
  + an optional discrete 1-cosine gust.
* Ground: a plane at ``ground_height``; touchdown (z at or below it while descending) is
  interpolated inside the step, recorded, and the body stops there (no bounce, no lift-off).
* Rotor spread: ``rotor_thrust_scale`` multiplies each rotor's thrust and moments from the
  start (a propeller or motor a few per cent off the nominal; a partial failure multiplies on).
* Battery: holds ``battery_energy`` at the start and loses the motor energy of eq.
  (motor_power) (no conversion losses); empty, it stops every motor.
"""

from dataclasses import dataclass, fields, replace
import math
import os

import numpy as np

from .dynamics import STATE_SIZE, QuadrotorModel, make_state
from .kernels import plant as _plant
from .kernels import rigid_body as _rb
from .fileio import ConfigError, Fields, load_yaml_mapping, replace_from_mapping
from .signals import BatterySample, ImuSample, OdometrySample, RotorSpeeds

DECAY_MODES = ('lag', 'instant')
#: [rad/s] +-2000 deg/s, the full scale of common MEMS gyros (a few reach +-4000)
GYRO_RANGE_2000DPS = math.radians(2000.0)
_EPS_T = 1e-9     # [s] tolerance when comparing times (sample ticks, event times)


class SimConfigError(ConfigError):
    """A simulator configuration is invalid; the message names the key and the value."""


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings (SI units); ``config/sim.yaml`` has every key with a comment.

    Noise figures are standard deviations per sample of zero-mean white noise at the sensor's
    rate; ``noise = False`` switches off all sensor noise and biases (perfect sensors).
    """

    dt: float = 0.001                                 # [s] RK4 step
    imu_rate: float = 1000.0                          # [Hz]
    odometry_rate: float = 1000.0                     # [Hz]
    esc_rate: float = 1000.0                          # [Hz] ESC telemetry
    noise: bool = True                                # sensor noise and biases on/off
    gyro_noise: float = 0.11                          # [rad/s] per sample
    gyro_bias: tuple = (0.01, -0.01, 0.005)           # [rad/s; body FLU]
    accel_noise: float = 0.5                          # [m/s^2] per sample
    accel_bias: tuple = (0.1, -0.1, 0.05)             # [m/s^2; body FLU]
    position_noise: float = 0.01                      # [m] odometry, per axis
    velocity_noise: float = 0.02                      # [m/s] odometry, per axis
    attitude_noise: float = 0.005                     # [rad] odometry, small rotation per axis
    rate_noise: float = 0.02                          # [rad/s] odometry body rates
    esc_noise: float = 2.0                            # [rad/s] measured rotor speeds
    gyro_range: float = GYRO_RANGE_2000DPS            # [rad/s] per axis; 0: never saturates
    odometry_latency: float = 0.0                     # [s] measurement -> delivery
    wind: tuple = (0.0, 0.0, 0.0)                     # [m/s; world ENU] constant part
    turbulence_std: tuple = (0.0, 0.0, 0.0)           # [m/s] stationary std per axis
    turbulence_time_constant: tuple = (2.0, 2.0, 1.0)  # [s] first-order filter per axis
    gust_amplitude: tuple = (0.0, 0.0, 0.0)           # [m/s; world ENU] 1-cosine peak
    gust_start: float = 0.0                           # [s]
    gust_duration: float = 2.0                        # [s]
    failure_decay: str = 'lag'                        # 'lag' or 'instant'
    motor_stop_speed: float = 5.0                     # [rad/s] a motor told 0 stops below it
    ground_height: float = 0.0                        # [m] world z of the ground plane
    battery_energy: float = 20000.0                   # [J] energy in the battery at the start
    battery_voltage: float = 11.1                     # [V] terminal voltage (3S LiPo)
    rotor_thrust_scale: tuple = (1.0, 1.0, 1.0, 1.0)  # [-] each rotor's thrust/moment factor
    seed: int = 0

    def __post_init__(self):
        _validate(self)

    def as_dict(self):
        """Return the file keys and values (the inverse of :func:`sim_config_from_mapping`)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def gyro_limit(self):
        """Return the gyro's clipping level [rad/s] (inf for ``gyro_range = 0``)."""
        return self.gyro_range if self.gyro_range > 0.0 else math.inf

    def with_overrides(self, **changes):
        """Return a validated copy with some keys changed."""
        return replace(self, **changes)


_VECTOR_KEYS = ('gyro_bias', 'accel_bias', 'wind', 'turbulence_std', 'turbulence_time_constant',
                'gust_amplitude')


def _validate(c):
    """Check a :class:`SimConfig` (raise SimConfigError naming the key and value)."""
    f = Fields(c.as_dict(), 'sim', SimConfigError)
    for key in ('dt', 'imu_rate', 'odometry_rate', 'esc_rate', 'gust_duration',
                'battery_energy', 'battery_voltage'):
        f.real(key, positive=True)
    for key in ('gyro_noise', 'accel_noise', 'position_noise', 'velocity_noise',
                'attitude_noise', 'rate_noise', 'esc_noise', 'gust_start', 'motor_stop_speed',
                'gyro_range', 'odometry_latency'):
        f.real(key, nonnegative=True)
    f.real('ground_height')
    for key in _VECTOR_KEYS:
        f.vector(key, 3, positive=key == 'turbulence_time_constant',
                 nonnegative=key == 'turbulence_std')
    if c.dt > 0.01:
        f.fail('dt', f'{c.dt} s is too coarse for the 20 ms motor lag and the 15 Hz spin; '
                     f'use <= 0.01 s')
    if c.odometry_latency > 1.0:
        f.fail('odometry_latency', f'{c.odometry_latency} s: an estimate that old cannot fly '
                                   f'a spinning vehicle; use <= 1 s')
    for key in ('imu_rate', 'odometry_rate', 'esc_rate'):
        if getattr(c, key) * c.dt > 1.0 + 1e-9:
            f.fail(key, f'{getattr(c, key)} Hz is faster than the simulation step '
                        f'(1/dt = {1.0 / c.dt:g} Hz)')
    scale = f.vector('rotor_thrust_scale', 4, positive=True)
    if any(not 0.5 <= k <= 1.5 for k in scale):
        f.fail('rotor_thrust_scale', f'each factor must lie in [0.5, 1.5] (a manufacturing '
                                     f'spread, not a failure), got {list(scale)!r}')
    f.boolean('noise')
    if c.failure_decay not in DECAY_MODES:
        f.fail('failure_decay', f'expected one of {", ".join(DECAY_MODES)}, '
                                f'got {c.failure_decay!r}')
    f.integer('seed', minimum=0)


def sim_config_from_mapping(data, where='sim', base=None):
    """Build a :class:`SimConfig` from a mapping; keys left out keep ``base``'s values.

    Raises
    ------
    SimConfigError
        On an unknown key, a wrong type, NaN/inf or a value out of range; the message names
        ``where``, the key and the value.
    """
    return replace_from_mapping(base or SimConfig(), data, where, SimConfigError, 'sim',
                                vectors=_VECTOR_KEYS, raw=('noise', 'failure_decay', 'seed'),
                                readers={'rotor_thrust_scale': lambda f, k: f.vector(k, 4)})


def load_sim_config(path=None):
    """Load and validate a simulator file (default: the shipped ``config/sim.yaml``)."""
    from .vehicle import _find_data_file
    path = os.path.normpath(path or _find_data_file('config', 'sim.yaml'))
    return sim_config_from_mapping(load_yaml_mapping(path, SimConfigError), where=path)


@dataclass(frozen=True)
class Touchdown:
    """First ground contact: time [s], position [m; world ENU], velocity [m/s; world ENU]."""

    t: float
    pos_w: tuple
    vel_w: tuple

    @property
    def speed(self):
        """Return |v| at contact [m/s]."""
        return math.sqrt(sum(v * v for v in self.vel_w))

    @property
    def vertical_speed(self):
        """Return the sink rate -v_z at contact [m/s] (positive downwards)."""
        return -self.vel_w[2]


@dataclass(frozen=True)
class FailureEvent:
    """A rotor failure: ``rotors`` (1-based) lose thrust at time ``t`` [s].

    ``efficiency = 0`` is a complete failure: the motor stops (command forced to 0, speed
    decaying per ``decay``). ``0 < efficiency < 1`` is a partial loss: the rotor still follows
    its commands but thrust and moments are scaled by ``efficiency``.
    """

    rotors: tuple
    t: float
    efficiency: float = 0.0
    decay: str = None

    def __post_init__(self):
        rotors = tuple(self.rotors)
        if not rotors or len(rotors) > 2 or len(set(rotors)) != len(rotors) \
                or any(isinstance(k, bool) or k not in (1, 2, 3, 4) for k in rotors):
            raise ValueError(f'failure rotors must be one or two distinct rotors in 1..4, '
                             f'got {list(rotors)!r}')
        if not (math.isfinite(self.t) and 0.0 <= self.efficiency < 1.0):
            raise ValueError(f'failure time must be finite and efficiency in [0, 1), got '
                             f't = {self.t!r}, efficiency = {self.efficiency!r}')
        if self.decay is not None and self.decay not in DECAY_MODES:
            raise ValueError(f'decay must be one of {DECAY_MODES}, got {self.decay!r}')
        object.__setattr__(self, 'rotors', tuple(int(k) for k in rotors))

    @property
    def complete(self):
        """Return True if the rotors stop (efficiency 0)."""
        return self.efficiency == 0.0


class _Normals:
    """Standard-normal rows of ``width`` drawn from a Generator in blocks (one call per block)."""

    def __init__(self, rng, width, block=1024):
        self._rng, self._width, self._block = rng, width, block
        self._rows, self._i = np.empty((0, width)), 0

    def ready(self):
        """Draw the next block if this one is used up; return (rows, index of the next row).

        The compiled loop reads rows from here and hands the index back (:meth:`advance`).
        """
        if self._i == len(self._rows):
            self._rows = self._rng.standard_normal((self._block, self._width))
            self._i = 0
        return self._rows, self._i

    def advance(self, index):
        """Set the index of the next row (after the compiled loop used rows up to it)."""
        self._i = int(index)

    def next(self):
        """Return the next row (an ndarray of ``width`` floats; do not modify)."""
        rows, i = self.ready()
        self._i = i + 1
        return rows[i]


class _Ticker:
    """Sample instants ``t0 + j / rate``; :meth:`due` says whether time ``t`` reached the next.

    The instants live in a float64 array (t0, period, next) that the compiled loop advances
    too (:func:`.kernels.plant.ticker_due`).
    """

    def __init__(self, t0, rate):
        self.tick = np.array([t0, 1.0 / rate, t0])

    def due(self, t):
        """Return True (and move on to the following instant) if ``t`` reached the next one."""
        return _plant.ticker_due(self.tick, t)


_EMPTY = np.zeros(4)
_NO_ROW = np.zeros(3)
_NO_ODOM_ROW = np.zeros(12)


class Simulator:
    """The quadcopter in its environment, advanced in fixed steps by the caller.

    Parameters
    ----------
    vehicle : Vehicle
    config : SimConfig, optional
    state : array (17,), optional
        Initial truth state (layout of :mod:`.dynamics`); default: at rest at the origin.
    t0 : float
        Initial time [s].
    rng : numpy.random.Generator, optional
        Source of all randomness (independent streams are spawned from it); default: a
        Generator seeded with ``config.seed``.
    """

    def __init__(self, vehicle, config=None, state=None, t0=0.0, rng=None):
        self.vehicle = vehicle
        self.config = config or SimConfig()
        self.model = QuadrotorModel(vehicle)
        self._vp = self.model.vp
        self._work = np.empty(_rb.RK4_WORK)                   # kernel scratch
        c = self.config
        self._gyro_bias, self._accel_bias = np.array(c.gyro_bias), np.array(c.accel_bias)
        self._no_bias = np.zeros(4)
        self._odom_sd = np.array([c.position_noise, c.velocity_noise, c.attitude_noise,
                                  c.rate_noise])
        rng = rng if rng is not None else np.random.default_rng(self.config.seed)
        gyro, accel, odom, esc, wind = rng.spawn(5)
        self._noise_imu = _Normals(gyro, 3), _Normals(accel, 3)
        self._noise_odom = _Normals(odom, 12)
        self._noise_esc = _Normals(esc, 4)
        self._noise_wind = _Normals(wind, 3)
        self.reset(make_state() if state is None else state, t0)

    # -- state ------------------------------------------------------------------------------------
    def reset(self, state, t0=0.0):
        """Start again from ``state`` at time ``t0`` [s]: no failures, no contact, zero energy.

        The noise and turbulence streams continue (they are not re-seeded).
        """
        x = np.asarray(state, dtype=float)
        if x.shape != (STATE_SIZE,) or not np.all(np.isfinite(x)):
            raise ValueError(f'state must be {STATE_SIZE} finite floats, got {x.tolist()!r}')
        c = self.config
        self._s = x.copy()
        self._t = float(t0)
        self._t_base, self._n_base = float(t0), 0    # t = t_base + n dt: no drift in sums
        self._cmd = self._s[13:17].copy()
        self._eff = tuple(float(k) for k in c.rotor_thrust_scale)   # 1: the nominal rotor
        self._eff_a = np.array(self._eff)
        self._running = np.ones(4)
        self._sf = np.empty(3)
        self._stopped = frozenset()
        self._events = []
        self._applied = []
        self._touchdown = None
        self._energy = 0.0
        self._power = 0.0
        self._steps = 0
        self._wv = np.array(c.wind + c.turbulence_std + c.turbulence_time_constant
                            + c.gust_amplitude + (c.gust_start, c.gust_duration), dtype=float)
        self._turb = np.zeros(3)
        if any(c.turbulence_std):
            first = self._noise_wind.next()    # stationary start of the Gauss-Markov process
            self._turb = np.array([sd * n for sd, n in zip(c.turbulence_std, first)])
        self._set_wind(self._wind_at(self._t))
        self._wind_varies = any(c.turbulence_std) or any(c.gust_amplitude)
        self._ticks = {name: _Ticker(self._t, rate) for name, rate in (
            ('imu', c.imu_rate), ('odom', c.odometry_rate), ('esc', c.esc_rate))}
        self._imu = self._odom = self._esc = None
        # measured, not yet delivered (latency): rows of stamp + 13 values, shared with the
        # compiled loop (kernels.plant.ring_push / ring_deliver)
        depth = int(math.ceil(c.odometry_latency * c.odometry_rate + 1e-9)) + 2
        self._odom_ring = np.full((depth, 14), np.nan)
        self._odom_ring_idx = np.zeros(2, dtype=np.int64)
        self._sample_sensors()

    @property
    def t(self):
        """Return the simulated time [s]."""
        return self._t

    @property
    def state(self):
        """Return a copy of the truth state, ndarray (17,) (layout of :mod:`.dynamics`)."""
        return self._s.copy()

    @property
    def state_floats(self):
        """Return the truth state, the simulator's own ndarray (17,) (do not modify).

        The fast read for a loop that runs every step (a step replaces the array, it never
        writes into it); :attr:`state` is the safe copy.
        """
        return self._s

    @property
    def rotor_speeds(self):
        """Return the true signed rotor speeds [rad/s] (tuple of 4)."""
        return tuple(self._s[13:17].tolist())

    @property
    def rotor_command(self):
        """Return the command the motors follow after clipping and failures [rad/s]."""
        return tuple(self._cmd.tolist())

    @property
    def wind_w(self):
        """Return the wind held over the current step [m/s; world ENU]."""
        return self._wind

    @property
    def efficiency(self):
        """Return each rotor's thrust-and-moment factor (below 1 after a partial loss)."""
        return self._eff

    @property
    def failed_rotors(self):
        """Return the 1-based rotors that have failed completely so far (sorted tuple)."""
        return tuple(sorted(self._stopped))

    @property
    def failures(self):
        """Return the failure events applied so far (list of :class:`FailureEvent`)."""
        return list(self._applied)

    @property
    def energy(self):
        """Return the motor energy used so far, eq. (motor_power) integrated [J]."""
        return self._energy

    @property
    def battery(self):
        """Return the battery state now (:class:`BatterySample`; energy never below 0)."""
        c = self.config
        left = max(0.0, c.battery_energy - self._energy)
        return BatterySample(self._t, left, c.battery_energy, c.battery_voltage, self._power)

    @property
    def on_ground(self):
        """Return True once the vehicle has touched the ground."""
        return self._touchdown is not None

    @property
    def touchdown(self):
        """Return the :class:`Touchdown` record, or None while airborne."""
        return self._touchdown

    @property
    def steps(self):
        """Return the number of steps taken since the last reset."""
        return self._steps

    # -- failures ---------------------------------------------------------------------------------
    def schedule_failure(self, rotors, t, efficiency=0.0, decay=None):
        """Make ``rotors`` (1-based) fail at time ``t`` [s] (see :class:`FailureEvent`).

        The event takes effect at the start of the first step that begins at or after ``t``.
        """
        event = FailureEvent(tuple(rotors), float(t), float(efficiency), decay)
        self._events.append(event)
        self._events.sort(key=lambda e: e.t)
        return event

    def _apply(self, event):
        """Put a failure event into effect now."""
        decay = event.decay or self.config.failure_decay
        if event.complete:
            self._stopped = self._stopped | frozenset(event.rotors)
            for k in event.rotors:
                self._running[k - 1] = 0.0
            if decay == 'instant':
                self._s = self._s.copy()        # samples already taken keep the old array
                for k in event.rotors:
                    self._s[12 + k] = 0.0
        else:
            self._eff = tuple(e * event.efficiency if (i + 1) in event.rotors else e
                              for i, e in enumerate(self._eff))
            self._eff_a = np.array(self._eff)
        self._applied.append(replace(event, t=self._t, decay=decay))

    # -- stepping ---------------------------------------------------------------------------------
    def limit_command(self, rotor_cmd):
        """Return ``rotor_cmd`` clipped to [0, max_rotor_speed] in each spin direction.

        Stopped rotors get 0. ``rotor_cmd`` is 4 signed speeds [rad/s] (NaN counts as 0).
        """
        return tuple(self._limit(rotor_cmd).tolist())

    def _limit(self, rotor_cmd):
        out = np.empty(4)
        _plant.limit_command(self._vp, np.asarray(rotor_cmd, dtype=float), self._running, out)
        return out

    def step(self, rotor_cmd, dt=None):
        """Advance by one RK4 step of ``dt`` [s] (default ``config.dt``) holding ``rotor_cmd``.

        Parameters
        ----------
        rotor_cmd : sequence of 4 floats
            Signed rotor-speed commands [rad/s], clipped by :meth:`limit_command`.
        dt : float, optional

        Returns
        -------
        float
            The new time [s].
        """
        dt = self.config.dt if dt is None else float(dt)
        if not dt > 0.0:
            raise ValueError(f'dt must be > 0, got {dt!r}')
        while self._events and self._events[0].t <= self._t + _EPS_T:
            self._apply(self._events.pop(0))
        if self._energy >= self.config.battery_energy:
            rotor_cmd = _EMPTY                       # the battery is empty: every motor stops
        self._cmd = cmd = self._limit(rotor_cmd)
        s = self._s
        s_new = np.empty(STATE_SIZE)
        energy = _plant.step(self._vp, s, dt, cmd, self._wind_a, self._eff_a,
                             self.config.motor_stop_speed, s_new, self._sf, self._work)
        if self._touchdown is None:
            if s_new[2] <= self.config.ground_height and s_new[5] < 0.0:
                s_new = self._contact(s, s_new, dt)
        else:       # at rest on the ground: only the motors move
            s_new[0:13] = s[0:13]
        if not math.isfinite(s_new[2] + s_new[10] + s_new[11] + s_new[12]):
            raise SimulationDiverged(f'state became non-finite at t = {self._t + dt:.4f} s')
        self._s = s_new
        self._energy += energy
        self._power = energy / dt
        if dt == self.config.dt:
            self._n_base += 1
            self._t = self._t_base + self._n_base * dt
        else:
            self._t_base, self._n_base = self._t + dt, 0
            self._t = self._t_base
        self._steps += 1
        if self._wind_varies:
            self._set_wind(self._wind_at(self._t, dt))
        self._sample_sensors()
        return self._t

    def advance_to(self, t, rotor_cmd):
        """Step with ``config.dt`` (the last step shorter if needed) until time ``t`` [s].

        Returns the number of steps taken.
        """
        n = 0
        while self._t < t - _EPS_T:
            self.step(rotor_cmd, min(self.config.dt, t - self._t))
            n += 1
        return n

    def _contact(self, s, s_new, dt):
        """Interpolate the touchdown inside the step, record it and stop the body there."""
        g = self.config.ground_height
        z0, z1 = s[2] - g, s_new[2] - g
        d0, d1 = s[5] * dt, s_new[5] * dt
        a = z0 / (z0 - z1) if z0 > z1 else 1.0
        for _ in range(4):      # Newton on the cubic Hermite z(a): exact for constant accel.
            h00, h10 = 2 * a ** 3 - 3 * a * a + 1, a ** 3 - 2 * a * a + a
            h01, h11 = -2 * a ** 3 + 3 * a * a, a ** 3 - a * a
            z = h00 * z0 + h10 * d0 + h01 * z1 + h11 * d1
            dz = (6 * a * a - 6 * a) * (z0 - z1) + (3 * a * a - 4 * a + 1) * d0 \
                + (3 * a * a - 2 * a) * d1
            if dz >= 0.0:
                break
            a = min(max(a - z / dz, 0.0), 1.0)
        at = s + a * (s_new - s)
        self._touchdown = Touchdown(self._t + a * dt, (float(at[0]), float(at[1]), g),
                                    tuple(at[3:6].tolist()))
        rest = s_new.copy()
        rest[0:3] = (at[0], at[1], g)
        rest[3:6] = 0.0
        rest[6:10] = at[6:10] / math.sqrt(float(at[6:10] @ at[6:10]))
        rest[10:13] = 0.0
        return rest

    # -- wind -------------------------------------------------------------------------------------
    def _set_wind(self, wind_w):
        self._wind = wind_w
        self._wind_a = np.array(wind_w)

    def _wind_at(self, t, dt=0.0):
        """Return the wind at ``t`` after advancing the turbulence by ``dt`` [m/s; world ENU].

        :func:`.kernels.plant.wind_at`; a turbulent wind takes a row of its noise stream.
        """
        row = self._noise_wind.next() if dt > 0.0 and _plant.turbulent(self._wv) else _NO_ROW
        out = np.empty(3)
        _plant.wind_at(self._wv, self._turb, float(t), float(dt), row, out)
        return tuple(out.tolist())

    # -- sensors ----------------------------------------------------------------------------------
    def _sample_sensors(self):
        """Record the samples due at the current time (built lazily when read).

        An odometry measurement waits ``odometry_latency`` before it is delivered (stamped
        with its measurement time); :meth:`reset` delivers its first one at once.
        """
        t, s = self._t, self._s
        ticks = self._ticks
        noisy = self.config.noise
        if ticks['imu'].due(t):
            rows = (self._noise_imu[0].next(), self._noise_imu[1].next()) if noisy else None
            self._imu = (t, s, self._wind_a, self._eff_a, rows, self._touchdown is not None)
        latency = self.config.odometry_latency
        if ticks['odom'].due(t):
            rec = (t, s, self._noise_odom.next() if noisy else None)
            if latency > 0.0 and self._odom is not None:
                v = self._measure_odometry(rec)
                _plant.ring_push(self._odom_ring, self._odom_ring_idx, t, v)
            else:
                self._odom = rec          # at once (and the first one after a reset)
        if latency > 0.0:
            row = np.empty(14)
            if _plant.ring_deliver(self._odom_ring, self._odom_ring_idx, t, latency, row):
                self._odom = OdometrySample(float(row[0]), row[1:4], row[4:7], row[7:11],
                                            row[11:14])
        if ticks['esc'].due(t):
            self._esc = (t, s, self._noise_esc.next() if noisy else None)

    @property
    def imu_time(self):
        """Return the time [s] of the latest IMU sample (changes when a new one is taken)."""
        return _sample_time(self._imu)

    @property
    def odometry_time(self):
        """Return the time [s] of the latest odometry sample."""
        return _sample_time(self._odom)

    @property
    def esc_time(self):
        """Return the time [s] of the latest ESC telemetry sample."""
        return _sample_time(self._esc)

    def imu(self):
        """Return the latest IMU sample (gyro and specific force, body FLU) as ImuSample."""
        rec = self._imu
        if isinstance(rec, ImuSample):
            return rec
        t, s, wind, eff, rows, grounded = rec
        sf = np.empty(3)
        if grounded:      # at rest: the ground carries the weight
            qw, qx, qy, qz = s[6:10].tolist()
            g = self.vehicle.gravity
            sf[:] = (2.0 * (qx * qz - qw * qy) * g, 2.0 * (qy * qz + qw * qx) * g,
                     (1.0 - 2.0 * (qx * qx + qy * qy)) * g)
        else:
            _rb.specific_force(self._vp, s, wind, eff, sf, self._work)
        c = self.config
        gyro, accel = np.empty(3), np.empty(3)
        noisy = rows is not None
        g_row, a_row = rows if noisy else (_NO_ROW, _NO_ROW)
        _plant.sense_imu(self._vp, s, sf, self._gyro_bias, self._accel_bias, c.gyro_noise,
                         c.accel_noise, g_row, a_row, noisy, c.gyro_limit, gyro, accel)
        self._imu = ImuSample(t, gyro, accel)
        return self._imu

    def odometry(self):
        """Return the latest odometry sample (truth plus noise) as OdometrySample."""
        rec = self._odom
        if isinstance(rec, OdometrySample):
            return rec
        t = rec[0]
        v = self._measure_odometry(rec)
        self._odom = OdometrySample(t, v[0:3], v[3:6], v[6:10], v[10:13])
        return self._odom

    def _measure_odometry(self, rec):
        """Return the odometry values (13,) of a lazy record (t, state, noise row or None)."""
        _, s, n = rec
        v = np.empty(13)
        noisy = n is not None
        _plant.sense_odometry(self._vp, s, self._odom_sd, n if noisy else _NO_ODOM_ROW, noisy,
                              self.config.gyro_limit, v)
        return v

    def truth(self):
        """Return the noise-free state now as an OdometrySample."""
        s = self._s.copy()
        return OdometrySample(self._t, s[0:3], s[3:6], s[6:10], s[10:13])

    def esc_telemetry(self):
        """Return the latest measured rotor speeds (ESC telemetry, with noise) as RotorSpeeds."""
        rec = self._esc
        if isinstance(rec, RotorSpeeds):
            return rec
        t, s, n = rec
        speeds = s[13:17].copy()
        if n is not None:
            _plant.add_noise(s[13:17], self._no_bias, self.config.esc_noise, n, speeds)
        self._esc = RotorSpeeds(t, speeds)
        return self._esc


def _sample_time(rec):
    """Return the time of a sensor record (a built sample or its lazy tuple)."""
    return rec[0] if isinstance(rec, tuple) else rec.t


class SimulationDiverged(RuntimeError):
    """The integration produced non-finite numbers (the vehicle tumbled out of the model)."""
