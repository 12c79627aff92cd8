"""RRT* planning (quad_emergency.core.planning): geometry, errors, validity, shortening, CLI."""

import itertools
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import linprog

from quad_emergency.cli import main
from quad_emergency.core.maps import load_map, map_from_mapping
from quad_emergency.core.planning import (
    Planner, PlannerConfig, PlanningError, densify, path_length, segments_hit_boxes,
    shortest_through_vertices)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER_CITY = os.path.join(ROOT, 'maps', 'paper_city.yaml')
UNIT = (np.zeros((1, 3)), np.ones((1, 3)))   # the closed box [0, 1]^3


def _town():
    """Return a small test town: three blocks, a tall tower and a floating slab [m]."""
    return map_from_mapping({
        'name': 'test_town', 'bounds': {'min': [0, 0, 0], 'max': [300, 300, 150]},
        'obstacles': [
            {'name': 'block_a', 'min': [40, 40, 0], 'max': [120, 110, 90]},
            {'name': 'block_b', 'min': [160, 40, 0], 'max': [260, 120, 140]},
            {'name': 'tower', 'min': [120, 160, 0], 'max': [170, 210, 150]},
            {'name': 'slab', 'min': [180, 180, 60], 'max': [280, 280, 80]},
            {'name': 'kiosk', 'min': [60, 200, 0], 'max': [80, 220, 20]},
        ]})


@pytest.fixture(scope='module')
def town():
    return _town()


@pytest.fixture(scope='module')
def planner(town):
    return Planner(town)


# ---- segment vs box, hand-computed --------------------------------------------------------

HAND_CASES = [
    # (p0, p1, hits [0, 1]^3?, what)
    ((-1, .5, .5), (2, .5, .5), True, 'straight through'),
    ((-1, 2, .5), (2, 2, .5), False, 'passes beside'),
    ((-1, .5, 1), (2, .5, 1), True, 'lies in the top face (parallel, touching)'),
    ((-1, .5, 1 + 1e-9), (2, .5, 1 + 1e-9), False, 'parallel just above the top face'),
    ((.2, .2, .2), (.8, .7, .6), True, 'entirely inside'),
    ((1, .5, .5), (3, .5, .5), True, 'start point on a face'),
    ((3, .5, .5), (1, .5, .5), True, 'end point on a face'),
    ((3, .5, .5), (1 + 1e-9, .5, .5), False, 'ends just short of a face'),
    ((-3, .5, .5), (-.5, .5, .5), False, 'the line would hit, the segment stops short'),
    ((2, 0, .5), (0, 2, .5), True, 'crosses a vertical edge at (1, 1)'),
    ((2.1, 0, .5), (0, 2.1, .5), False, 'diagonal missing the edge by 0.1'),
    ((1, 1, 1), (2, 2, 2), True, 'touches a corner'),
    ((.5, 1.5, -1), (.5, 1.5, 2), False, 'vertical, beside the box'),
    ((.5, .5, 5), (.5, .5, 1), True, 'vertical descent onto the top face'),
    ((.5, .5, .5), (.5, .5, .5), True, 'degenerate segment inside'),
    ((.5, .5, 1.5), (.5, .5, 1.5), False, 'degenerate segment outside'),
]


@pytest.mark.parametrize('p0, p1, expected, what', HAND_CASES, ids=[c[3] for c in HAND_CASES])
def test_segment_box_hand_cases(p0, p1, expected, what):
    assert bool(segments_hit_boxes(p0, p1, *UNIT)[0]) is expected, what
    unit_map = map_from_mapping({
        'name': 'u', 'bounds': {'min': [-5, -5, -5], 'max': [5, 5, 5]},
        'obstacles': [{'name': 'u', 'min': [0, 0, 0], 'max': [1, 1, 1]}]})
    p = Planner(unit_map, margin=0.0, floor_clearance=0.0, step=1.0)
    assert p.segment_free(p0, p1) is (not expected), what          # scalar hot path
    assert bool(p.segments_free([p0], [p1])[0]) is (not expected), what


def test_scalar_and_vectorised_checks_agree(planner):
    rng = np.random.default_rng(0)
    lo, hi = planner.bounds_min, planner.bounds_max
    a = rng.uniform(lo, hi, size=(3000, 3))
    b = a + rng.normal(scale=40.0, size=a.shape)
    b[::3, :2] = a[::3, :2]                         # vertical segments
    b[1::3, 2] = a[1::3, 2]                         # level segments
    b[2::7] = rng.uniform(lo, hi, size=b[2::7].shape)   # long ones (vectorised fallback)
    scalar = np.array([planner.segment_free(tuple(p), tuple(q)) for p, q in zip(a, b)])
    full = ~segments_hit_boxes(a, b, planner.box_min, planner.box_max).any(axis=1)
    assert np.array_equal(scalar, full)
    assert np.array_equal(planner.segments_free(a, b), full)
    assert 0.1 < full.mean() < 0.95                 # both outcomes are exercised


