"""The emergency landing: after a declared rotor failure, choose a spot, plan, fly it down.

:class:`GuidanceComponent` is the mission logic between the failure detector, the landing-spot
selector, the planner and the flight controller (the ``emergency_guidance`` node)::

    HOLD ----------> STABILIZE ----------------------> FOLLOW ----------> TOUCHDOWN
    (no failure:     (failure declared: ask for a       (the path, flown     (setpoint sinks
     hold the start)  spot and a path at once, hold     at speed)            below the ground
                      position while the body spins                          at the touchdown
                      up and the answer comes)                               speed until contact)
                           |
                           +--(no spot / no path / no answer in time)--> DESCEND or SAFE_HOLD

At the declaration the guidance publishes a plan request from where the vehicle is; the
selector answers with the landing spot of eq. (path_cost) within the energy horizon, the planner
with an RRT* path to it (both in their own components, so their latency costs time while the
vehicle holds). The path is flown once the yaw rate has reached ``spin_fraction`` of the relaxed
hover's (from the controller's trim) and at least ``hold_min`` after the declaration, or at
``hold_max`` whatever the spin, with a speed profile (:class:`TimedPath`): ``cruise_speed``
along each segment, slower where the descent rate would exceed ``descent_speed`` (both from
config/landing.yaml, the speeds the energy horizon assumed) and at corners, the last, vertical
leg from ``approach_height`` at ``touchdown_speed``, and speed changes limited to
``path_acceleration``.

Fallbacks (each recorded in :attr:`GuidanceComponent.events` with the reason): when the
selector or the planner answers with an error, or nothing answers within ``answer_timeout``,
the vehicle descends where it is (DESCEND) only if the column below it is free of obstacles
grown by ``descent_margin`` down to the ground; otherwise it holds its relaxed hover where it
is (SAFE_HOLD, the documented safe state while any energy remains). It never descends into an
obstacle.

Everything is explicit state and time comes in as an argument, so a ROS node can drive it.
"""

from dataclasses import dataclass
import math
import os

import numpy as np

from .components import check_path, check_spot
from .fileio import ConfigError, Fields, load_yaml_mapping
from .graph import Component
from .kernels import path as _path
from .landing import load_landing_config
from .maps import load_map
from .signals import ERROR, GuidanceState, PlanRequest, Setpoint
from .topics import (FAULT, GUIDANCE, LANDING_SPOT, ODOM, PATH, PLAN_REQUEST, SETPOINT, STATE,
                     STATUS, TRIM)

HOLD, STABILIZE, FOLLOW, TOUCHDOWN = 'hold', 'stabilize', 'follow', 'touchdown'
DESCEND, SAFE_HOLD = 'descend', 'safe_hold'
PHASES = (HOLD, STABILIZE, FOLLOW, DESCEND, SAFE_HOLD, TOUCHDOWN)


class MissionConfigError(ConfigError):
    """A mission file is invalid; the message names the key and the value."""


@dataclass(frozen=True)
class MissionConfig:
    """Parameters of the emergency landing (``config/mission.yaml``), SI units."""

    hold_min: float = 3.0             # [s] after the declaration, before planning
    hold_max: float = 10.0            # [s] plan at the latest this long after it
    spin_fraction: float = 0.85       # [-] |r| / |r_bar| to reach before planning
    touchdown_speed: float = 0.5      # [m/s] setpoint speed of the final vertical leg
    planner: str = 'rrtstar'          # OMPL planner name (core.planning.PLANNERS)
    planner_seed: int = 0             # OMPL seed (deterministic plans)
    planner_time: float = 5.0         # [s] cap on one planning query
    planner_samples: int = 0          # [-] RRT* iterations per query; 0: until the first path
    margin: float = 10.0              # [m] obstacle inflation of the planner
    approach_height: float = 10.0     # [m] height of the final vertical leg (planner floor)
    path_acceleration: float = 0.5    # [m/s^2] limit on the setpoint's speed changes
    answer_timeout: float = 20.0      # [s] after the request: no spot/path by then -> fallback
    descent_margin: float = 2.0       # [m] lateral clearance of a descent in place
    setpoint_period: float = 0.01     # [s] between setpoints (the controller extrapolates)


_KEYS = tuple(MissionConfig.__dataclass_fields__)


