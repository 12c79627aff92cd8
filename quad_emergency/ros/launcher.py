"""Start the node graph, fly one emergency landing through DDS, record and score it.

:func:`launch` starts the six nodes (:data:`~quad_emergency.core.topics.NODES`) as child
processes on one ROS_DOMAIN_ID (:class:`~.processes.ProcessGroup`), listens to the flight with
a :class:`~.probe.Probe` that feeds the same :class:`~quad_emergency.core.recorder.FlightRecorder`
the in-process runner uses, and ends at touchdown (or a collision, or the time cap) with every
child stopped. A node that dies during the flight is restarted or ends the run with its name
and exit code, by its failure policy (:mod:`.supervision`).
"""

import bisect
from dataclasses import dataclass, field
import os
import signal
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile

from ..core import topics
from ..core.fileio import to_jsonable
from ..core.topics import (FAULT, LANDING_SPOT, NODES, PATH, PLAN_REQUEST, SIMULATOR, STATE,
                           STATUS, TOUCHDOWN, TRIM, TRUTH)
from .node import DIAGNOSTICS
from .processes import ProcessGroup, install_signal_handlers, python_node_argv
from .supervision import NodeLost, RestartLimits, Supervisor, restart_report

#: Contract topics the launcher records (besides what the FlightRecorder needs).
RECORDED = (FAULT, TRIM, PLAN_REQUEST, LANDING_SPOT, PATH, STATE, STATUS)
#: Parameters of a node's first start in a launch only (a restart runs without them). Nothing
#: is latched when the flight begins (the simulator holds t = 0 until every node runs, and only
#: a declaration makes a trim), so the detector need not wait out ``latched_grace`` (3 s of
#: wall time at every launch) for a trim that cannot exist; a restarted one must.
FIRST_START_PARAMS = {topics.DETECTOR: {'latched_grace': 0.0}}


class LaunchError(RuntimeError):
    """The graph could not fly: a node died, the simulator stalled, or nothing started."""


@dataclass
class LaunchOptions:
    """What to fly (SI units, world ENU); the ``quad-emergency launch`` options."""

    map_file: str
    vehicle_file: str = ''
    start: tuple = (500.0, 500.0, 550.0)
    failed_rotors: tuple = (4,)
    failure_time: float = 5.0
    seed: int = None                   # None: config/sim.yaml's
    wind: tuple = None                 # [m/s; world ENU] None: config/sim.yaml's
    mode: str = 'lockstep'
    duration: float = 900.0            # [s] simulated time cap
    wall_timeout: float = 3600.0       # [s] wall time cap of the whole run
    out: str = None
    domain_id: int = None
    node_params: dict = field(default_factory=dict)   # node -> {name: value} extra
    restart_limits: RestartLimits = field(default_factory=RestartLimits)
    record: bool = True                # write every topic to OUT/flight.mcap (ros/recording.py)


#: Environment variables Fast DDS 2 (Jazzy) and 3 read their XML profiles file from.
FASTDDS_PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def use_fastdds_profile():
    """Point this process and its children at config/fastdds.xml (the heartbeat period).

    Left alone if the user set a profiles file already. Set before any participant of the
    launch exists (the probe's, the nodes'), which read it when they are created.
    """
    if any(os.environ.get(name) for name in FASTDDS_PROFILE_VARIABLES):
        return
    from ..core.vehicle import _find_data_file
    path = _find_data_file('config', 'fastdds.xml')
    for name in FASTDDS_PROFILE_VARIABLES:
        os.environ[name] = path


