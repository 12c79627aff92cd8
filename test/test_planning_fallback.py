"""Planner fallbacks (quad_emergency.core.planning): result codes, the escape from a start within
the margin, retries with smaller margins, and the free-descent check."""

import pickle

import numpy as np
import pytest
from test_planning import PAPER_CITY, _assert_clear, _town

from quad_emergency.core.maps import load_map, map_from_mapping
from quad_emergency.core.planning import PlanCode, Planner, PlanningError

GOAL_W = (500.0, 101.0, 0.0)      # the paper's landing spot on paper_city [m; world ENU]


@pytest.fixture(scope='module')
def city():
    return load_map(PAPER_CITY)


@pytest.fixture(scope='module')
def city_planner(city):
    return Planner(city)


@pytest.fixture(scope='module')
def town_planner():
    return Planner(_town())


def _gap_map(gap_y):
    """Return two full-height walls across a 200 m x 100 m map, ``gap_y`` [m] apart."""
    lo, hi = 50.0 - gap_y / 2.0, 50.0 + gap_y / 2.0
    return map_from_mapping({
        'name': 'gap', 'bounds': {'min': [0, 0, 0], 'max': [200, 100, 60]},
        'obstacles': [{'name': 'south', 'min': [90, 0, 0], 'max': [110, lo, 60]},
                      {'name': 'north', 'min': [90, hi, 0], 'max': [110, 100, 60]}]})


def _twin_map():
    """Return two 60 m tall blocks 12 m apart in x: their 10 m margins overlap at x 92..100."""
    return map_from_mapping({
        'name': 'twins', 'bounds': {'min': [0, 0, 0], 'max': [200, 100, 80]},
        'obstacles': [{'name': 'west', 'min': [50, 30, 0], 'max': [90, 70, 60]},
                      {'name': 'east', 'min': [102, 30, 0], 'max': [150, 70, 60]}]})


def _outside_inflated(planner, p):
    """Return True if p lies outside every inflated box (independent of the planner's code)."""
    for box in planner.map.obstacles:
        grown = box.inflated(planner.config.margin)
        if grown.contains(p):
            return False
    return True


# ---- the roof case of the mission (start sinks into the margin while spinning up) ----------

@pytest.mark.parametrize('sink', [0.04, 0.15])
def test_roof_start_within_the_margin_climbs_out(city, city_planner, sink):
    under = [b for b in city.obstacles
             if b.min[0] <= 530 <= b.max[0] and b.min[1] <= 500 <= b.max[1]]
    roof = max(b.max[2] for b in under)                      # centre_tower_e, 510 m
    start = np.array([530.0, 500.0, roof + 10.0 - sink])
    with pytest.raises(PlanningError, match='within the 10 m margin') as refused:
        city_planner.plan(start, GOAL_W, until_found=True, seed=0)
    assert refused.value.code is PlanCode.START_BLOCKED
    r = city_planner.plan(start, GOAL_W, until_found=True, seed=0, escape=True)
    assert r.found and r.code is PlanCode.OK and r.margin == 10.0
    assert np.array_equal(r.path[0], start) and np.array_equal(r.path[1], r.escape)
    assert np.array_equal(r.escape[:2], start[:2])                   # straight up ...
    assert roof + 10.0 < r.escape[2] < start[2] + 1.0                # ... just out of it
    assert np.array_equal(r.path[-1], GOAL_W) and r.length <= r.raw_length + 1e-9
    _assert_clear(city, r.path[1:], 10.0)        # the inflated boxes after the escape point
    _assert_clear(city, r.path[:2], 9.0)         # the escape leg: far from the raw roof
    assert city_planner.path_free(r.path[1:]) and not city_planner.path_free(r.path)


# ---- the escape point -------------------------------------------------------------------------

def test_start_beside_a_wall_retreats_sideways(town_planner):
    start = (35.0, 75.0, 50.0)                 # 5 m west of block_a (x >= 40, top 90 m)
    e = town_planner.escape_point(start)
    overshoot = town_planner.config.escape_overshoot
    assert e.code is PlanCode.OK and e.leg_clearance == 1.0
    assert np.allclose(e.point_w, (30.0 - overshoot, 75.0, 50.0))
    close = town_planner.escape_point((39.0, 75.0, 50.0))           # 1 m from the wall
    assert close.leg_clearance == 0.5 and np.allclose(close.point_w, e.point_w)
    r = town_planner.plan(start, (280, 290, 0), until_found=True, seed=1, escape=True)
    assert r.found and np.array_equal(r.path[1], e.point_w)
    _assert_clear(town_planner.map, r.path[1:], 10.0)
    _assert_clear(town_planner.map, r.path[:2], 4.9)


