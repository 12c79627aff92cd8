"""One topic-level integration test per node: a real node process, a probe feeding and reading.

Each test reserves its own ROS_DOMAIN_ID, starts the node with ``python -m
quad_emergency.ros.nodes.<name>`` (no launch_testing), waits on topics with timeouts (never
fixed sleeps) and stops the process at the end (exit code 0, 130 or -2). Nodes other than the
simulator run with ``use_sim_time:=false``; the components take their control times from the
sample stamps.
"""

import contextlib
import io
import math
import os
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest

from quad_emergency.core import signals, topics
from quad_emergency.core.components import DETECTOR_HEARTBEAT
from quad_emergency.core.landing import LandingSiteMap, energy_horizon, load_landing_config
from quad_emergency.core.maps import load_map
from quad_emergency.core.planning import PlanCode
from quad_emergency.core.scenario import Scenario, initial_state
from quad_emergency.core.sim import Simulator, load_sim_config
from quad_emergency.core.trim import nominal_hover_speeds, solve_relaxed_hover
from quad_emergency.core.vehicle import load_vehicle
from quad_emergency.ros import convert
from quad_emergency.ros.domain import reserve_domain_id
from quad_emergency.ros.nodes.simulator import MAX_DETECTOR_LAG
from quad_emergency.ros.node import DIAGNOSTICS
from quad_emergency.ros.probe import Probe
from quad_emergency.ros.processes import SIGINT_EXIT_CODES, ProcessGroup, python_node_argv

pytestmark = pytest.mark.ros
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SINGLE_BOX = os.path.join(ROOT, 'maps', 'single_box.yaml')
NO_SIM_TIME = {'use_sim_time': False}
START_TIMEOUT = 30.0         # s, node start-up (imports, map, planner)
CONTROLLER_TIMEOUT = 60.0    # s, the controller builds four gain schedules first
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.fixture(autouse=True)
def _localhost_discovery(monkeypatch):
    """The probes discover like the node processes (ProcessGroup sets the same)."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def expect(probe, topic, predicate=None, timeout=10.0, what=''):
    """Return the first sample on ``topic`` matching ``predicate``; fail naming the topic."""
    try:
        return probe.wait_for(topic, predicate, timeout=timeout)
    except TimeoutError as exc:
        raise AssertionError(f'{what or topic}: {exc}') from None


@contextlib.contextmanager
def running(node, params, probes=1):
    """Yield (group, probe, ...) with node ``node`` started on a domain of its own.

    At the end the node must still be running; it is stopped with SIGINT and must exit with
    0, 130 or -2.
    """
    domain_id, lock = reserve_domain_id()
    with lock, ProcessGroup(domain_id, output=io.StringIO()) as group:
        group.start(node, python_node_argv(f'quad_emergency.ros.nodes.{node}', node, params),
                    cwd=ROOT)
        opened = []
        try:
            for i in range(probes):
                opened.append(Probe(domain_id, name=f'probe_{i}'))
            yield (group, *opened)
            assert group.poll() == [], f'{node} exited early: {tail(group, node)}'
        except BaseException:
            print(f'[{node}] on domain {domain_id}, output:', *group.output(node),
                  sep='\n')                                       # shown on failure
            raise
        finally:
            for probe in opened:
                probe.close()
        codes = group.stop()
    assert codes[node] in SIGINT_EXIT_CODES, f'{node}: exit code {codes[node]}: ' \
                                             f'{tail(group, node)}'


def tail(group, node, n=15):
    return ' | '.join(group.output(node)[-n:])


def stamp(t):
    """Return ``t`` [s] as it comes back from a message stamp (whole nanoseconds)."""
    return convert.time_from_msg(convert.time_to_msg(t))


def diagnostics_count(probe, topic, count, timeout=10.0):
    """Wait until the node's /diagnostics reports ``count`` messages received on ``topic``."""
    key = f'received {topic}'

    def reached(msg):
        values = {kv.key: kv.value for kv in msg.status[0].values}
        return int(values.get(key, 0)) >= count

    try:
        probe.wait_for(DIAGNOSTICS, reached, timeout=timeout, raw=True)
    except TimeoutError as exc:
        raise AssertionError(f'{topic}: the node did not report {count} received message(s) '
                             f'on {DIAGNOSTICS}: {exc}') from None