def node_parameters(opts):
    """Return ``{node: {parameter: value}}`` for the six nodes of a launch."""
    common = {'vehicle_file': opts.vehicle_file}
    with_map = {'map_file': opts.map_file}
    sim_stats = os.path.join(opts.out, 'simulator_stats.json') if opts.out else ''
    params = {
        SIMULATOR: dict(common, start=list(opts.start),
                        failed_rotors=','.join(str(k) for k in opts.failed_rotors),
                        failure_time=opts.failure_time, mode=opts.mode,
                        duration=opts.duration, truth_subscribers=1, stats_file=sim_stats),
        topics.DETECTOR: dict(common, use_sim_time=True),
        topics.CONTROLLER: dict(common, use_sim_time=True),
        topics.SELECTOR: dict(with_map, use_sim_time=True),
        topics.PLANNER: dict(with_map, use_sim_time=True),
        topics.GUIDANCE: dict(with_map, use_sim_time=True, hold_position=list(opts.start)),
    }
    if opts.seed is not None:
        params[SIMULATOR]['seed'] = int(opts.seed)
    if opts.wind is not None:
        params[SIMULATOR]['wind'] = [float(v) for v in opts.wind]
    for node in params:                  # each reports when matched with the others (Wiring)
        params[node]['graph_nodes'] = ','.join(n for n in NODES if n != node)
    for node, extra in opts.node_params.items():
        params[node].update(extra)
    return params


class FlightListener:
    """Feed a FlightRecorder from a probe and keep the mission's messages with their times.

    ``wall`` [s] is when each message was published (the probe's ``published`` times; the
    recorded publish time on replay), so the wall and simulated figures of the summary
    (fault -> path, a restart's recovery) are the graph's own, not those of the recorder's
    readers, which may match a writer late. The simulated time of a message is that of the
    newest truth sample published at or before it.
    """

    def __init__(self, recorder, watch=None):
        self.recorder = recorder
        self.watch = watch                 # watch(topic, sample, wall) after recording
        self.lock = threading.Lock()
        self.ended = threading.Event()
        self.sim_t = None                  # newest truth stamp [s]
        self.first_wall = None             # wall time of the first truth sample [s]
        self.last_wall = None
        self.failure_wall = None           # wall time of the first truth sample after it
        self.arrivals = {}                 # topic -> [(wall s, sim s, sample)]
        self._truth_walls, self._truth_t = [], []     # each truth sample's wall and stamp [s]

    def __call__(self, topic, sample, wall):
        with self.lock:
            if topic == TRUTH:
                self.sim_t = sample.t
                self.first_wall = self.first_wall or wall
                self.last_wall = wall
                if self.failure_wall is None and self.recorder.failure_rotors and \
                        sample.t >= self.recorder.failure_time - 1e-9:
                    self.failure_wall = wall
                if not self._truth_walls or wall >= self._truth_walls[-1]:
                    self._truth_walls.append(wall)
                    self._truth_t.append(sample.t)
            if topic in self.recorder.inputs:
                self.recorder.handle(topic, sample, sample_time(sample, self.sim_t))
            if topic in RECORDED or topic == TOUCHDOWN:
                self.arrivals.setdefault(topic, []).append((wall, self.sim_at(wall), sample))
            if self.recorder.done:
                self.ended.set()
        if self.watch is not None:
            self.watch(topic, sample, wall)

    def sim_at(self, wall):
        """Return the stamp [s] of the newest truth sample published by ``wall`` [s], or None."""
        i = bisect.bisect_right(self._truth_walls, wall)
        return self._truth_t[i - 1] if i else None

    def first(self, topic, predicate=None):
        """Return the first (wall, sim time, sample) on ``topic`` matching, or None."""
        for item in self.arrivals.get(topic, ()):
            if predicate is None or predicate(item[2]):
                return item
        return None


def sample_time(sample, default):
    """Return the stamp of a sample (its ``t``), or ``default`` for one without."""
    t = getattr(sample, 't', None)
    return default if t is None else t


