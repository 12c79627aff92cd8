"""The campaign report: DIR/report.md and its figures, built from the stored table alone.

Contents: the success rate (``landed``) with its 95 % Wilson score interval, the counts per
outcome, the safety goals (collisions, declarations before the failure, wrong isolations),
distributions of the scored quantities, the start points by outcome on each map, the success
rate binned against each dispersed parameter, two sensitivity rankings over the same random
runs, and the failed runs with their reproduction commands (a plant file each, in
DIR/repro/).

Sensitivity (no design of its own is needed: both work on the campaign's random sample):

* Monte Carlo filtering (regional sensitivity, Saltelli et al., *Global Sensitivity
  Analysis*, ch. 5): for each parameter the two-sample Kolmogorov-Smirnov distance between
  its values in the runs that met every goal and in those that did not, with the test's
  p-value; a large distance names the parameter region the failures come from.
* SALib's delta moment-independent measure (Borgonovo 2007, ``SALib.analyze.delta``) of
  each continuous result (altitude loss, peak tilt, touchdown speed, minimum clearance,
  energy, detection latency) with respect to every numeric parameter.
"""

import math
import os

import numpy as np

from ..core.campaign.run import RESULTS, SUCCESS, reproduction, write_plant
from ..core.campaign.sampling import NUMERIC_PARAMETERS, PARAMETERS
from .store import existing_campaign

#: z of the two-sided 95 % normal quantile.
Z95 = 1.959963984540054
#: The distributions drawn: (column, axis label).
DISTRIBUTIONS = (
    ('detection_latency', 'detection latency [s]'),
    ('altitude_loss_before_planning', 'altitude loss in the spin-up [m]'),
    ('peak_tilt', 'peak tilt of the spin axis [deg]'),
    ('touchdown_speed', 'touchdown speed [m/s]'),
    ('min_clearance', 'min obstacle clearance [m]'),
    ('energy_used', 'energy used [J]'),
    ('path_ratio', 'path length / straight line [-]'),
    ('planning_ms', 'spot + path wall time [ms]'),
    ('battery_left', 'battery left at the end [J]'),
)
#: The continuous results ranked by the delta measure.
#: The independent-noise column of :func:`delta_rankings` (its delta is the estimator's floor).
NOISE_COLUMN = '(independent noise)'
DELTA_OUTPUTS = ('altitude_loss_before_planning', 'peak_tilt', 'touchdown_speed', 'min_clearance',
                 'energy_used', 'detection_latency')
#: Quantile bins of the binned success rates.
BINS = 5
#: Parameters derived from the sampled ones (name, what): analysed like them.
DERIVED = (('inertia_ratio', 'Izz factor / mean of the Ixx and Iyy factors (the spinning '
                             "body's gyroscopic coupling scales with Izz - Ixx)"),)


def with_derived(frame):
    """Return the table with the :data:`DERIVED` columns added."""
    frame = frame.copy()
    frame['inertia_ratio'] = frame['inertia_scale_z'] / (
        (frame['inertia_scale_x'] + frame['inertia_scale_y']) / 2.0)
    return frame


def analysed_parameters():
    """Return the numeric parameters and the derived ones (the inputs of the analyses)."""
    return NUMERIC_PARAMETERS + tuple(name for name, _ in DERIVED)


def wilson_interval(successes, n, z=Z95):
    """Return the Wilson score interval (low, high) of a binomial proportion.

    Parameters
    ----------
    successes, n : int
        Successes and trials (``n >= 0``; ``n = 0`` gives (0, 1)).
    z : float
        Normal quantile (1.96: 95 %).
    """
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def goals_met(frame):
    """Return a boolean Series: landed, no collision, no early declaration, right rotors."""
    return (frame['outcome'] == SUCCESS) & ~frame['declared_early'] & ~frame['wrong_isolation']


