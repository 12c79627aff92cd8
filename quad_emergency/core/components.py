"""The graph's components: thin wrappers that connect the core algorithms to topics.

Each class is one node of the graph (:mod:`.topics`): it converts nothing (samples are the core
signals of :mod:`.signals`) and decides nothing an algorithm module does not already decide; it
keeps the latest inputs, calls the algorithm when its trigger arrives and returns what to
publish. The ROS nodes (``quad_emergency.ros.nodes``) wrap exactly these objects, and the
in-process bus (:mod:`.graph`) runs them in one process.

===========================  ======================  =========================================
component                    node                    wraps
===========================  ======================  =========================================
SimulatorComponent           simulator               core.sim.Simulator
DetectorComponent            fault_detector          core.detection.RotorFailureDetector
OracleDetectorComponent      fault_detector          (tests: the injected truth after a delay)
ControllerComponent          trim_controller         core.control.FlightController, core.trim
LandingSpotComponent         landing_spot_selector   core.landing.LandingSiteMap
PlannerComponent             rrt_planner             core.planning.Planner
ScenarioSetpointComponent    emergency_guidance      core.scenario.Scenario (setpoint schedule)
GuidanceComponent            emergency_guidance      core.mission (in mission.py)
===========================  ======================  =========================================
"""

import math

import numpy as np

from .graph import Component
from .signals import (ERROR, OK, ComponentStatus, FaultStatus, InvalidSample, LandingSpotSample,
                      PathSample, RotorSpeeds, Setpoint, TouchdownSample, TrimStatus)
from .topics import (BATTERY, CONTROLLER, DETECTOR, FAULT, GUIDANCE, GVD, IMU, LANDING_SPOT,
                     OBSTACLES, ODOM, PATH, PLAN_REQUEST, PLANNER, ROTOR_COMMAND, ROTOR_SPEEDS,
                     SELECTOR, SETPOINT, SIMULATOR, STATUS, TOUCHDOWN, TRIM, TRUTH,
                     TRUTH_ROTORS)

_EPS_T = 1e-9       # [s] tolerance when comparing stamps with ticks
#: [s] of sample time between two of the detector's heartbeats on /emergency/fault (it also
#: publishes on every change). A lockstep simulator paces itself on their stamps, so its
#: ``max_detector_lag`` must exceed this. Each one is a reliable publish to four readers
#: (simulator, controller, guidance, the launcher's recorder): it was 10 ms until 2026-12-18.
DETECTOR_HEARTBEAT = 0.025


class Every:
    """A tick every ``period`` [s] of sample time (``None``: every call)."""

    def __init__(self, period):
        self.period = period
        self.next = -math.inf

    def due(self, t):
        if self.period is None:
            return True
        if t >= self.next - _EPS_T:
            self.next = t + self.period
            return True
        return False


def check_spot(obstacle_map, topic_name, sample):
    """Raise InvalidSample if a LandingSpotSample's spot is off the map or in an obstacle."""
    why = obstacle_map.point_problem(sample.spot_w)
    if why:
        raise InvalidSample(topic_name, 'spot_w', np.asarray(sample.spot_w).tolist(), why)


def check_path(obstacle_map, topic_name, sample):
    """Raise InvalidSample if a PathSample leaves the map or meets an obstacle."""
    found = obstacle_map.path_problem(sample.points)
    if found is not None:
        i, why = found
        raise InvalidSample(topic_name, f'points[{i}]',
                            np.asarray(sample.points[i]).tolist(), why)


