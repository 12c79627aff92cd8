"""Scenario files, the closed-loop runner, its summary and the ``simulate`` CLI contract."""

import argparse
import csv
import json
import math

import numpy as np
import pytest

from quad_emergency.commands import simulate
from quad_emergency.core.scenario import (SUMMARY_KEYS, TRAJECTORY_COLUMNS, Scenario,
                                          ScenarioError, load_scenario, run_scenario,
                                          scenario_from_mapping)
from quad_emergency.core.signals import FaultStatus
from quad_emergency.core.sim import SimConfig

SHIPPED = ('step', 'failure_at_hover', 'failure_in_cruise', 'nominal_hover')
QUIET = SimConfig(noise=False)
CONTRACT_KEYS = ('outcome', 'failed_rotor', 'fault_injected_at', 'final_position',
                 'max_altitude_loss', 'peak_tilt', 'settle_time', 'touchdown_speed',
                 'energy_used', 'sim_time', 'wall_time', 'real_time_factor')
DETECTOR_KEYS = ('fault_detected_at', 'isolated_rotor')      # added by the detector's runner


def _check_keys(keys):
    """Assert the contract keys in order, and nothing else but the detector's two."""
    keys = list(keys)
    assert [k for k in keys if k in CONTRACT_KEYS] == list(CONTRACT_KEYS)
    assert set(keys) - set(CONTRACT_KEYS) <= set(DETECTOR_KEYS)


class Zero:
    """A controller that switches every motor off (the vehicle falls)."""

    period = 0.002

    def __init__(self):
        self.declared = []

    def update(self, t, odom, setpoint_w, velocity_w=None):
        return np.zeros(4)

    def declare_failure(self, rotors, t):
        self.declared.append((tuple(rotors), t))


# -- scenario files -------------------------------------------------------------------------------
@pytest.mark.parametrize('name', SHIPPED)
def test_shipped_scenarios_load(name):
    sc = load_scenario(name)
    assert sc.name == name and sc.duration > 0


def test_step_scenario_is_the_papers_fig5():
    sc = load_scenario('step')
    assert sc.start == (0.0, 0.0, 10.0) and sc.goal == (-5.0, 2.0, 16.0)
    assert sc.failed_rotor == (4,) and sc.failure_time == 0.0
    assert sc.initial_trim == 'relaxed_hover'


@pytest.mark.parametrize('data, words', [
    ({'durations': 3.0}, ['unknown key', 'durations']),
    ({'duration': -1.0}, ['duration', '-1.0']),
    ({'start': [0, 0]}, ['start', '3 numbers']),
    ({'failed_rotor': 5}, ['failed_rotor', '5']),
    ({'failed_rotor': [1, 2, 3]}, ['failed_rotor']),
    ({'failed_rotor': 'four'}, ['failed_rotor', 'four']),
    ({'detection': 'psychic'}, ['detection', 'psychic']),
    ({'initial_trim': 'relaxed_hover'}, ['initial_trim', 'failed_rotor']),
    ({'goal': [1, 2, 3], 'cruise_velocity': [5, 0, 0]}, ['goal', 'cruise_velocity']),
    ({'failure_efficiency': 1.5}, ['failure_efficiency', '1.5']),
    ({'noise': 'maybe'}, ['noise', 'maybe']),
    ({'sim': {'dt': 'fast'}}, ['sim', 'dt', 'fast']),
    ({'sim': {'bogus': 1}}, ['sim', 'bogus']),
])
def test_bad_scenarios_name_key_and_value(data, words):
    with pytest.raises(ScenarioError) as err:
        scenario_from_mapping(data, where='bad.yaml')
    text = str(err.value)
    assert text.startswith('bad.yaml')
    for w in words:
        assert w in text


def test_missing_scenario_file_is_a_clear_error(tmp_path):
    with pytest.raises(ScenarioError, match='no such'):
        load_scenario(str(tmp_path / 'nope.yaml'))
    with pytest.raises(ScenarioError, match='no such'):
        load_scenario('no_such_shipped_scenario')


