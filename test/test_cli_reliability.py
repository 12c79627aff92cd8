"""Bad input gives one clear line and exit 2; honest results elsewhere (the exit-code policy)."""

import json
import math
import os

import numpy as np
import pytest
import yaml

from quad_emergency.cli import main
from quad_emergency.core.fileio import ConfigError, load_yaml_mapping
from quad_emergency.core.maps import PositionNotFree, load_map
from quad_emergency.core.vehicle import VehicleFileError, load_vehicle, vehicle_from_mapping

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER_CITY = os.path.join(ROOT, 'maps', 'paper_city.yaml')
TWO_WALLS = os.path.join(ROOT, 'maps', 'two_walls.yaml')


def _vehicle_file(folder, **changes):
    data = load_vehicle().as_dict()
    data.update(changes)
    path = folder / 'vehicle.yaml'
    path.write_text(yaml.safe_dump({k: list(v) if isinstance(v, tuple) else v
                                    for k, v in data.items()}))
    return str(path)


def _one_line_error(capsys, argv, *needles):
    """Run ``argv``; assert exit 2 and one ``quad-emergency CMD: error:`` line naming needles."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'quad-emergency {argv[0]}: error: '), err
    for needle in needles:
        assert needle in lines[0]
    return lines[0]


@pytest.fixture
def spare(tmp_path):
    """Return (an existing file, a folder) under tmp_path."""
    file = tmp_path / 'a_file'
    file.write_text('x')
    return str(file), str(tmp_path)


@pytest.mark.parametrize('argv,needle', [
    (['hover', '--failed-rotor', '5'], '--failed-rotor'),
    (['hover', '--failed-rotor', '0'], '--failed-rotor'),
    (['hover', '--failed-rotor', '1', '1'], '[1, 1]'),
    (['hover', '--failed-rotor', '1', '2', '3'], '[1, 2, 3]'),
    (['hover', '--rho', '-1'], '--rho'),
    (['hover', '--rho', 'nan'], '--rho'),
    (['design-sweep', '--rho-points', '0', '--out', 'x'], '--rho-points'),
    (['design-sweep', '--rho-points', '-3', '--out', 'x'], '--rho-points'),
    (['design-sweep', '--rho-points', '100000000', '--out', 'x'], '--rho-points'),
    (['design-sweep', '--rho-max', 'nan', '--out', 'x'], '--rho-max'),
    (['design-sweep', '--failed-rotor', '7', '--out', 'x'], '--failed-rotor'),
    (['simulate', '--failed-rotor', '1', '2', '--out', 'x'], 'adjacent'),
    (['simulate', '--failure-time', '5', '--duration', '1', '--failed-rotor', '4',
      '--out', 'x'], 'failure_time'),
    (['simulate', '--start', '0', '0', '-1', '--out', 'x'], 'below the ground'),
    (['simulate', '--duration', '1e9', '--out', 'x'], '--duration'),
    (['mission', '--start', '110', '246', '35', '--out', 'x'], "obstacle 'south_block_1'"),
    (['mission', '--start', '500', '500', '-5', '--out', 'x'], 'below the ground'),
    (['mission', '--start', '1500', '500', '50', '--out', 'x'], 'outside the bounds'),
    (['mission', '--failure-time', '5', '--duration', '3', '--out', 'x'], 'failure_time'),
    (['landing-spot', '--map', PAPER_CITY, '--position', '110', '246', '35'],
     'nearest free point (110, 246, 70.5)'),
    (['landing-spot', '--map', PAPER_CITY, '--position', '500', '500', '550', '--plot', ''],
     '--plot'),
    (['landing-spot', '--map', PAPER_CITY, '--position', '500', '500', '550', '--plot',
      'out/plan.txt'], "unsupported extension '.txt'"),
    (['plan', '--map', PAPER_CITY, '--start', '500', '500', '550', '--goal', '500', '101', '0',
      '--samples', '0'], '--samples'),
    (['plan', '--map', PAPER_CITY, '--start', '500', '500', '550', '--goal', '500', '101', '0',
      '--floor', '700'], '--floor 700'),
    (['bench', '--out', 'report.txt'], 'use .md'),
])
def test_bad_arguments_are_one_line_and_exit_2(capsys, tmp_path, argv, needle):
    argv = [str(tmp_path / 'out') if a == 'x' else a for a in argv]
    _one_line_error(capsys, argv, needle)


def test_sensitivity_of_an_infeasible_hover_is_a_negative_result(capsys):
    assert main(['hover', '--sensitivity', '--rho', '4', '--tilt', '0.4']) == 1
    out = capsys.readouterr().out
    assert 'feasible     : False' in out and 'none (no relaxed hover to differentiate)' in out
    assert main(['hover', '--sensitivity', '--rho', '4', '--tilt', '0.4', '--json']) == 1
    result = json.loads(capsys.readouterr().out)
    assert result['feasible'] is False and result['sensitivity'] is None


def test_output_paths_are_checked_before_the_run(capsys, spare):
    file, folder = spare
    _one_line_error(capsys, ['design-sweep', '--out', file], 'existing file')
    _one_line_error(capsys, ['simulate', '--out', os.path.join(file, 'run')], 'is a file')
    _one_line_error(capsys, ['landing-spot', '--map', PAPER_CITY, '--position', '500', '500',
                             '550', '--plot', folder], 'is a folder')
    _one_line_error(capsys, ['hover', '--vehicle', folder], 'is a folder')
    assert os.listdir(folder) == ['a_file']                 # nothing written


@pytest.mark.parametrize('mass', [1.5, 50.0])
def test_vehicle_without_relaxed_hover_is_named_up_front(capsys, tmp_path, mass):
    vehicle = _vehicle_file(tmp_path, mass=mass)
    out = str(tmp_path / 'out')
    for argv in (['simulate', '--duration', '0.2', '--out', out],
                 ['mission', '--out', out],
                 ['design-sweep', '--tilts', '0', '0.4', '--rho-points', '3', '--out', out]):
        line = _one_line_error(capsys, argv + ['--vehicle', vehicle], 'no ')
        assert 'hover' in line and ('rad/s' in line or 'advance ratio' in line)
    assert not os.path.exists(out)


def test_a_prepared_failure_without_hover_is_named_as_such(capsys, tmp_path):
    vehicle = _vehicle_file(tmp_path, mass=0.7)       # hovers on 4 rotors, not on 3 at rho 0
    out = str(tmp_path / 'out')
    line = _one_line_error(capsys, ['simulate', '--failed-rotor', '4', '--failure-time', '0.1',
                                    '--duration', '0.2', '--out', out, '--vehicle', vehicle],
                           'no relaxed hover')
    assert 'rotor(s) [4] failed' in line            # the run's own failure is checked first


def test_hover_table_marks_infeasible_rows(capsys, tmp_path):
    vehicle = _vehicle_file(tmp_path, mass=1.5)
    assert main(['hover-table', '--vehicle', vehicle]) == 1
    lines = capsys.readouterr().out.splitlines()[1:]
    assert len(lines) == 3 and all('infeasible: ' in line for line in lines)
    assert 'max_rotor_speed' in lines[1] and 'nan' not in ''.join(lines)


def test_exit_code_follows_the_outcome(capsys, tmp_path):
    out = str(tmp_path / 'run')
    assert main(['simulate', '--open-loop', '--duration', '0.2', '--no-plot', '--no-noise',
                 '--out', out]) == 0                               # completed
    assert main(['simulate', '--open-loop', '--duration', '0.2', '--no-plot', '--goal', '5',
                 '0', '10', '--out', out]) == 1                    # timeout
    with open(os.path.join(out, 'summary.json'), encoding='utf-8') as stream:
        assert json.load(stream)['outcome'] == 'timeout'


def test_bench_writes_only_what_was_named(monkeypatch, tmp_path, capsys):
    from quad_emergency.commands import bench
    report = tmp_path / 'sub' / 'report.md'
    calls = []
    monkeypatch.setattr('quad_emergency.benchmarks.runner.run_suites',
                        lambda names, out, quick, section_dir: calls.append((out, section_dir)))
    assert main(['bench', '--suite', 'trim', '--out', str(report)]) == 0
    assert calls == [(str(report), None)]
    docs = tmp_path / 'docs' / 'benchmarks.md'
    monkeypatch.setattr(bench, 'source_checkout_docs', lambda: str(docs))
    _one_line_error(capsys, ['bench', '--suite', 'trim'], '--out is required')   # never implied
    _one_line_error(capsys, ['bench', '--suite', 'trim', '--quick', '--out', str(docs)],
                    '--quick is a smoke run')
    assert main(['bench', '--suite', 'trim', '--out', str(docs)]) == 0
    assert calls[-1] == (str(docs), str(tmp_path / 'docs' / 'bench'))
    assert len(calls) == 2
    monkeypatch.setattr(bench, 'source_checkout_docs', lambda: None)
    _one_line_error(capsys, ['bench', '--suite', 'trim'], '--out is required')


def test_a_suite_section_replaces_its_block_in_a_doc_and_only_that(tmp_path):
    from quad_emergency.benchmarks.runner import embed_section
    doc = tmp_path / 'control.md'
    doc.write_text('# Control\n\nbefore\n<!-- bench:robust begin -->\nold table\n'
                   '<!-- bench:robust end -->\nafter\n')
    embed_section(str(doc), 'robust', '## Title\n\nSuite `robust`, run now.\n\n| a |\n')
    assert doc.read_text() == ('# Control\n\nbefore\n<!-- bench:robust begin -->\n'
                               'Suite `robust`, run now.\n\n| a |\n'
                               '<!-- bench:robust end -->\nafter\n')
    other = tmp_path / 'other.md'
    other.write_text('no markers\n')
    with pytest.raises(ValueError, match='no <!-- bench:robust begin -->'):
        embed_section(str(other), 'robust', 'x')
    assert other.read_text() == 'no markers\n'


# -- the core helpers -----------------------------------------------------------------------------
def test_yaml_12_numbers_and_duplicate_keys(tmp_path):
    path = tmp_path / 'f.yaml'
    path.write_text('a: 1.0e12\nb: 1e-9\nc: 012\nd: .inf\ne: "1e3"\nf: 0x10\n')
    assert load_yaml_mapping(path) == {'a': 1e12, 'b': 1e-9, 'c': 12, 'd': math.inf,
                                       'e': '1e3', 'f': 16}
    path.write_text('mass: 1\ngravity: 9.81\nmass: 2\n')
    with pytest.raises(ConfigError, match=r"line 3, column 1: duplicate key 'mass' \(first on "
                                          r'line 1\)'):
        load_yaml_mapping(path)
    path.write_text('base: &b {x: 1}\nother: {<<: *b, x: 2}\n')     # a merge may override
    assert load_yaml_mapping(path)['other'] == {'x': 2}


def test_check_position_names_the_obstacle_and_a_free_point():
    city = load_map(PAPER_CITY)
    assert np.array_equal(city.check_position((500, 500, 550)), [500.0, 500.0, 550.0])
    with pytest.raises(PositionNotFree, match="start .* inside obstacle 'south_block_1'") as info:
        city.check_position((110, 246, 35), 'start')
    free = info.value.nearest_free_w
    assert city.obstacle_at(free) is None and city.in_bounds(free)
    assert free == (110.0, 246.0, 70.5)
    with pytest.raises(PositionNotFree, match='below the ground'):
        city.check_position((5, 5, -1))
    with pytest.raises(PositionNotFree, match='axis y: 1100 not in'):
        city.check_position((5, 1100, 10))
    with pytest.raises(PositionNotFree, match='3 finite numbers'):
        city.check_position((5, math.nan, 10))


def test_vehicle_scale_checks():
    good = load_vehicle().as_dict()
    with pytest.raises(VehicleFileError, match='mass: 1e-09 kg gives a static thrust-to-weight'):
        vehicle_from_mapping(dict(good, mass=1e-9))
    with pytest.raises(VehicleFileError, match=r'inertia: .* exceeds m \(l \+ R_b\)\^2'):
        vehicle_from_mapping(dict(good, inertia=[0.05, 0.05, 0.09]))
    assert vehicle_from_mapping(dict(good, mass=50.0)).mass == 50.0    # valid, cannot hover


def test_diverged_run_and_finite_summary(vehicle):
    from quad_emergency.core.scenario import Scenario, _outcome, build_summary, run_scenario
    res = run_scenario(Scenario(duration=0.05, controller='open_loop'), vehicle)
    res.error = 'SimulationDiverged: state not finite'
    res.log[-1, 1] = math.inf
    ctx = dict(energy=2.6e69 * math.inf, wall=0.1, t_inj=None, max_loss=0.0,
               peak_tilt=math.nan, collision=None)
    assert _outcome(res, ctx) == 'diverged'
    summary = build_summary(res, ctx)
    assert summary['outcome'] == 'diverged' and summary['energy_used'] is None
    assert summary['peak_tilt'] is None and summary['final_position'][0] is None
    json.dumps(summary, allow_nan=False)


def test_plot_of_a_failure_that_was_not_injected(vehicle, tmp_path):
    from quad_emergency.core.scenario import Scenario, run_scenario
    from quad_emergency.plotting.simulation import plot_run
    res = run_scenario(Scenario(duration=0.05, controller='open_loop', failed_rotor=(4,),
                                failure_time=0.04), vehicle)
    res.summary['fault_injected_at'] = None          # as a run that stopped before it
    assert os.path.getsize(plot_run(res, str(tmp_path / 'p.png'))) > 1000


def test_a_reader_closing_the_pipe_ends_the_command_quietly(monkeypatch, capsys):
    import io
    read_end, write_end = os.pipe()
    os.close(read_end)                          # `| head` that has already gone
    closed = io.TextIOWrapper(io.FileIO(write_end, 'w'), write_through=True)
    with capsys.disabled():
        monkeypatch.setattr('sys.stdout', closed)
        code = main(['hover'])
    assert code == 0
    closed.write('later output goes nowhere\n')   # stdout now points at /dev/null
    closed.close()
