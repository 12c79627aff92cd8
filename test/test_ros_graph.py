"""The whole node graph through DDS: it lands where the in-process mission lands.

The launcher starts the six nodes as processes (lockstep), records the flight from the topics
with the same FlightRecorder the in-process runner uses, and stops every node at touchdown.
"""

import numpy as np
import pytest

from quad_emergency.core.mission import run_mission
from quad_emergency.core.topics import NODES
from quad_emergency.core.vehicle import _find_data_file
from quad_emergency.ros.launcher import LaunchError, LaunchOptions, launch
from quad_emergency.ros.processes import SIGINT_EXIT_CODES

BOX = _find_data_file('maps', 'single_box.yaml')
START = (20.0, 20.0, 30.0)


@pytest.mark.ros
def test_the_graph_lands_on_the_spot_the_in_process_mission_chooses(tmp_path):
    opts = LaunchOptions(map_file=BOX, start=START, failed_rotors=(4,), failure_time=1.0,
                         seed=0, duration=90.0, wall_timeout=600.0, out=str(tmp_path))
    result, report = launch(opts, log=lambda *_: None)
    s = result.summary
    assert s['outcome'] == 'landed', s
    assert s['isolated_rotor'] == 4 and 0.0 < s['fault_detected_at'] - 1.0 < 0.03
    spot, touchdown = np.array(s['landing_spot']), np.array(s['touchdown_position'])
    assert np.linalg.norm(touchdown[:2] - spot[:2]) < 1.0
    assert s['min_obstacle_clearance'] > 5.0 and s['touchdown_speed'] <= 2.0
    assert sorted(s['exit_codes']) == sorted(NODES)
    assert all(code in SIGINT_EXIT_CODES + (130,) for code in s['exit_codes'].values()), \
        s['exit_codes']
    assert s['path'][0] == pytest.approx(list(START), abs=0.5)
    assert s['timing']['fault_to_path_wall_s'] < 5.0
    # the same scenario in one process: the same spot, touchdown within 1 m
    twin, _ = run_mission(BOX, start_w=START, failure_time=1.0, duration=90.0, seed=0)
    t = twin.summary
    assert t['outcome'] == 'landed'
    assert t['mission']['landing_spot'] == pytest.approx(list(spot))
    assert np.linalg.norm(np.array(t['final_position']) - touchdown) < 1.0


@pytest.mark.ros
def test_a_node_that_dies_ends_the_launch_with_its_name_and_code(tmp_path):
    opts = LaunchOptions(map_file=BOX, start=START, failure_time=1.0, duration=30.0,
                         wall_timeout=120.0, out=str(tmp_path),
                         node_params={'rrt_planner': {'no_such_parameter': 1.0}})
    with pytest.raises(LaunchError, match='node rrt_planner exited with code 2'):
        launch(opts, log=lambda *_: None)
