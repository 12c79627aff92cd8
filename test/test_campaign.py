"""Campaign files, the sampler, the dispersed plant, the store and the report's statistics."""

import math
import os
import re

import numpy as np
import pytest
import yaml

from quad_emergency.cli import main
from quad_emergency.core.campaign.config import (CampaignConfigError, default_campaign_path,
                                                 load_campaign_config)
from quad_emergency.core.campaign.run import RunCache, sample
from quad_emergency.core.campaign.sampling import (NUMERIC_PARAMETERS, PARAMETER_COLUMNS,
                                                   plant_of, rotor_set)
from quad_emergency.core.plant import PlantFileError, load_plant, write_plant_file
from quad_emergency.core.sim import load_sim_config

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CAMPAIGNS = os.path.join(ROOT, 'config', 'campaigns')


@pytest.fixture(scope='module')
def config():
    """Return the shipped default campaign."""
    return load_campaign_config(default_campaign_path())


@pytest.fixture(scope='module')
def draws(config):
    """Return 150 runs of seed 5 (index -> parameters) drawn with one cache."""
    cache = RunCache()
    return {i: sample(config, 5, i, cache) for i in range(150)}


def test_same_seed_and_index_give_the_same_run_in_any_order(config, draws):
    fresh = RunCache()
    for i in (149, 17, 0, 17):
        assert sample(config, 5, i, fresh) == draws[i]
    assert sample(config, 6, 17, fresh) != draws[17]
    assert list(draws[3]) == list(PARAMETER_COLUMNS)


def test_every_draw_lies_in_its_range(config, draws):
    rows = list(draws.values())
    for name in NUMERIC_PARAMETERS:
        values = np.array([r[name] for r in rows])
        key = re.sub(r'_(x|y|z|[1-4])$', '', name)
        if key in ('start',):
            continue
        if key in ('gyro_bias', 'accel_bias'):
            bound = getattr(config, key)
            assert np.all(np.abs(values) <= bound), name
        elif key in ('wind_direction', 'gust_direction'):
            assert np.all((values >= 0.0) & (values < 360.0)), name
        else:
            lo, hi = getattr(config, key)
            assert np.all((values >= lo) & (values <= hi)), name
            assert values.max() - values.min() > 0.5 * (hi - lo), f'{name} spans its range'
    assert {rotor_set(r['failed_rotor']) for r in rows} == set(config.failed_rotor)
    names = {os.path.splitext(os.path.basename(p))[0] for p in config.map_files}
    assert {r['map'] for r in rows} == names


def test_start_points_lie_in_free_space_above_the_minimum_altitude(config, draws):
    cache = RunCache()
    maps = {m.name: m for m in cache.obstacle_maps(config).values()}
    for r in draws.values():
        m = maps[r['map']]
        p = np.array([r['start_x'], r['start_y'], r['start_z']])
        assert m.clearance(p)[0] >= config.start_clearance
        assert p[2] >= m.bounds.min_w[2] + config.start_min_altitude
        assert p[2] <= m.bounds.max_w[2] - config.start_top_margin
        assert np.all(p[:2] >= m.bounds.min_w[:2] + config.start_clearance)
        assert np.all(p[:2] <= m.bounds.max_w[:2] - config.start_clearance)
    z = [r['start_z'] for r in draws.values() if r['map'] == 'paper_city']
    assert max(z) - min(z) > 300.0          # the whole column, not one layer


def test_plant_disperses_the_simulator_only_and_round_trips(config, draws, vehicle,
                                                            tmp_path):
    base = load_sim_config()
    r = draws[7]
    plant = plant_of(r, vehicle, base)
    assert math.isclose(plant.vehicle.mass, vehicle.mass * r['mass_scale'])
    assert plant.vehicle.motor_time_constant == r['motor_time_constant']
    assert plant.vehicle.yaw_drag == plant.vehicle.rotational_drag[2]
    assert math.isclose(math.hypot(*plant.sim.wind[:2]), r['wind_speed'])
    assert math.isclose(plant.sim.gyro_noise, base.gyro_noise * r['noise_scale'])
    assert plant.sim.rotor_thrust_scale == tuple(r[f'thrust_scale_{k}'] for k in range(1, 5))
    path = write_plant_file(plant, str(tmp_path / 'plant.yaml'), 'run 7', vehicle, base)
    again = load_plant(path, vehicle, base)
    assert again.vehicle.as_dict() == plant.vehicle.as_dict()
    assert again.sim.as_dict() == plant.sim.as_dict()