def binned_success(frame, bins=BINS):
    """Return ``{parameter: (centres, rates, lower, upper, counts)}`` of the landed rate.

    Numeric parameters are cut at their quantiles into ``bins`` bins; the map and the failed
    rotor(s) are grouped by value.
    """
    ok = (frame['outcome'] == SUCCESS).to_numpy()
    out = {}
    for name in ('map', 'failed_rotor') + analysed_parameters():
        values = frame[name].to_numpy()
        if name in ('map', 'failed_rotor'):
            keys = sorted(set(values))
            groups = [values == k for k in keys]
            centres = list(keys)
        else:
            edges = np.unique(np.quantile(values.astype(float), np.linspace(0, 1, bins + 1)))
            if len(edges) < 2:
                continue
            index = np.clip(np.searchsorted(edges, values, side='right') - 1, 0,
                            len(edges) - 2)
            groups = [index == k for k in range(len(edges) - 1)]
            centres = list((edges[:-1] + edges[1:]) / 2.0)
        counts = [int(g.sum()) for g in groups]
        wins = [int(ok[g].sum()) for g in groups]
        bounds = [wilson_interval(w, c) for w, c in zip(wins, counts)]
        out[name] = (centres, [w / c if c else math.nan for w, c in zip(wins, counts)],
                     [b[0] for b in bounds], [b[1] for b in bounds], counts)
    return out


def filtering_ranking(frame):
    """Return [(parameter, KS distance, p-value, failure median, success median)], ranked.

    Monte Carlo filtering: the runs are split by :func:`goals_met`; empty if either side has
    no run.
    """
    from scipy.stats import ks_2samp
    good = goals_met(frame).to_numpy()
    if good.all() or not good.any():
        return []
    out = []
    for name in analysed_parameters():
        x = frame[name].to_numpy(dtype=float)
        res = ks_2samp(x[~good], x[good])
        out.append((name, float(res.statistic), float(res.pvalue),
                    float(np.median(x[~good])), float(np.median(x[good]))))
    return sorted(out, key=lambda r: -r[1])


def delta_rankings(frame, seed=0):
    """Return ``{output: (ranking, floor)}``: ``[(parameter, delta, half-width), ...]`` ranked.

    SALib's delta moment-independent measure on the campaign's runs (the given-data
    estimator: no design of its own); outputs with fewer than 20 finite values are skipped.
    The bootstrap is seeded with ``seed + 1``: SALib seeds numpy only for a truthy seed, so
    ``seed=0`` left the ranking to the global generator, and two reports of the same table
    named different leading parameters (2026-12-22). ``floor`` is the delta of a column of
    independent uniform noise analysed with them: what a parameter without any effect scores
    with this many runs (about 0.3 at 1000 runs); only values well above it rank anything.
    """
    from SALib.analyze import delta
    names = [n for n in analysed_parameters() if np.ptp(frame[n].to_numpy(dtype=float)) > 0.0]
    noise = np.random.default_rng(seed).uniform(size=len(frame))
    x_all = np.column_stack([frame[names].to_numpy(dtype=float), noise])
    problem = {'num_vars': len(names) + 1, 'names': names + [NOISE_COLUMN],
               'bounds': [[float(x_all[:, k].min()), float(x_all[:, k].max())]
                          for k in range(len(names) + 1)]}
    out = {}
    for output in DELTA_OUTPUTS:
        y = frame[output].to_numpy(dtype=float)
        finite = np.isfinite(y)
        if finite.sum() < 20 or np.ptp(y[finite]) == 0.0:
            continue
        res = delta.analyze(problem, x_all[finite], y[finite], num_resamples=10,
                            seed=int(seed) + 1, method='delta')
        # SALib >= 1.5 reports the bias-corrected ("balanced") estimator under its own key
        key = 'delta' if 'delta' in res else 'delta_balanced'
        ranked = sorted(zip(names, res[key][:-1], res[f'{key}_conf'][:-1]),
                        key=lambda r: -r[1])
        out[output] = ([(n, float(d), float(c)) for n, d, c in ranked], float(res[key][-1]))
    return out


