"""Tests of the landing-spot search (quad_emergency.core.landing) against known answers."""

import contextlib
import io
import json
import math
import os

import numpy as np
import pytest

from quad_emergency.core.landing import (
    energy_horizon, InsufficientEnergy, landing_config_from_mapping, LandingConfigError,
    LandingError, LandingSiteMap, load_landing_config, NoLandingSpot, PositionOutsideMap)
from quad_emergency.core.maps import load_map, map_from_mapping

MAPS = os.path.join(os.path.dirname(__file__), '..', 'maps')


def _load(name):
    return load_map(os.path.join(MAPS, f'{name}.yaml'))


def _square(*boxes, size=100.0):
    """Return a map of side ``size`` with the given ``(x0, y0, x1, y1)`` footprints."""
    obstacles = [{'name': f'b{k}', 'min': [x0, y0, 0], 'max': [x1, y1, 10]}
                 for k, (x0, y0, x1, y1) in enumerate(boxes)]
    return map_from_mapping({'name': 'square', 'bounds': {'min': [0, 0, 0],
                                                          'max': [size, size, 50]},
                             'obstacles': obstacles})


@pytest.fixture(scope='module')
def city():
    return LandingSiteMap.from_map(_load('paper_city'))


@pytest.fixture(scope='module')
def walls():
    return LandingSiteMap.from_map(_load('two_walls'))


def _gvd_points(site):
    rows, cols = np.nonzero(site.gvd)
    return site.x[cols], site.y[rows]


def test_two_walls_gvd_is_the_midline(walls):
    x, y = _gvd_points(walls)
    between = (x >= 40) & (x <= 160) & (y > 25) & (y < 75)
    assert np.all(np.abs(y[between] - 50.0) <= 1.0)          # within one cell
    columns = np.arange(40, 161)
    on_midline = np.isin(columns, x[between & (y == 50.0)])
    assert on_midline.all()                                   # and unbroken
    j = int(np.flatnonzero(walls.y == 50.0)[0])
    np.testing.assert_allclose(walls.clearance[j, 40:161], 25.0)
    spot = walls.select((100.0, 50.0, 20.0))
    assert spot.spot_w == (100.0, 50.0, 0.0)
    assert spot.clearance == 25.0 and spot.distance == 20.0
    assert spot.cost == pytest.approx(50000.0 / 25.0 + 20.0)


def test_coarser_resolution_keeps_the_midline():
    site = LandingSiteMap.from_map(_load('two_walls'), resolution=2.0)
    assert site.spacing == (2.0, 2.0) and site.blocked.shape == (51, 101)
    spot = site.select((101.0, 50.0, 20.0))
    assert spot.spot_w[1] == 50.0 and spot.spot_w[0] in (100.0, 102.0)
    # The wall faces y = 25 and 75 fall between nodes: each is snapped outward to the nearest
    # node (26, 74), so the clearance is conservative by half a cell.
    assert spot.clearance == 24.0
    odd = LandingSiteMap.from_map(_load('two_walls'), resolution=3.0)
    assert odd.spacing == pytest.approx((200.0 / 67, 100.0 / 33))   # edges stay on nodes


def test_single_box_spot_against_hand_computation():
    # The widest GVD vertex: map edges x = 100, y = 0 and the box corner (60, 40) equidistant:
    # (100 - c, c) with c = sqrt(2) (40 - c), c = 40 sqrt(2) / (1 + sqrt(2)) = 23.43 m.
    c = 40.0 * math.sqrt(2.0) / (1.0 + math.sqrt(2.0))
    site = LandingSiteMap.from_map(_load('single_box'))
    spot = site.select((80.0, 30.0, 10.0), a=1e6, b=1.0)
    assert math.dist(spot.spot_w[:2], (100.0 - c, c)) <= math.sqrt(2.0)
    assert abs(spot.clearance - c) <= 1.0
    # On the 1 m lattice the largest clearance is 23 m, at (77, 23), (77, 24) and (76, 23);
    # (77, 24) is the nearest to the vehicle.
    assert spot.spot_w == (77.0, 24.0, 0.0) and spot.clearance == 23.0
    assert spot.distance == pytest.approx(math.sqrt(3 ** 2 + 6 ** 2 + 10 ** 2))