# ---- independent exact check of returned paths --------------------------------------------

def _linf_distance_lp(p0, p1, lo, hi):
    """Return min over the segment of the L-inf distance to box [lo, hi] (exact, an LP)."""
    d = np.subtract(p1, p0)
    # variables (t, s): minimise s with  p0 + t d - hi <= s,  lo - p0 - t d <= s.
    a_ub = np.vstack([np.column_stack([d, -np.ones(3)]), np.column_stack([-d, -np.ones(3)])])
    b_ub = np.concatenate([hi - p0, p0 - lo])
    res = linprog([0.0, 1.0], A_ub=a_ub, b_ub=b_ub, bounds=[(0, 1), (0, None)],
                  method='highs')
    assert res.status == 0
    return res.fun


def _euclid_distance_dense(p0, p1, lo, hi, spacing=0.05):
    """Return a lower bound on the Euclidean segment-box distance (samples + Lipschitz)."""
    n = max(2, int(np.ceil(np.linalg.norm(np.subtract(p1, p0)) / spacing)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = p0 + t * np.subtract(p1, p0)
    closest = np.clip(pts, lo, hi)
    gap = np.linalg.norm(pts - closest, axis=1).min()
    return gap - 0.5 * np.linalg.norm(np.subtract(p1, p0)) / (n - 1)


def _assert_clear(obstacle_map, path, margin):
    """Fail if any segment of ``path`` comes within ``margin`` of a raw obstacle."""
    path = np.asarray(path, dtype=float)
    for p0, p1 in zip(path[:-1], path[1:]):
        for box in obstacle_map.obstacles:
            lo, hi = box.min_w, box.max_w
            # The L-inf gap to the box is at least the gap between the bounding boxes.
            gap = np.max(np.maximum(lo - np.maximum(p0, p1), np.minimum(p0, p1) - hi))
            if gap > margin + 1.0:
                continue
            linf = _linf_distance_lp(p0, p1, lo, hi)
            assert linf > margin - 1e-9, (p0, p1, box.name, linf)
            assert _euclid_distance_dense(p0, p1, lo, hi) > margin - 1e-6, (p0, p1, box.name)


def test_independent_checker_flags_a_colliding_path(town):
    with pytest.raises(AssertionError):
        _assert_clear(town, [(10, 75, 50), (290, 75, 50)], 10.0)    # through block_a
    with pytest.raises(AssertionError):
        _assert_clear(town, [(30, 75, 50), (30, 10, 50)], 10.0)     # 10 m from block_a: touch
    _assert_clear(town, [(29.9, 75, 50), (29.9, 10, 50)], 10.0)


@pytest.mark.parametrize('name', ['rrtstar', 'rrtconnect', 'bitstar', 'informedrrtstar'])
def test_paths_avoid_inflated_obstacles(town, planner, name):
    for seed in range(3):
        for start, goal in [((20, 20, 100), (280, 290, 0)), ((150, 280, 140), (20, 150, 0)),
                            ((140, 20, 40), (230, 230, 30)), ((20, 280, 5), (280, 20, 0))]:
            r = planner.plan(start, goal, planner=name, until_found=True, seed=seed)
            assert r.found, r.reason
            for path in (r.path, r.raw_path):
                assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
                _assert_clear(town, path, planner.config.margin)
                assert path_length(path) == pytest.approx(
                    np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
            inner = r.path[1:-1]
            assert np.all(inner[:, 2] >= planner.floor_z - 1e-9)   # floor away from the legs
            assert r.length <= r.raw_length + 1e-9


def test_paper_city_path_is_clear():
    city = load_map(PAPER_CITY)
    p = Planner(city)
    for seed in range(3):
        r = p.plan((500, 500, 550), (500, 101, 0), samples=2000, seed=seed)
        assert r.found and r.iterations == 2000
        _assert_clear(city, r.path, 10.0)
        _assert_clear(city, r.raw_path, 10.0)
        # the final descent is vertical over the spot
        assert np.allclose(r.path[-2], (500, 101, 10)) and np.allclose(r.path[-1], (500, 101, 0))


# ---- clear errors and results ---------------------------------------------------------------

def test_start_inside_obstacle_is_an_error(planner):
    with pytest.raises(PlanningError, match=r"start \(80, 75, 50\) m lies inside obstacle "
                                            r"'block_a'"):
        planner.plan((80, 75, 50), (280, 290, 0))
    with pytest.raises(PlanningError, match=r"within the 10 m margin of obstacle 'block_a'"):
        planner.plan((35, 75, 50), (280, 290, 0))


def test_goal_inside_obstacle_or_out_of_bounds_is_an_error(planner):
    with pytest.raises(PlanningError, match=r"goal \(200, 80, 0\) m lies inside obstacle "
                                            r"'block_b'"):
        planner.plan((20, 20, 100), (200, 80, 0))
    with pytest.raises(PlanningError, match='outside the map bounds'):
        planner.plan((20, 20, 100), (310, 20, 0))
    with pytest.raises(PlanningError, match='outside the map bounds'):
        planner.plan((20, 20, 100), (20, 20, -1))
    with pytest.raises(PlanningError, match='3 finite coordinates'):
        planner.plan((20, 20, np.nan), (20, 30, 0))
    assert issubclass(PlanningError, ValueError)


def test_goal_under_an_overhang_is_an_error(planner):
    # The spot (230, 230, 0) lies under the slab (z 60..80); with a 100 m floor clearance the
    # vertical leg up to the floor must cross it.
    with pytest.raises(PlanningError, match="vertical leg .* meets obstacle 'slab'"):
        Planner(_town(), floor_clearance=100.0).plan((20, 20, 140), (230, 230, 0))


def test_no_path_within_budget_is_a_result(planner):
    wall = map_from_mapping({
        'name': 'wall', 'bounds': {'min': [0, 0, 0], 'max': [200, 200, 100]},
        'obstacles': [{'name': 'wall', 'min': [90, 0, 0], 'max': [110, 200, 100]}]})
    for name in ('rrtstar', 'rrtconnect', 'bitstar'):
        r = Planner(wall).plan((20, 100, 50), (180, 100, 0), planner=name, samples=300, seed=1)
        assert not r.found and 'no path within 300 iterations' in r.reason, r.reason
        assert r.path.shape == (0, 3) and r.length == np.inf and r.iterations >= 300
        assert r.to_dict()['length'] is None and r.to_dict()['path'] == []
    r = Planner(wall).plan((20, 100, 50), (180, 100, 0), until_found=True, time_s=0.05)
    assert not r.found and 'no path within 0.05 s' in r.reason
    # an open map, but a budget too small to reach the goal
    r = planner.plan((20, 20, 100), (280, 290, 0), samples=2, seed=1)
    assert not r.found and 'came within' in r.reason


def test_bad_arguments(planner):
    with pytest.raises(ValueError, match='unknown planner'):
        planner.plan((20, 20, 100), (280, 290, 0), planner='prm')
    with pytest.raises(ValueError, match='samples'):
        planner.plan((20, 20, 100), (280, 290, 0), samples=0)
    with pytest.raises(ValueError, match='margin'):
        PlannerConfig(margin=-1.0)


# ---- budgets and determinism ------------------------------------------------------------------

def test_scenarios_and_determinism(planner):
    start, goal = (20, 20, 100), (280, 290, 0)
    a = planner.plan(start, goal, samples=600, seed=11)
    planner.plan(start, goal, samples=300, seed=12)           # another query in between
    b = planner.plan(start, goal, samples=600, seed=11)
    assert a.found and a.iterations == 600
    assert np.array_equal(a.raw_path, b.raw_path) and np.array_equal(a.path, b.path)
    c = planner.plan(start, goal, samples=600, seed=13)
    assert not np.array_equal(a.raw_path, c.raw_path)
    first = planner.plan(start, goal, until_found=True, seed=11)
    assert first.found and first.iterations < 600
    again = planner.plan(start, goal, until_found=True, seed=11)
    assert np.array_equal(first.path, again.path) and first.iterations == again.iterations


# ---- shortening -----------------------------------------------------------------------------

def _brute_force_shortest(points, visible):
    """Return the length of the shortest simple path 0 -> n-1 in the visibility graph."""
    n = len(points)
    best = np.inf
    inner = range(1, n - 1)
    for k in range(n - 1):
        for chain in itertools.permutations(inner, k):
            order = (0,) + chain + (n - 1,)
            if all(visible[u, v] for u, v in zip(order[:-1], order[1:])):
                best = min(best, path_length(points[list(order)]))
    return best


def test_shortening_matches_brute_force_on_random_zigzags(planner):
    rng = np.random.default_rng(5)
    for _ in range(40):
        n = rng.integers(3, 8)
        pts = rng.uniform(planner.bounds_min + [0, 0, 10], planner.bounds_max, size=(n, 3))
        visible = np.zeros((n, n), dtype=bool)
        i, j = np.triu_indices(n, k=1)
        visible[i, j] = planner.segments_free(pts[i], pts[j])
        visible |= visible.T
        visible[np.arange(n - 1), np.arange(1, n)] = True      # the input's own edges
        visible[np.arange(1, n), np.arange(n - 1)] = True
        short, order = shortest_through_vertices(pts, planner.segments_free)
        assert path_length(short) <= path_length(pts) + 1e-9
        assert np.array_equal(short[0], pts[0]) and np.array_equal(short[-1], pts[-1])
        assert path_length(short) == pytest.approx(_brute_force_shortest(pts, visible))
        for u, v in zip(order[:-1], order[1:]):
            assert abs(u - v) == 1 or planner.segments_free([pts[u]], [pts[v]])[0]


def test_shortening_limits():
    rng = np.random.default_rng(2)
    pts = rng.uniform(0, 100, size=(30, 3))
    short, order = shortest_through_vertices(pts, lambda a, b: np.ones(len(a), dtype=bool))
    assert np.array_equal(order, [0, 29])                          # free space: one edge
    short, order = shortest_through_vertices(pts, lambda a, b: np.zeros(len(a), dtype=bool))
    assert np.array_equal(order, np.arange(30))                    # nothing visible: unchanged
    assert len(shortest_through_vertices(pts[:2], None)[0]) == 2


def test_taut_shortening_is_never_longer_than_the_papers(town, planner):
    for seed in range(4):
        r = planner.plan((20, 20, 100), (280, 290, 0), until_found=True, seed=seed,
                         shortening='none')
        paper = planner.shorten(r.raw_path)
        taut = planner.tighten(r.raw_path)
        assert path_length(taut) <= path_length(paper) + 1e-9
        _assert_clear(town, taut, planner.config.margin)
        assert np.allclose(taut[0], r.raw_path[0]) and np.allclose(taut[-1], r.raw_path[-1])
    dense = densify([(0, 0, 0), (10, 0, 0), (10, 25, 0)], 4.0)
    steps = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    assert len(dense) == 1 + 3 + 7 and np.all(steps <= 4.0 + 1e-12)
    assert path_length(dense) == pytest.approx(35.0)
    with pytest.raises(ValueError, match='spacing'):
        planner.tighten(r.raw_path, spacing=0.0)


def test_ompl_simplifier_option(planner):
    r = planner.plan((20, 20, 100), (280, 290, 0), until_found=True, seed=3, shortening='ompl')
    assert r.found and r.length <= r.raw_length + 1e-9
    _assert_clear(planner.map, r.path, planner.config.margin)


# ---- CLI --------------------------------------------------------------------------------------

def test_cli_json_contract(capsys, tmp_path):
    png = tmp_path / 'plan.png'
    code = main(['plan', '--map', PAPER_CITY, '--start', '500', '500', '550', '--goal', '500',
                 '101', '0', '--until-found', '--seed', '1', '--json', '--plot', str(png)])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and set(out) == {'found', 'path', 'length', 'raw_length', 'iterations',
                                      'time_ms', 'planner'}
    assert out['found'] and out['planner'] == 'rrtstar' and out['path'][-1] == [500, 101, 0]
    assert out['length'] <= out['raw_length'] and png.stat().st_size > 10000
    code = main(['plan', '--map', PAPER_CITY, '--start', '500', '500', '550', '--goal', '500',
                 '101', '0', '--samples', '3', '--json'])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out['found'] is False and out['length'] is None


def test_cli_errors_and_no_leak_message(tmp_path):
    exe = [sys.executable, '-m', 'quad_emergency.cli', 'plan', '--map', PAPER_CITY,
           '--start', '500', '500', '550']
    run = subprocess.run(exe + ['--goal', '500', '205', '0'], capture_output=True, text=True,
                         cwd=ROOT, timeout=60)
    assert run.returncode == 2 and "inside obstacle 'south_block_3'" in run.stderr
    run = subprocess.run(exe + ['--goal', '500', '101', '0', '--planner', 'bitstar',
                                '--until-found', '--seed', '2', '--plot',
                                str(tmp_path / 'bit.png')],
                         capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert run.returncode == 0 and 'found a path' in run.stdout
    assert 'leaked' not in run.stderr + run.stdout
