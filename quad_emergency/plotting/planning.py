"""Planning figure in the style of the seed paper's Fig. 4: obstacles, RRT* tree and paths."""

import matplotlib.pyplot as plt
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.patches import Rectangle
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
import numpy as np

TREE = 'tab:green'      # paper: RRT* graph in green
RAW = 'magenta'         # paper: initial path in magenta
SHORT = 'gold'          # paper: final shortest path in yellow
OBSTACLE = 'tab:red'    # paper: obstacles in red


def _box_faces(lo, hi):
    """Return the six faces of the box [lo, hi] as lists of 3-D corners."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    c = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    quads = ((0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 3, 7, 4))
    return [c[list(q)] for q in quads]


def _draw_3d(ax, obstacle_map, result, start, goal, flown=None):
    """Draw the 3-D view (no depth sorting: the paths stay visible through the boxes)."""
    ax.computed_zorder = False
    faces = [f for b in obstacle_map.obstacles for f in _box_faces(b.min, b.max)]
    if faces:
        ax.add_collection3d(Poly3DCollection(faces, facecolor=OBSTACLE, edgecolor='0.3',
                                             linewidth=0.15, alpha=0.12, zorder=1))
    if result.tree is not None and len(result.tree):
        ax.add_collection3d(Line3DCollection(result.tree, colors=TREE, linewidths=0.4,
                                             alpha=0.6, zorder=2))
    if result.found:
        ax.plot(*result.raw_path.T, color=RAW, linewidth=1.6, zorder=3)
        ax.plot(*result.path.T, color=SHORT, linewidth=2.6, marker='o', markersize=3,
                markeredgecolor='k', markeredgewidth=0.4, zorder=4)
    if flown is not None:
        ax.plot(*flown.T, color='k', linestyle='--', linewidth=1.2, zorder=6)
    ax.scatter(*start, s=50, facecolors='none', edgecolors='blue', linewidths=2,
               depthshade=False, zorder=5)
    ax.scatter(*goal, s=140, marker='*', color='magenta', edgecolors='k', linewidths=0.5,
               depthshade=False, zorder=5)
    lo, hi = obstacle_map.bounds.min, obstacle_map.bounds.max
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(np.subtract(hi, lo), zoom=1.15)
    ax.view_init(elev=28, azim=-115)
    ax.set_xlabel('x (east) [m]')
    ax.set_ylabel('y (north) [m]')
    ax.zaxis.set_rotate_label(False)
    ax.set_zlabel('z (up) [m]', rotation=90)


def _draw_plane(ax, obstacle_map, result, start, goal, axes, margin, flown=None):
    """Draw a projection on world axes ``axes`` (e.g. (0, 1) top view, (1, 2) side view)."""
    i, j = axes
    rects, grown = [], []
    for b in obstacle_map.obstacles:
        rects.append(Rectangle((b.min[i], b.min[j]), b.max[i] - b.min[i], b.max[j] - b.min[j]))
        g = b.inflated(margin)
        grown.append(Rectangle((g.min[i], g.min[j]), g.max[i] - g.min[i], g.max[j] - g.min[j]))
    if grown and margin > 0:
        ax.add_collection(PatchCollection(grown, facecolor='none', edgecolor=OBSTACLE,
                                          linewidth=0.4, linestyle=':', zorder=1))
    if rects:
        ax.add_collection(PatchCollection(rects, facecolor=OBSTACLE, edgecolor='0.3',
                                          linewidth=0.3, alpha=0.3 if j == 2 else 0.45,
                                          zorder=1))
    if result.tree is not None and len(result.tree):
        ax.add_collection(LineCollection(result.tree[:, :, [i, j]], colors=TREE,
                                         linewidths=0.3, alpha=0.5, zorder=2))
    if result.found:
        ax.plot(result.raw_path[:, i], result.raw_path[:, j], color=RAW, linewidth=1.4,
                zorder=3)
        ax.plot(result.path[:, i], result.path[:, j], color=SHORT, linewidth=2.4, marker='o',
                markersize=3, markeredgecolor='k', markeredgewidth=0.4, zorder=4)
    if flown is not None:
        ax.plot(flown[:, i], flown[:, j], color='k', linestyle='--', linewidth=1.0, zorder=6)
    ax.plot(start[i], start[j], 'o', markersize=8, markerfacecolor='none',
            markeredgecolor='blue', markeredgewidth=2, zorder=5)
    ax.plot(goal[i], goal[j], '*', color='magenta', markersize=14, markeredgecolor='k',
            markeredgewidth=0.5, zorder=5)
    lo, hi = obstacle_map.bounds.min, obstacle_map.bounds.max
    ax.set_xlim(lo[i], hi[i])
    ax.set_ylim(lo[j], hi[j])
    ax.set_aspect('equal')
    names = ('x (east) [m]', 'y (north) [m]', 'z (up) [m]')
    ax.set_xlabel(names[i])
    ax.set_ylabel(names[j])


def plot_plan(obstacle_map, result, margin=0.0, start_w=None, goal_w=None, title=None,
              flown_w=None):
    """Draw a planning result like the paper's Fig. 4: 3-D view, top view and side view.

    Obstacles are red (dotted outlines: grown by ``margin``), the planner's tree green, the
    raw path magenta, the shortened path yellow, the start a blue circle and the goal a
    magenta star.

    Parameters
    ----------
    obstacle_map : quad_emergency.core.maps.ObstacleMap
        The map [m; world ENU].
    result : quad_emergency.core.planning.PlanResult
        The query's result (``keep_tree=True`` to show the tree).
    margin : float
        Safety margin drawn around the obstacles in the 2-D views [m].
    start_w, goal_w : array_like, optional
        Start and goal [m; world ENU] (default: the ends of ``result.raw_path``).
    title : str, optional
        Figure title (default: map, planner and lengths).
    flown_w : array_like (N, 3), optional
        The trajectory actually flown [m; world ENU], drawn dashed black (paper's Fig. 4).

    Returns
    -------
    matplotlib.figure.Figure
    """
    start = np.asarray(start_w if start_w is not None else result.raw_path[0], dtype=float)
    goal = np.asarray(goal_w if goal_w is not None else result.raw_path[-1], dtype=float)
    fig = plt.figure(figsize=(15, 5.6))
    grid = fig.add_gridspec(1, 3, width_ratios=[1.35, 1, 1])
    ax3 = fig.add_subplot(grid[0], projection='3d')
    flown = None if flown_w is None else np.asarray(flown_w, dtype=float).reshape(-1, 3)
    _draw_3d(ax3, obstacle_map, result, start, goal, flown)
    ax_top = fig.add_subplot(grid[1])
    _draw_plane(ax_top, obstacle_map, result, start, goal, (0, 1), margin, flown)
    ax_top.set_title('top view')
    ax_side = fig.add_subplot(grid[2])
    _draw_plane(ax_side, obstacle_map, result, start, goal, (1, 2), margin, flown)
    ax_side.set_title('side view (looking west)')
    handles = [plt.Line2D([], [], color=TREE, linewidth=1, label=f'{result.planner} tree'),
               plt.Line2D([], [], color=RAW, linewidth=1.6, label=(
                   f'initial path {result.raw_length:.0f} m' if result.found else 'no path')),
               plt.Line2D([], [], color=SHORT, linewidth=2.6, label=(
                   f'shortened path {result.length:.0f} m' if result.found else 'no path')),
               plt.Line2D([], [], marker='o', linestyle='', markerfacecolor='none',
                          markeredgecolor='blue', markeredgewidth=2,
                          label='start ({:g}, {:g}, {:g})'.format(*start)),
               plt.Line2D([], [], marker='*', linestyle='', color='magenta',
                          markeredgecolor='k', markersize=12,
                          label='goal ({:g}, {:g}, {:g})'.format(*goal))]
    if flown is not None:
        handles.append(plt.Line2D([], [], color='k', linestyle='--', label='flown'))
    fig.legend(handles=handles, loc='lower center', ncol=len(handles), frameon=False, fontsize=9)
    if title is None:
        status = (f'{result.length:.1f} m after shortening (raw {result.raw_length:.1f} m)'
                  if result.found else result.reason)
        title = (f'{obstacle_map.name}: {result.planner}, {result.iterations} iterations, '
                 f'{result.time_ms:.1f} ms; {status}')
    fig.suptitle(title)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.14, top=0.9, wspace=0.22)
    return fig
