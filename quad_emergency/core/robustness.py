"""Robustness of the fault-tolerant flight: the controller's vehicle file against the plant.

The controller, its gain schedules and the detector are designed for the nominal vehicle
file; the airframe that flies differs inside an uncertainty band (inertia per axis, collective
thrust, centre of mass, motor lag, odometry latency), and its sensors are those of a vehicle
(noise on, the gyro clipping at +-2000 deg/s). This module flies a rotor failure from hover and
from 5 m/s cruise for each mismatch and checks the goals (issue 13):

* altitude loss <= :data:`MAX_LOSS` (0.5 m) below the setpoint after the failure;
* peak tilt of the spin axis n <= :data:`MAX_TILT` (30 deg);
* back within :data:`RADIUS` (1 m) of the setpoint and held there for :data:`HOLD` (30 s)
  until the end of the run.

A :class:`Mismatch` is one row; :func:`band_rows` gives the band's edges, one parameter at a
time, and :func:`corner_rows` its combined corners. :func:`fly` runs one case (the real
detector, not an oracle), :func:`margin` the value of one parameter where a goal first
breaks. :func:`linear_check` is the multi-model check on the linearised model: the closed-loop
poles of the shipped gains on the perturbed plant's own trims along the whole r schedule.
"""

from dataclasses import dataclass, field, replace
import itertools
import math

import numpy as np

MAX_LOSS = 0.5       # [m]
MAX_TILT = 30.0      # [deg]
RADIUS = 1.0         # [m]
HOLD = 30.0          # [s]
#: [s] simulated after the failure: up to 10 s to come back, then the 30 s hold
AFTER_FAILURE = 40.0
STARTS = ('hover', 'cruise')
ROTORS = (1, 2, 3, 4)
#: the band of issue 13
INERTIA_BAND = 0.10        # [-] per axis
THRUST_BAND = 0.05         # [-] collective
COM_BAND = 0.01            # [m] towards / away from the failed rotor
LAG_BAND = (0.010, 0.040)  # [s] motor time constant (vehicle file: 0.02)
LATENCY_BAND = 0.005       # [s] odometry latency
#: [s] input delays of the linear check at the hold: the band's latency, and that plus the
#: loop's own 3 ms (500 Hz hold of the command, ESC telemetry fused a period old)
CHECK_DELAYS = (LATENCY_BAND, LATENCY_BAND + 0.003)


@dataclass(frozen=True)
class Mismatch:
    """A plant that differs from the vehicle file (the controller keeps the file).

    inertia_scale : factors on (Ixx, Iyy, Izz) [-]
    thrust_scale : factor on every rotor's thrust and moments [-]
    com_to_failed : [m] centre of mass moved towards the failed rotor (negative: away)
    motor_time_constant : [s] the plant's motor lag (None: the file's)
    odometry_latency : [s] measurement -> delivery of the odometry
    """

    name: str
    inertia_scale: tuple = (1.0, 1.0, 1.0)
    thrust_scale: float = 1.0
    com_to_failed: float = 0.0
    motor_time_constant: float = None
    odometry_latency: float = 0.0

    def plant(self, vehicle, failed_rotor):
        """Return the simulated airframe (a Vehicle) for a failure of ``failed_rotor``."""
        azimuth = (failed_rotor - 1) * math.pi / 2.0
        com = (round(self.com_to_failed * math.cos(azimuth), 12),
               round(self.com_to_failed * math.sin(azimuth), 12), 0.0)
        changes = {'inertia': tuple(i * k for i, k in zip(vehicle.inertia, self.inertia_scale)),
                   'center_of_mass': com}
        if self.motor_time_constant is not None:
            changes['motor_time_constant'] = self.motor_time_constant
        return replace(vehicle, **changes)

    def sim(self, base):
        """Return the simulator settings (a SimConfig) of this plant from ``base``."""
        return base.with_overrides(rotor_thrust_scale=(self.thrust_scale,) * 4,
                                   odometry_latency=self.odometry_latency)