def deliver(probe, topic, sample, count, timeout=10.0):
    """Publish ``sample`` on best-effort ``topic`` until the node's /diagnostics reports
    ``count`` messages received there (a writer matches a reader before the reader matches
    it, so the first samples after discovery can be lost)."""
    deadline = time.monotonic() + timeout
    while True:
        probe.publish(topic, sample)
        try:
            return diagnostics_count(probe, topic, count, timeout=2.5)
        except AssertionError:
            if time.monotonic() > deadline:
                raise


def hover_odometry(t, pos=(0.0, 0.0, 10.0), yaw_rate=0.0):
    return signals.OdometrySample(stamp(t), np.array(pos, dtype=float), np.zeros(3), IDENTITY,
                                  np.array([0.0, 0.0, yaw_rate]))


def relaxed_hover_trim(vehicle, t, rotors=(4,)):
    sol = solve_relaxed_hover(vehicle, rotors, 0.0)
    return signals.TrimStatus(stamp(t), rotors, bool(sol.feasible), float(sol.omega_body[2]),
                              float(sol.power), np.array(sol.n), np.array(sol.rotor_speeds))


def exchange(probe, topic, sample, reply, predicate, timeout=5.0, resend=0.25):
    """Publish ``sample`` on best-effort ``topic`` (again every ``resend`` s: it may be lost)
    until a ``reply`` message satisfying ``predicate`` arrives; return it."""
    deadline = time.monotonic() + timeout
    while True:
        probe.publish(topic, sample)
        try:
            return probe.wait_for(reply, predicate, timeout=resend)
        except TimeoutError:
            if time.monotonic() > deadline:
                raise AssertionError(f'{reply}: no answer to {topic} t = {sample.t} within '
                                     f'{timeout} s; received {len(probe.messages(reply))}, '
                                     f'last: {probe.messages(reply)[-1:]}') from None