def test_cruise_setpoint_freezes_at_the_declaration():
    sc = Scenario(start=(0.0, 0.0, 50.0), cruise_velocity=(5.0, 0.0, 0.0))
    pos, vel = sc.setpoint(2.0)
    assert pos.tolist() == [10.0, 0.0, 50.0] and vel.tolist() == [5.0, 0.0, 0.0]
    pos, vel = sc.setpoint(6.0, frozen_at=4.0)
    assert pos.tolist() == [20.0, 0.0, 50.0] and vel.tolist() == [0.0, 0.0, 0.0]
    step = Scenario(goal=(-5.0, 2.0, 16.0), goal_time=1.0)
    assert step.setpoint(0.5)[0].tolist() == [0.0, 0.0, 10.0]
    assert step.setpoint(1.0)[0].tolist() == [-5.0, 2.0, 16.0]


# -- the runner and its summary -------------------------------------------------------------------
def test_open_loop_trim_completes_and_summary_has_the_contract_keys(vehicle):
    sc = Scenario(duration=1.0, controller='open_loop')
    res = run_scenario(sc, vehicle, QUIET)
    _check_keys(res.summary)
    assert tuple(res.summary) == SUMMARY_KEYS
    s = res.summary
    assert s['outcome'] == 'completed' and s['failed_rotor'] is None
    assert s['fault_injected_at'] is None and s['max_altitude_loss'] is None
    assert s['settle_time'] == 0.0 and s['touchdown_speed'] is None
    assert s['peak_tilt'] < 1e-6
    assert s['sim_time'] == pytest.approx(1.0)
    assert s['real_time_factor'] == pytest.approx(s['sim_time'] / s['wall_time'])
    assert res.log.shape == (101, len(TRAJECTORY_COLUMNS))           # 100 Hz + both ends
    np.testing.assert_allclose(s['final_position'], (0.0, 0.0, 10.0), atol=1e-9)
    hover_power = s['energy_used'] / 1.0
    assert 40.0 < hover_power < 60.0


def test_failure_metrics_follow_their_definitions(vehicle):
    class CutOff(Zero):
        """Hold the hover trim until told of the failure, then switch the motors off."""

        def update(self, t, odom, setpoint_w, velocity_w=None):
            return np.zeros(4) if self.declared else np.array(speeds)

    from quad_emergency.core.trim import nominal_hover_speeds
    speeds = nominal_hover_speeds(vehicle)
    sc = Scenario(duration=1.5, start=(0.0, 0.0, 50.0), failed_rotor=(4,), failure_time=0.5,
                  detection='oracle', detection_delay=0.05)
    ctrl = CutOff()
    res = run_scenario(sc, vehicle, QUIET, controller=ctrl)
    s = res.summary
    assert s['failed_rotor'] == 4 and s['fault_injected_at'] == pytest.approx(0.5)
    assert ctrl.declared == [((4,), pytest.approx(0.55))]          # oracle after the delay
    assert res.fault_declared_at == pytest.approx(0.55)
    t, z = res.log[:, 0], res.log[:, 3]
    assert np.all(z[t <= 0.5] == 50.0)
    assert s['max_altitude_loss'] == pytest.approx(50.0 - z.min(), rel=1e-9)
    # motors off at 0.55 s: at most 0.95 s of free fall by the end (less: drag, motor lag)
    fall = 0.5 * 9.81 * 0.95 ** 2
    assert 0.85 * fall < s['max_altitude_loss'] < fall
    assert s['peak_tilt'] > 1.0                # three rotors for 50 ms tip the vehicle
    assert s['outcome'] == 'timeout' and s['settle_time'] is None


def test_touchdown_decides_landed_or_crashed(vehicle):
    for limit, outcome in ((1.0, 'crashed'), (10.0, 'landed')):
        sc = Scenario(duration=3.0, start=(0.0, 0.0, 1.0), landing_speed_limit=limit)
        res = run_scenario(sc, vehicle, QUIET, controller=Zero())
        assert res.summary['outcome'] == outcome
        assert res.summary['touchdown_speed'] == pytest.approx(math.sqrt(2 * 9.81), rel=0.05)
        assert res.summary['sim_time'] < 0.5                  # the run ends at the touchdown


