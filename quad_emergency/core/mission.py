"""The emergency landing: after a declared rotor failure, choose a spot, plan, fly it down.

:class:`EmergencyGuidance` is the mission logic between the failure detector and the flight
controller; the scenario runner asks it for the position setpoint at every control tick::

    HOLD ----------> STABILIZE ---------> FOLLOW ----------> TOUCHDOWN
    (no failure:     (failure declared:   (landing spot of     (setpoint sinks below the
     hold the start)  hold position while  eq. (path_cost) on   ground at the touchdown
                      the body spins up)   the GVD, RRT* path,  speed until contact)
                                           flown at speed)

Planning starts once the yaw rate has reached ``spin_fraction`` of the relaxed hover's and at
least ``hold_min`` after the declaration (the spin-up takes I_zz / beta ~ 2 s per e-fold), or
at ``hold_max`` whatever the spin. The landing spot comes from
:class:`~quad_emergency.core.landing.LandingSiteMap` (built once per map) within the energy
horizon of the relaxed-hover power; the path from :class:`~quad_emergency.core.planning.Planner`
(RRT* "until found", taut shortening). The path is flown with a
speed profile (:class:`TimedPath`): ``cruise_speed`` along each segment, slower where the
descent rate would exceed ``descent_speed`` (both from config/landing.yaml, the speeds the
energy horizon assumed) and at corners, the last, vertical leg from ``approach_height`` at
``touchdown_speed``, and speed changes limited to ``path_acceleration``. A failure of the
landing search or the planner is not fatal: the vehicle then descends where it is, and
:attr:`EmergencyGuidance.events` records why.

Everything is explicit state and time comes in as an argument, so a ROS node can drive it.
"""

from dataclasses import dataclass
import math
import os
import time

import numpy as np

from .fileio import ConfigError, Fields, load_yaml_mapping
from .landing import LandingError, LandingSiteMap, load_landing_config
from .maps import load_map
from .planning import Planner, PlannerConfig, PlanningError
from .trim import solve_relaxed_hover

HOLD, STABILIZE, FOLLOW, TOUCHDOWN = 'hold', 'stabilize', 'follow', 'touchdown'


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
    margin: float = 10.0              # [m] obstacle inflation of the planner
    approach_height: float = 10.0     # [m] height of the final vertical leg (planner floor)
    path_acceleration: float = 0.5    # [m/s^2] limit on the setpoint's speed changes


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
        elif key == 'planner_seed':
            values[key] = f.integer(key, minimum=0)
        elif key in ('margin',):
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

    def sample(self, t):
        """Return (position [m], velocity [m/s]) at absolute time ``t`` [s]; past the end,
        the last point with zero velocity."""
        tau = t - self.t0
        if tau <= 0.0 or len(self.times) < 2:
            return self.points[0].copy(), np.zeros(3)
        if tau >= self.times[-1]:
            return self.points[-1].copy(), np.zeros(3)
        i = int(np.searchsorted(self.times, tau, side='right')) - 1
        span = self.times[i + 1] - self.times[i]
        a, b = self.points[i], self.points[i + 1]
        v0, v1 = self.speeds[i], self.speeds[i + 1]
        accel = (v1 - v0) / span              # constant between samples
        dt = tau - self.times[i]
        along = v0 * dt + 0.5 * accel * dt * dt
        direction = (b - a) / np.linalg.norm(b - a)
        return a + along * direction, (v0 + accel * dt) * direction