def segment_hits_box(a, b, lo, hi):
    """Return True if the closed segment a-b meets the closed box [lo, hi] (slab test)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = b - a
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-12:
            if a[k] < lo[k] or a[k] > hi[k]:
                return False
            continue
        u, v = (lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]
        t0, t1 = max(t0, min(u, v)), min(t1, max(u, v))
        if t0 > t1:
            return False
    return True


def test_segment_hits_box_check_itself():
    lo, hi = np.array([40.0, 40.0, 0.0]), np.array([60.0, 60.0, 30.0])
    assert segment_hits_box((20, 50, 20), (80, 50, 10), lo, hi)      # straight through
    assert segment_hits_box((50, 50, 40), (50, 50, 30), lo, hi)      # touches the top
    assert not segment_hits_box((20, 50, 20), (20, 80, 20), lo, hi)
    assert not segment_hits_box((20, 50, 35), (80, 50, 35), lo, hi)  # over it
    assert not segment_hits_box((30, 30, 5), (39.9, 70, 5), lo, hi)


# -- fault_detector --------------------------------------------------------------------------
FAILURE_TIME = 0.3           # s
STREAM_END = 0.4             # s of samples published
LEAD = MAX_DETECTOR_LAG      # s, samples published ahead of the detector's heartbeat


def test_fault_detector_declares_rotor_4_from_a_simulated_stream():
    vehicle = load_vehicle()
    state, _, _ = initial_state(Scenario(start=(0.0, 0.0, 10.0)), vehicle)
    sim = Simulator(vehicle, load_sim_config(), state)
    sim.schedule_failure((4,), FAILURE_TIME)
    hover = np.array(nominal_hover_speeds(vehicle))
    with running(topics.DETECTOR, NO_SIM_TIME) as (group, probe):
        probe.subscribe(DIAGNOSTICS, DiagnosticArray)
        probe.subscribe(topics.FAULT)
        # the probe stands in for the controller: a publisher of the (latched) trim with no
        # sample; the detector holds the sensor samples latched_grace (3 s) after it matched
        for name in (topics.TRIM, topics.ROTOR_COMMAND, topics.IMU, topics.ROTOR_SPEEDS):
            probe.wait_for_subscribers(name, timeout=START_TIMEOUT)
        deliver(probe, topics.IMU, sim.imu(), 1)          # t = 0, the initial state
        deliver(probe, topics.ROTOR_SPEEDS, sim.esc_telemetry(), 1)
        sent = {topics.IMU: 1, topics.ROTOR_SPEEDS: 1}

        def publish_samples():
            probe.publish(topics.IMU, sim.imu())
            probe.publish(topics.ROTOR_SPEEDS, sim.esc_telemetry())
            sent[topics.IMU] += 1
            sent[topics.ROTOR_SPEEDS] += 1

        while sim.t < STREAM_END - 1e-9:
            t = sim.t
            if t > LEAD:                                   # pace on the heartbeat stamp
                try:
                    probe.wait_for(topics.FAULT, lambda s, t=t: s.t >= t - LEAD - 1e-9,
                                   timeout=10.0)
                except TimeoutError as exc:
                    raise AssertionError(f'{topics.FAULT}: no heartbeat within '
                                         f'{LEAD} s of t = {t:.3f} s: {exc}') from None
            probe.publish(topics.ROTOR_COMMAND, signals.RotorSpeeds(stamp(t), hover))
            for _ in range(2):
                sim.step(hover)
                publish_samples()
        probe.publish(topics.ROTOR_COMMAND, signals.RotorSpeeds(stamp(sim.t), hover))

        declared = expect(probe, topics.FAULT, lambda s: s.fault, timeout=10.0,
                          what=f'{topics.FAULT}: no declaration')
        assert declared.failed_rotors == (4,), f'{topics.FAULT}: {declared}'
        assert FAILURE_TIME <= declared.detected_at <= FAILURE_TIME + 0.03, \
            f'{topics.FAULT}: detected_at {declared.detected_at} s, failure at {FAILURE_TIME} s'
        statuses = probe.messages(topics.FAULT)
        early = [s for s in statuses if s.t < FAILURE_TIME]
        assert early and max(s.t for s in early) >= FAILURE_TIME - DETECTOR_HEARTBEAT - 1e-9, \
            f'{topics.FAULT}: no heartbeat shortly before the failure: {early[-1:]}'
        assert not any(s.fault for s in early), \
            f'{topics.FAULT}: fault reported before {FAILURE_TIME} s: ' \
            f'{[s for s in early if s.fault][:1]}'
        assert all(s.detected_at >= FAILURE_TIME for s in statuses if s.fault), \
            f'{topics.FAULT}: a declaration dated before the failure'
        assert not any(s.imu_fault for s in statuses), f'{topics.FAULT}: IMU distrusted'
        for name, count in sent.items():      # nothing dropped on the best-effort topics
            diagnostics_count(probe, name, count)
        assert group.poll() == [], tail(group, topics.DETECTOR)


def test_a_detector_started_under_a_latched_trim_declares_from_it_before_any_sample():
    """A (re)started detector whose latched trim (rotor 4, from the controller) arrives after
    its first sensor samples, as over DDS each subscription matches in its own time: the
    samples are held until the trim is in, so its first status already names rotor 4 at the
    trim's time (mode resumed), never a healthy vehicle, and it declares nothing else."""
    vehicle = load_vehicle()
    state, _, _ = initial_state(Scenario(start=(0.0, 0.0, 10.0)), vehicle)
    sim = Simulator(vehicle, load_sim_config(), state)
    sim.schedule_failure((4,), 0.0)
    speeds = np.array(solve_relaxed_hover(vehicle, (4,), 0.0).rotor_speeds)
    # no publisher of the trim until the probe's: only the trim may end the hold here
    with running(topics.DETECTOR, dict(NO_SIM_TIME, latched_wait=120.0)) as (group, probe):
        probe.subscribe(DIAGNOSTICS, DiagnosticArray)
        probe.subscribe(topics.FAULT)
        for name in (topics.ROTOR_COMMAND, topics.IMU, topics.ROTOR_SPEEDS):
            probe.wait_for_subscribers(name, timeout=START_TIMEOUT)
        probe.publish(topics.ROTOR_COMMAND, signals.RotorSpeeds(stamp(sim.t), speeds))
        deliver(probe, topics.IMU, sim.imu(), 1)                     # best effort: until in
        for _ in range(50):                                          # 0.1 s of samples
            for _ in range(2):
                sim.step(speeds)
                probe.publish(topics.IMU, sim.imu())
                probe.publish(topics.ROTOR_SPEEDS, sim.esc_telemetry())
            probe.publish(topics.ROTOR_COMMAND, signals.RotorSpeeds(stamp(sim.t), speeds))
        assert not probe.messages(topics.FAULT), f'{topics.FAULT}: published before the trim'
        probe.publish(topics.TRIM, relaxed_hover_trim(vehicle, 0.5))      # latched
        expect(probe, topics.FAULT, lambda s: s.t >= 0.05, timeout=10.0,
               what=f'{topics.FAULT}: no heartbeat from the samples')
        statuses = probe.messages(topics.FAULT)
        assert all(s.failed_rotors == (4,) and s.detected_at == stamp(0.5) for s in statuses), \
            f'{topics.FAULT}: {[s for s in statuses if s.failed_rotors != (4,)][:1]}'
        assert statuses[0].confidence == 1.0, statuses[0]
        assert group.poll() == [], tail(group, topics.DETECTOR)


