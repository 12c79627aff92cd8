"""The emergency landing: guidance unit checks and one whole closed-loop mission."""

import numpy as np
import pytest

from quad_emergency.core.maps import load_map
from quad_emergency.core.mission import (GuidanceComponent, MissionConfig, MissionConfigError,
                                         TimedPath, mission_config_from_mapping, run_mission)
from quad_emergency.core.signals import (ERROR, ComponentStatus, FaultStatus, OdometrySample,
                                         PathSample, TrimStatus)
from quad_emergency.core.topics import (FAULT, ODOM, PATH, PLAN_REQUEST, SETPOINT, STATE,
                                        STATUS, TRIM)
from quad_emergency.core.vehicle import _find_data_file


def _odom(t, pos, r=0.0):
    return OdometrySample(t, np.asarray(pos, float), np.zeros(3), np.array([1.0, 0, 0, 0]),
                          np.array([0.0, 0.0, r]))


def test_timed_path_respects_speeds_and_acceleration():
    pts = [(0, 0, 100), (100, 0, 100), (100, 0, 10), (100, 0, 0)]
    path = TimedPath.from_path(pts, t0=5.0, cruise_speed=5.0, descent_speed=3.0,
                               last_leg_speed=0.5, acceleration=0.5)
    t = np.arange(5.0, 5.0 + path.duration, 0.05)
    pos, vel = zip(*(path.sample(tk) for tk in t))
    pos, vel = np.array(pos), np.array(vel)
    speed = np.linalg.norm(vel, axis=1)
    assert speed[0] < 0.5 and speed.max() <= 5.0 + 1e-9           # starts from hover
    level = pos[:, 2] > 100 - 1e-9
    assert speed[level].max() == pytest.approx(5.0, rel=1e-3)      # reaches cruise
    sinking = (pos[:, 2] < 95) & (pos[:, 2] > 15)
    assert np.all(-vel[sinking, 2] <= 3.0 + 1e-9)                  # descent-rate cap
    assert np.all(speed[pos[:, 2] < 9.99] <= 0.5 + 1e-9)           # last leg
    accel = np.abs(np.diff(speed)) / 0.05
    assert accel.max() <= 0.5 * 1.05 + 1e-9                        # sampled, so 5 % slack
    # the 90 deg corner at (100, 0, 100) is taken at (1 + cos 90 deg) / 2 * 5 = 2.5 m/s at most
    corner = np.argmin(np.linalg.norm(pos - [100, 0, 100], axis=1))
    assert speed[corner] <= 2.5 + 0.1
    assert path.sample(0.0)[0] == pytest.approx(pts[0])
    assert path.sample(1e4)[0] == pytest.approx(pts[-1])
    assert path.sample(1e4)[1] == pytest.approx([0, 0, 0])
    # at least as long as flying each segment at its cap
    assert path.duration > 100 / 5 + 90 / 3 + 10 / 0.5