def test_collision_with_a_map_obstacle(vehicle, tmp_path):
    path = tmp_path / 'wall.yaml'
    path.write_text('name: wall\nframe_id: map\n'
                    'bounds: {min: [-50, -50, 0], max: [50, 50, 60]}\n'
                    'obstacles:\n  - {name: slab, min: [-5, -5, 0], max: [5, 5, 8]}\n')
    sc = Scenario(duration=3.0, start=(0.0, 0.0, 10.0), map=str(path))
    res = run_scenario(sc, vehicle, QUIET, controller=Zero())
    assert res.summary['outcome'] == 'collision'
    assert res.log[-1, 3] <= 8.0


def test_a_detector_plugs_in_between_sensors_and_declare_failure(vehicle):
    class Detector:
        """Declare rotor 4 once its ESC telemetry reads 0 (the runner's detector interface)."""

        def __init__(self):
            self.calls = self.commands = 0
            self.t = 0.0
            self.failed = ()

        def update_imu(self, imu):
            self.calls += 1
            self.t = imu.t
            assert imu.gyro_b.shape == (3,) and imu.accel_b.shape == (3,)

        def update_telemetry(self, measured):
            assert measured.speeds.shape == (4,)
            if measured.speeds[3] == 0.0 and not self.failed:
                self.failed = (4,)

        def update_command(self, commanded):
            self.commands += 1
            assert commanded.speeds.shape == (4,)

        def status(self):
            return FaultStatus(self.t, self.failed, 1.0 if self.failed else 0.0)

    class Hold(Zero):
        def update(self, t, odom, setpoint_w, velocity_w=None):
            return np.array(speeds)

    from quad_emergency.core.trim import nominal_hover_speeds
    speeds = nominal_hover_speeds(vehicle)
    sc = Scenario(duration=0.5, start=(0.0, 0.0, 50.0), failed_rotor=(4,), failure_time=0.2,
                  failure_decay='instant', detection='detector', noise=False)
    ctrl, det = Hold(), Detector()
    res = run_scenario(sc, vehicle, QUIET, controller=ctrl, detector=det)
    assert det.calls == 501                       # every IMU sample at 1 kHz, t = 0 .. 0.5 s
    assert det.commands == 250 + 1                # every controller tick (500 Hz) + the alarm
    assert ctrl.declared == [((4,), pytest.approx(0.201))]
    assert res.declared_rotors == (4,) and res.fault_declared_at == pytest.approx(0.201)


def test_runs_repeat_exactly_for_a_seed(vehicle):
    sc = Scenario(duration=0.3, controller='open_loop', noise=True, seed=3,
                  sim={'turbulence_std': [1.0, 1.0, 1.0]})
    a, b = (run_scenario(sc, vehicle) for _ in range(2))
    np.testing.assert_array_equal(a.log, b.log)
    assert {k: v for k, v in a.summary.items() if k not in ('wall_time', 'real_time_factor')} \
        == {k: v for k, v in b.summary.items() if k not in ('wall_time', 'real_time_factor')}