def mission_config_from_mapping(data, where='mission'):
    """Build a :class:`MissionConfig` from a mapping (raise MissionConfigError)."""
    f = Fields(data, where, MissionConfigError)
    f.check_keys((), _KEYS)
    values = {}
    for key in _KEYS:
        if key not in data:
            continue
        if key == 'planner':
            values[key] = f.text(key)
        elif key in ('planner_seed', 'planner_samples'):
            values[key] = f.integer(key, minimum=0)
        elif key in ('margin', 'descent_margin'):
            values[key] = f.real(key, nonnegative=True)
        else:
            values[key] = f.real(key, positive=True)
    cfg = MissionConfig(**values)
    if cfg.hold_max < cfg.hold_min:
        f.fail('hold_max', f'{cfg.hold_max} s must be >= hold_min ({cfg.hold_min} s)')
    if cfg.spin_fraction > 1.0:
        f.fail('spin_fraction', f'must be <= 1, got {cfg.spin_fraction}')
    from .planning import PLANNERS
    if cfg.planner not in PLANNERS:
        f.fail('planner', f'expected one of {", ".join(PLANNERS)}, got {cfg.planner!r}')
    return cfg


def load_mission_config(path=None):
    """Load and validate a mission file (default: the shipped config/mission.yaml)."""
    from .vehicle import _find_data_file
    path = os.path.normpath(path or _find_data_file('config', 'mission.yaml'))
    return mission_config_from_mapping(load_yaml_mapping(path, MissionConfigError), where=path)


@dataclass(frozen=True)
class TimedPath:
    """A polyline with a speed profile (positions [m; world ENU], times [s]).

    Built by :meth:`from_path` on vertices every ``spacing`` metres, so that between two
    samples the speed is linear in time and the acceleration bounded.
    """

    points: np.ndarray     # (N, 3) dense samples of the path
    times: np.ndarray      # (N,) arrival time at each sample, from 0
    t0: float              # [s] start time
    speeds: np.ndarray = None   # (N,) [m/s] speed at each sample (linear in time between)

    @classmethod
    def from_path(cls, points, t0, cruise_speed, descent_speed, last_leg_speed,
                  acceleration=0.5, spacing=1.0, start_speed=0.0):
        """Time ``points`` with speed caps, corner slow-downs and an acceleration limit.

        Each segment is flown at ``cruise_speed`` at most, slower where its descent rate would
        exceed ``descent_speed``; the last segment (the vertical leg down to the ground) at
        ``last_leg_speed``. At a vertex turning by ``theta`` the speed is at most
        ``cruise_speed (1 + cos theta) / 2`` (at least ``last_leg_speed``). A forward and a
        backward pass over the samples limit ``|dv/dt|`` to ``acceleration`` [m/s^2], starting
        from ``start_speed`` (the vehicle hovers when the path is handed over).
        """
        from .planning import densify
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        seg = np.diff(pts, axis=0)
        length = np.linalg.norm(seg, axis=1)
        keep = length > 1e-9
        pts = np.vstack([pts[:1], pts[1:][keep]])
        seg, length = seg[keep], length[keep]
        if len(seg) == 0:
            return cls(pts[:1].copy(), np.zeros(1), float(t0), np.zeros(1))
        cap = np.full(len(seg), float(cruise_speed))
        sink = np.maximum(-seg[:, 2], 0.0)
        steep = sink > 0.0
        cap[steep] = np.minimum(cap[steep], descent_speed * length[steep] / sink[steep])
        cap[-1] = last_leg_speed
        dense, speed = [pts[:1]], [float(start_speed)]
        for i, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
            piece = densify([a, b], spacing)[1:]
            dense.append(piece)
            speed += [cap[i]] * len(piece)
            if i + 1 < len(seg):                     # corner at vertex i + 1
                u, w = seg[i] / length[i], seg[i + 1] / length[i + 1]
                corner = cruise_speed * (1.0 + float(np.clip(u @ w, -1.0, 1.0))) / 2.0
                speed[-1] = min(speed[-1], cap[i + 1], max(corner, last_leg_speed))
        dense = np.vstack(dense)
        v = np.array(speed)
        ds = np.linalg.norm(np.diff(dense, axis=0), axis=1)
        for k in range(1, len(v)):                   # accelerate at most ``acceleration``
            v[k] = min(v[k], math.sqrt(v[k - 1] ** 2 + 2.0 * acceleration * ds[k - 1]))
        for k in range(len(v) - 2, 0, -1):           # brake in time for every cap ahead
            v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2.0 * acceleration * ds[k]))
        v = np.maximum(v, 1e-3)
        mean = (v[:-1] + v[1:]) / 2.0
        return cls(dense, np.concatenate([[0.0], np.cumsum(ds / mean)]), float(t0), v)

    @property
    def duration(self):
        """Return the time to fly the whole path [s]."""
        return float(self.times[-1])

    @classmethod
    def load_kernel(cls):
        """Load the compiled sampler (:func:`.kernels.path.sample`) into this process now.

        A process's first call of a numba kernel loads it from the cache and sets numba up,
        about half a second here: the guidance does it at its start, not when the first path
        arrives (in real time that half second would be a half second without setpoints).
        """
        cls(np.zeros((2, 3)), np.array([0.0, 1.0]), 0.0, np.ones(2)).sample(0.5)

    def sample(self, t):
        """Return (position [m], velocity [m/s]) at absolute time ``t`` [s]; past the end,
        the last point with zero velocity (:func:`.kernels.path.sample`)."""
        pos, vel = np.empty(3), np.empty(3)
        _path.sample(self.points, self.times, self.speeds, float(self.t0), float(t), pos, vel)
        return pos, vel


