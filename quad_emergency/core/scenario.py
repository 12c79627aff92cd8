"""Scenario runner: a simulator, a flight controller and (optionally) a failure detector.

A :class:`Scenario` (``config/scenarios/*.yaml``) names where the vehicle starts, what it is
asked to do (hold, step to a goal, cruise), which rotor fails when, and how the failure reaches
the controller. :func:`run_scenario` closes the loop::

    Simulator --odometry--> FlightController --rotor commands--> Simulator
        |  IMU, ESC telemetry, commands                               ^
        +-----------> detector --FaultStatus--> declare_failure ------+

Detection modes: ``detector`` (the default) runs a
:class:`~quad_emergency.core.detection.RotorFailureDetector` (config/detection.yaml unless one is
passed in): each new IMU sample and ESC telemetry sample goes in before the controller's tick,
each new rotor command right after it (stamped with the time from which it holds), and what the
detector declares is declared to the controller at the detector's decision time. ``oracle``
declares the injected truth after ``detection_delay`` (for comparison); ``none`` never declares
(the nominal law keeps flying, e.g. after a partial loss). A detector passed in with ``oracle``
or ``none`` only observes (read its ``decision`` afterwards).

Summary (:data:`SUMMARY_FIELDS`, written to ``summary.json``; ``None`` where not applicable):

outcome
    ``collision`` (the centre of mass entered an obstacle of the scenario's map),
    ``diverged`` (the simulation or the controller produced non-finite numbers; ``error``
    of the result says where), ``landed`` / ``crashed`` (ground contact with
    ``touchdown_speed`` at most / above ``landing_speed_limit``), ``airborne`` (a scenario
    ``until_touchdown``, an emergency landing, still in the air at the end: the mission
    report's phase says where, e.g. ``safe_hold``), ``completed`` (airborne at the end,
    within ``settle_radius`` of the setpoint) or ``timeout`` (airborne at the end, farther
    away). Every number of the summary is finite or None.
failed_rotor
    The failed rotor (1-based int), a list for two rotors, None without a failure.
fault_injected_at
    Time the failure took effect in the simulator [s].
fault_detected_at, isolated_rotor
    When the controller was told of a failure and which rotor(s) (an int, a list for two):
    the detector's decision (``detection: detector``) or the oracle's; None if never.
final_position
    Position at the end of the run [m; world ENU].
max_altitude_loss
    Largest drop below the altitude at injection, ``max(z_inj - z(t))`` over ``t >= t_inj``,
    at least 0 [m]; None without a failure.
peak_tilt
    Largest angle between the world-frame spin axis ``n_w = R n_bar`` and world z after the
    failure [deg], ``n_bar`` being the relaxed-hover spin axis of the trim (body frame); without
    a failure the body z axis over the whole run.
settle_time
    Time after injection (after the start without a failure) from which the position stays
    within ``settle_radius`` of the setpoint until the end, on the logged samples [s]; None if
    it is outside at the end.
touchdown_speed
    |v| at the first ground contact, interpolated inside the step [m/s]; None if airborne.
energy_used
    Integral of the total motor power, eq. (motor_power), over the run [J].
sim_time, wall_time, real_time_factor
    Simulated time [s], wall-clock time of the closed loop (set-up and file output excluded)
    [s], and their ratio.
"""

from dataclasses import dataclass, field, replace
import math
import os
import time

import numpy as np

from .dynamics import make_state
from .fileio import ConfigError, Fields, load_yaml_mapping, to_jsonable
from .rotation import quat_from_two_vectors
from .sim import (DECAY_MODES, SimConfig, SimulationDiverged, Simulator, load_sim_config,
                  sim_config_from_mapping)
from .trim import nominal_hover_speeds, solve_relaxed_hover

TRAJECTORY_COLUMNS = ('t', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'qw', 'qx', 'qy', 'qz',
                      'p', 'q', 'r', 'w1', 'w2', 'w3', 'w4')
OUTCOMES = ('landed', 'crashed', 'collision', 'diverged', 'timeout', 'completed', 'airborne')
DETECTION_MODES = ('oracle', 'detector', 'none')
INITIAL_TRIMS = ('hover', 'relaxed_hover')
CONTROLLERS = ('flight', 'open_loop')


