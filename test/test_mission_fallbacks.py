"""The emergency landing's fallbacks in closed loop: each ends landed or in the safe hold.

Never a descent into an obstacle: the roof start escapes upwards, a refused or failed request
descends only where the column below is free and otherwise holds the relaxed hover.
"""

from dataclasses import replace

import numpy as np
import pytest

from quad_emergency.core.landing import load_landing_config
from quad_emergency.core.maps import load_map
from quad_emergency.core.mission import load_mission_config, run_mission
from quad_emergency.core.vehicle import _find_data_file

BOX = _find_data_file('maps', 'single_box.yaml')       # box (40..60, 40..60, 0..30)


def _run(start, duration, mission=None, landing=None, map_path=BOX):
    result, m = run_mission(map_path, start_w=start, failure_time=1.0, duration=duration,
                            config=mission, landing_config=landing, noise=True, seed=1)
    return result, m, result.summary


def _raw_clearance(map_path, log):
    return float(load_map(map_path).clearance(log[:, 1:4]).min())


def test_a_start_at_the_roof_margin_climbs_out_and_lands(vehicle):
    # 10 m above the roof: the spin-up sinks the vehicle into the planner's 10 m margin
    result, m, s = _run((50.0, 50.0, 40.0), 120.0)
    assert s['outcome'] == 'landed', m.guidance.events
    plan = m.planner.result
    assert plan.escape is not None and plan.escape[2] > 40.0           # up, not down
    assert plan.path[1] == pytest.approx(plan.escape)
    assert _raw_clearance(BOX, result.log) > 5.0
    spot = s['mission']['landing_spot']
    assert np.linalg.norm(np.array(s['final_position'][:2]) - spot[:2]) < 1.0


def test_no_path_in_the_budget_descends_in_place_over_open_ground():
    mission = replace(load_mission_config(), planner_time=1e-4)         # every query times out
    result, m, s = _run((20.0, 20.0, 30.0), 60.0, mission)
    assert m.guidance.failure.code == 'timeout'
    assert s['outcome'] == 'landed' and m.guidance.phase == 'touchdown'
    assert s['final_position'][:2] == pytest.approx([20.0, 20.0], abs=1.0)
    assert _raw_clearance(BOX, result.log) > 10.0


def test_no_path_over_a_roof_holds_the_relaxed_hover():
    mission = replace(load_mission_config(), planner_time=1e-4)
    result, m, s = _run((50.0, 50.0, 40.0), 15.0, mission)
    assert m.guidance.phase == 'safe_hold', m.guidance.events
    assert s['outcome'] == 'airborne' and s['mission']['phase'] == 'safe_hold'
    assert np.linalg.norm(np.subtract(s['final_position'], (50.0, 50.0, 40.0))) < 1.0
    assert result.log[:, 3].min() > 39.0                # never sank towards the roof
    assert _raw_clearance(BOX, result.log) > 9.0


def test_no_landing_spot_descends_in_place():
    landing = replace(load_landing_config(), min_clearance=1000.0)     # no GVD cell qualifies
    result, m, s = _run((20.0, 20.0, 30.0), 60.0, landing=landing)
    assert m.guidance.failure.source == 'landing_spot_selector'
    assert m.guidance.failure.code == 'no_landing_spot'
    assert s['outcome'] == 'landed'
    assert s['final_position'][:2] == pytest.approx([20.0, 20.0], abs=1.0)


@pytest.mark.slow
def test_paper_city_roof_start_escapes_flies_clear_and_lands():
    # the reported case: 10 m above a roof of paper_city (530, 500, 520), the 60 s and
    # on to the landing
    city = _find_data_file('maps', 'paper_city.yaml')
    result, m, s = _run((530.0, 500.0, 520.0), 600.0, map_path=city)
    assert s['outcome'] == 'landed' and m.guidance.phase == 'touchdown', m.guidance.events
    assert m.planner.result.escape[2] > 520.0                          # up, not onto the roof
    assert _raw_clearance(city, result.log) > 9.0
    assert s['final_position'][2] == pytest.approx(0.0, abs=0.5)        # on the ground