# -- the vehicle ---------------------------------------------------------------------------------
class SimulatorComponent(Component):
    """The simulated vehicle: rotor commands in, sensors (and simulator-only truth) out.

    Parameters
    ----------
    sim : Simulator
    odometry_period : float or None
        [s] publish the latest odometry sample this often (None: each new sample).
    battery_period : float
        [s] between battery samples.
    truth_period : float or None
        [s] between noise-free state samples on ``/sim/truth`` and the true rotor speeds on
        ``/sim/rotor_speeds`` (None: every step).
    """

    name = SIMULATOR
    inputs = (ROTOR_COMMAND,)
    outputs = (IMU, ODOM, ROTOR_SPEEDS, BATTERY, TRUTH, TRUTH_ROTORS, TOUCHDOWN)

    def __init__(self, sim, odometry_period=None, battery_period=0.1, truth_period=None):
        self.sim = sim
        self.command = tuple(sim.rotor_speeds)      # hold the initial speeds until told
        self.command_t = None
        self._odom = Every(odometry_period)
        self._battery = Every(battery_period)
        self._truth = Every(truth_period)
        self._seen = {}
        self._touchdown_sent = False

    @property
    def t(self):
        """Return the simulated time [s]."""
        return self.sim.t

    @property
    def dt(self):
        """Return the simulation step [s]."""
        return self.sim.config.dt

    def handle(self, topic_name, sample, t):
        """Take a rotor command (it holds from the next step on)."""
        self.command = sample.speeds
        self.command_t = sample.t
        return []

    def start(self, t):
        """Publish the sensors at the initial state."""
        return self._samples()

    def step(self):
        """Advance one step holding the latest command; return what is published then."""
        self.sim.step(self.command)
        return self._samples()

    def resend(self, sensors=False):
        """Return the latest odometry again (a lost best-effort sample, re-sent by a node).

        With ``sensors`` also the latest IMU sample and ESC telemetry (for a detector that
        started after they were sent: it needs one to report how far it has got).
        """
        out = [(ODOM, self.sim.odometry())]
        if sensors:
            out += [(IMU, self.sim.imu()), (ROTOR_SPEEDS, self.sim.esc_telemetry())]
        return out

    def _new(self, key, stamp):
        if self._seen.get(key) == stamp:
            return False
        self._seen[key] = stamp
        return True

    def _samples(self):
        sim = self.sim
        out = []
        t = sim.t
        if self._new(IMU, sim.imu_time):
            out.append((IMU, sim.imu()))
        if self._new(ROTOR_SPEEDS, sim.esc_time):
            out.append((ROTOR_SPEEDS, sim.esc_telemetry()))
        if self._odom.due(sim.odometry_time) and self._new(ODOM, sim.odometry_time):
            out.append((ODOM, sim.odometry()))
        if self._battery.due(t):
            out.append((BATTERY, sim.battery))
        if self._truth.due(t):
            out.append((TRUTH_ROTORS, RotorSpeeds(t, np.array(sim.rotor_speeds))))
            out.append((TRUTH, sim.truth()))
        if sim.touchdown is not None and not self._touchdown_sent:
            self._touchdown_sent = True
            td = sim.touchdown
            out.append((TOUCHDOWN, TouchdownSample(td.t, np.array(td.pos_w),
                                                   np.array(td.vel_w))))
        return out


# -- failure detection ---------------------------------------------------------------------------
def _same_fault(a, b):
    return b is not None and a.failed_rotors == b.failed_rotors and a.imu_fault == b.imu_fault


class DetectorComponent(Component):
    """IMU, ESC telemetry and rotor commands in; the latched fault status out.

    Publishes on every change of the failed rotors or of the IMU trust and, as a heartbeat,
    every ``heartbeat`` seconds of sample time (its stamp says how far the detector has got:
    a lockstep simulator node paces itself on it so that no IMU sample is dropped). With
    ``declare=False`` it only observes (the detector's record stays readable; nothing is
    published).

    The controller's relaxed-hover trim (latched) names the rotors it flies without: a
    detector started after the declaration (a restarted node) takes the declaration over
    from it (:meth:`~quad_emergency.core.detection.RotorFailureDetector.resume`); for one
    that made the declaration itself the trim changes nothing. A sensor sample not newer
    than the last one of its topic (a re-sent sample) is dropped.
    """

    name = DETECTOR
    inputs = (TRIM, IMU, ROTOR_SPEEDS, ROTOR_COMMAND)
    outputs = (FAULT,)
    latched_first = (TRIM,)              # a declaration in force, before any sample

    def __init__(self, detector, declare=True, heartbeat=DETECTOR_HEARTBEAT,
                 command_period=0.002, max_wait=0.02):
        self.detector = detector
        self.declare = bool(declare)
        self._beat = Every(heartbeat)
        self.command_period = float(command_period)
        self.max_wait = float(max_wait)
        self.published = None
        self.command_t = None
        self.waiting = []                  # (topic, sample) held for their command
        self.newest = {}                   # sensor topic -> stamp of its newest sample [s]

    def handle(self, topic_name, sample, t):
        """Feed the detector in time order; return the status when it changed (or beats).

        The detector's motor model needs the command in force before the sensor samples
        it shaped. Over DDS a command (from the controller) and the samples that follow it
        (from the vehicle) arrive on different topics in any order, so a sample newer than
        the latest command's period waits, up to ``max_wait`` [s] of sample time, for that
        command (in process the order is already right and nothing waits). The status is
        looked at after each IMU and each telemetry sample.
        """
        det = self.detector
        if topic_name == TRIM:
            known = set(self.published.failed_rotors) if self.published is not None else set()
            if not self.declare or set(sample.failed_rotors) <= known or \
                    not det.resume(sample.failed_rotors, sample.t):
                return []                  # its own declaration (or an observer): nothing new
            return self._status()
        if topic_name == ROTOR_COMMAND:
            det.update_command(sample)
            self.command_t = sample.t if self.command_t is None else max(self.command_t,
                                                                         sample.t)
            return self._release(None)
        newest = self.newest.get(topic_name)
        if newest is not None and sample.t <= newest + _EPS_T:
            return []
        self.newest[topic_name] = sample.t
        self.waiting.append((topic_name, sample))
        return self._release(sample.t)

    def _release(self, newest):
        out = []
        covered = -math.inf if self.command_t is None else self.command_t + self.command_period
        while self.waiting:
            topic_name, sample = self.waiting[0]
            if sample.t > covered + _EPS_T and newest is not None and \
                    newest - sample.t < self.max_wait - _EPS_T and self.command_t is not None:
                break
            self.waiting.pop(0)
            if topic_name == ROTOR_SPEEDS:
                self.detector.update_telemetry(sample)
            else:
                self.detector.update_imu(sample)
            out += self._status()
        return out

    def _status(self):
        if not self.declare:
            return []
        status = self.detector.status()
        if not _same_fault(status, self.published) or self._beat.due(status.t):
            self.published = status
            return [(FAULT, status)]
        return []