class ScenarioError(ConfigError):
    """A scenario file or override is invalid; the message names the key and the value."""


@dataclass(frozen=True)
class Scenario:
    """What to simulate (SI units; world ENU). Keys of ``config/scenarios/*.yaml``."""

    name: str = 'scenario'
    description: str = ''
    duration: float = 10.0                      # [s]
    start: tuple = (0.0, 0.0, 10.0)             # [m] initial position
    start_velocity: tuple = (0.0, 0.0, 0.0)     # [m/s]
    initial_trim: str = 'hover'                 # rotor speeds, rates, attitude to start with
    trim_rho: float = 0.0                       # [-] eq. (add_constraints) of a relaxed hover
    goal: tuple = None                          # [m] setpoint after goal_time (None: start)
    goal_time: float = 0.0                      # [s]
    cruise_velocity: tuple = (0.0, 0.0, 0.0)    # [m/s] setpoint moves until the declaration
    failed_rotor: tuple = ()                    # 1-based; () for no failure
    failure_time: float = 2.0                   # [s]
    failure_efficiency: float = 0.0             # 0: rotor stops; (0, 1): partial loss
    failure_decay: str = None                   # 'lag' / 'instant' (None: sim config)
    detection: str = 'detector'                 # see module docstring
    detection_delay: float = 0.02               # [s] oracle: injection -> declaration
    controller: str = 'flight'                  # 'flight' or 'open_loop' (hold the trim)
    controller_config: str = None               # path of a controller file (None: shipped)
    log_rate: float = 100.0                     # [Hz] trajectory.csv rows
    settle_radius: float = 1.0                  # [m]
    landing_speed_limit: float = 1.0            # [m/s] landed vs crashed
    map: str = None                             # obstacle map file for collisions
    until_touchdown: bool = False               # a landing: ending in the air is 'airborne'
    noise: bool = None                          # None: the sim config's
    wind: tuple = None                          # [m/s] constant wind (None: sim config's)
    seed: int = None                            # None: the sim config's
    sim: dict = field(default_factory=dict)     # SimConfig overrides

    def __post_init__(self):
        _validate_scenario(self)

    def with_overrides(self, **changes):
        """Return a validated copy with the non-None ``changes`` applied."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    @property
    def failure_rotors(self):
        """Return the failed rotors as a tuple (empty without a failure)."""
        return tuple(self.failed_rotor)

    def setpoint(self, t, frozen_at=None):
        """Return (position [m], velocity feed-forward [m/s]) of the setpoint at ``t`` [s].

        A cruise setpoint moves from ``start`` at ``cruise_velocity`` until ``frozen_at`` (the
        failure declaration) and stays there afterwards.
        """
        if any(self.cruise_velocity):
            tc = t if frozen_at is None else min(t, frozen_at)
            pos = [s + v * tc for s, v in zip(self.start, self.cruise_velocity)]
            vel = list(self.cruise_velocity) if frozen_at is None or t < frozen_at else \
                [0.0, 0.0, 0.0]
            return np.array(pos), np.array(vel)
        if self.goal is not None and t >= self.goal_time:
            return np.array(self.goal, dtype=float), np.zeros(3)
        return np.array(self.start, dtype=float), np.zeros(3)


_SCENARIO_VECTORS = ('start', 'start_velocity', 'goal', 'cruise_velocity', 'wind')


def _validate_scenario(s):
    f = Fields({k: getattr(s, k) for k in Scenario.__dataclass_fields__}, s.name or 'scenario',
               ScenarioError)
    f.text('name')
    if not isinstance(s.description, str):
        f.fail('description', f'expected a string, got {s.description!r}')
    f.real('duration', positive=True)
    f.real('log_rate', positive=True)
    f.real('settle_radius', positive=True)
    f.real('landing_speed_limit', positive=True)
    for key in ('failure_time', 'detection_delay', 'goal_time', 'trim_rho'):
        f.real(key, nonnegative=True)
    for key in _SCENARIO_VECTORS:
        if getattr(s, key) is not None:
            f.vector(key, 3)
    if s.failed_rotor:
        check_failure_time(s.failure_time, s.duration, s.name or 'scenario')
    eff = f.real('failure_efficiency', nonnegative=True)
    if eff >= 1.0:
        f.fail('failure_efficiency', f'must be < 1 (1 is a healthy rotor), got {eff!r}')
    rotors = s.failed_rotor
    if not isinstance(rotors, tuple) or len(rotors) > 2 or len(set(rotors)) != len(rotors) \
            or any(isinstance(k, bool) or k not in (1, 2, 3, 4) for k in rotors):
        f.fail('failed_rotor', f'expected null, a rotor 1..4 or two distinct rotors, '
                               f'got {rotors!r}')
    for key, allowed in (('initial_trim', INITIAL_TRIMS), ('detection', DETECTION_MODES),
                         ('controller', CONTROLLERS)):
        if getattr(s, key) not in allowed:
            f.fail(key, f'expected one of {", ".join(allowed)}, got {getattr(s, key)!r}')
    if s.failure_decay is not None and s.failure_decay not in DECAY_MODES:
        f.fail('failure_decay', f'expected one of {", ".join(DECAY_MODES)} or null, '
                                f'got {s.failure_decay!r}')
    if s.initial_trim == 'relaxed_hover' and not rotors:
        f.fail('initial_trim', 'relaxed_hover needs failed_rotor (the trim of which failure?)')
    if s.initial_trim == 'relaxed_hover' and s.failure_time > 0.0:
        f.fail('failure_time', f'a relaxed-hover start has the rotor failed from t = 0, got '
                               f'{s.failure_time!r}')
    if s.goal is not None and any(s.cruise_velocity):
        f.fail('goal', 'give either goal or cruise_velocity, not both')
    f.boolean('until_touchdown')
    if s.noise is not None:
        f.boolean('noise')
    if s.seed is not None:
        f.integer('seed', minimum=0)
    for key in ('controller_config', 'map'):
        if getattr(s, key) is not None:
            f.text(key)
    if not isinstance(s.sim, dict):
        f.fail('sim', f'expected a mapping of simulator keys, got {s.sim!r}')
    try:
        sim_config_from_mapping(s.sim, where=f'{s.name}: sim')  # unknown keys, bad values
    except ConfigError as exc:
        raise ScenarioError(str(exc)) from None


def check_failure_time(failure_time, duration, where='scenario'):
    """Check that a scheduled failure happens before the end of the run.

    Parameters
    ----------
    failure_time, duration : float
        When the rotor fails and how long the run lasts [s].
    where : str
        Prefix of the message (scenario name, file or command).

    Raises
    ------
    ScenarioError
        If ``failure_time >= duration`` (the run would report no failure at all).
    """
    if failure_time >= duration:
        raise ScenarioError(f'{where}: failure_time: {failure_time!r} s is not before the end '
                            f'of the run (duration {duration!r} s): the failure would never '
                            f'happen')


def check_start_above_ground(scenario, sim_config):
    """Check that the scenario starts at or above the simulator's ground plane.

    Parameters
    ----------
    scenario : Scenario
    sim_config : SimConfig
        The simulator settings the run uses (after the scenario's overrides).

    Raises
    ------
    ScenarioError
        If ``start[2]`` lies below ``ground_height`` (the run would end at t = 0).
    """
    z, ground = float(scenario.start[2]), float(sim_config.ground_height)
    if z < ground:
        raise ScenarioError(f'{scenario.name}: start: z = {z:g} m lies below the ground '
                            f'(ground_height {ground:g} m of the simulator config)')


def scenario_from_mapping(data, where='scenario', name=None):
    """Build a :class:`Scenario` from a mapping with the scenario-file keys.

    Raises
    ------
    ScenarioError
        On an unknown key, a wrong type or a bad value; the message names the key and value.
    """
    f = Fields(data, where, ScenarioError)
    known = tuple(Scenario.__dataclass_fields__)
    f.check_keys((), known)
    values = {}
    for key, value in data.items():
        if key in _SCENARIO_VECTORS and value is not None:
            values[key] = f.vector(key, 3)
        elif key == 'failed_rotor':
            values[key] = _rotor_tuple(f, value)
        elif key in ('sim',) and value is None:
            values[key] = {}
        elif key in ('duration', 'trim_rho', 'goal_time', 'failure_time', 'failure_efficiency',
                     'detection_delay', 'log_rate', 'settle_radius', 'landing_speed_limit'):
            values[key] = f.real(key)
        else:
            values[key] = value
    values.setdefault('name', name or 'scenario')
    try:
        return Scenario(**values)
    except ScenarioError as exc:
        raise ScenarioError(f'{where}: {str(exc).split(": ", 1)[-1]}') from None


def _rotor_tuple(f, value):
    if value is None:
        return ()
    if isinstance(value, int) and not isinstance(value, bool):
        return (value,)
    if isinstance(value, list) and all(isinstance(k, int) and not isinstance(k, bool)
                                       for k in value):
        return tuple(value)
    f.fail('failed_rotor', f'expected null, a rotor 1..4 or a list of two, got {value!r}')


def load_scenario(path):
    """Load a scenario file; a bare name (``step``) means ``config/scenarios/<name>.yaml``."""
    path = os.fspath(path)
    if not os.path.exists(path) and os.sep not in path and not path.endswith('.yaml'):
        from .vehicle import _find_data_file
        try:
            path = _find_data_file('config', 'scenarios', f'{path}.yaml')
        except FileNotFoundError:
            raise ScenarioError(f'{path}: no such scenario file or shipped scenario') from None
    name = os.path.splitext(os.path.basename(path))[0]
    return scenario_from_mapping(load_yaml_mapping(path, ScenarioError), where=path, name=name)


# -- the closed loop ------------------------------------------------------------------------------
class OpenLoopController:
    """Hold fixed rotor commands (the initial trim); stopped rotors are left to the simulator."""

    def __init__(self, rotor_speeds, period=0.002):
        self.command = np.asarray(rotor_speeds, dtype=float)
        self.period = period
        self.failed_rotors = ()

    def update(self, t, odom, setpoint_w, velocity_w=None):
        """Return the held command (4,) [rad/s]."""
        return self.command

    def declare_failure(self, failed_rotors, t):
        """Note the failure (the held command is not changed)."""
        self.failed_rotors = tuple(failed_rotors)


@dataclass
class ScenarioResult:
    """What :func:`run_scenario` produced: the summary, the log and the run's records."""

    scenario: Scenario
    summary: dict
    log: np.ndarray                  # (N, 18): TRAJECTORY_COLUMNS
    setpoints: np.ndarray            # (N, 3) [m] setpoint at each logged time
    tilt: np.ndarray                 # (N,) [deg] tilt of n_w at each logged time
    touchdown: object = None         # sim.Touchdown or None
    fault_declared_at: float = None  # [s] when the controller was told (None: never)
    declared_rotors: tuple = ()
    error: str = None                # message of a divergence, if any
    bus: object = None               # the InProcessBus that ran (components, message counts)
    engine: str = 'bus'              # who advanced it: 'bus' or 'compiled' (core.fastloop)


def initial_state(scenario, vehicle):
    """Return (state (17,), rotor commands (4,), n_bar (3,) [body]) to start ``scenario``."""
    if scenario.initial_trim == 'relaxed_hover':
        sol = solve_relaxed_hover(vehicle, scenario.failure_rotors, rho=scenario.trim_rho)
        if not sol.feasible:
            raise ScenarioError(f'{scenario.name}: initial_trim: no feasible relaxed hover for '
                                f'rotor(s) {list(scenario.failure_rotors)}: {sol.reason}')
        quat = quat_from_two_vectors(sol.n, (0.0, 0.0, 1.0))   # n_bar vertical in the world
        state = make_state(scenario.start, scenario.start_velocity, quat, sol.omega_body,
                           sol.rotor_speeds)
        return state, np.array(sol.rotor_speeds), np.array(sol.n)
    speeds = nominal_hover_speeds(vehicle)
    state = make_state(scenario.start, scenario.start_velocity, rotor_speed=speeds)
    return state, np.array(speeds), spin_axis(vehicle, scenario)


def spin_axis(vehicle, scenario):
    """Return n_bar [body] of the scenario's failure (body z without one)."""
    if not scenario.failure_rotors or scenario.failure_efficiency > 0.0:
        return np.array([0.0, 0.0, 1.0])
    sol = solve_relaxed_hover(vehicle, scenario.failure_rotors, rho=scenario.trim_rho)
    return np.array(sol.n) if sol.feasible else np.array([0.0, 0.0, 1.0])


def make_sim_config(scenario, base=None):
    """Return the SimConfig of a scenario: ``base`` (or config/sim.yaml) + its overrides."""
    cfg = base or load_sim_config()
    if scenario.sim:
        cfg = sim_config_from_mapping(scenario.sim, where=f'{scenario.name}: sim', base=cfg)
    changes = {}
    if scenario.noise is not None:
        changes['noise'] = scenario.noise
    if scenario.wind is not None:
        changes['wind'] = tuple(scenario.wind)
    if scenario.seed is not None:
        changes['seed'] = scenario.seed
    return cfg.with_overrides(**changes) if changes else cfg


def make_controller(scenario, vehicle, trim_command):
    """Return the scenario's controller (the FlightController or an open-loop hold)."""
    if scenario.controller == 'open_loop':
        return OpenLoopController(trim_command)
    from .control import FlightController
    return FlightController(vehicle, scenario.controller_config)


ENGINES = ('auto', 'bus', 'compiled')


def run_scenario(scenario, vehicle=None, sim_config=None, controller=None, detector=None,
                 guidance=None, components=(), slow_latency='measured', engine='auto',
                 plant_vehicle=None, obstacle_map=None):
    """Simulate ``scenario`` in closed loop and return a :class:`ScenarioResult`.

    The simulator, the detector (or the oracle), the setpoint source and the controller are
    the graph's components (:mod:`.components`) on an in-process bus (:mod:`.graph`), wired by
    the topic contract exactly as the ROS nodes are; a :class:`~.recorder.FlightRecorder`
    scores the flight.

    Parameters
    ----------
    scenario : Scenario
    vehicle : Vehicle, optional
        The vehicle the controller, the trims and the detector are designed for (default:
        the shipped config/vehicle.yaml); also the simulated one unless ``plant_vehicle``.
    sim_config : SimConfig, optional
        Base simulator settings (default config/sim.yaml); the scenario's overrides apply.
        Only the simulator reads them (sensors, wind, battery, rotor spread).
    controller : object, optional
        ``update(t, odom, setpoint_w, velocity_w) -> (4,)``, ``declare_failure(rotors, t)``
        and ``period`` [s]; default: :func:`make_controller`.
    detector : object, optional
        ``update_imu(ImuSample)``, ``update_telemetry(RotorSpeeds)``,
        ``update_command(RotorSpeeds)`` and ``status() -> FaultStatus``; default for
        ``detection: detector``: a RotorFailureDetector with config/detection.yaml.
    guidance : Component, optional
        The setpoint source in place of the scenario's own schedule (e.g. the emergency
        landing's :class:`~quad_emergency.core.mission.GuidanceComponent`).
    components : sequence of Component
        More components on the bus (e.g. the landing-spot selector and the planner).
    slow_latency : float or 'measured'
        Delay of the slow components' outputs (see :class:`~.graph.InProcessBus`).
    engine : {'auto', 'bus', 'compiled'}
        Who advances the bus: ``bus.run`` step by step, or the compiled loop between the
        steps that need Python (:class:`~.fastloop.FastLoop`; the same flight, faster);
        ``auto`` takes the compiled loop where the graph allows it (:func:`.fastloop.
        unsupported`), ``compiled`` insists (ValueError naming why not).
    plant_vehicle : Vehicle, optional
        The simulated airframe when it differs from ``vehicle`` (a dispersed plant,
        :mod:`.plant`): the truth the nominal controller and detector do not know. The run
        starts from ``vehicle``'s hover (what the controller commands).
    obstacle_map : ObstacleMap, optional
        The scenario's map, already loaded (default: loaded from ``scenario.map``).
    """
    from .components import (ControllerComponent, DetectorComponent, OracleDetectorComponent,
                             ScenarioSetpointComponent, SimulatorComponent)
    from .fastloop import FastLoop, unsupported
    from .graph import InProcessBus
    from .recorder import FlightRecorder
    from .sim import Touchdown
    if vehicle is None:
        from .vehicle import load_vehicle
        vehicle = load_vehicle()
    cfg = make_sim_config(scenario, sim_config)
    state, trim_cmd, n_bar = initial_state(scenario, vehicle)
    if scenario.initial_trim == 'hover':
        n_bar = spin_axis(vehicle, scenario)
    if controller is None:
        controller = make_controller(scenario, vehicle, trim_cmd)
    if scenario.detection == 'detector' and detector is None:
        from .detection import RotorFailureDetector
        detector = RotorFailureDetector(vehicle)
    sim = Simulator(plant_vehicle or vehicle, cfg, state)
    rotors = scenario.failure_rotors
    complete = bool(rotors) and scenario.failure_efficiency == 0.0
    if rotors:
        sim.schedule_failure(rotors, scenario.failure_time, scenario.failure_efficiency,
                             scenario.failure_decay)
    obstacles = obstacle_map
    if obstacles is None and scenario.map is not None:
        from .maps import load_map
        obstacles = load_map(scenario.map)

    parts = [SimulatorComponent(sim, battery_period=None)]
    if detector is not None:
        parts.append(DetectorComponent(detector, declare=scenario.detection == 'detector'))
    if complete and scenario.detection == 'oracle':
        parts.append(OracleDetectorComponent(rotors, scenario.failure_time,
                                             scenario.detection_delay))
    parts.append(guidance or ScenarioSetpointComponent(scenario))
    parts.append(ControllerComponent(controller, vehicle))
    parts += list(components)
    recorder = FlightRecorder(rotors, scenario.failure_time, n_bar, scenario.log_rate,
                              obstacles)
    parts.append(recorder)
    if engine not in ENGINES:
        raise ValueError(f'engine must be one of {", ".join(ENGINES)}, got {engine!r}')
    bus = InProcessBus(parts, slow_latency=slow_latency)
    driver = bus
    if engine == 'compiled' or (engine == 'auto' and unsupported(parts) is None):
        driver = FastLoop(bus)
    error = None
    wall0 = time.perf_counter()
    try:
        driver.run(until=scenario.duration, stop=lambda: recorder.done)
    except (SimulationDiverged, ArithmeticError, _control_error()) as exc:
        error = f'{type(exc).__name__}: {exc}'
    wall = time.perf_counter() - wall0
    recorder.finish()

    td = recorder.touchdown
    result = ScenarioResult(
        scenario=scenario, summary={}, log=np.array(recorder.rows),
        setpoints=np.array(recorder.setpoints), tilt=np.array(recorder.tilts),
        touchdown=None if td is None else Touchdown(td.t, tuple(td.pos_w), tuple(td.vel_w)),
        fault_declared_at=recorder.declared_at, declared_rotors=recorder.declared,
        error=error, bus=bus, engine='bus' if driver is bus else 'compiled')
    result.summary = build_summary(result, recorder.context(wall))
    return result


def _control_error():
    """Return the controller's failure exception class (a non-finite command, no design)."""
    try:
        from .control import ControlDesignError
    except ImportError:         # the control package is optional for open-loop runs
        return SimulationDiverged
    return ControlDesignError


# -- the summary ----------------------------------------------------------------------------------
def _outcome(res, ctx):
    if ctx['collision'] is not None:
        return 'collision'
    if res.error is not None:
        return 'diverged'
    if res.touchdown is not None:
        return 'landed' if res.touchdown.speed <= res.scenario.landing_speed_limit \
            else 'crashed'
    if res.scenario.until_touchdown:        # an emergency landing that did not get down
        return 'airborne'
    err = np.linalg.norm(res.log[-1, 1:4] - res.setpoints[-1])
    return 'completed' if err <= res.scenario.settle_radius else 'timeout'


def _failed_rotor(res, ctx):
    rotors = res.scenario.failure_rotors
    if not rotors:
        return None
    return rotors[0] if len(rotors) == 1 else list(rotors)


def _settle_time(res, ctx):
    t0 = ctx['t_inj'] if ctx['t_inj'] is not None else res.log[0, 0]
    t = res.log[:, 0]
    err = np.linalg.norm(res.log[:, 1:4] - res.setpoints, axis=1)
    outside = np.flatnonzero((err > res.scenario.settle_radius) & (t >= t0 - 1e-9))
    if outside.size and outside[-1] == len(t) - 1:
        return None
    if not outside.size:
        return 0.0
    return float(t[outside[-1] + 1] - t0)


def _real_time_factor(res, ctx):
    sim_time = res.log[-1, 0] - res.log[0, 0]
    return sim_time / ctx['wall'] if ctx['wall'] > 0 else None


#: (key, function(result, context)) in summary.json order; add entries here to extend it.
SUMMARY_FIELDS = [
    ('outcome', _outcome),
    ('failed_rotor', _failed_rotor),
    ('fault_injected_at', lambda res, ctx: ctx['t_inj']),
    ('fault_detected_at', lambda res, ctx: res.fault_declared_at),
    ('isolated_rotor', lambda res, ctx: None if not res.declared_rotors else
     (res.declared_rotors[0] if len(res.declared_rotors) == 1 else list(res.declared_rotors))),
    ('final_position', lambda res, ctx: res.log[-1, 1:4].tolist()),
    ('max_altitude_loss', lambda res, ctx: ctx['max_loss'] if ctx['t_inj'] is not None
     else None),
    ('peak_tilt', lambda res, ctx: ctx['peak_tilt']),
    ('settle_time', _settle_time),
    ('touchdown_speed', lambda res, ctx: res.touchdown.speed if res.touchdown else None),
    ('energy_used', lambda res, ctx: ctx['energy']),
    ('sim_time', lambda res, ctx: float(res.log[-1, 0] - res.log[0, 0])),
    ('wall_time', lambda res, ctx: ctx['wall']),
    ('real_time_factor', _real_time_factor),
]

SUMMARY_KEYS = tuple(k for k, _ in SUMMARY_FIELDS)


def build_summary(result, context):
    """Return the summary dict (keys :data:`SUMMARY_KEYS`, in order) of a finished run.

    Non-finite numbers (a diverged run's energy or position) become None.
    """
    return {key: _finite_or_none(fn(result, context)) for key, fn in SUMMARY_FIELDS}


def _finite_or_none(value):
    """Return ``value`` with floats as Python floats and NaN/inf replaced by None."""
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


# -- output files ---------------------------------------------------------------------------------
def write_outputs(result, out_dir):
    """Write ``summary.json`` and ``trajectory.csv`` to ``out_dir``; return their paths.

    The plot is drawn outside the core (``quad_emergency.plotting.simulation``).
    """
    import json
    os.makedirs(out_dir, exist_ok=True)
    summary = to_jsonable(result.summary)
    with open(os.path.join(out_dir, 'summary.json'), 'w', encoding='utf-8') as f:
        json.dump(summary, f, indent=2)
        f.write('\n')
    np.savetxt(os.path.join(out_dir, 'trajectory.csv'), result.log, delimiter=',',
               fmt='%.9g', header=','.join(TRAJECTORY_COLUMNS), comments='')
    return [os.path.join(out_dir, 'summary.json'), os.path.join(out_dir, 'trajectory.csv')]


def default_scenario():
    """Return the scenario used when none is given: hold (0, 0, 10) for 10 s, no failure."""
    return Scenario(name='default', description='hover at (0, 0, 10) m, no failure')


__all__ = [
    'CONTROLLERS', 'DETECTION_MODES', 'INITIAL_TRIMS', 'OUTCOMES', 'OpenLoopController',
    'SUMMARY_FIELDS', 'SUMMARY_KEYS', 'Scenario', 'ScenarioError', 'ScenarioResult',
    'SimConfig', 'TRAJECTORY_COLUMNS', 'build_summary', 'check_failure_time',
    'check_start_above_ground',
    'default_scenario', 'initial_state',
    'load_scenario', 'make_controller', 'make_sim_config', 'run_scenario',
    'scenario_from_mapping', 'write_outputs',
]