@pytest.mark.parametrize('z, expected', [
    (20.0, (96.0, 80.0 + 0.1, 20.0)),     # climb 50.1 m > 1.5 x sideways 28.1 m: sideways
    (35.0, (96.0, 52.0, 70.0 + 0.1)),     # climb 35.1 m <= 1.5 x 28.1 m: climb preferred
])
def test_start_within_two_overlapping_margins(z, expected):
    planner = Planner(_twin_map())
    start = (96.0, 52.0, z)                # 6 m from both blocks: leaving one enters the other
    assert not _outside_inflated(planner, (100.1, 52.0, z))         # the nearest faces ...
    assert not _outside_inflated(planner, (91.9, 52.0, z))          # ... lead into the other
    e = planner.escape_point(start)
    assert e.code is PlanCode.OK and np.allclose(e.point_w, expected)
    assert _outside_inflated(planner, e.point_w)
    r = planner.plan(start, (180, 50, 0), until_found=True, seed=0, escape=True)
    assert r.found and np.array_equal(r.escape, e.point_w)
    _assert_clear(planner.map, r.path[1:], 10.0)
    _assert_clear(planner.map, r.path[:2], 1.0 - 1e-6)


def test_escape_combines_the_faces_of_two_boxes():
    # The start is within the margin of 'west' only; leaving it east (x = 100.1) enters the
    # margin of 'east', which is short in y: the nearest exit takes 'west''s x face and
    # 'east''s y face (19.1 m), nearer than leaving 'west' north (28.1 m).
    planner = Planner(map_from_mapping({
        'name': 'tee', 'bounds': {'min': [0, 0, 0], 'max': [200, 100, 80]},
        'obstacles': [{'name': 'west', 'min': [50, 30, 0], 'max': [90, 70, 60]},
                      {'name': 'east', 'min': [106, 40, 0], 'max': [150, 60, 60]}]}))
    start = np.array([94.0, 52.0, 20.0])
    assert planner.map.obstacle_at(start, margin=10.0).name == 'west'
    assert not _outside_inflated(planner, (100.1, 52.0, 20.0))
    e = planner.escape_point(start)
    assert e.code is PlanCode.OK and np.allclose(e.point_w, (100.1, 70.1, 20.0))
    assert np.linalg.norm(e.point_w - start) == pytest.approx(np.hypot(6.1, 18.1))
    assert _outside_inflated(planner, e.point_w)


def test_start_in_a_raw_obstacle_or_walled_in(town_planner):
    with pytest.raises(PlanningError, match="inside obstacle 'block_a'") as inside:
        town_planner.plan((80, 75, 50), (280, 290, 0), escape=True)
    assert inside.value.code is PlanCode.START_IN_OBSTACLE
    e = town_planner.escape_point((80, 75, 50))
    assert e.point_w is None and e.code is PlanCode.START_IN_OBSTACLE
    pit = map_from_mapping({
        'name': 'pit', 'bounds': {'min': [0, 0, 0], 'max': [100, 100, 50]},
        'obstacles': [{'name': 'w', 'min': [40, 40, 0], 'max': [45, 60, 50]},
                      {'name': 'e', 'min': [55, 40, 0], 'max': [60, 60, 50]},
                      {'name': 's', 'min': [45, 40, 0], 'max': [55, 45, 50]},
                      {'name': 'n', 'min': [45, 55, 0], 'max': [55, 60, 50]}]})
    e = Planner(pit).escape_point((50, 50, 30))
    assert e.point_w is None and e.code is PlanCode.START_BLOCKED
    assert 'no point outside the 10 m margins' in e.message
    with pytest.raises(PlanningError, match='no point outside') as walled:
        Planner(pit).plan((50, 50, 30), (90, 90, 0), escape=True)
    assert walled.value.code is PlanCode.START_BLOCKED
    assert Planner(pit).escape_point((90, 90, 30)).code is PlanCode.OK      # needs none


# ---- retries with smaller margins -------------------------------------------------------------