def write_report(out_dir, stats=None):
    """Build DIR/report.md, its PNGs and the reproduction files from the stored table.

    Parameters
    ----------
    out_dir : str
        The campaign folder.
    stats : dict, optional
        The throughput of the session that just ran (:func:`~.runner.run_campaign`).

    Returns
    -------
    str
        The path of report.md.
    """
    from ..core.campaign.run import WORKER_CACHE
    from ..plotting.campaign import plot_binned, plot_distributions, plot_starts
    store, meta, config = existing_campaign(out_dir)
    frame = with_derived(store.compact())
    figures = os.path.join(out_dir, 'figures')
    lines = _summary(meta, frame, stats)
    if len(frame):
        plot_distributions(frame, DISTRIBUTIONS, os.path.join(figures, 'distributions.png'))
        lines += ['## Distributions', '', '![distributions](figures/distributions.png)', '',
                  _quantile_table(frame), '']
        lines += ['## Start points by outcome', '']
        maps = WORKER_CACHE.obstacle_maps(config)
        for path, obstacle_map in maps.items():
            part = frame[frame['map'] == obstacle_map.name]
            if len(part):
                name = f'starts_{obstacle_map.name}.png'
                plot_starts(part, obstacle_map, os.path.join(figures, name))
                lines += [f'![{obstacle_map.name}](figures/{name})', '']
        binned = binned_success(frame)
        plot_binned(binned, os.path.join(figures, 'binned_success.png'))
        lines += ['## Success rate against each dispersed parameter', '',
                  f'Quantile bins ({BINS} per numeric parameter), 95 % Wilson intervals.', '',
                  '![binned](figures/binned_success.png)', '']
        lines += _sensitivity(frame, figures)
    lines += _failures(config, meta, frame, out_dir)
    lines += _columns()
    path = os.path.join(out_dir, 'report.md')
    with open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(lines).rstrip() + '\n')
    return path


def _summary(meta, frame, stats):
    n = len(frame)
    wins = int((frame['outcome'] == SUCCESS).sum())
    low, high = wilson_interval(wins, n)
    good = int(goals_met(frame).sum()) if n else 0
    lines = [f'# Campaign report: {n} runs (seed {meta["seed"]})', '',
             f'Command: `{meta["command"]}`', '',
             f'Campaign file: `{os.path.relpath(meta["config_file"])}`', '',
             '## Result', '',
             '| quantity | value |', '|---|---|',
             f'| landed | {wins} of {n} = {100.0 * wins / max(n, 1):.2f} % (95 % Wilson '
             f'interval {100 * low:.2f} - {100 * high:.2f} %) |',
             f'| met every goal (landed, no early declaration, right rotors) | {good} of {n} |',
             f'| collisions | {int((frame["outcome"] == "collision").sum())} |',
             f'| declarations before the failure | {int(frame["declared_early"].sum())} |',
             f'| wrong isolations (declared rotors differ from the failed ones) | '
             f'{int(frame["wrong_isolation"].sum())} |', '']
    lines += ['| outcome | runs |', '|---|---|']
    for outcome, count in frame['outcome'].value_counts().items():
        lines.append(f'| {outcome} | {count} |')
    lines += ['', '| failed rotor(s) | runs | landed | wrong isolation |', '|---|---|---|---|']
    for rotors, part in frame.groupby('failed_rotor'):
        lines.append(f'| {rotors} | {len(part)} | {int((part["outcome"] == SUCCESS).sum())} | '
                     f'{int(part["wrong_isolation"].sum())} |')
    lines += ['', '| map | runs | landed |', '|---|---|---|']
    for name, part in frame.groupby('map'):
        lines.append(f'| {name} | {len(part)} | {int((part["outcome"] == SUCCESS).sum())} |')
    lines.append('')
    if stats and stats.get('runs'):
        lines += [f'Last session: {stats["runs"]} runs in {stats["wall_s"]:.0f} s, '
                  f'{stats["runs_per_min"]:.1f} runs/min ({stats["engine"]}).', '']
    wall = frame['wall_time'].to_numpy(dtype=float) if n else np.array([])
    if wall.size:
        lines += [f'Wall time per run (on the worker): median {np.median(wall):.1f} s, '
                  f'90th percentile {np.quantile(wall, 0.9):.1f} s, max {wall.max():.1f} s; '
                  f'simulated {frame["sim_time"].sum():.0f} s in all.', '']
    return lines


def _quantile_table(frame):
    rows = ['| quantity | median | 5 % | 95 % | max |', '|---|---|---|---|---|']
    for name, label in DISTRIBUTIONS:
        v = frame[name].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if v.size:
            q = np.quantile(v, [0.5, 0.05, 0.95])
            rows.append(f'| {label} | {q[0]:.3g} | {q[1]:.3g} | {q[2]:.3g} | {v.max():.3g} |')
    return '\n'.join(rows)


