"""Landing-spot figure in the style of the seed paper's Fig. 3 (top view of the map)."""

import math

import matplotlib.pyplot as plt
from matplotlib.collections import PatchCollection
from matplotlib.patches import Circle, Rectangle
import numpy as np


def plot_landing(site, spot=None, ax=None, title=None):
    """Draw footprints (coloured by height), GVD nodes, horizon circle, start and spot.

    Parameters
    ----------
    site : LandingSiteMap
        Grid and GVD of the map [m; world ENU].
    spot : LandingSpot, optional
        Result of ``site.select``; adds the start, the horizon circle and the chosen spot.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into (default: a new figure).
    title : str, optional
        Title (default: map name and the result).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.5, 6.5))
    else:
        fig = ax.figure
    omap = site.obstacle_map
    lo, hi = omap.bounds.min, omap.bounds.max
    rects = [Rectangle((b.min[0], b.min[1]), b.max[0] - b.min[0], b.max[1] - b.min[1])
             for b in omap.obstacles]
    if rects:
        heights = np.array([b.max[2] for b in omap.obstacles])
        boxes = PatchCollection(rects, cmap='Reds', edgecolor='0.25', linewidth=0.4, zorder=2)
        boxes.set_array(heights)
        boxes.set_clim(0.0, hi[2])
        ax.add_collection(boxes)
        fig.colorbar(boxes, ax=ax, shrink=0.8, label='obstacle height [m]')
    rows, cols = np.nonzero(site.gvd)
    ax.scatter(site.x[cols], site.y[rows], s=1.0, c='tab:blue', marker='.', linewidths=0,
               rasterized=True, zorder=3)
    ax.plot([], [], '-', color='tab:blue', label='GVD')   # legend entry for the dots
    ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False,
                           edgecolor='k', linewidth=1.0, zorder=4))
    if spot is not None:
        px, py, pz = spot.position_w
        altitude = pz - site.ground_z
        if math.isfinite(spot.horizon) and spot.horizon > altitude:
            reach = math.sqrt(spot.horizon ** 2 - altitude ** 2)
            corners = [(cx, cy) for cx in (lo[0], hi[0]) for cy in (lo[1], hi[1])]
            whole = reach >= max(math.dist((px, py), c) for c in corners)
            label = (f'horizon ({spot.horizon:.0f} m 3-D, {reach:.0f} m on the ground'
                     f'{": whole map" if whole else ""})')
            ax.add_patch(Circle((px, py), reach, fill=False, linestyle='--', edgecolor='0.2',
                                linewidth=1.0, zorder=4, label=label))
        ax.plot(px, py, 'o', markersize=8, markerfacecolor='none', markeredgecolor='blue',
                markeredgewidth=2, zorder=5, label=f'start ({px:g}, {py:g}, {pz:g})')
        sx, sy, _ = spot.spot_w
        ax.plot(sx, sy, '*', color='magenta', markersize=16, markeredgecolor='k',
                markeredgewidth=0.6, zorder=6, label=f'landing spot ({sx:g}, {sy:g}, 0)')
        if title is None:
            title = (f'{omap.name}: spot ({sx:g}, {sy:g}), r = {spot.clearance:.1f} m, '
                     f'd = {spot.distance:.1f} m, J = {spot.cost:.1f}')
    ax.set_title(title or omap.name)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect('equal')
    ax.set_xlabel('x (east) [m]')
    ax.set_ylabel('y (north) [m]')
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.09), ncol=2, fontsize=8,
              frameon=False)
    return fig