def launch(opts, log=print, handle_signals=False, watch=None):
    """Fly ``opts`` through the node graph; return (ScenarioResult, report dict).

    With ``handle_signals`` (the CLI), SIGINT and SIGTERM stop every node and exit with
    128 + the signal (no orphans); the previous handlers come back at the end. ``watch(topic,
    sample, wall, group)``, if given, sees every recorded sample as it arrives (on the
    recorder's thread) with the :class:`~.processes.ProcessGroup` (e.g. to kill a node).

    Raises
    ------
    LaunchError
        If a node whose failure policy is fatal dies (:mod:`.supervision`), the simulator
        stalls, or the flight does not start within the wall timeout; every child is stopped
        first.
    """
    from ..core.maps import load_map
    from ..core.vehicle import load_vehicle
    from .domain import reserve_domain_id
    from .probe import Probe
    obstacle_map = load_map(opts.map_file)
    vehicle = load_vehicle(opts.vehicle_file or None)
    use_fastdds_profile()
    if opts.out:
        if os.path.exists(opts.out) and not os.path.isdir(opts.out):
            raise LaunchError(f'out: {opts.out!r} is an existing file, not a folder')
        os.makedirs(opts.out, exist_ok=True)     # as the CLI does: the outputs go in there
    scenario, recorder, listener = flight_scoring(opts, obstacle_map, vehicle)
    supervisor = None
    lock = None
    domain = opts.domain_id
    if domain is None:
        domain, lock = reserve_domain_id()
    params = node_parameters(opts)
    error = None
    previous = {}
    recording = None
    wall0 = time.perf_counter()
    try:
        with ProcessGroup(domain_id=domain) as group, Probe(domain, 'launch_recorder') as probe:
            if handle_signals:
                previous = install_signal_handlers(group)
            if watch is not None:
                listener.watch = lambda topic, sample, wall: watch(topic, sample, wall, group)
            supervisor = Supervisor(group, opts.restart_limits, log, lambda: listener.sim_t)
            for topic in recorder.inputs + RECORDED:
                probe.subscribe(topic, callback=listener, published=True)
            probe.subscribe(DIAGNOSTICS, DiagnosticArray, QoSProfile(depth=50))
            recording = _start_recording(opts, probe, domain, recorder.n_bar)
            for name in NODES:                       # the simulator waits for the others
                module = f'quad_emergency.ros.nodes.{name}'
                first = FIRST_START_PARAMS.get(name)
                group.start(name, python_node_argv(module, name, params[name]),
                            first_argv=first and python_node_argv(
                                module, name, dict(params[name], **first)))
            log(f'launch: {len(NODES)} nodes on ROS_DOMAIN_ID {domain} ({opts.mode})')
            deadline = time.monotonic() + opts.wall_timeout
            while not listener.ended.wait(0.05):
                try:
                    supervisor.check()
                except NodeLost as exc:
                    raise LaunchError(str(exc)) from None
                if listener.sim_t is not None and listener.sim_t >= opts.duration - 1e-9:
                    break
                if time.monotonic() > deadline:
                    raise LaunchError(f'no touchdown within the wall timeout of '
                                      f'{opts.wall_timeout:g} s (t = {listener.sim_t})')
            probe.freeze()          # the flight is over: what follows is neither scored nor kept
            if recording is not None:
                recording.freeze()
            probe_counts = {t: len(probe.messages(t, raw=True)) for t in recorder.inputs
                            + RECORDED}
            node_counts = node_message_counts(probe.messages(DIAGNOSTICS, raw=True))
            codes = group.stop()
            for name, sent in group.escalated.items():
                log(f'launch: {name} did not stop on SIGINT; {sent} sent (exit code '
                    f'{codes[name]})')
    except LaunchError as exc:
        error = str(exc)
    except BaseException:              # Ctrl-C, a bug: the recording so far stays readable
        if recording is not None:
            recording.close()
        raise
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if lock is not None:
            lock.release()
    if recording is not None and error is not None:
        recording.close()
    if error is not None:
        raise LaunchError(error)
    total_wall = time.perf_counter() - wall0
    restarts = restart_report(supervisor.events, listener.arrivals)
    if recording is not None:
        recording.close(exit_codes=codes, launch_wall_time=total_wall, restarts=restarts)
    return score_flight(scenario, recorder, listener, obstacle_map, probe_counts, node_counts,
                        codes, total_wall, restarts)


def _start_recording(opts, probe, domain, n_bar_b):
    """Return the FlightRecording of ``opts`` on ``probe`` (None without --record or --out)."""
    if not (opts.record and opts.out):
        return None
    from .recording import RECORDING_FILE, FlightRecording
    return FlightRecording(probe, os.path.join(opts.out, RECORDING_FILE), opts, domain,
                           n_bar_b)