# -- trim_controller -------------------------------------------------------------------------
TICK_NS = 2_000_000          # the controller's 2 ms period [ns]


def test_trim_controller_commands_on_each_tick_and_switches_to_the_relaxed_hover():
    vehicle = load_vehicle()
    hover = np.array(nominal_hover_speeds(vehicle))
    pos = (0.0, 0.0, 10.0)
    with running(topics.CONTROLLER, NO_SIM_TIME) as (group, probe):
        probe.subscribe(topics.ROTOR_COMMAND)
        probe.subscribe(topics.TRIM)
        probe.wait_for_subscribers(topics.ODOM, timeout=CONTROLLER_TIMEOUT)
        probe.wait_for_subscribers(topics.SETPOINT)
        probe.wait_for_subscribers(topics.FAULT)
        probe.wait_for_publishers(topics.ROTOR_COMMAND)    # volatile: match before the first
        probe.publish(topics.SETPOINT, signals.Setpoint(0.0, np.array(pos), np.zeros(3)))

        def tick(k):
            t = k * TICK_NS / 1e9
            return exchange(probe, topics.ODOM, hover_odometry(t, pos), topics.ROTOR_COMMAND,
                            lambda s, t=t: s.t == t, timeout=CONTROLLER_TIMEOUT if k == 0
                            else 5.0)

        nominal = [tick(k) for k in range(10)]
        probe.publish(topics.ODOM, hover_odometry(0.019, pos))        # between two ticks
        nominal.append(tick(10))
        stamps = [s.t for s in probe.messages(topics.ROTOR_COMMAND)]
        assert stamps == [k * TICK_NS / 1e9 for k in range(11)], \
            f'{topics.ROTOR_COMMAND}: stamps {stamps} are not one per 2 ms tick'
        for cmd in nominal:
            assert np.all(np.isfinite(cmd.speeds)) and cmd.speeds.shape == (4,), \
                f'{topics.ROTOR_COMMAND}: {cmd}'
            assert np.array_equal(np.sign(cmd.speeds), [-1, 1, -1, 1]), \
                f'{topics.ROTOR_COMMAND}: spin signs of {cmd.speeds}'
            np.testing.assert_allclose(cmd.speeds, hover, rtol=0.05,
                                       err_msg=f'{topics.ROTOR_COMMAND}: not near hover')

        at = nominal[-1].t                    # declared at the last odometry's stamp
        probe.publish(topics.FAULT, signals.FaultStatus(at, (4,), 0.99, at, at))
        trim = expect(probe, topics.TRIM, timeout=10.0,
                      what=f'{topics.TRIM}: no trim after the declaration')
        assert trim.failed_rotors == (4,) and trim.feasible, f'{topics.TRIM}: {trim}'
        assert trim.t == at, f'{topics.TRIM}: stamp {trim.t}, declared at {at}'
        assert abs(trim.yaw_rate - (-95.0)) < 2.0, f'{topics.TRIM}: yaw rate {trim.yaw_rate}'
        assert abs(trim.power - 45.0) < 2.0, f'{topics.TRIM}: power {trim.power}'
        assert trim.rotor_speeds[3] == 0.0, f'{topics.TRIM}: rotor 4 of {trim.rotor_speeds}'
        switched = probe.wait_for(topics.ROTOR_COMMAND,
                                  lambda s: s.t == at and s.speeds[3] == 0.0, timeout=10.0)
        later = [tick(k) for k in range(11, 16)]
        for cmd in [switched] + later:
            assert np.all(np.isfinite(cmd.speeds)) and cmd.speeds[3] == 0.0, \
                f'{topics.ROTOR_COMMAND}: rotor 4 not stopped after the declaration: {cmd}'
        assert group.poll() == [], tail(group, topics.CONTROLLER)


# -- landing_spot_selector -------------------------------------------------------------------