class OracleDetectorComponent(Component):
    """Declare the injected failure ``delay`` after it happened (for comparisons and tests)."""

    name = DETECTOR
    inputs = (IMU,)
    outputs = (FAULT,)

    def __init__(self, failed_rotors, failure_time, delay):
        self.rotors = tuple(failed_rotors)
        self.at = float(failure_time) + float(delay)
        self.done = not self.rotors

    def handle(self, topic_name, sample, t):
        """Declare once the IMU time reaches the failure time plus the delay."""
        if self.done or sample.t < self.at - _EPS_T:
            return []
        self.done = True
        return [(FAULT, FaultStatus(sample.t, self.rotors, 1.0, sample.t, sample.t))]


# -- control -------------------------------------------------------------------------------------
class ControllerComponent(Component):
    """Odometry, setpoint and fault in; rotor commands and the relaxed-hover trim out.

    The control law runs on odometry whose stamp reaches the next control tick (every
    ``controller.period``) and at once on a new declaration. Between setpoints the controller
    flies ``pos_w + vel_w (t - t_setpoint)``; before the first one it holds the first
    odometry position. A declaration for which no law exists (two adjacent rotors) is
    recorded in :attr:`refused` and the law in use keeps flying. A declaration switches
    ``controller`` to the fault-tolerant law and
    publishes the relaxed hover it flies (:func:`~quad_emergency.core.trim.solve_relaxed_hover`
    with the controller's own rho), which the selector (power) and the guidance (spin rate)
    use.

    Parameters
    ----------
    controller : FlightController or compatible
        ``update(t, odom, setpoint_w, velocity_w)``, ``declare_failure(rotors, t)``, ``period``.
    vehicle : Vehicle
    trim_rho : float or None
        rho of eq. (add_constraints) of the trim to publish (None: the controller's
        fault-tolerant config, or no trim for a controller without one).
    """

    name = CONTROLLER
    inputs = (ODOM, SETPOINT, FAULT, ROTOR_SPEEDS)
    outputs = (ROTOR_COMMAND, TRIM)
    filtered_inputs = (ROTOR_SPEEDS,)      # see wants(): one telemetry sample in two

    def __init__(self, controller, vehicle, trim_rho=None):
        self.controller = controller
        self.vehicle = vehicle
        if trim_rho is None and hasattr(getattr(controller, 'config', None), 'fault_tolerant'):
            trim_rho = controller.config.fault_tolerant.rho
        self.trim_rho = trim_rho
        self.period = None                 # ticks follow the odometry stamps, not a timer
        self._control_period = float(getattr(controller, 'period', 0.0))
        self.next_tick = -math.inf
        self.odom = None
        self.setpoint = None
        self.declared = ()
        self.declared_at = None
        self.trim = None
        self.last_command = None           # the RotorSpeeds of the last tick
        self.refused = []                  # (t, rotors, why) of declarations without a law

    def wants(self, topic_name, stamp):
        """Return False for ESC telemetry stamped ``stamp`` [s] that no law call will fuse.

        A call at ``t`` fuses the newest sample stamped at or before ``t - period``
        (:mod:`.kernels.motor`), so a sample 1.5 periods or more before the next tick is
        always replaced by a newer one when the telemetry is at least twice as fast as the
        control (1 kHz against 500 Hz shipped): one sample in two is passed over unread.
        Slower telemetry loses a sample now and then (the motor model bridges it). Passing
        these over changes nothing the law computes (test_components.py).
        """
        period = self._control_period
        return not period or stamp > self.next_tick - 1.5 * period + _EPS_T

    def handle(self, topic_name, sample, t):
        """Store setpoints; run the law on due odometry; switch laws on a declaration."""
        if topic_name == SETPOINT:
            self.setpoint = sample
            return []
        if topic_name == ROTOR_SPEEDS:
            measure = getattr(self.controller, 'measure_rotor_speeds', None)
            if measure is not None:
                measure(sample)
            return []
        if topic_name == ODOM:
            self.odom = sample
            if sample.t >= self.next_tick - _EPS_T:
                return self._command(sample.t)
            last = self.last_command
            if last is not None and abs(sample.t - last.t) <= _EPS_T:
                # the odometry the last command answered, sent again: over DDS the vehicle
                # re-sends it when no command came (a command published before its reader
                # had matched is lost): answer again, or the lockstep waits for ever
                return [(ROTOR_COMMAND, last)]
            return []
        rotors = tuple(sample.failed_rotors)
        if not rotors or rotors == self.declared:
            return []
        at = sample.updated_at if sample.updated_at is not None else sample.detected_at
        at = sample.t if at is None else at
        from .control import ControlDesignError
        try:
            self.controller.declare_failure(rotors, at)
        except ControlDesignError as exc:       # e.g. two adjacent rotors: no law exists
            self.refused.append((at, rotors, str(exc)))
            return []                           # keep flying the law in use
        self.declared, self.declared_at = rotors, at
        out = []
        if self.trim_rho is not None:
            from .trim import solve_relaxed_hover
            sol = solve_relaxed_hover(self.vehicle, rotors, self.trim_rho)
            self.trim = TrimStatus(at, rotors, bool(sol.feasible), float(sol.omega_body[2]),
                                   float(sol.power), np.array(sol.n),
                                   np.array(sol.rotor_speeds), sol.reason or '')
            out.append((TRIM, self.trim))
        if self.odom is not None:
            out += self._command(max(at, self.odom.t))
        return out

    def _command(self, t):
        odom = self.odom
        if self.setpoint is None:
            pos, vel = np.asarray(odom.pos_w, dtype=float), np.zeros(3)
            self.setpoint = Setpoint(odom.t, pos, vel)
        sp = self.setpoint
        pos = np.asarray(sp.pos_w, dtype=float) + np.asarray(sp.vel_w) * max(0.0, t - sp.t)
        cmd = self.controller.update(t, odom, pos, sp.vel_w)
        self.next_tick = t + self._control_period
        self.last_command = RotorSpeeds(t, np.array(cmd, dtype=float))
        return [(ROTOR_COMMAND, self.last_command)]