def flight_scoring(opts, obstacle_map, vehicle):
    """Return (Scenario, FlightRecorder, FlightListener) that score a flight of ``opts``.

    The one construction of the scoring for a live launch and for a replayed recording.
    """
    from ..core.recorder import FlightRecorder
    from ..core.scenario import Scenario, spin_axis
    scenario = Scenario(name='launch', start=tuple(opts.start),
                        failed_rotor=tuple(opts.failed_rotors), failure_time=opts.failure_time,
                        duration=opts.duration, map=opts.map_file, log_rate=20.0,
                        until_touchdown=True)
    recorder = FlightRecorder(scenario.failure_rotors, opts.failure_time,
                              spin_axis(vehicle, scenario), scenario.log_rate, obstacle_map)
    return scenario, recorder, FlightListener(recorder)


def score_flight(scenario, recorder, listener, obstacle_map, counts, node_counts, codes,
                 total_wall, restarts=()):
    """Return (ScenarioResult, report dict) of a flight the listener has heard to its end.

    The one place a launched flight is scored: the live launch and the replay of its
    recording both end here. ``restarts`` is the supervisor's report
    (:func:`.supervision.restart_report`), kept in the recording's metadata for the replay.
    """
    from ..core.scenario import build_summary
    with listener.lock:
        recorder.finish()
        result = _result(scenario, recorder)
        wall = (listener.last_wall or 0.0) - (listener.first_wall or 0.0)
        result.summary = build_summary(result, recorder.context(wall))
        report = _report(listener, result, obstacle_map, counts, node_counts, codes,
                         total_wall)
        report['restarts'] = list(restarts)
    result.summary.update(report)
    return result, report


def _result(scenario, recorder):
    from ..core.scenario import ScenarioResult
    from ..core.sim import Touchdown
    td = recorder.touchdown
    return ScenarioResult(
        scenario=scenario, summary={}, log=np.array(recorder.rows),
        setpoints=np.array(recorder.setpoints), tilt=np.array(recorder.tilts),
        touchdown=None if td is None else Touchdown(td.t, tuple(td.pos_w), tuple(td.vel_w)),
        fault_declared_at=recorder.declared_at, declared_rotors=recorder.declared)


def node_message_counts(diagnostics):
    """Return ``{node: {'received /topic': n, 'published /topic': n, ...}}`` from the last
    /diagnostics report of each node (the nodes count per topic, ros/node.py)."""
    out = {}
    for msg in diagnostics:
        for status in msg.status:
            out[status.name] = {kv.key: int(kv.value) for kv in status.values
                                if kv.value.isdigit()}
    return out


def _report(listener, result, obstacle_map, counts, node_counts, codes, total_wall):
    """Return the launch's own summary keys (spot, path, timings, message counts)."""
    out = {}
    spot = listener.first(LANDING_SPOT)
    path = listener.first(PATH)
    fault = listener.first(FAULT, lambda s: s.fault)
    out['landing_spot'] = None if spot is None else spot[2].spot_w.tolist()
    td = result.touchdown
    out['touchdown_position'] = None if td is None else list(td.pos_w)
    out['path'] = None if path is None else path[2].points.tolist()
    if len(result.log):
        out['min_obstacle_clearance'] = float(obstacle_map.clearance(result.log[:, 1:4]).min())
    timing = {}
    if fault is not None:
        if listener.failure_wall is not None:
            timing['failure_to_fault_wall_s'] = fault[0] - listener.failure_wall
        if result.summary.get('fault_injected_at') is not None:
            timing['failure_to_fault_sim_s'] = fault[2].detected_at - \
                result.summary['fault_injected_at']
        for key, item in (('spot', spot), ('path', path)):
            if item is not None:
                timing[f'fault_to_{key}_wall_s'] = item[0] - fault[0]
                if item[1] is not None and fault[1] is not None:
                    timing[f'fault_to_{key}_sim_s'] = item[1] - fault[1]
    out['timing'] = timing
    out['events'] = [{'t': sim, 'source': getattr(s, 'source', 'emergency_guidance'),
                      'message': getattr(s, 'message', None) or getattr(s, 'phase', '')}
                     for topic in (STATE, STATUS)
                     for _, sim, s in listener.arrivals.get(topic, ())]
    out['events'].sort(key=lambda e: (e['t'] is None, e['t'] or 0.0))
    out['message_counts'] = counts
    out['node_message_counts'] = node_counts
    out['exit_codes'] = codes
    out['launch_wall_time'] = total_wall
    return to_jsonable(out)