def test_landing_spot_selector_answers_requests_as_the_core_does():
    vehicle = load_vehicle()
    obstacle_map = load_map(SINGLE_BOX)
    cfg = load_landing_config()
    site = LandingSiteMap.from_map(obstacle_map, cfg.resolution)
    trim = relaxed_hover_trim(vehicle, 1.0)
    start = np.array([10.0, 10.0, 20.0])
    battery = signals.BatterySample(0.5, 500.0, 20000.0, 11.1)
    # the energy the node reads back: BatteryState's charge and voltage are float32 on the wire
    msg = convert.battery_to_msg(battery)
    energy = float(np.float32(msg.charge)) * 3600.0 * float(np.float32(msg.voltage))
    horizon = energy_horizon(trim.power, start[2] - site.ground_z, energy, cfg.energy_reserve,
                             cfg.cruise_speed, cfg.descent_speed)
    expected = site.select(start, horizon=horizon, a=cfg.a, b=cfg.b,
                           min_clearance=cfg.min_clearance)
    unlimited = site.select(start, a=cfg.a, b=cfg.b, min_clearance=cfg.min_clearance)
    assert not np.allclose(expected.spot_w, unlimited.spot_w)   # the battery matters here
    params = dict(NO_SIM_TIME, map_file=SINGLE_BOX)
    with running(topics.SELECTOR, params) as (group, probe):
        probe.subscribe(DIAGNOSTICS, DiagnosticArray)
        probe.wait_for_subscribers(topics.PLAN_REQUEST, timeout=START_TIMEOUT)
        probe.wait_for_subscribers(topics.TRIM)
        probe.wait_for_subscribers(topics.BATTERY)
        # latched: published at start-up, before this subscription
        obstacles = probe.wait_for(topics.OBSTACLES, raw=True)
        gvd = probe.wait_for(topics.GVD, raw=True)
        cubes = [m for m in obstacles.markers if m.action == m.ADD]
        assert len(cubes) == 1 and obstacles.markers[0].action == obstacles.markers[0].DELETEALL, \
            f'{topics.OBSTACLES}: {obstacles.markers}'
        cube = cubes[0]
        assert cube.header.frame_id == 'map', f'{topics.OBSTACLES}: frame {cube.header.frame_id}'
        assert (cube.pose.position.x, cube.pose.position.y, cube.pose.position.z) == \
            (50.0, 50.0, 15.0) and (cube.scale.x, cube.scale.y, cube.scale.z) == \
            (20.0, 20.0, 30.0), f'{topics.OBSTACLES}: {cube}'
        want = convert.gvd_to_msg(site)
        assert gvd.header.frame_id == 'map', f'{topics.GVD}: frame {gvd.header.frame_id}'
        assert (gvd.info.width, gvd.info.height, gvd.info.resolution) == \
            (want.info.width, want.info.height, want.info.resolution), f'{topics.GVD}: {gvd.info}'
        assert list(gvd.data) == list(want.data), f'{topics.GVD}: cells differ from the core'
        assert {0, 50, 100} == set(gvd.data), f'{topics.GVD}: values {set(gvd.data)}'

        deliver(probe, topics.BATTERY, battery, 1)
        probe.publish(topics.TRIM, trim)
        request = signals.PlanRequest(stamp(2.0), start)
        probe.publish(topics.PLAN_REQUEST, request)
        spot = expect(probe, topics.LANDING_SPOT, lambda s: s.request_t == request.t, timeout=15.0,
                      what=f'{topics.LANDING_SPOT}: no answer')
        assert spot.spot_w[2] == 0.0, f'{topics.LANDING_SPOT}: z = {spot.spot_w[2]}'
        np.testing.assert_allclose(spot.spot_w, expected.spot_w, atol=1e-9,
                                   err_msg=f'{topics.LANDING_SPOT}: not the core\'s spot')
        ok = probe.wait_for(topics.STATUS, lambda s: s.request_t == request.t, timeout=10.0)
        assert (ok.source, ok.level, ok.code) == (topics.SELECTOR, signals.OK, 'ok'), \
            f'{topics.STATUS}: {ok}'
        assert math.isclose(float(ok.values['horizon']), horizon, rel_tol=1e-9), \
            f'{topics.STATUS}: horizon {ok.values["horizon"]}, expected {horizon}'

        deliver(probe, topics.BATTERY, signals.BatterySample(3.0, 100.0, 20000.0, 11.1), 2)
        second = signals.PlanRequest(stamp(3.5), start)
        probe.publish(topics.PLAN_REQUEST, second)
        refused = expect(probe, topics.STATUS, lambda s: s.request_t == second.t, timeout=15.0,
                         what=f'{topics.STATUS}: no answer to the second request')
        assert (refused.source, refused.level, refused.code) == \
            (topics.SELECTOR, signals.ERROR, 'insufficient_energy'), f'{topics.STATUS}: {refused}'
        assert group.poll() == [], tail(group, topics.SELECTOR)


