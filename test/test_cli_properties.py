"""Property-based tests over the loaders and the CLI's argument space (hypothesis).

Each property calls ``quad_emergency.cli.main(argv)`` in-process and asserts the contract:
the exit status is 0, 1 or 2; nothing escapes as an exception (which would be a traceback);
a status 2 comes with exactly one ``quad-emergency CMD: error:`` line; JSON output and
summaries hold no NaN or inf; a path ``plan`` reports as found misses every obstacle, checked
here by an exact segment-versus-box test written independently of the planner.
Simulation-heavy commands are only driven into their up-front refusals or 0.1 s open-loop runs.
"""

import json
import os

from hypothesis import HealthCheck, given, settings, strategies as st
import numpy as np
import yaml

from quad_emergency.cli import main
from quad_emergency.core.maps import load_map
from quad_emergency.core.vehicle import load_vehicle

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TWO_WALLS = os.path.join(ROOT, 'maps', 'two_walls.yaml')
PAPER_CITY = os.path.join(ROOT, 'maps', 'paper_city.yaml')

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])

#: Tokens a user might type where a number belongs.
NUMBER_TOKENS = st.one_of(
    st.sampled_from(['nan', 'inf', '-inf', '', 'abc', '1e400', '-0', '0', '1e9', '-1e9']),
    st.integers(-10, 10).map(str),
    st.floats(-1e3, 1e3, allow_nan=False).map(repr))

#: Rotor lists: the valid ones half of the time, anything typed otherwise.
ROTORS = st.one_of(st.sampled_from([['4'], ['1'], ['1', '3'], ['2', '4'], ['1', '2']]),
                   st.lists(st.integers(-1, 6).map(str), min_size=1, max_size=4))


def _decimal(lo, hi):
    """Return a strategy of decimal tokens in [lo, hi] (``-1e-05`` would read as an option)."""
    return st.floats(lo, hi).map(lambda x: f'{x:.3f}')


def _number(lo, hi):
    """Return a strategy of number tokens, in [lo, hi] half of the time."""
    return st.one_of(_decimal(lo, hi), NUMBER_TOKENS)


def _reject_constant(name):
    raise AssertionError(f'JSON output holds {name}')


def _run(capfd, argv):
    """Run the CLI on ``argv``; check the exit status and stderr contract; return (code, out)."""
    code = main(argv)
    out, err = capfd.readouterr()
    assert code in (0, 1, 2), (argv, code)
    assert 'Traceback' not in err, err
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f'quad-emergency {argv[0]}: error: '), \
            (argv, err)
    return code, out


def _json(out):
    """Parse JSON output, refusing NaN and Infinity."""
    return json.loads(out, parse_constant=_reject_constant)


# -- loaders -------------------------------------------------------------------------------------
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10 ** 6, 10 ** 6),
    st.sampled_from(['1e12', '1.0e-9', '0x10', 'yes', '~', '[1, 2]', '"text"', '.nan', '']),
    st.lists(st.floats(-10, 10), max_size=5), st.booleans(), st.none())


SCALARS = sorted(k for k, v in load_vehicle().as_dict().items() if isinstance(v, float))


@SETTINGS
@given(changes=st.dictionaries(st.sampled_from(sorted(load_vehicle().as_dict()) + ['extra']),
                               VALUES, max_size=2),
       scaled=st.dictionaries(st.sampled_from(SCALARS), st.floats(0.2, 5.0), max_size=3),
       duplicate=st.booleans())
def test_vehicle_file_space(capfd, tmp_path, changes, scaled, duplicate):
    data = {k: list(v) if isinstance(v, tuple) else v for k, v in load_vehicle().as_dict().items()}
    changes = {**{k: data[k] * f for k, f in scaled.items()}, **changes}
    lines = [f'{k}: {json.dumps(v)}' for k, v in data.items() if k not in changes]
    lines += [f'{k}: {v}' if isinstance(v, str) else f'{k}: {json.dumps(v)}'
              for k, v in changes.items()]
    if duplicate:
        lines.append(lines[0])
    path = tmp_path / 'vehicle.yaml'
    path.write_text('\n'.join(lines).replace('NaN', '.nan').replace('Infinity', '.inf') + '\n')
    code, out = _run(capfd, ['hover', '--vehicle', str(path), '--json'])
    if duplicate:
        assert code == 2
    if code != 2:
        assert set(_json(out)) >= {'feasible', 'power'}


@SETTINGS
@given(boxes=st.lists(st.tuples(st.tuples(st.floats(0, 70), st.floats(0, 70), st.just(0.0)),
                                st.tuples(st.floats(1, 30), st.floats(1, 30), st.floats(1, 45))),
                      max_size=4),
       junk=st.sampled_from(['', '', '', 'obstacles: 3\n', 'name: again\n',
                             'bounds: {min: [0, 0], max: [1, 1]}\n']),
       position=st.tuples(st.floats(-5, 105), st.floats(-5, 105), st.floats(-1, 55))
       .map(lambda p: tuple(round(c, 3) for c in p)))
def test_map_file_space(capfd, tmp_path, boxes, junk, position):
    obstacles = [dict(name=f'b{i}', min=list(lo), max=[a + b for a, b in zip(lo, size)])
                 for i, (lo, size) in enumerate(boxes)]
    text = yaml.safe_dump(dict(name='m', bounds=dict(min=[0, 0, 0], max=[100, 100, 50]),
                               obstacles=obstacles)) + junk
    path = tmp_path / 'map.yaml'
    path.write_text(text)
    code, out = _run(capfd, ['landing-spot', '--map', str(path), '--position',
                             *map(repr, position), '--horizon', '200', '--resolution', '2',
                             '--json'])
    if code == 0:
        result = _json(out)
        omap = load_map(path)
        assert omap.obstacle_at(result['spot']) is None
        assert omap.in_bounds(position) and omap.obstacle_at(position) is None


