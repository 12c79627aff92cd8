"""Benchmark of the path planner on paper_city: time to first path, quality, OMPL comparisons."""

import math
import os
import statistics
import time

import numpy as np

from .timing import md_table
from ..core.maps import load_map
from ..core.planning import Planner, path_length

TITLE = 'Path planning (OMPL RRT* + shortening, paper Sec. IV.B)'
START_W = (500.0, 500.0, 550.0)
PAPER_SPOT_W = (500.0, 101.0, 0.0)
GOAL_FIRST_MS = 10.0      # median time to the first path, RRT*
GOAL_RATIO_1S = 1.02      # length after 1 s of planning / best-known length
VARIANTS = (   # how the paper's "step 50 m, rewire radius 150 m" can be put to OMPL's RRT*
    ('range 50, radius mode (default)', {}),
    ('range 50, radius mode, rewire factor 3', {'rewire_factor': 3.0}),
    ('range 150, radius mode', {'step': 150.0}),
    ('range 50, k-nearest', {'k_nearest': True}),
)


def _paper_city():
    here = os.path.dirname(os.path.abspath(__file__))
    return load_map(os.path.join(here, '..', '..', 'maps', 'paper_city.yaml'))


def _median(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(values) if values else math.nan


def _landing_spot(city):
    """Return the landing selector's spot for START_W, or None if it is unavailable."""
    try:
        from ..core.landing import find_landing_spot
        return tuple(find_landing_spot(city, START_W).spot_w)
    except Exception:  # noqa: BLE001 - the selector is another module; report, don't fail
        return None


def _paper_shortened(planner, result):
    """Return (length, ms) of the paper's shortening applied to ``result.raw_path``."""
    t0 = time.perf_counter()
    path = planner.shorten(result.raw_path)
    return path_length(path), (time.perf_counter() - t0) * 1e3


def _taut(planner, result):
    """Return (length, ms) of the taut shortening (``Planner.tighten``) of the raw path."""
    t0 = time.perf_counter()
    path = planner.tighten(result.raw_path)
    return path_length(path), (time.perf_counter() - t0) * 1e3


def _run_queries(tool, goal, seeds, **kwargs):
    """Plan once per seed with OMPL's simplifier; add the paper's and the taut shortening."""
    out = []
    for seed in seeds:
        r = tool.plan(START_W, goal, seed=seed, shortening='ompl', **kwargs)
        if r.found:
            r.paper_length, r.paper_ms = _paper_shortened(tool, r)
            r.taut_length, r.taut_ms = _taut(tool, r)
        else:
            r.paper_length, r.paper_ms = math.inf, 0.0
            r.taut_length, r.taut_ms = math.inf, 0.0
        out.append(r)
    return out


def _ratio(value, best):
    return f'{value / best:.3f}' if math.isfinite(value) else 'n/a'


def _radius_table(planner):
    """Return OMPL's radius-mode rewire radius r(n) = min(range, r_rrt (log n / n)^(1/3))."""
    cfg = planner.config
    extent = planner.bounds_max - np.array([*planner.bounds_min[:2], planner.floor_z])
    measure = float(np.prod(extent))
    unit_ball = 4.0 / 3.0 * math.pi
    r_star = (2.0 * (1.0 + 1.0 / 3.0) * measure / unit_ball) ** (1.0 / 3.0)
    rows = []
    for n in (300, 2000, 40000, 10 ** 6):
        shrink = (math.log(n) / n) ** (1.0 / 3.0)
        r11 = cfg.rewire_factor * r_star * shrink
        rows.append([f'{n:,}', f'{r11:.0f}', f'{min(50.0, r11):.0f}', f'{min(150.0, r11):.0f}',
                     f'{math.ceil(cfg.rewire_factor * math.e * (1 + 1 / 3) * math.log(n))}'])
    header = ['tree size n', f'r(n), factor {cfg.rewire_factor:g} [m]', 'range 50: radius [m]',
              'range 150: radius [m]', 'k-nearest: k']
    return md_table(header, rows)


def _check_cost(planner, goal):
    """Time the motion checks of one 2000-sample query: grid + scalar vs numpy per segment."""
    segments = []
    check = planner.segment_free

    def record(p0, p1):
        segments.append((p0, p1))
        return check(p0, p1)

    planner.segment_free = record
    try:
        r = planner.plan(START_W, goal, samples=2000, seed=1, shortening='none')
    finally:
        del planner.segment_free
    a = np.array([s[0] for s in segments])
    b = np.array([s[1] for s in segments])
    t0 = time.perf_counter()
    fast = [planner.segment_free(p, q) for p, q in segments]
    t1 = time.perf_counter()
    full = [bool(planner.segments_free(p[None], q[None])[0]) for p, q in zip(a, b)]
    t2 = time.perf_counter()
    assert fast == full
    n = len(segments)
    return r, n, (t1 - t0) / n * 1e6, (t2 - t1) / n * 1e6


def run(quick=False):
    """Run the planning benchmark on paper_city; return Markdown."""
    seeds = range(5) if quick else range(21)
    seeds_1s = range(3) if quick else range(9)
    long_s = 5.0 if quick else 20.0
    city = _paper_city()
    selector = _landing_spot(city)
    goal = PAPER_SPOT_W
    base = Planner(city)
    lines = [f'Map `paper_city` ({len(city.obstacles)} cuboids, margin '
             f'{base.config.margin:g} m, floor clearance {base.config.floor_clearance:g} m), '
             f'start {START_W}, goal = the paper\'s landing spot {goal}; the landing selector '
             f'(`core.landing`) picks {selector} '
             f"({'the same' if selector == goal else 'DIFFERENT; the paper spot is used'}). "
             f'Medians over {len(seeds)} seeds ({len(seeds_1s)} for the 1-s runs). '
             f'"paper" = the vertex search of Sec. IV.B, "ompl" = `PathSimplifier.simplifyMax`.',
             '']

    # Best-known length: long anytime runs (informed RRT*, BIT*) with both shortenings.
    best_runs = []
    for name in ('informedrrtstar', 'bitstar'):
        r = base.plan(START_W, goal, planner=name, time_s=long_s, seed=100,
                      shortening='ompl')
        shortest = min(r.length, _paper_shortened(base, r)[0], _taut(base, r)[0])
        best_runs.append((name, r, shortest))
    candidates = [b[2] for b in best_runs]

    # Scenario (ii): time to the first path, per planner.
    first = {}
    for name in ('rrtstar', 'rrtconnect', 'bitstar', 'informedrrtstar'):
        first[name] = _run_queries(base, goal, seeds, planner=name, until_found=True)
    # Scenario (i) and the rewire-radius mapping.
    fixed, first_var, anytime = {}, {}, {}
    for label, overrides in VARIANTS:
        p = Planner(city, **overrides)
        fixed[label] = _run_queries(p, goal, seeds, samples=2000)
        first_var[label] = (first['rrtstar'] if not overrides else
                            _run_queries(p, goal, seeds, until_found=True))
        if 'rewire_factor' not in overrides:
            anytime[label] = _run_queries(p, goal, seeds_1s, time_s=1.0)
    for name in ('informedrrtstar', 'bitstar'):
        anytime[f'{name} (range 50)'] = _run_queries(base, goal, seeds_1s, planner=name,
                                                     time_s=1.0)
    for group in (first, fixed, anytime):
        for results in group.values():
            candidates += [min(r.length, r.paper_length, r.taut_length)
                           for r in results if r.found]
    best = min(candidates)

    lines += ['### Best-known length', '',
              f'Best-known length **{best:.1f} m** (minimum over every path of this run; the '
              f'long runs of {long_s:g} s each gave '
              + ', '.join(f'{n} {v:.1f} m ({r.iterations:,} iterations)'
                          for n, r, v in best_runs)
              + f'). Straight line start -> goal (blocked): '
              f'{math.dist(START_W, goal):.1f} m.', '']

    rows = []
    for name, results in first.items():
        rows.append([name, f'{sum(r.found for r in results)}/{len(results)}',
                     f'{_median(r.solve_ms for r in results):.2f}',
                     f'{_median(r.solve_ms + r.paper_ms for r in results):.2f}',
                     f'{_median(r.iterations for r in results):.0f}',
                     _ratio(_median(r.raw_length for r in results), best),
                     _ratio(_median(r.paper_length for r in results), best),
                     _ratio(_median(r.length for r in results), best),
                     f'{_median(r.paper_ms for r in results):.2f}',
                     f'{_median(r.shorten_ms for r in results):.2f}'])
    lines += ['### Scenario (ii): until the first path', '',
              md_table(['planner', 'found', 'time to first path [ms]', '+ paper shortening [ms]',
                        'iterations', 'raw / best', 'paper / best', 'ompl / best',
                        'paper shortening [ms]', 'ompl simplify [ms]'], rows), '']
    t_first = _median(r.solve_ms for r in first['rrtstar'])
    lines.append(f'- RRT* time to first path: {t_first:.2f} ms median (goal <= '
                 f"{GOAL_FIRST_MS:g} ms: {'met' if t_first <= GOAL_FIRST_MS else 'MISSED'}).")
    lines.append('')

    rows = []
    for label, results in fixed.items():
        rows.append([label, f'{sum(r.found for r in results)}/{len(results)}',
                     f'{_median(r.solve_ms for r in results):.1f}',
                     f'{_median(r.motion_checks for r in results):.0f}',
                     _ratio(_median(r.raw_length for r in results), best),
                     _ratio(_median(r.paper_length for r in results), best),
                     _ratio(_median(r.length for r in results), best)])
    lines += ['### Scenario (i): 2000 samples, and the rewire-radius mapping', '',
              md_table(['RRT* setting', 'success', 'time [ms]', 'motion checks',
                        'raw / best', 'paper / best', 'ompl / best'], rows), '']

    rows = []
    for label, results in first_var.items():
        rows.append([label, f'{_median(r.solve_ms for r in results):.2f}',
                     f'{_median(r.iterations for r in results):.0f}',
                     _ratio(_median(r.raw_length for r in results), best),
                     _ratio(_median(r.paper_length for r in results), best)])
    lines += ['OMPL\'s RRT* connects and rewires only within `range` in both modes (k-nearest '
              'neighbours farther than `range` are skipped), so the rewire factor and '
              'k-nearest rows repeat the default\'s paths and motion checks exactly; only '
              '`range` changes the tree.', '',
              'First path with each setting:', '',
              md_table(['RRT* setting', 'time to first path [ms]', 'iterations', 'raw / best',
                        'paper / best'], rows), '',
              'OMPL radius-mode rewire radius on this map (state space 1000 x 1000 x 590 m; '
              'r_rrt = factor (2 (1 + 1/3) mu / zeta_3)^(1/3)):', '', _radius_table(base), '']

    rows = []
    for label, results in anytime.items():
        rows.append([label, f'{_median(r.iterations for r in results):,.0f}',
                     _ratio(_median(r.raw_length for r in results), best),
                     _ratio(_median(r.paper_length for r in results), best),
                     _ratio(_median(r.taut_length for r in results), best),
                     _ratio(_median(r.length for r in results), best),
                     f'{_median(r.taut_ms for r in results):.1f}'])
    lines += ['### Anytime: length after 1 s of planning', '',
              md_table(['planner / RRT* setting', 'iterations', 'raw / best', 'paper / best',
                        'taut / best', 'ompl / best', 'taut shortening [ms]'], rows), '']
    taut = _median(r.taut_length for r in anytime[VARIANTS[0][0]]) / best
    ratio = _median(r.paper_length for r in anytime[VARIANTS[0][0]]) / best
    inf_ratio = _median(r.paper_length for r in anytime['informedrrtstar (range 50)']) / best
    lines.append(f'- RRT* (paper settings) + paper shortening after 1 s: {ratio:.3f} x best '
                 f"(goal <= {GOAL_RATIO_1S} x: {'met' if ratio <= GOAL_RATIO_1S else 'MISSED'}); "
                 f'informed RRT* + paper shortening: {inf_ratio:.3f} x.')
    lines.append(f'- RRT* (paper settings) + taut shortening (the default: the paper\'s vertex '
                 f'search repeated on vertices added every 10 m) after 1 s: {taut:.3f} x best '
                 f"(goal <= {GOAL_RATIO_1S} x: {'met' if taut <= GOAL_RATIO_1S else 'MISSED'}).")
    lines.append('')

    r, n, fast_us, numpy_us = _check_cost(base, goal)
    lines += ['### Collision-check cost (profile of one 2000-sample RRT* query)', '',
              md_table(['motion checks', 'query time [ms]', 'grid + scalar slab [us/check]',
                        'numpy vectorised, per segment [us/check]',
                        'checks share of query (grid)'],
                       [[f'{n:,}', f'{r.solve_ms:.1f}', f'{fast_us:.1f}', f'{numpy_us:.1f}',
                         f'{n * fast_us / 1e3 / r.solve_ms:.0%}']]), '']
    return '\n'.join(lines)