# -- rrt_planner -----------------------------------------------------------------------------

def test_rrt_planner_paths_miss_the_obstacles():
    obstacle_map = load_map(SINGLE_BOX)
    params = dict(NO_SIM_TIME, map_file=SINGLE_BOX)
    start, goal = np.array([20.0, 50.0, 20.0]), np.array([80.0, 50.0, 0.0])
    lo, hi = obstacle_map.box_min, obstacle_map.box_max
    assert segment_hits_box(start, goal, lo[0], hi[0])      # the straight line would not do
    with running(topics.PLANNER, params) as (group, probe):
        probe.wait_for_subscribers(topics.PLAN_REQUEST, timeout=START_TIMEOUT)
        probe.wait_for_subscribers(topics.LANDING_SPOT)
        request = signals.PlanRequest(stamp(2.0), start)
        probe.publish(topics.PLAN_REQUEST, request)
        probe.publish(topics.LANDING_SPOT,
                      signals.LandingSpotSample(request.t, request.t, goal))
        path = expect(probe, topics.PATH, lambda s: s.request_t == request.t, timeout=20.0,
                      what=f'{topics.PATH}: no path')
        points = path.points
        assert len(points) >= 3, f'{topics.PATH}: {points}'
        np.testing.assert_allclose(points[0], start, atol=1e-9,
                                   err_msg=f'{topics.PATH}: does not start at the request')
        np.testing.assert_allclose(points[-1], goal, atol=1e-9,
                                   err_msg=f'{topics.PATH}: does not end at the spot')
        for a, b in zip(points[:-1], points[1:]):
            for box, box_lo, box_hi in zip(obstacle_map.obstacles, lo, hi):
                assert not segment_hits_box(a, b, box_lo, box_hi), \
                    f'{topics.PATH}: segment {a} -> {b} meets obstacle {box.name!r}'
            assert obstacle_map.in_bounds(b), f'{topics.PATH}: {b} outside the map'
        ok = probe.wait_for(topics.STATUS, lambda s: s.request_t == request.t, timeout=10.0)
        assert (ok.source, ok.level, ok.code) == (topics.PLANNER, signals.OK, 'ok'), \
            f'{topics.STATUS}: {ok}'

        inside = signals.PlanRequest(stamp(3.0), np.array([50.0, 50.0, 15.0]))
        probe.publish(topics.PLAN_REQUEST, inside)
        probe.publish(topics.LANDING_SPOT, signals.LandingSpotSample(inside.t, inside.t, goal))
        refused = expect(probe, topics.STATUS, lambda s: s.request_t == inside.t, timeout=20.0,
                         what=f'{topics.STATUS}: no answer to a start in the box')
        assert (refused.source, refused.level, refused.code) == \
            (topics.PLANNER, signals.ERROR, PlanCode.START_IN_OBSTACLE.value), \
            f'{topics.STATUS}: {refused}'
        assert group.poll() == [], tail(group, topics.PLANNER)


# -- emergency_guidance ----------------------------------------------------------------------

