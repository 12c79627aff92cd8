"""The emergency landing: guidance unit checks and one whole closed-loop mission."""

import numpy as np
import pytest

from quad_emergency.core.maps import load_map
from quad_emergency.core.mission import (EmergencyGuidance, MissionConfigError, TimedPath,
                                         mission_config_from_mapping, run_mission)
from quad_emergency.core.signals import OdometrySample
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


def test_guidance_holds_then_plans_after_spin_up(vehicle):
    city = load_map(_find_data_file('maps', 'single_box.yaml'))
    g = EmergencyGuidance(vehicle, city, (50.0, 50.0, 45.0))
    sp, vel = g.setpoint(0.0, _odom(0.0, (50, 50, 45)))
    assert sp == pytest.approx([50, 50, 45]) and g.phase == 'hold'
    g.setpoint(1.0, _odom(1.0, (50, 50, 45)), declared_at=1.0, failed_rotors=(4,))
    assert g.phase == 'stabilize'
    g.setpoint(3.0, _odom(3.0, (50, 50, 44.9), r=-90.0), 1.0, (4,))   # hold_min not reached
    assert g.phase == 'stabilize'
    g.setpoint(4.5, _odom(4.5, (50, 50, 44.9), r=-30.0), 1.0, (4,))   # still spinning up
    assert g.phase == 'stabilize'
    g.setpoint(4.6, _odom(4.6, (50, 50, 44.9), r=-90.0), 1.0, (4,))
    assert g.phase == 'follow' and g.plan.found
    assert g.spot.spot_w[2] == 0.0 and g.path.points[-1] == pytest.approx(g.spot.spot_w)
    assert g.report()['altitude_loss_before_planning'] == pytest.approx(0.1)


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
    result, guidance = run_mission(_find_data_file('maps', 'single_box.yaml'),
                                   start_w=(50.0, 50.0, 45.0), failure_time=1.0,
                                   duration=120.0, vehicle=vehicle, noise=True, seed=3)
    s = result.summary
    assert s['outcome'] == 'landed', (s, guidance.events)
    assert s['isolated_rotor'] == 4 and s['fault_detected_at'] - s['fault_injected_at'] < 0.03
    spot = np.array(s['mission']['landing_spot'])
    assert np.linalg.norm(np.array(s['final_position'][:2]) - spot[:2]) < 1.0
    assert s['touchdown_speed'] <= 1.0
    assert s['mission']['min_obstacle_clearance'] > 5.0
    assert s['mission']['altitude_loss_before_planning'] < 0.5
    assert s['peak_tilt'] < 30.0