class GuidanceComponent(Component):
    """Position setpoints for the emergency landing (see the module docstring).

    Parameters
    ----------
    hold_position_w : array (3,) or None
        Where to hover before the failure [m; world ENU]; None: where the first odometry
        says the vehicle is.
    obstacle_map : ObstacleMap
        For the fallback's column check (descend in place only where the column is free,
        :meth:`~quad_emergency.core.planning.Planner.descent_free`).
    config : MissionConfig, optional
    landing_config : LandingConfig, optional
        Default config/landing.yaml (the cruise and descent speeds of the flight plan).
    """

    name = GUIDANCE
    inputs = (ODOM, FAULT, TRIM, LANDING_SPOT, PATH, STATUS)
    outputs = (SETPOINT, PLAN_REQUEST, STATE)
    filtered_inputs = (ODOM,)              # see wants(): one odometry sample in five

    def __init__(self, hold_position_w, obstacle_map, config=None, landing_config=None):
        from .planning import Planner
        self.map = obstacle_map
        self._column = Planner(obstacle_map, margin=0.0, floor_clearance=0.0)
        self.config = config or MissionConfig()
        self.landing = landing_config or load_landing_config()
        self.hold_w = None
        if hold_position_w is not None:
            self.hold_w = np.asarray(hold_position_w, dtype=float)
        self.ground_z = float(obstacle_map.bounds.min[2])
        self.phase = HOLD
        self.odom = None
        self.next_setpoint = -math.inf
        self.declared_at = None
        self.failed_rotors = ()
        self.trim = None
        self.request = None
        self.spot = None
        self.path_points = None
        self.failure = None                 # the ComponentStatus of a refused request
        self.path = None                    # the TimedPath flown (FOLLOW or DESCEND)
        self.events = []                    # (t [s], phase, message)
        self.stabilize_z_min = math.inf     # [m] lowest altitude before the path is flown
        self.stabilize_z_start = None       # [m] altitude at the declaration
        self.max_tracking_error = 0.0       # [m] |position - setpoint| along the path

    def start(self, t):
        """Load the path sampler's kernel (:meth:`TimedPath.load_kernel`); publish the phase."""
        TimedPath.load_kernel()
        return [(STATE, GuidanceState(t, self.phase))]

    # -- inputs --------------------------------------------------------------------------------
    def validate(self, topic_name, sample):
        """Refuse a spot or a path that leaves the map or meets an obstacle (InvalidSample)."""
        if topic_name == LANDING_SPOT:
            check_spot(self.map, topic_name, sample)
        elif topic_name == PATH:
            check_path(self.map, topic_name, sample)

    def handle(self, topic_name, sample, t):
        """React to odometry (phases, setpoints), the fault, the trim and the answers."""
        if topic_name == ODOM:
            self.odom = sample
            if self.hold_w is None:
                self.hold_w = np.array(sample.pos_w, dtype=float)
            out = self._advance(sample.t)
            if sample.t >= self.next_setpoint - 1e-9:
                out += self._setpoint(sample.t)
            return out
        if topic_name == FAULT:
            return self._fault(sample, t)
        if topic_name == TRIM:
            self.trim = sample
        elif self.request is None or sample.request_t != self.request.t:
            return []                       # an answer to another (older) request
        elif topic_name == LANDING_SPOT:
            self.spot = sample
        elif topic_name == PATH:
            self.path_points = np.asarray(sample.points, dtype=float)
        elif sample.level == ERROR and self.failure is None:
            self.failure = sample
            self._event(t, f'{sample.source}: {sample.code}: {sample.message}')
        return []

    def wants(self, topic_name, stamp):
        """Return False for odometry stamped ``stamp`` [s] the guidance takes no note of.

        It takes every sample in HOLD (a declaration's plan request starts where the latest
        one puts the vehicle) and in STABILIZE (the lowest altitude, the spin-up of
        :meth:`_ready`); in the other phases only a setpoint tick and the end of the flight
        plan (:meth:`wake_at`) change anything: at 500 Hz odometry and 100 Hz setpoints, one
        sample in five. The bus and the node pass the others over unread (core.graph).
        """
        if self.phase in (HOLD, STABILIZE) or self.odom is None:
            return True
        return stamp >= self.next_setpoint - 1e-9 or stamp >= self.wake_at(stamp) - 1e-9

    # -- what the compiled loop (core.fastloop) asks of a setpoint source --------------------
    @property
    def next_tick(self):
        """Return the odometry time [s] from which the next setpoint is due."""
        return self.next_setpoint

    @next_tick.setter
    def next_tick(self, t):
        self.next_setpoint = float(t)

    @property
    def tick_period(self):
        """Return the setpoint period [s]."""
        return self.config.setpoint_period

    def needs_every_odometry(self):
        """Return True while every odometry sample matters (never: see :meth:`wake_on_spin`)."""
        return False

    def wake_at(self, t):
        """Return when odometry must reach :meth:`handle` besides the ticks [s].

        The end of the flight plan in FOLLOW and DESCEND (the switch to TOUCHDOWN). In
        STABILIZE (a little early: :meth:`_ready` compares differences): ``hold_max`` after the
        declaration once an answer (path or refusal) is in, else the answer timeout (nothing
        happens before it without an answer); from then on every sample decides.
        """
        if self.phase in (FOLLOW, DESCEND):
            return self.path.t0 + self.path.duration
        if self.phase == STABILIZE:
            if self.path_points is not None or self.failure is not None:
                return self.declared_at + self.config.hold_max - 1e-6
            return self.request.t + self.config.answer_timeout - 1e-6
        return math.inf

    def wake_on_spin(self, t):
        """Return (from [s], |r| [rad/s]) after which the spin-up may make the guidance act.

        In STABILIZE with an answer in: from ``hold_min`` after the declaration, ``|r|`` at
        ``spin_fraction`` of the trim's (both a little early); else never.
        """
        trim = self.trim
        if self.phase != STABILIZE or (self.path_points is None and self.failure is None) or \
                trim is None or not trim.feasible or not math.isfinite(trim.yaw_rate):
            return math.inf, math.inf
        return (self.declared_at + self.config.hold_min - 1e-6,
                self.config.spin_fraction * abs(trim.yaw_rate) * (1.0 - 1e-9))

    def tracks_altitude(self):
        """Return True in STABILIZE: the lowest altitude before the path is flown is reported."""
        return self.phase == STABILIZE

    def timed_path(self, t):
        """Return the TimedPath the setpoints sample from ``t`` [s] on, or None.

        In FOLLOW and DESCEND every setpoint is ``path.sample(t)`` with its tracking error
        kept (:meth:`_setpoint`): the compiled loop may take those ticks itself, up to the end
        of the path (:meth:`wake_at`), and report the error (:meth:`observe_path`).
        """
        return self.path if self.phase in (FOLLOW, DESCEND) else None

    def observe_path(self, max_error):
        """Take the largest tracking error [m] of the path ticks the compiled loop took."""
        self.max_tracking_error = max(self.max_tracking_error, max_error)

    def observe(self, odom, z_min=math.inf):
        """Take note of odometry the compiled loop delivered to the controller only.

        ``z_min`` [m] is the lowest altitude among those samples (STABILIZE records it).
        """
        self.odom = odom
        if self.phase == STABILIZE:
            self.stabilize_z_min = min(self.stabilize_z_min, float(z_min))

    def steady_until(self, t):
        """Return the time [s] up to which the setpoint stays the hold position, at rest.

        ``inf`` while holding (HOLD, SAFE_HOLD), else ``t`` (the setpoint moves).
        """
        return math.inf if self.phase in (HOLD, SAFE_HOLD) else t

    def _fault(self, status, t):
        if status.imu_fault:
            self._event(t, f'IMU not trusted: {status.imu_fault}')
        if not status.fault:
            return []
        if self.phase != HOLD:
            if tuple(status.failed_rotors) != self.failed_rotors:
                self.failed_rotors = tuple(status.failed_rotors)
                self._event(t, f'further failure: rotor(s) {list(self.failed_rotors)}')
            return []
        at = status.detected_at if status.detected_at is not None else status.t
        self.declared_at = float(at)
        self.failed_rotors = tuple(status.failed_rotors)
        here = self.odom.pos_w if self.odom is not None else self.hold_w
        self.stabilize_z_start = float(here[2])
        self.request = PlanRequest(self.declared_at, np.array(here, dtype=float))
        out = self._enter(t, STABILIZE, f'failure of rotor(s) {list(self.failed_rotors)} '
                                        f'declared; holding while spinning up')
        out.append((PLAN_REQUEST, self.request))
        return out

    # -- phases --------------------------------------------------------------------------------
    def _event(self, t, message):
        self.events.append((float(t), self.phase, message))

    def _enter(self, t, phase, message):
        self.phase = phase
        self._event(t, message)
        return [(STATE, GuidanceState(t, phase))]

    def _ready(self, t):
        since = t - self.declared_at
        if since >= self.config.hold_max:
            return True
        if since < self.config.hold_min:
            return False
        trim = self.trim
        if trim is None or not trim.feasible or not math.isfinite(trim.yaw_rate):
            return False
        return abs(self.odom.omega_b[2]) >= self.config.spin_fraction * abs(trim.yaw_rate)

    def _advance(self, t):
        """Move between phases at odometry time ``t`` [s]; return STATE samples."""
        if self.phase == STABILIZE:
            self.stabilize_z_min = min(self.stabilize_z_min, float(self.odom.pos_w[2]))
            if not self._ready(t):
                return []
            if self.path_points is not None:
                return self._follow(t)
            if self.failure is not None:
                return self._fallback(t, f'{self.failure.source} refused the request')
            if t - self.request.t >= self.config.answer_timeout:
                return self._fallback(t, f'no path within {self.config.answer_timeout:g} s '
                                         f'of the request')
            return []
        if self.phase in (FOLLOW, DESCEND) and t >= self.path.t0 + self.path.duration:
            return self._enter(t, TOUCHDOWN, 'end of path: sinking to contact')
        return []

    def _timed(self, points, t):
        return TimedPath.from_path(points, t, self.landing.cruise_speed,
                                   self.landing.descent_speed, self.config.touchdown_speed,
                                   self.config.path_acceleration)

    def _follow(self, t):
        here = np.asarray(self.odom.pos_w, dtype=float)
        self.path = self._timed(np.vstack([here, self.path_points]), t)
        return self._enter(t, FOLLOW, f'flying the path to {_xyz(self.path_points[-1])} '
                                      f'({self.path.duration:.0f} s)')

    def _fallback(self, t, why):
        here = np.asarray(self.odom.pos_w, dtype=float)
        column = self._column.descent_free(here, self.config.descent_margin)
        if column.free:
            approach = self.ground_z + self.config.approach_height    # last leg: touchdown speed
            legs = [here] + ([[here[0], here[1], approach]] if here[2] > approach else []) \
                + [[here[0], here[1], self.ground_z]]
            self.path = self._timed(legs, t)
            return self._enter(t, DESCEND, f'{why}: the column below is free; descending in '
                                           f'place')
        self.hold_w = here
        return self._enter(t, SAFE_HOLD, f"{why}: the column below meets obstacle "
                                         f"'{column.obstacle.name}'; holding the relaxed hover at "
                                         f'{_xyz(here)} (safe state)')

    # -- setpoints -----------------------------------------------------------------------------
    def _setpoint(self, t):
        self.next_setpoint = t + self.config.setpoint_period
        if self.phase in (HOLD, STABILIZE, SAFE_HOLD):
            return [(SETPOINT, Setpoint(t, self.hold_w.copy(), np.zeros(3)))]
        pos, vel = self.path.sample(t)
        if self.phase in (FOLLOW, DESCEND):
            self.max_tracking_error = max(self.max_tracking_error,
                                          float(_path.distance(self.odom.pos_w, pos)))
        else:                                                   # TOUCHDOWN
            sink = self.config.touchdown_speed * (t - self.path.t0 - self.path.duration)
            pos = pos - np.array([0.0, 0.0, min(sink, 2.0)])
            vel = np.array([0.0, 0.0, -self.config.touchdown_speed if sink < 2.0 else 0.0])
        return [(SETPOINT, Setpoint(t, pos, vel))]

    def report(self):
        """Return a JSON-ready dict of the mission's decisions."""
        out = {'phase': self.phase, 'declared_at': self.declared_at,
               'events': [{'t': t, 'phase': p, 'message': m} for t, p, m in self.events],
               'max_tracking_error': self.max_tracking_error}
        if self.stabilize_z_start is not None and math.isfinite(self.stabilize_z_min):
            out['altitude_loss_before_planning'] = self.stabilize_z_start - self.stabilize_z_min
        if self.spot is not None:
            out.update(landing_spot=list(self.spot.spot_w), clearance=self.spot.clearance,
                       spot_cost=self.spot.cost, horizon=self.spot.horizon)
        if self.path_points is not None:
            out['path'] = self.path_points.tolist()
        if self.failure is not None:
            out['refusal'] = {'source': self.failure.source, 'code': self.failure.code,
                              'message': self.failure.message}
        if self.path is not None:
            out['flight_plan_duration'] = self.path.duration
        return out