def test_empty_square_gvd_is_its_medial_axis():
    site = LandingSiteMap.from_map(_square())
    x, y = _gvd_points(site)
    on_diagonal = (np.abs(x - y) <= 1.0) | (np.abs(x + y - 100.0) <= 1.0)
    assert on_diagonal.all() and x.size > 300             # four edges, four labels
    spot = site.select((10.0, 90.0, 5.0), a=1e6)
    assert spot.spot_w == (50.0, 50.0, 0.0) and spot.clearance == 50.0


def test_touching_footprints_are_one_obstacle():
    joined = LandingSiteMap.from_map(_square((20, 40, 50, 60), (50, 40, 80, 60)))
    apart = LandingSiteMap.from_map(_square((20, 40, 49, 60), (51, 40, 80, 60)))
    above_seam = (slice(62, 70), 50)
    assert not joined.gvd[above_seam].any()
    assert apart.gvd[above_seam].all()
    assert len(np.unique(joined.labels)) == 5 and len(np.unique(apart.labels)) == 6


def test_ties_go_to_the_smaller_distance(walls):
    # With b = 0 every midline node costs a / 25: the tie goes to the node below the vehicle
    # (without the rule the first node in (y, x) order, at x = 25, would win).
    for x in (60.0, 140.0):
        spot = walls.select((x, 50.0, 20.0), b=0.0)
        assert spot.spot_w == (x, 50.0, 0.0) and spot.distance == 20.0


def test_paper_result(city):
    spot = city.select((500.0, 500.0, 550.0), a=50000.0, b=1.0)
    assert spot.spot_w == (500.0, 101.0, 0.0)
    assert spot.clearance == 101.0
    assert spot.distance == pytest.approx(math.sqrt(399.0 ** 2 + 550.0 ** 2))
    assert spot.cost == pytest.approx(50000.0 / 101.0 + spot.distance)


def test_horizon_excludes_far_cells(city):
    horizon = 650.0
    spot = city.select((500.0, 500.0, 550.0), horizon=horizon)
    assert spot.distance <= horizon and spot.spot_w != (500.0, 101.0, 0.0)
    # Brute force over the GVD with the full clearance grid.
    rows, cols = np.nonzero(city.gvd)
    d = np.sqrt((city.x[cols] - 500.0) ** 2 + (city.y[rows] - 500.0) ** 2 + 550.0 ** 2)
    cost = 50000.0 / city.clearance[rows, cols] + d
    inside = d <= horizon
    assert spot.candidates == np.count_nonzero(inside)
    assert spot.cost == pytest.approx(cost[inside].min())
    with pytest.raises(NoLandingSpot, match='within the horizon of 500.0 m'):
        city.select((500.0, 500.0, 550.0), horizon=500.0)     # below the altitude


def test_min_clearance(walls):
    near = walls.select((100.0, 12.0, 20.0), a=1.0, b=1.0)
    assert near.clearance == pytest.approx(10.0, abs=1.0)      # the strip south of a wall
    wide = walls.select((100.0, 12.0, 20.0), a=1.0, b=1.0, min_clearance=20.0)
    assert wide.spot_w == (100.0, 50.0, 0.0) and wide.clearance == 25.0
    with pytest.raises(NoLandingSpot, match=r'clearance >= 30.0 m \(the largest there is 25'):
        walls.select((100.0, 12.0, 20.0), min_clearance=30.0)


def test_no_landable_cell():
    site = LandingSiteMap.from_map(_load('no_landing'))
    assert site.landable_count == 0
    with pytest.raises(NoLandingSpot, match="'no_landing' has no landable cell"):
        site.select((25.0, 25.0, 35.0))


def test_position_outside_the_map(walls):
    with pytest.raises(PositionOutsideMap, match=r'\(250.0, 50.0, 20.0\) m lies outside map'):
        walls.select((250.0, 50.0, 20.0))
    with pytest.raises(PositionOutsideMap):
        walls.select((100.0, 50.0, 60.0))                       # above the map
    with pytest.raises(LandingError, match='3 finite numbers'):
        walls.select((100.0, math.nan, 20.0))
    assert issubclass(PositionOutsideMap, ValueError)


@pytest.mark.parametrize('resolution, message', [
    (0.0, 'positive finite'), (-1.0, 'positive finite'), (math.nan, 'positive finite'),
    ('fine', 'must be a number'), (80.0, 'too coarse'), (0.01, 'more than the limit'),
])
def test_bad_resolution(resolution, message):
    with pytest.raises(LandingError, match=message):
        LandingSiteMap.from_map(_load('single_box') if resolution != 0.01
                                else _load('paper_city'), resolution)