def test_emergency_guidance_holds_stabilizes_and_follows_the_path():
    vehicle = load_vehicle()
    hold = np.array([10.0, 10.0, 20.0])
    here = np.array([10.3, 9.8, 19.9])          # odometry: not where the setpoint holds
    path_points = np.array([here, [23.4, 23.4, 10.0], [23.4, 23.4, 0.0]])
    params = dict(NO_SIM_TIME, map_file=SINGLE_BOX, hold_position=hold.tolist())
    with running(topics.GUIDANCE, params) as (group, probe):
        probe.subscribe(DIAGNOSTICS, DiagnosticArray)
        probe.subscribe(topics.STATE)
        probe.subscribe(topics.PLAN_REQUEST)
        probe.wait_for_subscribers(topics.ODOM, timeout=START_TIMEOUT)
        probe.wait_for_publishers(topics.SETPOINT)         # volatile: match before the first
        for name in (topics.FAULT, topics.TRIM, topics.PATH):
            probe.wait_for_subscribers(name)
        assert probe.wait_for(topics.STATE).phase == 'hold', f'{topics.STATE}: not hold'

        def odom(t, yaw_rate=0.0):
            t = stamp(t)
            return exchange(probe, topics.ODOM, hover_odometry(t, here, yaw_rate),
                            topics.SETPOINT, lambda s: s.t == t)

        for k in range(5):
            sp = odom(1.0 + 0.01 * k)
            np.testing.assert_array_equal(sp.pos_w, hold, err_msg=f'{topics.SETPOINT}: '
                                          'not the hold position')
            np.testing.assert_array_equal(sp.vel_w, np.zeros(3), err_msg=topics.SETPOINT)

        at = stamp(1.05)
        probe.publish(topics.FAULT, signals.FaultStatus(at, (4,), 0.99, at, at))
        request = expect(probe, topics.PLAN_REQUEST, timeout=10.0,
                         what=f'{topics.PLAN_REQUEST}: none after the fault')
        assert request.t == at, f'{topics.PLAN_REQUEST}: stamp {request.t}, declared at {at}'
        np.testing.assert_allclose(request.start_w, here, atol=1e-12,
                                   err_msg=f'{topics.PLAN_REQUEST}: not from the odometry')
        probe.wait_for(topics.STATE, lambda s: s.phase == 'stabilize', timeout=10.0)

        trim = relaxed_hover_trim(vehicle, at)
        probe.publish(topics.TRIM, trim)
        probe.publish(topics.PATH, signals.PathSample(request.t, request.t, path_points))
        diagnostics_count(probe, topics.TRIM, 1)
        diagnostics_count(probe, topics.PATH, 1)
        spin = trim.yaw_rate                      # the body spins at the trim's rate
        hold_min = 3.0
        t = at
        while t < at + hold_min - 0.1:            # stabilising: still holding
            t = round(t + 0.1, 9)
            sp = odom(t, spin)
            np.testing.assert_array_equal(sp.pos_w, hold, err_msg=f'{topics.SETPOINT}: left '
                                          f'the hold position at t = {t} before hold_min')
        assert [s.phase for s in probe.messages(topics.STATE)][-1] == 'stabilize', \
            f'{topics.STATE}: {probe.messages(topics.STATE)}'
        t_follow = round(at + hold_min + 0.05, 9)
        odom(t_follow, spin)
        expect(probe, topics.STATE, lambda s: s.phase == 'follow', timeout=10.0,
               what=f'{topics.STATE}: no follow after hold_min')
        along = path_points[1] - path_points[0]
        along /= np.linalg.norm(along)
        progress = []
        for dt in (0.5, 1.0, 2.0, 3.0, 4.0):
            sp = odom(t_follow + dt, spin)
            offset = sp.pos_w - here
            s = float(offset @ along)
            assert np.linalg.norm(offset - s * along) < 1e-6, \
                f'{topics.SETPOINT}: {sp.pos_w} is off the path'
            assert np.linalg.norm(sp.vel_w) > 0.0 and \
                np.linalg.norm(np.cross(sp.vel_w, along)) < 1e-6, \
                f'{topics.SETPOINT}: velocity {sp.vel_w} not along the path'
            progress.append(s)
        assert all(b > a for a, b in zip(progress, progress[1:])) and progress[0] > 0.0 \
            and progress[-1] > 1.0, f'{topics.SETPOINT}: not moving along the path: {progress}'
        assert group.poll() == [], tail(group, topics.GUIDANCE)


# -- simulator -------------------------------------------------------------------------------