# -- landing spot and path -----------------------------------------------------------------------
class LandingSpotComponent(Component):
    """Plan requests, the trim and the battery in; the landing spot out (eq. (path_cost)).

    Answers the newest request once it has a trim for the declared failure (for the power of
    the energy horizon) and a battery sample; without a feasible trim the horizon is not
    limited. Publishes the obstacles and the GVD once at start-up.

    Parameters
    ----------
    site : LandingSiteMap
    landing_config : LandingConfig
        Weights a, b, the minimum clearance and the horizon model (speeds, reserve).
    """

    name = SELECTOR
    inputs = (PLAN_REQUEST, TRIM, BATTERY)
    outputs = (LANDING_SPOT, STATUS, GVD, OBSTACLES)
    slow_inputs = (PLAN_REQUEST, TRIM)

    def __init__(self, site, landing_config):
        self.site = site
        self.config = landing_config
        self.request = None
        self.trim = None
        self.battery = None
        self.answered = None
        self.spot = None                  # the LandingSpot of the last answer

    def start(self, t):
        """Publish the map's obstacles and GVD (latched)."""
        return [(OBSTACLES, self.site.obstacle_map), (GVD, self.site)]

    def handle(self, topic_name, sample, t):
        """Store the input; answer a pending request when everything is known."""
        if topic_name == BATTERY:
            self.battery = sample
            return []
        if topic_name == TRIM:
            self.trim = sample
        else:
            self.request = sample
        if self.request is None or self.trim is None or self.request.t == self.answered:
            return []
        return self._answer(t)

    def _answer(self, t):
        from .landing import LandingError
        req = self.request
        self.answered = req.t
        here = np.asarray(req.start_w, dtype=float)
        cfg = self.config
        energy = self.battery.energy if self.battery is not None else None
        try:
            horizon = math.inf
            if self.trim.feasible and energy is not None:
                horizon = cfg.horizon(self.trim.power, here[2] - self.site.ground_z, energy)
            spot = self.site.select(here, horizon=horizon, a=cfg.a, b=cfg.b,
                                    min_clearance=cfg.min_clearance)
        except LandingError as exc:
            return [(STATUS, ComponentStatus(t, SELECTOR, ERROR, _code(type(exc).__name__),
                                             str(exc), req.t))]
        self.spot = spot
        msg = (f'landing spot ({spot.spot_w[0]:g}, {spot.spot_w[1]:g}, {spot.spot_w[2]:g}) m, '
               f'clearance {spot.clearance:.1f} m, horizon {horizon:.0f} m')
        values = {'clearance': repr(spot.clearance), 'cost': repr(spot.cost),
                  'horizon': repr(horizon), 'distance': repr(spot.distance)}
        return [(LANDING_SPOT, LandingSpotSample(req.t, req.t, np.array(spot.spot_w),
                                                 spot.clearance, spot.cost, horizon)),
                (STATUS, ComponentStatus(t, SELECTOR, OK, 'ok', msg, req.t, values))]