@dataclass(frozen=True)
class CaseResult:
    """One flight: the mismatch, the rotor, the start and what the goals measure."""

    mismatch: str
    rotor: int
    start: str
    loss: float            # [m] largest altitude loss after the failure
    tilt: float            # [deg] peak tilt of n
    settle: float          # [s] from the failure until within RADIUS for good (nan: never)
    max_error: float       # [m] largest distance from the setpoint after the failure
    final_error: float     # [m] at the end
    declared: float        # [s] failure -> declaration (nan: not declared)
    error: str = ''        # the run's exception (a diverged simulation), '' if none

    @property
    def held(self):
        """Return True if the run came back within RADIUS and stayed for HOLD seconds."""
        return not self.error and math.isfinite(self.settle) and \
            self.settle <= AFTER_FAILURE - HOLD + 1e-9

    @property
    def goals(self):
        """Return {'loss', 'tilt', 'hold'}: True where the goal is met."""
        return {'loss': not self.error and self.loss <= MAX_LOSS,
                'tilt': not self.error and self.tilt <= MAX_TILT, 'hold': self.held}

    @property
    def ok(self):
        """Return True if every goal is met."""
        return all(self.goals.values())


@dataclass
class Flights:
    """What the flights of one study share: vehicle, controller file, schedules, settings."""

    vehicle: object = None
    controller_config: object = None
    sim_config: object = None
    seed: int = 0
    schedules: dict = field(default_factory=dict)

    def __post_init__(self):
        from .control import load_controller_config
        from .sim import load_sim_config
        from .vehicle import load_vehicle
        self.vehicle = self.vehicle or load_vehicle()
        if self.controller_config is None or isinstance(self.controller_config, str):
            self.controller_config = load_controller_config(self.controller_config)
        self.sim_config = self.sim_config or load_sim_config()
        if not self.sim_config.noise:
            raise ValueError('robustness flights fly with sensor noise on (sim noise: true)')


def flight(mismatch, rotor, start, flights, after=AFTER_FAILURE):
    """Fly one rotor failure on the mismatched plant; return (Scenario, ScenarioResult).

    The scenarios are config/scenarios/failure_at_hover.yaml and failure_in_cruise.yaml with
    the real detector, noise on, and ``after`` seconds [s] after the failure.
    """
    from .control import FlightController
    from .scenario import load_scenario, run_scenario
    name = {'hover': 'failure_at_hover', 'cruise': 'failure_in_cruise'}[start]
    base = load_scenario(name)
    scenario = base.with_overrides(failed_rotor=(rotor,), detection='detector', noise=True,
                                   seed=flights.seed, duration=base.failure_time + after)
    controller = FlightController(flights.vehicle, flights.controller_config,
                                  schedules=flights.schedules)
    flights.schedules.update(controller.schedules)
    sim = mismatch.sim(flights.sim_config)
    return scenario, run_scenario(scenario, vehicle=flights.vehicle, sim_config=sim,
                                  controller=controller,
                                  plant_vehicle=mismatch.plant(flights.vehicle, rotor))


def fly(mismatch, rotor, start, flights):
    """Fly one rotor failure for :data:`AFTER_FAILURE` s (:func:`flight`); return a
    :class:`CaseResult`."""
    scenario, res = flight(mismatch, rotor, start, flights)
    s = res.summary
    t = res.log[:, 0]
    after = t >= scenario.failure_time - 1e-9
    err = np.linalg.norm(res.log[after, 1:4] - res.setpoints[after], axis=1)
    declared = math.nan if res.fault_declared_at is None else \
        res.fault_declared_at - scenario.failure_time
    settle = s['settle_time']
    return CaseResult(mismatch.name, rotor, start, float(s['max_altitude_loss'] or 0.0),
                      float(s['peak_tilt']), math.nan if settle is None else float(settle),
                      float(err.max()), float(err[-1]), declared, res.error or '')


def band_rows():
    """Return the band's edges, one parameter at a time (and the nominal plant first)."""
    lo, hi = LAG_BAND
    rows = [Mismatch('nominal')]
    for k, axes in ((-INERTIA_BAND, 'xy'), (INERTIA_BAND, 'xy'), (-INERTIA_BAND, 'z'),
                    (INERTIA_BAND, 'z')):
        scale = tuple(1.0 + (k if a in axes else 0.0) for a in 'xyz')
        rows.append(Mismatch(f'I_{axes} {k:+.0%}', inertia_scale=scale))
    rows += [Mismatch(f'thrust {k:+.0%}', thrust_scale=1.0 + k)
             for k in (-THRUST_BAND, THRUST_BAND)]
    rows += [Mismatch(f'CoM {k * 100:+.0f} cm to failed', com_to_failed=k)
             for k in (COM_BAND, -COM_BAND)]
    rows += [Mismatch(f'motor lag {tc * 1e3:.0f} ms', motor_time_constant=tc) for tc in (lo, hi)]
    rows.append(Mismatch(f'odometry latency {LATENCY_BAND * 1e3:.0f} ms',
                         odometry_latency=LATENCY_BAND))
    return rows