def _xyz(p):
    return f'({p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f}) m'


@dataclass
class Mission:
    """The components of one emergency landing (for reports and figures)."""

    map: object
    guidance: GuidanceComponent
    selector: object
    planner: object
    site_build_ms: float

    def report(self, result):
        """Return the summary's ``mission`` entry: the guidance's decisions and timings."""
        out = self.guidance.report()
        res = self.planner.result
        if res is not None and res.found:
            out.update(path_length=res.length, raw_path_length=res.raw_length,
                       plan_query_ms=res.time_ms)
        wall = result.bus.slow_wall if result.bus is not None else {}
        out['site_build_ms'] = self.site_build_ms
        out['selector_ms'] = 1e3 * sum(wall.get(self.selector.name, []))
        out['planner_ms'] = 1e3 * sum(wall.get(self.planner.name, []))
        out['planning_ms'] = out['selector_ms'] + out['planner_ms']
        if len(result.log):
            out['min_obstacle_clearance'] = float(self.map.clearance(result.log[:, 1:4]).min())
        return out


def planner_component(obstacle_map, config):
    """Return the mission's :class:`~.components.PlannerComponent` on ``obstacle_map``.

    The planner keeps ``config.margin`` from the obstacles and ``config.approach_height``
    above the floor, caps a query at ``config.planner_time`` and runs ``config.planner`` with
    ``config.planner_seed`` for ``config.planner_samples`` iterations (0: until the first
    path).
    """
    from .components import PlannerComponent
    from .planning import Planner, PlannerConfig
    planner = Planner(obstacle_map, PlannerConfig(
        margin=config.margin, floor_clearance=config.approach_height,
        max_time_s=config.planner_time))
    return PlannerComponent(planner, config.planner, config.planner_seed,
                            config.planner_samples)