# -- the CLI contract -----------------------------------------------------------------------------
def _cli(argv):
    parser = argparse.ArgumentParser()
    simulate.register(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(['simulate'] + argv)
    return args.func(args)


def _read_outputs(out):
    with open(out / 'summary.json', encoding='utf-8') as f:
        summary = json.load(f)
    with open(out / 'trajectory.csv', encoding='utf-8') as f:
        rows = list(csv.reader(f))
    return summary, rows


def test_cli_contract_keys_header_and_files(tmp_path, capsys):
    out = tmp_path / 'run'
    code = _cli(['--open-loop', '--duration', '0.5', '--start', '1', '2', '20',
                 '--failed-rotor', '4', '--failure-time', '0.2', '--seed', '3', '--no-noise',
                 '--wind', '1', '0', '0', '--out', str(out)])
    assert code == 0
    summary, rows = _read_outputs(out)
    _check_keys(summary)
    assert summary['outcome'] in ('landed', 'crashed', 'collision', 'timeout', 'completed')
    assert summary['failed_rotor'] == 4 and summary['fault_injected_at'] == pytest.approx(0.2)
    assert rows[0] == list(TRAJECTORY_COLUMNS)
    assert ','.join(rows[0]) == 't,x,y,z,vx,vy,vz,qw,qx,qy,qz,p,q,r,w1,w2,w3,w4'
    data = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(data[0, 1:4], (1.0, 2.0, 20.0))
    assert data[-1, 0] == pytest.approx(0.5) and len(data) == 51
    assert (out / 'plot.png').stat().st_size > 10000
    assert json.loads(capsys.readouterr().out.split('\nwrote')[0])['outcome'] \
        == summary['outcome']


def test_cli_flags_override_the_scenario_file(tmp_path, capsys):
    out = tmp_path / 'step'
    # 0.2 s cannot reach the goal 1.7 m away: outcome timeout, exit status 1 (the policy)
    assert _cli(['--scenario', 'step', '--open-loop', '--duration', '0.2', '--goal', '1', '1',
                 '11', '--no-plot', '--out', str(out)]) == 1
    summary, rows = _read_outputs(out)
    assert summary['outcome'] == 'timeout'
    assert summary['failed_rotor'] == 4 and summary['fault_injected_at'] == 0.0
    assert summary['sim_time'] == pytest.approx(0.2)
    assert not (out / 'plot.png').exists()
    with pytest.raises(SystemExit, match='2'):          # refused by the argument type
        _cli(['--failed-rotor', '7', '--out', str(out)])
    assert 'argument --failed-rotor: must be in [0, 4], got 7' in capsys.readouterr().err


def test_cli_runs_the_flight_controller(tmp_path):
    out = tmp_path / 'hover'
    assert _cli(['--duration', '1.0', '--no-noise', '--no-plot', '--out', str(out)]) == 0
    summary, _ = _read_outputs(out)
    assert summary['outcome'] == 'completed'
    assert np.linalg.norm(np.subtract(summary['final_position'], (0, 0, 10))) < 0.05


# -- issue 3 "must show" (long runs) --------------------------------------------------------------
@pytest.mark.slow
def test_fig5_step_ends_within_half_a_metre(vehicle):
    res = run_scenario(load_scenario('step'), vehicle)
    err = np.linalg.norm(np.subtract(res.summary['final_position'], (-5.0, 2.0, 16.0)))
    assert res.summary['outcome'] == 'completed' and err <= 0.5


@pytest.fixture(scope='module')
def flight_controller_schedules():
    from quad_emergency.core.control import FlightController
    from quad_emergency.core.vehicle import load_vehicle
    return FlightController(load_vehicle()).schedules


@pytest.mark.slow
@pytest.mark.parametrize('rotor', [1, 2, 3, 4])
@pytest.mark.parametrize('name', ['failure_at_hover', 'failure_in_cruise'])
def test_failure_in_flight_reaches_the_relaxed_hover(vehicle, flight_controller_schedules,
                                                     rotor, name):
    from quad_emergency.core.control import FlightController
    sc = load_scenario(name).with_overrides(failed_rotor=(rotor,))
    ctrl = FlightController(vehicle, schedules=flight_controller_schedules)
    res = run_scenario(sc, vehicle, controller=ctrl)
    s = res.summary
    assert s['max_altitude_loss'] <= 0.5, s
    assert s['peak_tilt'] <= 30.0, s
    assert s['outcome'] == 'completed' and s['settle_time'] is not None, s
    assert abs(res.log[-1, 13]) > 80.0                 # spinning in the relaxed hover


@pytest.mark.slow
def test_nominal_hover_with_noise_stays_within_a_decimetre(vehicle):
    res = run_scenario(load_scenario('nominal_hover'), vehicle)
    err = np.linalg.norm(res.log[:, 1:4] - res.setpoints, axis=1)
    assert err[res.log[:, 0] >= 1.0].max() <= 0.1