def corner_rows(latency=LATENCY_BAND):
    """Return the band's combined corners: inertia (x, y) x thrust x CoM x lag, with latency.

    16 plants; the z inertia is left nominal (the x-y scale moves Izz/Ixx, the ratio that
    matters, and the band's edge rows show z alone).
    """
    rows = []
    for ki, kt, kc, tc in itertools.product((-INERTIA_BAND, INERTIA_BAND),
                                            (-THRUST_BAND, THRUST_BAND),
                                            (COM_BAND, -COM_BAND), LAG_BAND):
        name = (f'I_xy {ki:+.0%}, thrust {kt:+.0%}, CoM {kc * 100:+.0f} cm, '
                f'lag {tc * 1e3:.0f} ms, latency {latency * 1e3:.0f} ms')
        rows.append(Mismatch(name, inertia_scale=(1.0 + ki, 1.0 + ki, 1.0),
                             thrust_scale=1.0 + kt, com_to_failed=kc, motor_time_constant=tc,
                             odometry_latency=latency))
    return rows


def fly_rows(rows, flights, rotors=ROTORS, starts=STARTS, progress=None):
    """Fly every row for every rotor and start; return the list of CaseResult."""
    out = []
    for m in rows:
        for start in starts:
            for rotor in rotors:
                out.append(fly(m, rotor, start, flights))
                if progress is not None:
                    progress(out[-1])
    return out


def summarise(results):
    """Return per mismatch (in order) the worst figures over its rotors and starts.

    A dict name -> {'loss', 'tilt', 'settle', 'max_error', 'failed': [(start, rotor, goals
    missed)], 'cases'}.
    """
    out = {}
    for r in results:
        row = out.setdefault(r.mismatch, {'loss': 0.0, 'tilt': 0.0, 'settle': 0.0,
                                          'max_error': 0.0, 'failed': [], 'cases': 0})
        row['cases'] += 1
        row['loss'] = max(row['loss'], r.loss)
        row['tilt'] = max(row['tilt'], r.tilt)
        row['settle'] = max(row['settle'], r.settle if r.held else math.inf)
        row['max_error'] = max(row['max_error'], r.max_error)
        missed = [k for k, ok in r.goals.items() if not ok]
        if missed:
            row['failed'].append((r.start, r.rotor, missed))
    return out


def margin(make, values, flights, rotor=4, starts=STARTS):
    """Return the first of ``values`` (ordered outwards) at which a goal breaks, or None.

    ``make(value)`` returns the Mismatch of that value; every start is flown with ``rotor``.
    Returns (value, CaseResult of the first failing case) or (None, None).
    """
    for v in values:
        for start in starts:
            r = fly(make(v), rotor, start, flights)
            if not r.ok:
                return v, r
    return None, None