def test_margin_fallback_finds_the_narrow_gap():
    planner = Planner(_gap_map(8.0), step=20.0)
    r = planner.plan_with_fallback((20, 50, 30), (180, 50, 0), margins=(5.0, 2.0, 0.5),
                                   until_found=True, samples=400, seed=0)
    assert r.found and r.code is PlanCode.OK and r.margin == 2.0
    assert [(m, c) for m, c, _ in r.attempts] == [
        (10.0, PlanCode.NO_VALID_PATH), (5.0, PlanCode.NO_VALID_PATH), (2.0, PlanCode.OK)]
    _assert_clear(planner.map, r.path, 2.0)
    assert planner.with_margin(2.0) is planner.with_margin(2.0)           # built once
    assert planner.with_margin(2.0).with_margin(10.0) is planner


def test_margin_fallback_stops_where_no_margin_helps(town_planner):
    r = town_planner.plan_with_fallback((80, 75, 50), (280, 290, 0), until_found=True)
    assert not r.found and r.code is PlanCode.START_IN_OBSTACLE and len(r.attempts) == 1
    r = town_planner.plan_with_fallback((20, 20, 100), (200, 80, 0), until_found=True)
    assert not r.found and r.code is PlanCode.GOAL_OCCUPIED and len(r.attempts) == 1
    r = town_planner.plan_with_fallback((20, 20, 100), (30, 75, 0), until_found=True, seed=0)
    assert r.found and r.margin == 5.0                 # 10 m from block_a: only 5 m fits
    assert r.attempts[0][1] is PlanCode.GOAL_OCCUPIED
    closed = Planner(_gap_map(8.0), step=20.0).plan_with_fallback(
        (20, 50, 30), (180, 50, 0), margins=(5.0,), samples=50, until_found=True, seed=0)
    assert not closed.found and closed.code is PlanCode.NO_VALID_PATH
    assert closed.reason.startswith('margin 10 m: no path within 50 iterations')
    with pytest.raises(ValueError, match='margins'):
        town_planner.plan_with_fallback((20, 20, 100), (280, 290, 0), margins=(-1.0,))


# ---- descending in place ----------------------------------------------------------------------

def test_descent_free_in_the_open_not_over_a_roof(city_planner, town_planner):
    assert city_planner.descent_free((500, 101, 100)).free
    over = city_planner.descent_free((530, 500, 519.85))
    assert not over.free and over.obstacle.name == 'centre_tower_e' and over.contact_z == 510
    assert "'centre_tower_e'" in over.message
    beside = town_planner.descent_free((35, 75, 50))           # 5 m west of block_a
    assert not beside.free and beside.obstacle.name == 'block_a' and beside.contact_z == 50
    assert town_planner.descent_free((35, 75, 50), lateral_margin=4.9).free
    assert not town_planner.descent_free((35, 75, 50), lateral_margin=5.0).free    # touches
    with pytest.raises(ValueError, match='lateral_margin'):
        town_planner.descent_free((35, 75, 50), lateral_margin=-1.0)


# ---- result codes -----------------------------------------------------------------------------

def test_codes_of_refusals_and_budgets(town_planner):
    cases = [((310, 20, 100), (280, 290, 0), PlanCode.START_OUTSIDE_MAP),
             ((20, 20, np.nan), (280, 290, 0), PlanCode.START_OUTSIDE_MAP),
             ((35, 75, 50), (280, 290, 0), PlanCode.START_BLOCKED),
             ((20, 20, 100), (20, 20, -1), PlanCode.GOAL_OUTSIDE_MAP),
             ((20, 20, 100), (35, 75, 0), PlanCode.GOAL_OCCUPIED)]
    for start, goal, code in cases:
        with pytest.raises(PlanningError) as exc:
            town_planner.plan(start, goal)
        assert exc.value.code is code, (start, goal, str(exc.value))
    with pytest.raises(PlanningError, match='vertical leg') as leg:
        Planner(_town(), floor_clearance=100.0).plan((20, 20, 140), (230, 230, 0))
    assert leg.value.code is PlanCode.GOAL_BLOCKED
    copy = pickle.loads(pickle.dumps(leg.value))
    assert copy.code is PlanCode.GOAL_BLOCKED and str(copy) == str(leg.value)
    closed = Planner(_gap_map(8.0))
    r = closed.plan((20, 50, 30), (180, 50, 0), until_found=True, time_s=0.05)
    assert not r.found and r.code is PlanCode.TIMEOUT and 'no path within 0.05 s' in r.reason
    r = closed.plan((20, 50, 30), (180, 50, 0), samples=100, seed=0)
    assert not r.found and r.code is PlanCode.NO_VALID_PATH
    r = town_planner.plan((20, 20, 100), (280, 290, 0), until_found=True, seed=0)
    assert r.found and r.code is PlanCode.OK and r.escape is None and r.margin == 10.0