def test_simulator_lockstep_hovers_and_waits_for_commands():
    vehicle = load_vehicle()
    hover = np.array(nominal_hover_speeds(vehicle))
    params = {'mode': 'lockstep', 'max_detector_lag': 0.0, 'stall_timeout': 60.0}
    with running(topics.SIMULATOR, params, probes=2) as (group, probe, second):
        answering = {'on': True, 'answered': 0}
        resent = {}

        def controller(topic, sample, _wall):     # on the probe's executor thread
            resent[sample.t] = resent.get(sample.t, 0) + 1
            if answering['on']:
                probe.publish(topics.ROTOR_COMMAND, signals.RotorSpeeds(sample.t, hover))
                answering['answered'] += 1

        for name in (topics.CLOCK, topics.IMU, topics.ROTOR_SPEEDS, topics.BATTERY):
            probe.subscribe(name)
        probe.subscribe(topics.ODOM, callback=controller)
        second.subscribe(topics.ODOM)                 # the guidance's odometry subscription
        second.subscribe(topics.ROTOR_SPEEDS)         # the controller's ESC telemetry
        probe.wait_for_subscribers(topics.ROTOR_COMMAND, timeout=START_TIMEOUT)

        expect(probe, topics.ODOM, lambda s: s.t >= 0.5, timeout=30.0,
               what=f'{topics.ODOM}: the simulator did not reach 0.5 s')
        odometry = [s for s in probe.messages(topics.ODOM) if s.t <= 0.5]
        z = np.array([s.pos_w[2] for s in odometry])
        assert len(odometry) >= 200 and np.all(np.abs(z - 10.0) < 0.1), \
            f'{topics.ODOM}: height {z.min():.3f}..{z.max():.3f} m over 0.5 s'
        raw = probe.messages(topics.ODOM, raw=True)[0]
        assert (raw.header.frame_id, raw.child_frame_id) == ('map', 'base_link'), \
            f'{topics.ODOM}: frames {raw.header.frame_id!r} / {raw.child_frame_id!r}'
        accel = np.array([s.accel_b for s in probe.messages(topics.IMU)])
        assert len(accel) >= 200 and abs(accel[:, 2].mean() - 9.81) < 0.2 and \
            np.all(np.abs(accel[:, :2].mean(axis=0)) < 0.3), \
            f'{topics.IMU}: mean specific force {accel.mean(axis=0)} at hover (REP-145: +g)'
        assert probe.messages(topics.ROTOR_SPEEDS), f'{topics.ROTOR_SPEEDS}: nothing'
        battery = probe.wait_for(topics.BATTERY)
        assert 0.0 < battery.energy <= battery.capacity, f'{topics.BATTERY}: {battery}'
        clock = probe.wait_for(topics.CLOCK, lambda c: c >= 0.4, timeout=10.0)
        assert clock <= max(s.t for s in probe.messages(topics.ODOM)) + 1e-9, \
            f'{topics.CLOCK}: {clock} ahead of the odometry'

        answering['on'] = False                       # the controller stops answering
        stopped = max(s.t for s in probe.messages(topics.ODOM))
        try:                                          # the simulator re-sends one sample
            held = probe.wait_for(topics.ODOM, lambda s: s.t >= stopped and resent[s.t] >= 3,
                                  timeout=10.0)
        except TimeoutError as exc:
            raise AssertionError(f'{topics.ODOM}: no re-sent sample while waiting for a '
                                 f'command: {exc}') from None
        newest = max(s.t for s in probe.messages(topics.ODOM))
        assert newest == held.t, f'{topics.ODOM}: time went on to {newest} without a ' \
                                 f'command for {held.t}'
        assert max(probe.messages(topics.CLOCK)) <= held.t + 1e-9, \
            f'{topics.CLOCK}: advanced past {held.t} s without a command'

        answering['on'] = True                        # answer again: time resumes
        try:
            probe.wait_for(topics.CLOCK, lambda c: c >= held.t + 0.1, timeout=30.0)
        except TimeoutError as exc:
            raise AssertionError(f'{topics.CLOCK}: did not resume after the commands came '
                                 f'back: {exc}') from None
        assert second.messages(topics.ODOM), f'{topics.ODOM}: the second subscriber got nothing'
        assert group.poll() == [], tail(group, topics.SIMULATOR)


# -- a bad parameter ---------------------------------------------------------------------------

@pytest.mark.parametrize('node, params, message', [
    (topics.SIMULATOR, {'failure_time': 'abc'},
     "parameter 'failure_time': expected a number like 2.0, got 'abc'"),
    (topics.PLANNER, dict(NO_SIM_TIME, margn=5.0),
     "unknown parameter(s) 'margn' (did you mean 'margin'?)"),
    (topics.SIMULATOR, {'control_period': 5.0},
     "parameter 'control_period': must be in [0.0001, 0.1] s, got 5.0"),
    (topics.GUIDANCE, dict(NO_SIM_TIME, answer_timeout=-1.0), 'answer_timeout'),
    (topics.DETECTOR, dict(NO_SIM_TIME, max_stamp_lead=-1.0),
     "parameter 'max_stamp_lead': must be in [0, 3600] s, got -1.0"),
])
def test_a_bad_parameter_exits_2_with_one_line_naming_it(node, params, message):
    domain_id, lock = reserve_domain_id()
    with lock, ProcessGroup(domain_id, output=io.StringIO()) as group:
        group.start(node, python_node_argv(f'quad_emergency.ros.nodes.{node}', node, params),
                    cwd=ROOT)
        code = group.wait(node, timeout=START_TIMEOUT)
        lines = group.output(node)
    assert code == 2, f'{node}: exit code {code}: {lines}'
    assert len(lines) == 1 and lines[0].startswith(f'{node}: configuration error: '), lines
    assert message in lines[0], lines
