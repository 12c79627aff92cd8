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


def test_timed_path_respects_speeds():
    pts = [(0, 0, 100), (100, 0, 100), (100, 0, 10), (100, 0, 0)]
    path = TimedPath.from_path(pts, t0=5.0, cruise_speed=5.0, descent_speed=3.0,
                               last_leg_speed=0.5)
    # level 100 m at 5 m/s, vertical 90 m at 3 m/s, the last 10 m at 0.5 m/s
    assert path.times == pytest.approx([0.0, 20.0, 50.0, 70.0])
    pos, vel = path.sample(5.0 + 10.0)
    assert pos == pytest.approx([50, 0, 100]) and vel == pytest.approx([5, 0, 0])
    pos, vel = path.sample(5.0 + 35.0)
    assert pos == pytest.approx([100, 0, 55]) and vel == pytest.approx([0, 0, -3])
    assert path.sample(0.0)[0] == pytest.approx(pts[0])
    assert path.sample(1e3)[1] == pytest.approx([0, 0, 0])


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
