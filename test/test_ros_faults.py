"""The node graph when a node process dies mid-flight: restart or end, by the failure policy.

Each test flies the launcher on maps/single_box.yaml (lockstep, its own ROS_DOMAIN_ID) and
kills nodes with SIGKILL from the launcher's ``watch`` hook at a chosen message, so the kill
lands at a known point of the mission.
"""

import os
import signal
import time

import numpy as np
import pytest

from quad_emergency.core.topics import (CONTROLLER, DETECTOR, FAULT, GUIDANCE, NODES, PLANNER,
                                        PLAN_REQUEST, SELECTOR, TRIM, TRUTH)
from quad_emergency.core.vehicle import _find_data_file
from quad_emergency.ros.launcher import LaunchError, LaunchOptions, launch
from quad_emergency.ros.processes import SIGINT_EXIT_CODES
from quad_emergency.ros.supervision import RestartLimits

pytestmark = pytest.mark.ros
BOX = _find_data_file('maps', 'single_box.yaml')
START = (20.0, 20.0, 30.0)


class Killer:
    """A launcher watch that SIGKILLs nodes at the first sample matching a condition."""

    def __init__(self, plan):
        self.plan = list(plan)            # [(topic, predicate, (node, ...))]
        self.killed = {}                  # node -> (wall [s], pid)
        self.pids = {}                    # node -> every pid seen
        self.seen = {}                    # topic -> [(wall [s], sample)]

    def __call__(self, topic, sample, wall, group):
        self.seen.setdefault(topic, []).append((wall, sample))
        for name in group.names:
            self.pids.setdefault(name, set()).add(group.pid(name))
        for step in list(self.plan):
            when, predicate, nodes = step
            if topic == when and predicate(sample):
                self.plan.remove(step)
                for node in nodes:
                    self.killed[node] = (time.time(), group.pid(node))
                    os.kill(group.pid(node), signal.SIGKILL)


def fly(killer, **options):
    options = dict(dict(duration=90.0, wall_timeout=900.0), **options)
    opts = LaunchOptions(map_file=BOX, start=START, failed_rotors=(4,), failure_time=1.0,
                         seed=0, **options)
    return launch(opts, log=lambda *_: None, watch=killer)


def test_restartable_nodes_killed_mid_flight_come_back_and_the_vehicle_lands(tmp_path):
    killer = Killer([(FAULT, lambda s: bool(s.failed_rotors), (DETECTOR,)),
                     (PLAN_REQUEST, lambda s: True, (SELECTOR, PLANNER))])
    result, report = fly(killer, out=str(tmp_path))
    s = result.summary
    assert sorted(killer.killed) == sorted((DETECTOR, SELECTOR, PLANNER)), killer.killed
    assert s['outcome'] == 'landed', s
    spot, touchdown = np.array(s['landing_spot']), np.array(s['touchdown_position'])
    assert np.linalg.norm(touchdown[:2] - spot[:2]) < 1.0, (spot, touchdown)
    assert s['min_obstacle_clearance'] > 5.0
    restarts = {e['node']: e for e in report['restarts']}
    assert sorted(restarts) == sorted(killer.killed), report['restarts']
    for node, event in restarts.items():
        assert event['action'] == 'restart' and event['exit_code'] == -signal.SIGKILL, event
        assert 0.0 < event['death_to_output_wall_s'] < 60.0, event     # recovered
        assert event['died_wall'] - killer.killed[node][0] < 5.0, event
    # the restarted detector declared rotor 4 again: restored from the latched trim (every
    # status it published names rotor 4, at the first declaration's time: it held its samples
    # until the trim was in) or, when the kill beat the declaration to the controller (no
    # trim before the restart), detected anew
    restart = restarts[DETECTOR]['restarted_wall']
    first = next(f for _, f in killer.seen[FAULT] if f.failed_rotors)
    after = [f for wall, f in killer.seen[FAULT] if wall > restart]
    declared = [f for f in after if f.failed_rotors]
    assert declared and 4 in declared[0].failed_rotors, after[:3]
    if any(wall < restart for wall, _ in killer.seen.get(TRIM, ())):
        assert all(f.failed_rotors for f in after), \
            f'{FAULT}: the restarted detector published {after[:1]} under a latched trim'
        assert declared[0].detected_at == first.detected_at, (declared[0], first)
    # every node ran to the end; the restarted ones as new processes
    assert sorted(s['exit_codes']) == sorted(NODES)
    assert all(c in SIGINT_EXIT_CODES for c in s['exit_codes'].values()), s['exit_codes']
    for node in killer.killed:
        assert len(killer.pids[node]) == 2, (node, killer.pids[node])
    extra = sorted({f.failed_rotors for f in declared} - {(4,)})
    if extra:      # known defect (docs/ros.md "Failure policy"): reported, not yet fixed; on
        # 2026-12-22 once in the first status after the restart ((2, 4), updated 0.43 s after
        # the failure, in the spin-up before the gyro clips)
        pytest.xfail(f'the restarted detector later declared {extra} as well (its post-latch '
                     f'monitor after a restart): an adjacent pair the controller refuses, an '
                     f'opposite pair (2, 4) it would fly')


def test_a_planner_gone_for_good_leaves_the_guidance_to_descend_in_place(tmp_path):
    killer = Killer([(TRUTH, lambda s: s.t >= 0.5, (PLANNER,))])
    result, report = fly(killer, out=str(tmp_path), restart_limits=RestartLimits(0),
                         node_params={GUIDANCE: {'answer_timeout': 4.0,
                                                 'approach_height': 4.0}})
    s = result.summary
    assert [(e['node'], e['action']) for e in report['restarts']] == [(PLANNER, 'gave_up')]
    assert s['outcome'] == 'landed', s
    assert s['path'] is None and s['landing_spot'] is not None, s
    messages = [e['message'] for e in s['events']]
    assert 'descend' in [e['message'] for e in s['events'] if e['source'] == GUIDANCE], \
        messages
    np.testing.assert_allclose(s['touchdown_position'][:2], START[:2], atol=1.0)


def test_a_controller_that_dies_ends_the_run_with_its_name_and_leaves_no_process(tmp_path):
    killer = Killer([(PLAN_REQUEST, lambda s: True, (CONTROLLER,))])
    with pytest.raises(LaunchError, match=rf'node {CONTROLLER} exited with code -9 '
                                          r'\(policy: fatal\)'):
        fly(killer, out=str(tmp_path), duration=30.0)
    assert CONTROLLER in killer.killed
    for node, pids in killer.pids.items():
        for pid in pids:
            with pytest.raises(ProcessLookupError):
                os.killpg(pid, 0)          # neither the node nor anything in its group