class EmergencyGuidance:
    """Position setpoints for the emergency landing (see the module docstring).

    Parameters
    ----------
    vehicle : Vehicle
    obstacle_map : ObstacleMap
    hold_position_w : array (3,)
        Where to hover before the failure [m; world ENU].
    config : MissionConfig, optional
    landing_config : LandingConfig, optional
        Default config/landing.yaml (spot search, energy horizon, cruise/descent speeds).
    """

    def __init__(self, vehicle, obstacle_map, hold_position_w, config=None,
                 landing_config=None):
        self.vehicle = vehicle
        self.map = obstacle_map
        self.config = config or MissionConfig()
        self.landing = landing_config or load_landing_config()
        t0 = time.perf_counter()
        self.site = LandingSiteMap.from_map(obstacle_map, self.landing.resolution)
        self.site_build_ms = (time.perf_counter() - t0) * 1e3
        self.planner = Planner(obstacle_map, PlannerConfig(
            margin=self.config.margin, floor_clearance=self.config.approach_height,
            max_time_s=self.config.planner_time))
        self.hold_w = np.asarray(hold_position_w, dtype=float)
        self.phase = HOLD
        self.declared_at = None
        self.failed_rotors = ()
        self.trim = None
        self.spot = None
        self.plan = None
        self.path = None
        self.ground_z = float(obstacle_map.bounds.min[2])
        self.events = []          # (t [s], phase, message)
        self.planning_ms = None
        self.stabilize_z_min = math.inf        # [m] lowest altitude before planning
        self.stabilize_z_start = None          # [m] altitude at the declaration
        self.max_tracking_error = 0.0          # [m] |position - setpoint| along the path

    # -- the per-tick call ---------------------------------------------------------------------
    def setpoint(self, t, odom, declared_at=None, failed_rotors=()):
        """Return (position [m], velocity feed-forward [m/s]) in world ENU at time ``t`` [s].

        Parameters
        ----------
        t : float
            Time [s].
        odom : OdometrySample
            Current state estimate.
        declared_at : float or None
            Time the failure was declared to the controller [s] (None: no failure yet).
        failed_rotors : tuple of int
            The declared rotors (1-based).
        """
        if self.phase == HOLD:
            if declared_at is None:
                return self.hold_w.copy(), np.zeros(3)
            self._declare(t, declared_at, failed_rotors, odom)
        if self.phase == STABILIZE:
            self.stabilize_z_min = min(self.stabilize_z_min, float(odom.pos_w[2]))
            if self._ready(t, odom):
                self._plan(t, odom)
            else:
                return self.hold_w.copy(), np.zeros(3)
        pos, vel = self.path.sample(t)
        if self.phase == FOLLOW:
            self.max_tracking_error = max(self.max_tracking_error,
                                          float(np.linalg.norm(odom.pos_w - pos)))
        if t >= self.path.t0 + self.path.duration:
            if self.phase != TOUCHDOWN:
                self.phase = TOUCHDOWN
                self.events.append((t, TOUCHDOWN, 'end of path: sinking to contact'))
            sink = self.config.touchdown_speed * (t - self.path.t0 - self.path.duration)
            pos = pos - np.array([0.0, 0.0, min(sink, 2.0)])
            vel = np.array([0.0, 0.0, -self.config.touchdown_speed if sink < 2.0 else 0.0])
        return pos, vel

    # -- phases --------------------------------------------------------------------------------
    def _declare(self, t, declared_at, failed_rotors, odom):
        self.phase = STABILIZE
        self.declared_at = float(declared_at)
        self.failed_rotors = tuple(failed_rotors)
        self.stabilize_z_start = float(odom.pos_w[2])
        self.trim = solve_relaxed_hover(self.vehicle, self.failed_rotors, 0.0)
        self.events.append((t, STABILIZE, f'failure of rotor(s) {list(self.failed_rotors)} '
                                          f'declared; holding while spinning up'))

    def _ready(self, t, odom):
        since = t - self.declared_at
        if since >= self.config.hold_max:
            return True
        if since < self.config.hold_min:
            return False
        r_bar = self.trim.omega_body[2] if self.trim.feasible else math.nan
        return math.isfinite(r_bar) and abs(odom.omega_b[2]) >= \
            self.config.spin_fraction * abs(r_bar)

    def _plan(self, t, odom):
        """Choose the spot and the path from the current position; fall back to descending."""
        here = np.asarray(odom.pos_w, dtype=float)
        power = self.trim.power if self.trim.feasible else None
        target, points = None, None
        t0 = time.perf_counter()
        try:
            horizon = self.landing.horizon(power, here[2] - self.ground_z) \
                if power is not None else math.inf
            self.spot = self.site.select(here, horizon=horizon, a=self.landing.a,
                                         b=self.landing.b,
                                         min_clearance=self.landing.min_clearance)
            target = np.array(self.spot.spot_w)
            self.events.append((t, FOLLOW, f'landing spot ({target[0]:g}, {target[1]:g}, '
                                           f'{target[2]:g}) m, clearance '
                                           f'{self.spot.clearance:.1f} m, horizon '
                                           f'{horizon:.0f} m'))
        except LandingError as exc:
            self.events.append((t, FOLLOW, f'no landing spot ({exc}); descending in place'))
        if target is not None:
            try:
                self.plan = self.planner.plan(here, target, planner=self.config.planner,
                                              until_found=True, seed=self.config.planner_seed)
                if self.plan.found:
                    points = self.plan.path
                    self.events.append((t, FOLLOW, f'path {self.plan.length:.1f} m '
                                                   f'({len(points)} points, raw '
                                                   f'{self.plan.raw_length:.1f} m) in '
                                                   f'{self.plan.time_ms:.0f} ms'))
                else:
                    self.events.append((t, FOLLOW, f'no path: {self.plan.reason}; '
                                                   f'descending in place'))
            except PlanningError as exc:
                self.events.append((t, FOLLOW, f'planning refused: {exc}; descending in '
                                               f'place'))
        self.planning_ms = (time.perf_counter() - t0) * 1e3
        if points is None:
            points = np.array([here, [here[0], here[1], self.ground_z]])
        self.path = TimedPath.from_path(points, t, self.landing.cruise_speed,
                                        self.landing.descent_speed,
                                        self.config.touchdown_speed,
                                        self.config.path_acceleration)
        self.phase = FOLLOW

    def report(self):
        """Return a JSON-ready dict of the mission's decisions."""
        out = {'phase': self.phase, 'declared_at': self.declared_at,
               'events': [{'t': t, 'phase': p, 'message': m} for t, p, m in self.events],
               'site_build_ms': self.site_build_ms, 'planning_ms': self.planning_ms,
               'max_tracking_error': self.max_tracking_error}
        if self.stabilize_z_start is not None and math.isfinite(self.stabilize_z_min):
            out['altitude_loss_before_planning'] = self.stabilize_z_start - self.stabilize_z_min
        if self.spot is not None:
            out.update(landing_spot=list(self.spot.spot_w), clearance=self.spot.clearance,
                       spot_cost=self.spot.cost, horizon=self.spot.horizon)
        if self.plan is not None and self.plan.found:
            out.update(path=self.plan.path.tolist(), path_length=self.plan.length,
                       raw_path_length=self.plan.raw_length, plan_query_ms=self.plan.time_ms)
        if self.path is not None:
            out.update(flight_plan_duration=self.path.duration)
        return out