def _code(exception_name):
    """Return a snake_case code from an exception class name (NoLandingSpot: no_landing_spot)."""
    out = []
    for i, ch in enumerate(exception_name):
        if ch.isupper() and i and not exception_name[i - 1].isupper():
            out.append('_')
        out.append(ch.lower())
    return ''.join(out)


class PlannerComponent(Component):
    """Plan requests and landing spots in; the path (or a typed failure) out.

    Plans from the request's start to the spot that answers it with
    :meth:`~quad_emergency.core.planning.Planner.plan_with_fallback`: RRT* "until found", the
    taut shortening; a start within the margin first escapes to the nearest free point, and a
    query that fails is retried with smaller margins (``PlannerConfig.fallback_margins``).

    Parameters
    ----------
    planner : Planner
    algorithm : str
        OMPL planner name (:data:`~quad_emergency.core.planning.PLANNERS`).
    seed : int or None
        OMPL seed of every query (repeatable plans).
    samples : int
        RRT* iterations of a query, the best path of the tree (scenario (i)); 0: until the
        first path (scenario (ii)).
    """

    name = PLANNER
    inputs = (PLAN_REQUEST, LANDING_SPOT)
    outputs = (PATH, STATUS)
    slow_inputs = (PLAN_REQUEST, LANDING_SPOT)

    def __init__(self, planner, algorithm='rrtstar', seed=0, samples=0):
        self.planner = planner
        self.algorithm = algorithm
        self.seed = seed
        self.budget = dict(samples=int(samples)) if samples else dict(until_found=True)
        self.request = None
        self.spot = None
        self.answered = None
        self.result = None               # the PlanResult of the last query

    def validate(self, topic_name, sample):
        """Refuse a landing spot off the map or in an obstacle (InvalidSample)."""
        if topic_name == LANDING_SPOT:
            check_spot(self.planner.map, topic_name, sample)

    def handle(self, topic_name, sample, t):
        """Store the input; plan when the spot answering the newest request is known."""
        if topic_name == PLAN_REQUEST:
            self.request = sample
        else:
            self.spot = sample
        req, spot = self.request, self.spot
        if req is None or spot is None or spot.request_t != req.t or req.t == self.answered:
            return []
        self.answered = req.t
        res = self.planner.plan_with_fallback(req.start_w, spot.spot_w, planner=self.algorithm,
                                              seed=self.seed, **self.budget)
        self.result = res
        if not res.found:
            tried = '; '.join(f'{m:g} m: {code.value}' for m, code, _ in res.attempts)
            return [(STATUS, ComponentStatus(t, PLANNER, ERROR, res.code.value,
                                             f'{res.reason} (margins tried: {tried})',
                                             req.t))]
        msg = (f'path {res.length:.1f} m ({len(res.path)} points, raw {res.raw_length:.1f} m) '
               f'in {res.time_ms:.0f} ms')
        values = {'length': repr(res.length), 'raw_length': repr(res.raw_length),
                  'query_ms': repr(res.time_ms), 'margin': repr(res.margin)}
        if res.escape is not None:
            values['escape'] = ','.join(repr(float(c)) for c in res.escape)
            msg += f', escaping first to {tuple(round(float(c), 2) for c in res.escape)} m'
        return [(PATH, PathSample(req.t, req.t, np.array(res.path))),
                (STATUS, ComponentStatus(t, PLANNER, OK, 'ok', msg, req.t, values))]