def linear_check(vehicle=None, config=None, rotor=4, inertia=INERTIA_BAND, lags=LAG_BAND,
                 thrust=THRUST_BAND, delays=CHECK_DELAYS):
    """Closed-loop poles of the shipped gains on perturbed plants, over the r schedule.

    For every node of the gain schedule (the nominal K and trim), the perturbed vehicle (each
    inertia axis and the thrust at the band's edges, the motor lag at its ends; one at a
    time and all 2^3 x 2 x 2 inertia-thrust-lag corners) is trimmed at the same r
    (:func:`~.control.linearize.quasi_trim`), linearised with its own lag, and closed with the
    nominal gain. Returns a list of (name, slowest decay rate [1/s] over the schedule
    (negative: unstable), r [rad/s] where it is slowest, slowest rate at the relaxed hover's
    node r_bar, the rates at r_bar with each of ``delays`` [s] on both inputs (a tuple;
    third-order Pade, :func:`_slowest`)); NaN for a corner no rigid body has
    (the inertia's triangle inequality, e.g. Ixx, Iyy -10 % with Izz +10 %).
    """
    from .control import load_controller_config
    from .control.fault_tolerant import GainSchedule
    from .control.linearize import ControlDesignError, linearize, quasi_trim
    from .dynamics import QuadrotorModel
    from .vehicle import VehicleFileError, load_vehicle
    vehicle = vehicle or load_vehicle()
    config = config or load_controller_config()
    ft = config.fault_tolerant
    sched = GainSchedule(vehicle, (rotor,), ft)
    roles = sched.roles
    plants = [('nominal', (1.0, 1.0, 1.0), 1.0, vehicle.motor_time_constant)]
    for axis, name in enumerate(('I_xx', 'I_yy', 'I_zz')):
        for k in (-inertia, inertia):
            scale = [1.0, 1.0, 1.0]
            scale[axis] += k
            plants.append((f'{name} {k:+.0%}', tuple(scale), 1.0, vehicle.motor_time_constant))
    for k in (-thrust, thrust):
        plants.append((f'thrust {k:+.0%}', (1.0, 1.0, 1.0), 1.0 + k,
                       vehicle.motor_time_constant))
    for tc in lags:
        plants.append((f'motor lag {tc * 1e3:.0f} ms', (1.0, 1.0, 1.0), 1.0, tc))
    for kx, ky, kz, kt, tc in itertools.product((-inertia, inertia), (-inertia, inertia),
                                                (-inertia, inertia), (-thrust, thrust), lags):
        plants.append((f'I {kx:+.0%} {ky:+.0%} {kz:+.0%}, thrust {kt:+.0%}, '
                       f'lag {tc * 1e3:.0f} ms', (1.0 + kx, 1.0 + ky, 1.0 + kz), 1.0 + kt, tc))
    out = []
    for name, scale, kt, tc in plants:
        try:
            plant = replace(vehicle, inertia=tuple(i * k for i, k in zip(vehicle.inertia, scale)),
                            motor_time_constant=tc,
                            lift_coefficient=vehicle.lift_coefficient * kt)
        except VehicleFileError:             # e.g. Ixx + Iyy < Izz: no rigid body has it
            out.append((name, math.nan, math.nan, math.nan, (math.nan,) * len(delays)))
            continue
        model = QuadrotorModel(plant)
        worst, at, hover, delayed = math.inf, math.nan, math.nan, (math.nan,) * len(delays)
        i_bar = int(np.argmin(np.abs(sched.r_grid - sched.r_bar)))
        for j, tr in enumerate(sched.trims):
            guess = (tr.omega_body[0], tr.omega_body[1], abs(tr.rotor_speeds[roles.adjacent[0]]))
            try:
                ptr = quasi_trim(plant, roles, tr.r, ft.rho, guess=guess, model=model)
            except ControlDesignError:           # no trim of this plant at r: unstable
                worst, at = -math.inf, tr.r
                if j == i_bar:
                    hover, delayed = -math.inf, (-math.inf,) * len(delays)
                continue
            lin = linearize(plant, roles, ptr, model=model)
            lin = sched.design_model(lin, tr.r)
            k = sched.designs[j].k
            rate = _slowest(lin, k, tc, sched.preset.thrust_lag)
            if j == i_bar:
                hover = rate
                delayed = tuple(_slowest(lin, k, tc, sched.preset.thrust_lag, d)
                                for d in delays)
            if rate < worst:
                worst, at = rate, tr.r
        out.append((name, worst, at, hover, delayed))
    return out


def _slowest(lin, k, time_constant, thrust_lag, delay=0.0):
    """Return min(-Re(eig)) of the plant ``lin`` closed with gain ``k`` (lag states if any).

    ``delay`` [s] > 0 puts a dead time on both inputs (third-order Pade approximation).
    """
    import control
    if thrust_lag:
        a, b = lin.with_thrust_lag(time_constant)
    else:
        a, b = lin.a, lin.b + 0.0
    if delay > 0.0:
        n = a.shape[0]
        pade = control.ss(control.tf(*control.pade(delay, 3)))
        plant = control.ss(a, b, np.eye(n), np.zeros((n, 2))) * control.append(pade, pade)
        a_cl = control.feedback(plant, control.ss([], [], [], k)).A
    else:
        a_cl = a - b @ k
    return float(np.min(-np.linalg.eigvals(a_cl).real))


__all__ = ['AFTER_FAILURE', 'CaseResult', 'Flights', 'HOLD', 'MAX_LOSS', 'MAX_TILT',
           'Mismatch', 'RADIUS', 'band_rows', 'corner_rows', 'fly', 'fly_rows',
           'linear_check', 'margin', 'summarise']