# -- argument space ------------------------------------------------------------------------------
@SETTINGS
@given(rotors=ROTORS, rho=st.none() | _number(0, 2), tilt=st.none() | _number(-0.6, 0.6),
       best=st.booleans())
def test_hover_argument_space(capfd, rotors, rho, tilt, best):
    argv = ['hover', '--json', '--failed-rotor', *rotors]
    if rho is not None:
        argv += ['--rho=' + rho]
    if tilt is not None:
        argv += ['--tilt=' + tilt]
    if best:
        argv.append('--best-rho')
    code, out = _run(capfd, argv)
    if code != 2:
        result = _json(out)
        assert result['feasible'] == (code == 0)


@SETTINGS
@given(start=st.tuples(_decimal(-5, 5), _decimal(-5, 5), _number(-2, 20)),
       rotors=st.one_of(st.just(['0']), ROTORS), failure=_number(0, 0.15),
       duration=st.sampled_from(['0.1', '0.1', '0.1', '0.05', '0', '-1', 'nan', '1e9']))
def test_simulate_argument_space(capfd, tmp_path, start, rotors, failure, duration):
    out_dir = tmp_path / 'run'
    code, _ = _run(capfd, ['simulate', '--open-loop', '--no-plot', '--no-noise',
                           '--start', *start,
                           '--failed-rotor', *rotors, '--failure-time=' + failure,
                           '--duration', duration, '--out', str(out_dir)])
    if code != 2:
        with open(out_dir / 'summary.json', encoding='utf-8') as stream:
            summary = json.load(stream, parse_constant=_reject_constant)
        assert code == (0 if summary['outcome'] in ('landed', 'completed') else 1)


@SETTINGS
@given(start=st.tuples(st.floats(-50, 1050), st.floats(-50, 1050), st.floats(-50, 650))
       .map(lambda p: tuple(round(c, 3) for c in p)))
def test_mission_refuses_every_start_not_in_free_space(capfd, tmp_path, start):
    city = load_map(PAPER_CITY)
    argv = ['mission', '--start', *(f'{c:.3f}' for c in start), '--out', str(tmp_path / 'm')]
    free = city.in_bounds(start) and not any(
        np.all(np.asarray(start) >= b.min) and np.all(np.asarray(start) <= b.max)
        for b in city.obstacles)
    if free:        # keep the property cheap: a free start is refused for its failure time
        argv += ['--failure-time', '3', '--duration', '1']
    code, _ = _run(capfd, argv)
    assert code == 2 and not os.path.exists(tmp_path / 'm')


def _segment_hits_box(p, q, lo, hi):
    """Return True if the closed segment p-q meets the closed box [lo, hi] (slab method)."""
    d = q - p
    t0, t1 = 0.0, 1.0
    for axis in range(3):
        if d[axis] == 0.0:
            if not lo[axis] <= p[axis] <= hi[axis]:
                return False
            continue
        a, b = sorted(((lo[axis] - p[axis]) / d[axis], (hi[axis] - p[axis]) / d[axis]))
        t0, t1 = max(t0, a), min(t1, b)
        if t0 > t1:
            return False
    return True


def test_segment_check_itself():
    lo, hi = np.zeros(3), np.ones(3)
    assert _segment_hits_box(np.array([-1, 0.5, 0.5]), np.array([2, 0.5, 0.5]), lo, hi)
    assert _segment_hits_box(np.array([0.5, 0.5, 0.5]), np.array([0.6, 0.5, 0.5]), lo, hi)
    assert not _segment_hits_box(np.array([-1, 2, 0.5]), np.array([2, 2, 0.5]), lo, hi)
    assert not _segment_hits_box(np.array([-1, -1, 0]), np.array([-0.1, 3, 0]), lo, hi)
    assert _segment_hits_box(np.array([-1, 0.5, 1]), np.array([0, 0.5, 1]), lo, hi)   # touches


@SETTINGS
@given(start=st.tuples(st.floats(0, 200), st.floats(0, 100), st.floats(0, 50)),
       goal=st.tuples(st.floats(0, 200), st.floats(0, 100)),
       margin=st.sampled_from(['0', '2', '5']), seed=st.integers(0, 1000))
def test_plan_found_paths_are_collision_free(capfd, start, goal, margin, seed):
    walls = load_map(TWO_WALLS)
    code, out = _run(capfd, ['plan', '--map', TWO_WALLS, '--start', *map(repr, start),
                             '--goal', repr(goal[0]), repr(goal[1]), '0', '--margin', margin,
                             '--floor', '5', '--step', '20', '--until-found',
                             '--seed', str(seed), '--time', '2', '--json'])
    if code == 2:
        return
    result = _json(out)
    assert result['found'] == (code == 0)
    if not result['found']:
        return
    path = np.array(result['path'], dtype=float)
    assert np.allclose(path[0], start) and np.allclose(path[-1], (*goal, 0.0))
    lo_map, hi_map = walls.bounds.min_w, walls.bounds.max_w
    assert np.all(path >= lo_map - 1e-9) and np.all(path <= hi_map + 1e-9)
    for p, q in zip(path[:-1], path[1:]):
        for box in walls.obstacles:
            assert not _segment_hits_box(p, q, box.min_w, box.max_w), (box.name, p, q)