# -- setpoints of a plain scenario ---------------------------------------------------------------
class ScenarioSetpointComponent(Component):
    """Publish a scenario's setpoint schedule (hold, step, cruise frozen at the declaration).

    Runs in the guidance's place for ``quad-emergency simulate``: a setpoint every ``period``
    of odometry time and at once when a failure is declared (the cruise stops there).
    """

    name = GUIDANCE
    inputs = (ODOM, FAULT)
    outputs = (SETPOINT,)

    def __init__(self, scenario, period=0.01):
        self.scenario = scenario
        self._tick = Every(period)
        self.frozen_at = None
        self.last_t = None

    def handle(self, topic_name, sample, t):
        """Return the setpoint when due (or at the declaration)."""
        if topic_name == FAULT:
            if not sample.fault or self.frozen_at is not None:
                return []
            at = sample.detected_at if sample.detected_at is not None else sample.t
            self.frozen_at = at
            return self._setpoint(max(at, self.last_t or at))
        self.last_t = sample.t
        return self._setpoint(sample.t) if self._tick.due(sample.t) else []

    # -- what the compiled loop (core.fastloop) asks of a setpoint source --------------------
    @property
    def next_tick(self):
        """Return the odometry time [s] from which the next setpoint is due."""
        return self._tick.next

    @next_tick.setter
    def next_tick(self, t):
        self._tick.next = float(t)

    @property
    def tick_period(self):
        """Return the setpoint period [s]."""
        return self._tick.period

    def needs_every_odometry(self):
        """Return True while every odometry sample must reach :meth:`handle` (never here)."""
        return False

    def wake_at(self, t):
        """Return when odometry must reach :meth:`handle` besides the ticks [s] (never)."""
        return math.inf

    def wake_on_spin(self, t):
        """Return (from [s], |r| [rad/s]) after which a yaw rate must reach :meth:`handle`."""
        return math.inf, math.inf

    def tracks_altitude(self):
        """Return True if the lowest altitude of odometry not handled here matters (no)."""
        return False

    def timed_path(self, t):
        """Return the timed path the setpoints sample from ``t`` [s] on (none here)."""
        return None

    def observe(self, odom, z_min=math.inf):
        """Take note of odometry the compiled loop delivered to the controller only."""
        self.last_t = odom.t

    def steady_until(self, t):
        """Return the time [s] up to which the setpoint stays what it is at ``t``, at rest.

        ``inf`` for a hold (or after the goal time of a step), the goal time before it, and
        ``t`` itself for a cruise (it moves): ticks before that time publish the same position
        with zero velocity, so a caller may re-stamp the last one instead (the compiled loop).
        """
        s = self.scenario
        if any(s.cruise_velocity):
            return t
        if s.goal is not None and t < s.goal_time:
            return s.goal_time
        return math.inf

    def _setpoint(self, t):
        pos, vel = self.scenario.setpoint(t, self.frozen_at)
        return [(SETPOINT, Setpoint(t, np.asarray(pos, dtype=float),
                                    np.asarray(vel, dtype=float)))]


__all__ = ['ControllerComponent', 'DetectorComponent', 'LandingSpotComponent',
           'OracleDetectorComponent', 'PlannerComponent', 'ScenarioSetpointComponent',
           'SimulatorComponent']
