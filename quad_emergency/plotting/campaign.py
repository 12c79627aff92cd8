"""Figures of a Monte Carlo campaign: distributions, start points by outcome, binned success."""

import math

import numpy as np

from . import save

#: A colour per outcome (the rest grey).
OUTCOME_COLOURS = {'landed': '#2ca02c', 'crashed': '#d62728', 'collision': '#000000',
                   'diverged': '#9467bd', 'timeout': '#ff7f0e', 'completed': '#1f77b4',
                   'airborne': '#17becf'}


def plot_distributions(frame, columns, path):
    """Histogram each of ``columns`` ((name, label) pairs) of the table, landed vs not."""
    import matplotlib.pyplot as plt
    n = len(columns)
    cols = 3
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    ok = frame['outcome'] == 'landed'
    for ax, (name, label) in zip(axes.flat, columns):
        values = frame[name].to_numpy(dtype=float)
        finite = np.isfinite(values)
        if not finite.any():
            ax.set_visible(False)
            continue
        bins = np.histogram_bin_edges(values[finite], bins=30)
        ax.hist(values[finite & ok.to_numpy()], bins=bins, color=OUTCOME_COLOURS['landed'],
                alpha=0.8, label='landed')
        bad = finite & ~ok.to_numpy()
        if bad.any():
            ax.hist(values[bad], bins=bins, color='#d62728', alpha=0.8, label='not landed')
        ax.set_xlabel(label)
        ax.set_ylabel('runs')
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    return save(fig, path)


def plot_starts(frame, obstacle_map, path):
    """Plan view of one map: its obstacles and the start points coloured by outcome."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle
    fig, ax = plt.subplots(figsize=(6.5, 6.0))
    for box in obstacle_map.obstacles:
        lo, hi = box.min_w, box.max_w
        ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1],
                               color='0.75', lw=0))
    for outcome, part in frame.groupby('outcome'):
        bad = outcome != 'landed'
        ax.scatter(part['start_x'], part['start_y'], s=22 if bad else 8,
                   marker='x' if bad else 'o', color=OUTCOME_COLOURS.get(outcome, '0.4'),
                   label=f'{outcome} ({len(part)})', zorder=3 if bad else 2)
    early = frame[frame['declared_early'] | frame['wrong_isolation']]
    if len(early):
        ax.scatter(early['start_x'], early['start_y'], s=60, facecolors='none',
                   edgecolors='#1f77b4', label=f'false or wrong declaration ({len(early)})',
                   zorder=4)
    lo, hi = obstacle_map.bounds.min_w, obstacle_map.bounds.max_w
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect('equal')
    ax.set_xlabel('x [m, east]')
    ax.set_ylabel('y [m, north]')
    ax.set_title(f'{obstacle_map.name}: start points by outcome')
    ax.legend(fontsize=7, loc='upper right')
    return save(fig, path)


def plot_binned(binned, path):
    """Success rate with its 95 % Wilson interval per bin of each parameter.

    ``binned`` maps a parameter name to (bin centres, rates, lower, upper, counts).
    """
    import matplotlib.pyplot as plt
    n = len(binned)
    cols = 4
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.5 * rows), squeeze=False)
    for ax, (name, (centres, rate, lower, upper, counts)) in zip(axes.flat, binned.items()):
        x = np.arange(len(centres)) if isinstance(centres[0], str) else np.asarray(centres)
        below = np.clip(np.asarray(rate) - lower, 0.0, None)     # 0 - 1e-17 at a rate of 0
        above = np.clip(np.asarray(upper) - rate, 0.0, None)
        ax.errorbar(x, rate, yerr=[below, above],
                    fmt='o-', ms=3, lw=1, capsize=2)
        if isinstance(centres[0], str):
            ax.set_xticks(x)
            ax.set_xticklabels(centres, fontsize=7, rotation=30)
        ax.set_ylim(min(0.8, float(np.nanmin(lower)) - 0.02), 1.01)
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle('success rate (landed) per bin, 95 % Wilson interval', fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def plot_sensitivity(ranking, path, title):
    """Horizontal bars of a sensitivity ranking ((name, value) pairs, largest first)."""
    import matplotlib.pyplot as plt
    names = [n for n, _ in ranking][::-1]
    values = [v for _, v in ranking][::-1]
    fig, ax = plt.subplots(figsize=(6.0, 0.22 * len(names) + 1.2))
    ax.barh(names, values, color='#1f77b4')
    ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)
    fig.tight_layout()
    return save(fig, path)


def plot_budget(frame, path):
    """Path ratio and planning time per planner budget (the budget study)."""
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    labels = sorted(frame['budget'].unique(), key=lambda s: (len(s), s))
    ratio = [frame.loc[frame['budget'] == k, 'path_ratio'].dropna() for k in labels]
    latency = [frame.loc[frame['budget'] == k, 'planning_ms'].dropna() for k in labels]
    a.boxplot(ratio, tick_labels=labels)
    a.set_ylabel('path length / straight line [-]')
    b.boxplot(latency, tick_labels=labels)
    b.set_ylabel('spot + path wall time [ms]')
    b.set_yscale('log')
    for ax in (a, b):
        ax.set_xlabel('planner budget (RRT* samples; 0: until the first path)')
    fig.tight_layout()
    return save(fig, path)