#: The paper's setting (sec. V): paper_city, the vehicle at (500, 500, 550) m.
PAPER_START_W = (500.0, 500.0, 550.0)


def run_mission(map_path=None, start_w=PAPER_START_W, failed_rotors=(4,), failure_time=2.0,
                duration=900.0, vehicle=None, config=None, landing_config=None,
                sim_config=None, detection='detector', noise=None, seed=None, wind=None,
                slow_latency='measured', engine='auto', plant_vehicle=None, site=None,
                schedules=None, obstacle_map=None, controller_config=None,
                detection_config=None):
    """Simulate the whole emergency landing; return (ScenarioResult, Mission).

    The vehicle hovers at ``start_w`` on four rotors; ``failed_rotors`` stop at
    ``failure_time`` (spinning down with the motor lag); the detector (or the oracle) tells the
    controller and the guidance; the selector and the planner answer the guidance's request
    (their compute time costs simulated time, ``slow_latency``); the guidance flies the path
    down. Every part is a component of the graph on the in-process bus, wired as the ROS
    nodes are. The run ends at ground contact (``outcome`` landed/crashed), a collision with
    the map, or ``duration``. The summary gains a ``mission`` entry (:meth:`Mission.report`).
    ``engine`` is :func:`~.scenario.run_scenario`'s (the compiled loop where it can).

    A dispersed plant (:class:`~.plant.Plant`) is ``plant_vehicle`` (the simulated airframe)
    with ``sim_config`` (its sensors, wind, battery and rotor spread); the controller, the
    trims, the detector and the energy horizon keep ``vehicle``. A caller that flies many
    missions passes what it built once: ``obstacle_map`` (``map_path`` loaded), ``site`` (the
    map's :class:`~.landing.LandingSiteMap`, at ``landing_config.resolution``) and ``schedules``
    (the controller's gain schedules by failed rotors for ``vehicle``,
    :class:`~.control.FlightController`; filled in as they are built). ``controller_config``
    is a controller file (default: the shipped config/controller.yaml), ``detection_config``
    the detector's (a DetectionConfig, mapping or path; default config/detection.yaml).
    """
    import time
    from .components import LandingSpotComponent
    from .landing import LandingSiteMap
    from .scenario import Scenario, run_scenario
    from .vehicle import _find_data_file, load_vehicle
    vehicle = vehicle or load_vehicle()
    config = config or load_mission_config()
    landing_config = landing_config or load_landing_config()
    map_path = os.fspath(map_path or _find_data_file('maps', 'paper_city.yaml'))
    if obstacle_map is None:
        obstacle_map = load_map(map_path)
    t0 = time.perf_counter()
    if site is None:
        site = LandingSiteMap.from_map(obstacle_map, landing_config.resolution)
    site_ms = (time.perf_counter() - t0) * 1e3
    mission = Mission(
        obstacle_map, GuidanceComponent(start_w, obstacle_map, config, landing_config),
        LandingSpotComponent(site, landing_config), planner_component(obstacle_map, config),
        site_ms)
    scenario = Scenario(
        name='emergency_landing',
        description=f'rotor(s) {list(failed_rotors)} fail at {failure_time} s over '
                    f'{obstacle_map.name}; land on the GVD spot along the RRT* path',
        duration=duration, start=tuple(float(c) for c in start_w), initial_trim='hover',
        failed_rotor=tuple(failed_rotors), failure_time=failure_time, detection=detection,
        map=map_path, noise=noise, seed=seed, wind=None if wind is None else tuple(wind),
        log_rate=20.0, until_touchdown=True, controller_config=controller_config)
    controller = None
    if schedules is not None:
        from .control import FlightController
        controller = FlightController(vehicle, controller_config, schedules=schedules)
        schedules.update(controller.schedules)
    detector = None
    if detection == 'detector' and detection_config is not None:
        from .detection import RotorFailureDetector
        detector = RotorFailureDetector(vehicle, detection_config)
    result = run_scenario(scenario, vehicle, sim_config, controller=controller,
                          detector=detector, guidance=mission.guidance,
                          components=(mission.selector, mission.planner),
                          slow_latency=slow_latency, engine=engine,
                          plant_vehicle=plant_vehicle, obstacle_map=obstacle_map)
    if controller is not None:
        schedules.update(controller.schedules)
    result.summary['mission'] = mission.report(result)
    return result, mission


__all__ = ['DESCEND', 'FOLLOW', 'GuidanceComponent', 'HOLD', 'Mission', 'MissionConfig',
           'MissionConfigError', 'PAPER_START_W', 'PHASES', 'SAFE_HOLD', 'STABILIZE',
           'TOUCHDOWN', 'TimedPath', 'load_mission_config', 'planner_component',
           'mission_config_from_mapping', 'run_mission']
