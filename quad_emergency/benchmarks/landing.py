"""Benchmark of the landing-spot search: grid + GVD build and selection vs scipy's EDT."""

import os

import numpy as np
from scipy import ndimage

from .timing import md_table, median_time
from ..core.landing import LandingSiteMap
from ..core.maps import load_map, map_from_mapping

TITLE = 'Landing spot (GVD + eq. (path_cost))'
GOAL_MS = 60.0        # 1 km^2 at 1 m, grid build + selection
GOAL_RATIO = 1.5      # ... relative to scipy's distance_transform_edt alone, same grid
START_W = (500.0, 500.0, 550.0)


def _paper_city():
    here = os.path.dirname(os.path.abspath(__file__))
    return load_map(os.path.join(here, '..', '..', 'maps', 'paper_city.yaml'))


def _tiled(city, copies=2):
    """Return ``city`` repeated ``copies`` x ``copies`` times (2 x 2: 2 km x 2 km)."""
    size = np.subtract(city.bounds.max, city.bounds.min)[:2]
    obstacles = []
    for i in range(copies):
        for j in range(copies):
            dx, dy = i * size[0], j * size[1]
            obstacles += [{'name': f'{b.name}_{i}{j}',
                           'min': [b.min[0] + dx, b.min[1] + dy, b.min[2]],
                           'max': [b.max[0] + dx, b.max[1] + dy, b.max[2]]}
                          for b in city.obstacles]
    hi = [city.bounds.max[0] + (copies - 1) * size[0],
          city.bounds.max[1] + (copies - 1) * size[1], city.bounds.max[2]]
    return map_from_mapping({'name': f'{city.name}_x{copies * copies}',
                             'bounds': {'min': list(city.bounds.min), 'max': hi},
                             'obstacles': obstacles})


def _measure(obstacle_map, repeat):
    site = LandingSiteMap.from_map(obstacle_map)
    free = ~site.blocked
    spot = site.select(START_W)
    t = {
        'full': median_time(lambda: LandingSiteMap.from_map(obstacle_map).select(START_W),
                            repeat=repeat)[0],
        'select': median_time(lambda: site.select(START_W), repeat=repeat)[0],
        'edt': median_time(lambda: ndimage.distance_transform_edt(free), repeat=repeat)[0],
        'edt_idx': median_time(lambda: ndimage.distance_transform_edt(
            free, return_indices=True), repeat=repeat)[0],
        'ft': median_time(lambda: ndimage.distance_transform_edt(
            free, return_distances=False, return_indices=True), repeat=repeat)[0],
    }
    return site, spot, t


def run(quick=False):
    """Time the 1 km^2 paper city and a 2 km x 2 km tiling of it; return Markdown."""
    repeat = 5 if quick else 21
    city = _paper_city()
    rows, verdicts = [], []
    for label, omap in (('paper_city, 1 km x 1 km', city),
                        ('paper_city 2 x 2, 2 km x 2 km', _tiled(city))):
        site, spot, t = _measure(omap, repeat)
        ratio = t['full'] / t['edt']
        nodes = site.blocked.size
        rows.append([label, f'{nodes:,}', f'{site.gvd_count:,}',
                     f"{t['full'] * 1e3:.1f}", f"{t['select'] * 1e3:.2f}",
                     f"{t['edt'] * 1e3:.1f}", f"{t['edt_idx'] * 1e3:.1f}",
                     f"{t['ft'] * 1e3:.1f}", f'{ratio:.2f}',
                     f"({spot.spot_w[0]:g}, {spot.spot_w[1]:g})"])
        if omap is city:
            verdicts.append(
                f"- 1 km^2 at 1 m: {t['full'] * 1e3:.1f} ms (goal <= {GOAL_MS:g} ms: "
                f"{'met' if t['full'] * 1e3 <= GOAL_MS else 'MISSED'}); "
                f'{ratio:.2f} x the EDT alone (goal <= {GOAL_RATIO} x: '
                f"{'met' if ratio <= GOAL_RATIO else 'MISSED'}).")
    header = ['map (1 m grid)', 'nodes', 'GVD nodes', 'build + select [ms]', 'select [ms]',
              'EDT [ms]', 'EDT + indices [ms]', 'feature transform [ms]',
              'build + select / EDT', 'spot']
    notes = (
        '"EDT" is `scipy.ndimage.distance_transform_edt(free)` alone on the same grid, '
        '"EDT + indices" the same with `return_indices=True`, "feature transform" with '
        '`return_distances=False, return_indices=True` (what the build calls: distances '
        'are computed at the GVD nodes only). "build + select" is '
        '`LandingSiteMap.from_map(map).select((500, 500, 550))` from scratch; "select" is '
        'one query on a built map (what a node pays per new vehicle position). '
        f'Medians of {repeat} runs.')
    return '\n'.join([md_table(header, rows), '', notes, ''] + verdicts)