def test_bad_weights(walls):
    with pytest.raises(LandingError, match='a must be a finite number > 0'):
        walls.select((100.0, 50.0, 20.0), a=0.0)
    with pytest.raises(LandingError, match='horizon must be > 0'):
        walls.select((100.0, 50.0, 20.0), horizon=-5.0)


def test_energy_horizon_against_hand_computation():
    # 16000 J usable at 44.9 W: 356.35 s; descent 550 m / 3 m/s = 183.33 s;
    # level leg 5 m/s * 173.01 s = 865.07 m; 3-D horizon hypot(865.07, 550) = 1025.11 m.
    level = 5.0 * (0.8 * 20000.0 / 44.9 - 550.0 / 3.0)
    assert level == pytest.approx(865.07, abs=0.01)
    horizon = energy_horizon(44.9, 550.0, 20000.0, 0.2, 5.0, 3.0)
    assert horizon == pytest.approx(1025.11, abs=0.01)
    assert load_landing_config().horizon(44.9, 550.0, 20000.0) == pytest.approx(horizon)
    assert energy_horizon(50.0, 0.0, 1000.0, 0.0, 2.0, 1.0) == pytest.approx(40.0)
    with pytest.raises(InsufficientEnergy, match='less than the 183.3 s needed'):
        energy_horizon(44.9, 550.0, 5000.0)
    with pytest.raises(LandingError, match='energy_reserve must be in'):
        energy_horizon(44.9, 550.0, 20000.0, energy_reserve=1.0)


def test_landing_config_file_and_errors():
    config = load_landing_config()
    assert (config.a, config.b, config.resolution) == (50000.0, 1.0, 1.0)
    good = {k: getattr(config, k) for k in ('a', 'b', 'resolution',
                                            'energy_reserve', 'cruise_speed',
                                            'descent_speed', 'min_clearance')}
    for key, value, message in [('energy_reserve', 1.5, 'energy_reserve: must be < 1, got 1.5'),
                                ('cruise_speed', -2.0, 'cruise_speed: must be > 0, got -2.0'),
                                ('a', 'big', "a: expected a number, got str 'big'")]:
        with pytest.raises(LandingConfigError, match=message):
            landing_config_from_mapping(dict(good, **{key: value}), where='landing.yaml')
    with pytest.raises(LandingConfigError, match='missing key'):
        landing_config_from_mapping({'a': 1.0}, where='landing.yaml')


def test_results_are_read_only_and_queries_independent(walls):
    with pytest.raises(ValueError):
        walls.clearance[1, 1] = 0.0
    first = walls.select((100.0, 50.0, 20.0))
    walls.select((30.0, 10.0, 5.0))
    assert walls.select((100.0, 50.0, 20.0)) == first


def _cli(*argv):
    from quad_emergency.cli import main
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(['landing-spot', *argv])
    return status, out.getvalue()


def test_cli_json_keys(tmp_path):
    png = tmp_path / 'spot.png'
    status, text = _cli('--map', os.path.join(MAPS, 'two_walls.yaml'), '--position', '100',
                        '50', '20', '--horizon', '300', '--json', '--plot', str(png))
    assert status == 0
    result = json.loads(text)
    assert list(result) == ['spot', 'clearance', 'distance', 'cost', 'candidates', 'horizon',
                            'time_ms']
    assert result['spot'] == [100.0, 50.0, 0.0] and result['horizon'] == 300.0
    assert result['time_ms'] > 0.0
    assert png.stat().st_size > 10000


def test_cli_energy_horizon_and_errors(capsys):
    status, text = _cli('--map', os.path.join(MAPS, 'single_box.yaml'), '--position', '80',
                        '30', '10', '--json')
    assert status == 0
    horizon = json.loads(text)['horizon']
    # The trim's relaxed-hover power for the paper vehicle is near 44.9 W (paper sec. III-C).
    assert load_landing_config().horizon(47.0, 10.0, 20000.0) < horizon
    assert horizon < load_landing_config().horizon(42.0, 10.0, 20000.0)
    status, _ = _cli('--map', os.path.join(MAPS, 'no_landing.yaml'), '--position', '25', '25',
                     '35', '--horizon', '100')
    assert status == 1
    assert 'has no landable cell' in capsys.readouterr().err