@pytest.mark.parametrize('text,needle', [
    ('vehicle: {mass: -1.0}\n', 'mass'),
    ('vehicle: {wings: 2}\n', 'wings'),
    ('sim: {rotor_thrust_scale: [1.0, 1.0, 1.0, 0.1]}\n', 'rotor_thrust_scale'),
    ('sim: [1, 2]\n', 'sim'),
    ('weather: {}\n', 'weather'),
])
def test_bad_plant_file_names_file_key_and_value(tmp_path, text, needle):
    path = tmp_path / 'plant.yaml'
    path.write_text(text)
    with pytest.raises(PlantFileError, match=needle) as info:
        load_plant(str(path))
    assert str(path) in str(info.value)


def _campaign_file(tmp_path, **changes):
    with open(default_campaign_path(), encoding='utf-8') as f:
        data = yaml.safe_load(f)
    data.update(changes)
    for key in [k for k, v in changes.items() if v is None]:
        del data[key]
    path = tmp_path / 'campaign.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.mark.parametrize('changes,needle', [
    ({'mass_scale': [1.1, 0.9]}, 'mass_scale'),
    ({'wind_speed': [0.0, 50.0]}, 'wind_speed'),
    ({'failed_rotor': [1, [1, 2]]}, '[1, 2]'),
    ({'maps': {'atlantis': 1.0}}, 'atlantis'),
    ({'maps': {'paper_city': -1.0}}, 'paper_city'),
    ({'gyro_bias': 'big'}, 'gyro_bias'),
    ({'typo_key': 1.0}, 'typo_key'),
    ({'battery_energy': None}, 'battery_energy'),
    ({'failure_time': [1.0, 2000.0]}, 'failure_time'),
])
def test_bad_campaign_file_exits_2_with_one_line(tmp_path, capsys, changes, needle):
    path = _campaign_file(tmp_path, **changes)
    with pytest.raises(CampaignConfigError):
        load_campaign_config(path)
    code = main(['campaign', '--config', path, '--runs', '2', '--out',
                 str(tmp_path / 'out')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith('quad-emergency campaign: error: ') and needle in err[0]
    assert path in err[0]
    assert not os.path.exists(tmp_path / 'out' / 'campaign.json')


@pytest.mark.parametrize('argv,needle', [
    (['--runs', '0', '--out', 'x'], '--runs'),
    (['--runs', '2', '--out', 'x', '--workers', '-1'], '--workers'),
    (['--runs', '2', '--out', 'x', '--seed', '-3'], '--seed'),
    (['--runs', '2', '--out', 'x', '--scheduler', 'localhost'], '--scheduler'),
    (['--runs', '2', '--out', 'x', '--workers', '2', '--scheduler', 'tcp://h:1'],
     '--scheduler'),
    (['--runs', '2'], '--out'),
    (['--out', 'x'], '--runs'),
    (['--report-only', 'x', '--runs', '2'], '--report-only'),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, argv, needle):
    os.chdir(tmp_path)
    code = main(['campaign'] + argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith('quad-emergency campaign: error: ') and needle in err[0]


def test_resume_and_report_need_a_campaign_folder(tmp_path, capsys):
    empty = str(tmp_path / 'empty')
    os.makedirs(empty)
    for argv in (['--resume', '--out', empty], ['--report-only', empty]):
        assert main(['campaign'] + argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and 'no campaign' in err[0], err


def test_a_base_file_is_merged_under_the_child(tmp_path):
    lag = load_campaign_config(os.path.join(CAMPAIGNS, 'motor_lag.yaml'))
    default = load_campaign_config(default_campaign_path())
    assert lag.motor_time_constant == (0.010, 0.040)
    assert lag.maps == default.maps and lag.wind_speed == default.wind_speed
    own = tmp_path / 'self.yaml'
    own.write_text('base: self.yaml\n')
    with pytest.raises(CampaignConfigError, match='base'):
        load_campaign_config(str(own))


def test_wilson_interval_against_its_closed_form():
    from quad_emergency.campaign.report import Z95, wilson_interval
    z2 = Z95 * Z95
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and math.isclose(hi, z2 / (10 + z2))
    lo, hi = wilson_interval(10, 10)
    assert math.isclose(hi, 1.0) and math.isclose(lo, 10 / (10 + z2))
    lo, hi = wilson_interval(990, 1000)          # centre (p + z^2/2n) / (1 + z^2/n)
    assert math.isclose((lo + hi) / 2, (0.99 + z2 / 2000) / (1 + z2 / 1000))
    assert math.isclose(hi - lo, 2 * Z95 * math.sqrt(0.99 * 0.01 / 1000 + z2 / 4e6)
                        / (1 + z2 / 1000))


def test_the_sensitivity_ranking_is_the_same_for_the_same_table():
    import pandas as pd
    from quad_emergency.campaign.report import DELTA_OUTPUTS, analysed_parameters, \
        delta_rankings
    rng = np.random.default_rng(3)
    names = analysed_parameters()
    frame = pd.DataFrame(rng.uniform(size=(60, len(names))), columns=names)
    for k, output in enumerate(DELTA_OUTPUTS):
        frame[output] = frame[names[k]] + 0.1 * rng.standard_normal(60)
    first = delta_rankings(frame)
    np.random.seed(12345)                 # whatever the global generator holds meanwhile
    np.random.uniform(size=7)
    assert delta_rankings(frame) == first
    ranked, floor = first[DELTA_OUTPUTS[0]]
    assert ranked[0][0] == names[0] and ranked[0][1] > floor + 0.2     # the driver leads
    assert abs(ranked[-1][1] - floor) < 0.15     # a parameter without effect: at the floor


@pytest.mark.slow
def test_reproduction_line_flies_the_campaign_run_again(tmp_path, capsys):
    """The report's command (mission --plant --seed --planning-latency) repeats the run."""
    import json
    import shlex
    from quad_emergency.core.campaign.run import reproduction, run_one, write_plant
    path = _campaign_file(tmp_path, maps={'two_walls': 1.0}, failed_rotor=[2], duration=60.0,
                          failure_time=[1.0, 2.0])
    config = load_campaign_config(path)
    row = run_one(config, 11, 4, RunCache())
    plant = write_plant(config, row, str(tmp_path / 'run_00004.yaml'))
    os.chdir(ROOT)
    argv = shlex.split(reproduction(config, row, plant, out_dir=str(tmp_path / 'repro')))
    assert argv[:2] == ['quad-emergency', 'mission'] and '--plant' in argv
    main(argv[1:])
    capsys.readouterr()
    with open(tmp_path / 'repro' / 'run_00004' / 'summary.json', encoding='utf-8') as f:
        summary = json.load(f)
    assert summary['outcome'] == row['outcome']
    for key in ('fault_detected_at', 'touchdown_speed', 'energy_used', 'peak_tilt'):
        got = math.nan if summary[key] is None else summary[key]      # null: not applicable
        assert got == row[key] or (math.isnan(got) and math.isnan(row[key])), key


def test_rotor_thrust_scale_lifts_by_its_excess_times_g(vehicle):
    """At the nominal hover speeds, four rotors 4 % strong accelerate the body up at 0.04 g."""
    from quad_emergency.core.dynamics import make_state
    from quad_emergency.core.sim import SimConfig, Simulator
    from quad_emergency.core.trim import nominal_hover_speeds
    speeds = nominal_hover_speeds(vehicle)
    for scale in (1.0, 1.04):
        sim = Simulator(vehicle, SimConfig(noise=False, rotor_thrust_scale=(scale,) * 4),
                        make_state((0.0, 0.0, 50.0), rotor_speed=speeds))
        for _ in range(10):
            sim.step(speeds)
        vz = sim.state[5]
        assert vz == pytest.approx((scale - 1.0) * vehicle.gravity * 0.01, rel=2e-3, abs=1e-6)


def test_a_run_that_raises_is_a_row_of_its_own_not_the_end_of_the_campaign(config,
                                                                           monkeypatch, tmp_path):
    import pyarrow as pa
    from quad_emergency.campaign.store import schema
    from quad_emergency.core.campaign import run as campaign_run

    def broken(*args, **kwargs):
        raise ZeroDivisionError('a bug\n in the run')

    monkeypatch.setattr('quad_emergency.core.mission.run_mission', broken)
    row = campaign_run.run_one(config, 5, 3, RunCache())
    assert row['outcome'] == campaign_run.ERROR
    assert row['error'] == 'ZeroDivisionError: a bug in the run'
    assert row['run'] == 3 and math.isnan(row['peak_tilt']) and row['declared_early'] is False
    assert row['wall_time'] >= 0.0
    table = pa.Table.from_pylist([{c: row[c] for c in campaign_run.ROW_COLUMNS}],
                                 schema=schema())       # stores like any other row
    assert table.num_rows == 1