#: The paper's setting (sec. V): paper_city, the vehicle at (500, 500, 550) m.
PAPER_START_W = (500.0, 500.0, 550.0)


def run_mission(map_path=None, start_w=PAPER_START_W, failed_rotors=(4,), failure_time=2.0,
                duration=900.0, vehicle=None, config=None, landing_config=None,
                sim_config=None, detection='detector', noise=None, seed=None, wind=None):
    """Simulate the whole emergency landing; return (ScenarioResult, EmergencyGuidance).

    The vehicle hovers at ``start_w`` on four rotors; ``failed_rotors`` stop at
    ``failure_time`` (spinning down with the motor lag); the detector (or the oracle) tells the
    controller; :class:`EmergencyGuidance` holds, picks the spot, plans and flies it down; the
    run ends at ground contact (``outcome`` landed/crashed), a collision with the map, or
    ``duration``. The summary gains a ``mission`` entry (:meth:`EmergencyGuidance.report`).
    """
    from .scenario import Scenario, run_scenario
    from .vehicle import _find_data_file, load_vehicle
    vehicle = vehicle or load_vehicle()
    map_path = os.fspath(map_path or _find_data_file('maps', 'paper_city.yaml'))
    obstacle_map = load_map(map_path)
    guidance = EmergencyGuidance(vehicle, obstacle_map, start_w, config, landing_config)
    scenario = Scenario(
        name='emergency_landing',
        description=f'rotor(s) {list(failed_rotors)} fail at {failure_time} s over '
                    f'{obstacle_map.name}; land on the GVD spot along the RRT* path',
        duration=duration, start=tuple(float(c) for c in start_w), initial_trim='hover',
        failed_rotor=tuple(failed_rotors), failure_time=failure_time, detection=detection,
        map=map_path, noise=noise, seed=seed, wind=None if wind is None else tuple(wind),
        log_rate=20.0)
    result = run_scenario(scenario, vehicle, sim_config, guidance=guidance)
    report = guidance.report()
    report['min_obstacle_clearance'] = float(obstacle_map.clearance(result.log[:, 1:4]).min())
    result.summary['mission'] = report
    return result, guidance


__all__ = ['EmergencyGuidance', 'MissionConfig', 'MissionConfigError', 'PAPER_START_W',
           'TimedPath', 'load_mission_config', 'mission_config_from_mapping', 'run_mission']