def _sensitivity(frame, figures):
    from ..plotting.campaign import plot_sensitivity
    lines = ['## Sensitivity', '']
    ranking = filtering_ranking(frame)
    if ranking:
        plot_sensitivity([(r[0], r[1]) for r in ranking],
                         os.path.join(figures, 'sensitivity_failures.png'),
                         'Monte Carlo filtering: KS distance, goal met vs missed')
        lines += ['What separates the runs that missed a goal from the others (Monte Carlo '
                  'filtering: two-sample Kolmogorov-Smirnov distance of each parameter; the '
                  'medians show the direction):', '',
                  '| parameter | KS distance | p-value | median, missed | median, met |',
                  '|---|---|---|---|---|']
        for name, dist, p, bad, good in ranking[:12]:
            lines.append(f'| {name} | {dist:.3f} | {p:.2g} | {bad:.4g} | {good:.4g} |')
        lines += ['', '![filtering](figures/sensitivity_failures.png)', '']
    else:
        lines += ['Every run met every goal (or none did): no filtering ranking.', '']
    deltas = delta_rankings(frame) if len(frame) >= 20 else {}
    if deltas:
        lines += ['Delta moment-independent measure (SALib, Borgonovo 2007) of each result, '
                  'the three largest parameters, and the floor: the delta of a column of '
                  'independent noise analysed with them (a parameter without effect scores '
                  'about that; only values well above it, beyond their +- half-widths, say '
                  'what drives a result):', '', '| result | 1st | 2nd | 3rd | floor |',
                  '|---|---|---|---|---|']
        for output, (ranked, floor) in deltas.items():
            cells = [f'{n} {d:.2f} +- {c:.2f}' for n, d, c in ranked[:3]]
            lines.append(f'| {output} | ' + ' | '.join(cells) + f' | {floor:.2f} |')
        first = next(iter(deltas))
        plot_sensitivity([(n, d) for n, d, _ in deltas[first][0]],
                         os.path.join(figures, f'delta_{first}.png'),
                         f'delta measure of {first}')
        lines += ['', f'![delta](figures/delta_{first}.png)', '']
    return lines


def _failures(config, meta, frame, out_dir):
    bad = frame[~goals_met(frame)]
    lines = [f'## Runs that missed a goal ({len(bad)})', '']
    if not len(bad):
        return lines + ['None.', '']
    repro = os.path.join(out_dir, 'repro')
    os.makedirs(repro, exist_ok=True)
    lines += ['Each line flies the run again (`quad-emergency mission`; the plant file in '
              'repro/ beside this report holds its dispersed vehicle and sensors; paths are '
              'relative to the folder the report was built in, the repository root for the '
              'committed reports).', '']
    for row in bad.to_dict('records'):
        plant = os.path.join(repro, f'run_{int(row["run"]):05d}.yaml')
        write_plant(config, row, plant)
        why = [row['outcome']] + (['declared before the failure'] if row['declared_early']
                                  else []) \
            + ([f'declared {row["declared_rotors"]}'] if row['wrong_isolation'] else [])
        lines += [f'- run {int(row["run"])}: {row["map"]}, rotor {row["failed_rotor"]}, '
                  f'{", ".join(why)} (phase {row["phase"]}'
                  + (f', {row["refusal"]}' if row['refusal'] else '') + ')',
                  f'  `{reproduction(config, row, os.path.relpath(plant))}`']
    return lines + ['']


def _columns():
    lines = ['## Table columns (runs.parquet)', '', '| column | unit | meaning |', '|---|---|---|']
    for name, unit, what in PARAMETERS + RESULTS:
        lines.append(f'| {name} | {unit} | {what} |')
    lines.append('')
    for name, what in DERIVED:
        lines.append(f'Derived for the analyses (not stored): `{name}`, {what}.')
    return lines


__all__ = ['DERIVED', 'analysed_parameters', 'binned_success', 'delta_rankings',
           'filtering_ranking', 'goals_met', 'wilson_interval', 'with_derived', 'write_report']