def test_timed_path_samples_are_the_constant_acceleration_pieces():
    """TimedPath.sample (the compiled kernels.path.sample) against the piece's closed form."""
    pts = [(0, 0, 30), (40, 10, 30), (40, 10, 5), (42, 11, 0)]
    path = TimedPath.from_path(pts, t0=2.0, cruise_speed=6.0, descent_speed=2.0,
                               last_leg_speed=0.5, acceleration=0.8)
    for t in np.linspace(2.0 - 1.0, 2.0 + path.duration + 1.0, 777):
        pos, vel = path.sample(t)
        tau = t - path.t0
        if tau <= 0.0 or tau >= path.times[-1]:
            k = 0 if tau <= 0.0 else -1
            np.testing.assert_array_equal(pos, path.points[k])
            np.testing.assert_array_equal(vel, np.zeros(3))
            continue
        i = int(np.searchsorted(path.times, tau, side='right')) - 1
        a, b = path.points[i], path.points[i + 1]
        v0, v1 = path.speeds[i], path.speeds[i + 1]
        acc = (v1 - v0) / (path.times[i + 1] - path.times[i])
        dt = tau - path.times[i]
        u = (b - a) / np.linalg.norm(b - a)
        np.testing.assert_allclose(pos, a + (v0 * dt + 0.5 * acc * dt * dt) * u, rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(vel, (v0 + acc * dt) * u, rtol=0, atol=1e-12)


def _trim(r_bar=-95.0):
    return TrimStatus(1.0, (4,), True, r_bar, 45.0, np.array([0.0, 0.0, 1.0]), np.zeros(4))


def test_guidance_requests_at_once_then_flies_after_spin_up():
    city = load_map(_find_data_file('maps', 'single_box.yaml'))
    g = GuidanceComponent((50.0, 50.0, 45.0), city, MissionConfig())
    out = dict(g.handle(ODOM, _odom(0.0, (50, 50, 45)), 0.0))
    assert out[SETPOINT].pos_w == pytest.approx([50, 50, 45]) and g.phase == 'hold'
    out = dict(g.handle(FAULT, FaultStatus(1.0, (4,), 1.0, 1.0), 1.0))
    assert g.phase == 'stabilize' and out[STATE].phase == 'stabilize'
    assert out[PLAN_REQUEST].t == 1.0 and out[PLAN_REQUEST].start_w == pytest.approx([50, 50, 45])
    g.handle(TRIM, _trim(), 1.0)
    path = np.array([[50, 50, 45], [80, 80, 20], [80, 80, 0]], dtype=float)
    assert g.handle(PATH, PathSample(1.2, 0.5, path), 1.2) == []       # another request's
    g.handle(PATH, PathSample(1.2, 1.0, path), 1.2)
    g.handle(ODOM, _odom(3.0, (50, 50, 44.9), r=-90.0), 3.0)           # hold_min not reached
    assert g.phase == 'stabilize'
    g.handle(ODOM, _odom(4.5, (50, 50, 44.9), r=-30.0), 4.5)           # still spinning up
    assert g.phase == 'stabilize'
    out = dict(g.handle(ODOM, _odom(4.6, (50, 50, 44.9), r=-90.0), 4.6))
    assert g.phase == 'follow' and out[STATE].phase == 'follow'
    assert g.path.points[0] == pytest.approx([50, 50, 44.9])          # from where it is
    assert g.path.points[-1] == pytest.approx([80, 80, 0])
    assert g.report()['altitude_loss_before_planning'] == pytest.approx(0.1)


def test_guidance_wants_every_odometry_until_it_flies_then_only_ticks_and_the_path_end():
    """Component.wants: all of HOLD and STABILIZE; in FOLLOW the setpoint ticks (100 Hz) and
    the end of the flight plan, which switches to TOUCHDOWN; the bus then skips the rest."""
    city = load_map(_find_data_file('maps', 'single_box.yaml'))
    g = GuidanceComponent((50.0, 50.0, 45.0), city, MissionConfig())
    assert g.wants(ODOM, 0.0) and ODOM in g.filtered_inputs
    g.handle(ODOM, _odom(0.0, (50, 50, 45)), 0.0)
    assert g.wants(ODOM, 0.002)                                        # HOLD: every sample
    g.handle(FAULT, FaultStatus(1.0, (4,), 1.0, 1.0), 1.0)
    g.handle(TRIM, _trim(), 1.0)
    g.handle(PATH, PathSample(1.2, 1.0, np.array([[50, 50, 45], [52, 52, 44]], float)), 1.2)
    assert g.wants(ODOM, 1.002)                                        # STABILIZE: every one
    g.handle(ODOM, _odom(4.6, (50, 50, 44.9), r=-90.0), 4.6)
    assert g.phase == 'follow'
    tick = g.next_setpoint
    assert tick == pytest.approx(4.61)
    assert not g.wants(ODOM, 4.602) and not g.wants(ODOM, tick - 0.002)
    assert g.wants(ODOM, tick)
    end = g.path.t0 + g.path.duration
    g.next_setpoint = end + 0.008                                      # a tick after the end
    assert not g.wants(ODOM, end - 0.002) and g.wants(ODOM, end)
    g.handle(ODOM, _odom(end, (52, 52, 44)), end)
    assert g.phase == 'touchdown'


def _declared(g, at=(50, 50, 40)):
    g.handle(ODOM, _odom(0.0, at), 0.0)
    g.handle(FAULT, FaultStatus(1.0, (4,), 1.0, 1.0), 1.0)
    g.handle(TRIM, _trim(), 1.0)


@pytest.mark.parametrize('start, phase', [((50, 50, 40), 'safe_hold'),     # over the roof
                                          ((20, 20, 40), 'descend'),       # open ground
                                          ((37.5, 50, 40), 'safe_hold')])  # beside the wall
def test_a_refused_request_descends_only_where_the_column_is_free(start, phase):
    city = load_map(_find_data_file('maps', 'single_box.yaml'))
    g = GuidanceComponent(start, city, MissionConfig(descent_margin=3.0))
    _declared(g, start)
    g.handle(STATUS, ComponentStatus(1.1, 'rrt_planner', ERROR, 'timeout', 'no path'), 1.1)
    g.handle(STATUS, ComponentStatus(1.1, 'rrt_planner', ERROR, 'timeout', 'no path', 1.0), 1.1)
    assert g.failure.code == 'timeout'
    g.handle(ODOM, _odom(4.6, start, r=-90.0), 4.6)
    assert g.phase == phase, g.events
    sp = dict(g.handle(ODOM, _odom(9.0, start, r=-90.0), 9.0))[SETPOINT]
    if phase == 'safe_hold':
        assert sp.pos_w == pytest.approx(start) and 'safe state' in g.events[-1][2]
    else:
        assert sp.pos_w[2] < start[2] - 1.0 and sp.pos_w[:2] == pytest.approx(start[:2])


def test_no_answer_in_time_falls_back():
    city = load_map(_find_data_file('maps', 'single_box.yaml'))
    g = GuidanceComponent((20, 20, 40), city, MissionConfig(answer_timeout=6.0))
    _declared(g, (20, 20, 40))
    g.handle(ODOM, _odom(6.9, (20, 20, 40), r=-90.0), 6.9)
    assert g.phase == 'stabilize'                        # ready, but the planner may answer
    g.handle(ODOM, _odom(7.0, (20, 20, 40), r=-90.0), 7.0)
    assert g.phase == 'descend' and 'no path within 6 s' in g.events[-1][2]


def test_mission_config_errors():
    with pytest.raises(MissionConfigError, match='unknown key'):
        mission_config_from_mapping({'hold_minn': 3.0})
    with pytest.raises(MissionConfigError, match='hold_max'):
        mission_config_from_mapping({'hold_min': 5.0, 'hold_max': 2.0})
    with pytest.raises(MissionConfigError, match='planner'):
        mission_config_from_mapping({'planner': 'astar'})
    with pytest.raises(MissionConfigError, match='touchdown_speed: must be > 0'):
        mission_config_from_mapping({'touchdown_speed': 0.0})


def test_whole_mission_lands_on_the_spot(vehicle):
    result, mission = run_mission(_find_data_file('maps', 'single_box.yaml'),
                                  start_w=(50.0, 50.0, 45.0), failure_time=1.0,
                                  duration=120.0, vehicle=vehicle, noise=True, seed=3)
    s = result.summary
    assert s['outcome'] == 'landed', (s, mission.guidance.events)
    assert s['isolated_rotor'] == 4 and s['fault_detected_at'] - s['fault_injected_at'] < 0.03
    spot = np.array(s['mission']['landing_spot'])
    assert np.linalg.norm(np.array(s['final_position'][:2]) - spot[:2]) < 1.0
    assert s['touchdown_speed'] <= 1.0
    assert s['mission']['min_obstacle_clearance'] > 5.0
    assert s['mission']['altitude_loss_before_planning'] < 0.5
    assert s['peak_tilt'] < 30.0
    # the relaxed hover spins beyond the +-2000 deg/s gyro: clipped spans, not dropouts
    det = next(c.detector for c in result.bus.components if hasattr(c, 'detector'))
    assert det.gaps == 0 and det.clipped_spans >= 1
