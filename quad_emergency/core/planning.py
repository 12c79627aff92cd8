"""Collision-free path to the landing spot: OMPL RRT* in 3-D plus the paper's shortening.

Implements the paper's Sec. IV.B ("Path Planning") with the settings of Sec. V: an RRT*
tree grown from the vehicle position towards the landing spot with a step of 50 m, either with a
fixed budget of samples (scenario (i), 2000 samples, which may fail) or until a path is found
(scenario (ii)); then the path is shortened by a search over its own vertices for the shortest
chain of collision-free straight edges.

Geometry (world ENU, metres):

* The free space is the map's bounding box minus every obstacle cuboid grown by ``margin``
  (:meth:`~quad_emergency.core.maps.Box.inflated`); boxes are closed, so touching an inflated
  face is a collision.
* The ground is a floor: the planner's state space is the bounding box cut at
  ``z >= bounds.min.z + floor_clearance``. A start or goal below the floor (the landing spot is
  on the ground, z = 0) is joined to the floor by a vertical leg, which is checked exactly
  against the inflated boxes; RRT* plans between the two floor-level ends. The final descent is
  therefore vertical over the spot and no shortcut can skim the ground.
* Edges are checked exactly (segment against axis-aligned box, slab method, vectorised over
  boxes) by a Python ``ompl.base.MotionValidator``; states are never sampled along an edge.

OMPL mapping of the paper's settings: the step is OMPL's ``range`` (50 m). OMPL's RRT* rewires
within ``r(n) = min(range, rewire_factor * r_rrt (log n / n)^(1/3))`` in radius mode and skips
neighbours farther than ``range`` in k-nearest mode, so a 150 m rewire radius with a 50 m step
is not expressible: with range 50 m the rewire radius is 50 m for every tree size that matters
here (``r(n) > 50 m`` up to ~4 * 10^4 vertices on the 1 km city). ``docs/planning.md`` gives
the measured effect of the alternatives (range 150 m, a larger rewire factor, k-nearest).

Outcomes are typed (as Nav2's planner results): every :class:`PlanResult` and
:class:`PlanningError` carries a :class:`PlanCode`. A start inside the margin (but outside the
raw obstacles) can be planned from its escape point (:meth:`Planner.escape_point`,
``plan(..., escape=True)``); :meth:`Planner.plan_with_fallback` retries with smaller margins;
:meth:`Planner.descent_free` tells whether descending in place is safe.

Nothing here imports rclpy; a :class:`Planner` is built once per map and answers many queries.
"""

from contextlib import contextmanager
from dataclasses import dataclass, replace
import enum
import functools
import math
import time
from typing import NamedTuple

import numpy as np

PLANNERS = ('rrtstar', 'rrtconnect', 'bitstar', 'informedrrtstar', 'rrt')
"""Planner names accepted by :meth:`Planner.plan` (the first is the default)."""

SHORTENINGS = ('taut', 'paper', 'ompl', 'none')
"""Path post-processing: the paper's vertex search, OMPL's ``PathSimplifier``, or nothing."""


class PlanCode(str, enum.Enum):
    """Outcome of a planning query (Nav2-style result codes; the value is the JSON form).

    Start codes: ``START_OUTSIDE_MAP`` (outside the bounds or not 3 finite coordinates),
    ``START_IN_OBSTACLE`` (inside a raw obstacle: no escape exists), ``START_BLOCKED`` (within
    the margin of an obstacle, or its vertical leg to the floor clearance meets an inflated
    box, and no escape was asked for or found). Goal codes: ``GOAL_OUTSIDE_MAP``,
    ``GOAL_OCCUPIED`` (inside an obstacle or within its margin), ``GOAL_BLOCKED`` (the final
    vertical leg meets an inflated box). Search codes: ``TIMEOUT`` (the wall-time budget ran
    out first), ``NO_VALID_PATH`` (the iteration budget ran out without a path).
    """

    OK = 'ok'
    START_OUTSIDE_MAP = 'start_outside_map'
    START_IN_OBSTACLE = 'start_in_obstacle'
    START_BLOCKED = 'start_blocked'
    GOAL_OUTSIDE_MAP = 'goal_outside_map'
    GOAL_OCCUPIED = 'goal_occupied'
    GOAL_BLOCKED = 'goal_blocked'
    TIMEOUT = 'timeout'
    NO_VALID_PATH = 'no_valid_path'


# Which code an end-point problem gets, by end and kind of problem.
_ENDPOINT_CODES = {
    'start': {'outside': PlanCode.START_OUTSIDE_MAP, 'inside': PlanCode.START_IN_OBSTACLE,
              'margin': PlanCode.START_BLOCKED, 'leg': PlanCode.START_BLOCKED},
    'goal': {'outside': PlanCode.GOAL_OUTSIDE_MAP, 'inside': PlanCode.GOAL_OCCUPIED,
             'margin': PlanCode.GOAL_OCCUPIED, 'leg': PlanCode.GOAL_BLOCKED},
}

# Codes after which a smaller margin may succeed (see Planner.plan_with_fallback).
_RETRY_CODES = (PlanCode.START_BLOCKED, PlanCode.GOAL_OCCUPIED, PlanCode.GOAL_BLOCKED,
                PlanCode.TIMEOUT, PlanCode.NO_VALID_PATH)


class PlanningError(ValueError):
    """A query cannot be planned: start or goal out of bounds, in an obstacle or blocked.

    Parameters
    ----------
    message : str
        What is wrong, naming the point and the obstacle.
    code : PlanCode
        The typed outcome (``.code``); callers branch on it and print the message.
    """

    def __init__(self, message, code):
        super().__init__(message)
        self.code = PlanCode(code)

    def __reduce__(self):
        """Pickle with the code (multiprocessing campaigns pass errors between processes)."""
        return type(self), (str(self), self.code)


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of a :class:`Planner` (lengths in m, times in s).

    Attributes
    ----------
    margin : float
        Safety margin added to every obstacle on every side [m].
    floor_clearance : float
        Minimum height above the map floor away from the vertical start/goal legs [m].
    step : float
        RRT* step, OMPL ``range`` [m] (paper Sec. V: 50 m). Also used by RRT and RRTConnect.
    rewire_factor : float
        OMPL ``rewireFactor`` (scales the theoretical rewire radius or neighbour count).
    k_nearest : bool
        Rewire among the k nearest vertices instead of a radius (slower in 3-D).
    goal_bias : float
        Probability of sampling the goal (RRT, RRT*).
    samples : int
        Default sample budget of scenario (i) (paper Sec. IV.B: 2000).
    max_samples : int
        Cap on iterations in scenario (ii) ("until found").
    max_time_s : float
        Cap on wall time of any query [s].
    escape_clearance : float
        Distance the escape leg keeps from the raw obstacles where it can [m]
        (:meth:`Planner.escape_point`; reduced to half the start's clearance, then to 0).
    escape_overshoot : float
        How far beyond the inflated face the escape point lies [m].
    escape_climb_factor : float
        An escape straight up is preferred while it is at most this many times as long as
        the nearest escape [-].
    fallback_margins : tuple of float
        Margins tried in decreasing order after this config's ``margin`` by
        :meth:`Planner.plan_with_fallback` (those not below ``margin`` are skipped) [m];
        0 is the raw geometry.
    """

    margin: float = 10.0
    floor_clearance: float = 10.0
    step: float = 50.0
    rewire_factor: float = 1.1
    k_nearest: bool = False
    goal_bias: float = 0.05
    samples: int = 2000
    max_samples: int = 200000
    max_time_s: float = 30.0
    escape_clearance: float = 1.0
    escape_overshoot: float = 0.1
    escape_climb_factor: float = 1.5
    fallback_margins: tuple = (5.0, 2.0, 0.5)

    def __post_init__(self):
        """Reject non-physical values."""
        object.__setattr__(self, 'fallback_margins',
                           tuple(float(m) for m in self.fallback_margins))
        for m in self.fallback_margins:
            if not (math.isfinite(m) and m >= 0.0):
                raise ValueError(f'PlannerConfig.fallback_margins must be finite and >= 0 m, '
                                 f'got {self.fallback_margins!r}')
        if not self.escape_climb_factor >= 1.0:
            raise ValueError(f'PlannerConfig.escape_climb_factor must be >= 1, '
                             f'got {self.escape_climb_factor!r}')
        for name in ('margin', 'floor_clearance', 'escape_clearance'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f'PlannerConfig.{name} must be finite and >= 0 m, '
                                 f'got {getattr(self, name)!r}')
        for name in ('step', 'rewire_factor', 'max_time_s', 'escape_overshoot'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f'PlannerConfig.{name} must be finite and > 0, '
                                 f'got {getattr(self, name)!r}')
        if not 0.0 <= self.goal_bias <= 1.0:
            raise ValueError(f'PlannerConfig.goal_bias must be in [0, 1], got {self.goal_bias!r}')
        for name in ('samples', 'max_samples'):
            if int(getattr(self, name)) < 1:
                raise ValueError(f'PlannerConfig.{name} must be >= 1, got {getattr(self, name)!r}')


@dataclass
class PlanResult:
    """Outcome of one query (positions [m; world ENU]).

    Attributes
    ----------
    found : bool
        True if a collision-free path from start to goal was found within the budget.
    path : ndarray, shape (N, 3)
        The path after shortening, start first and goal last; shape (0, 3) if not found.
    raw_path : ndarray, shape (K, 3)
        The planner's path before shortening (with the vertical legs); (0, 3) if not found.
    length, raw_length : float
        Lengths of ``path`` and ``raw_path`` [m]; ``inf`` if not found.
    iterations : int
        Planner iterations used (RRT*: samples drawn; see :meth:`Planner.plan`).
    time_ms : float
        Wall time of the query: planning plus shortening [ms].
    planner : str
        Planner name (one of :data:`PLANNERS`).
    reason : str
        Why no path was returned (empty if ``found``).
    solve_ms, shorten_ms : float
        The two parts of ``time_ms`` [ms].
    tree : ndarray or None, shape (E, 2, 3)
        The planner's graph edges (for plots), if requested (not for BIT*, whose
        ``getPlannerData`` leaks in these bindings).
    seed : int or None
        The seed the query ran with.
    shortening : str
        The post-processing applied (one of :data:`SHORTENINGS`).
    motion_checks : int
        Calls of the exact motion validator during planning.
    code : PlanCode
        ``OK`` if found, else ``TIMEOUT`` or ``NO_VALID_PATH`` (:meth:`Planner.plan`) or the
        last attempt's code (:meth:`Planner.plan_with_fallback`).
    escape : ndarray or None, shape (3,)
        The escape point [m; world ENU] if the start lay within the margin and the path
        begins with the escape leg ``path[0] -> path[1] == escape`` (checked against the raw
        obstacles; the rest of the path against the inflated ones); None otherwise.
    margin : float
        The obstacle margin the path keeps (after the escape leg) [m].
    attempts : tuple of (float, PlanCode, str)
        :meth:`Planner.plan_with_fallback`: margin [m], code and message of each query tried.
    """

    found: bool
    path: np.ndarray
    raw_path: np.ndarray
    length: float
    raw_length: float
    iterations: int
    time_ms: float
    planner: str
    reason: str = ''
    solve_ms: float = 0.0
    shorten_ms: float = 0.0
    tree: np.ndarray = None
    seed: int = None
    shortening: str = 'taut'
    motion_checks: int = 0
    code: PlanCode = PlanCode.OK
    escape: np.ndarray = None
    margin: float = None
    attempts: tuple = ()

    @classmethod
    def failure(cls, code, reason, planner, **fields):
        """Return the result of a query that found no path (empty path, infinite lengths)."""
        empty = np.zeros((0, 3))
        fields.setdefault('iterations', 0)
        fields.setdefault('time_ms', 0.0)
        return cls(False, empty, empty, math.inf, math.inf, planner=planner, reason=reason,
                   code=PlanCode(code), **fields)

    def to_dict(self):
        """Return the CLI's JSON view (keys as in ``quad-emergency plan --json``)."""
        return {'found': self.found, 'path': self.path.tolist(),
                'length': self.length if self.found else None,
                'raw_length': self.raw_length if self.found else None,
                'iterations': self.iterations, 'time_ms': self.time_ms,
                'planner': self.planner}


class Escape(NamedTuple):
    """Where a start within the margin can leave it (:meth:`Planner.escape_point`).

    Attributes
    ----------
    point_w : ndarray or None, shape (3,)
        The escape point [m; world ENU]: outside every inflated box, in the bounds, at or
        above the floor clearance; None if there is none (then ``code`` says why).
    code : PlanCode
        ``OK``, ``START_OUTSIDE_MAP``, ``START_IN_OBSTACLE`` or ``START_BLOCKED``.
    message : str
        What was found, for logs.
    leg_clearance : float
        The straight leg start -> ``point_w`` misses the raw obstacles grown by this much on
        every side [m] (so its distance to them exceeds it); ``inf`` for a start that needs no
        escape, NaN without a point.
    """

    point_w: np.ndarray
    code: PlanCode
    message: str
    leg_clearance: float = math.nan


class Descent(NamedTuple):
    """Whether the vertical column below a point is free (:meth:`Planner.descent_free`).

    Attributes
    ----------
    free : bool
        True if the column from the point down to the ground misses every raw obstacle grown
        laterally by the lateral margin.
    obstacle : quad_emergency.core.maps.Box or None
        The first obstacle the descent meets (raw, not grown), if any.
    contact_z : float
        Height where the descent meets it (its top, or the point's own height if it is beside
        the point within the lateral margin); the ground height if free [m; world ENU].
    message : str
        A sentence for logs naming the point and the obstacle.
    """

    free: bool
    obstacle: object
    contact_z: float
    message: str


# --------------------------------------------------------------------------------------------
# Exact segment / box geometry
# --------------------------------------------------------------------------------------------

def _pairs_hit(a, d, lo, hi):
    """Return, elementwise over K pairs, whether a + t d (t in [0, 1]) meets box [lo, hi].

    All arguments broadcast to shape (..., 3); the result has shape (...). Closed boxes:
    touching counts. Axes with d = 0 (segment parallel to that slab) use a containment test.
    """
    parallel = d == 0.0
    inv = 1.0 / np.where(parallel, 1.0, d)
    ta = (lo - a) * inv
    tb = (hi - a) * inv
    within = (a >= lo) & (a <= hi)
    t_in = np.where(parallel, np.where(within, -np.inf, np.inf), np.minimum(ta, tb))
    t_out = np.where(parallel, np.where(within, np.inf, -np.inf), np.maximum(ta, tb))
    enter = np.maximum(t_in.max(axis=-1), 0.0)
    leave = np.minimum(t_out.min(axis=-1), 1.0)
    return enter <= leave


def _segment_meets_box(ax, ay, az, dx, dy, dz, box):
    """Return True if a + t d (t in [0, 1]) meets the closed box (scalar slab test).

    ``box`` is ``(xmin, ymin, zmin, xmax, ymax, zmax)`` [m]; same semantics as
    :func:`_pairs_hit`, with early exits.
    """
    t0 = 0.0
    t1 = 1.0
    for a, d, lo, hi in ((ax, dx, box[0], box[3]), (ay, dy, box[1], box[4]),
                         (az, dz, box[2], box[5])):
        if d == 0.0:
            if a < lo or a > hi:
                return False
            continue
        ta = (lo - a) / d
        tb = (hi - a) / d
        if ta > tb:
            ta, tb = tb, ta
        if ta > t0:
            t0 = ta
        if tb < t1:
            t1 = tb
        if t0 > t1:
            return False
    return True


def segments_hit_boxes(p0, p1, box_min, box_max):
    """Return which segments meet which closed axis-aligned boxes (slab method).

    Parameters
    ----------
    p0, p1 : array_like, shape (3,) or (S, 3)
        Segment end points [m].
    box_min, box_max : array_like, shape (M, 3)
        Box corners [m].

    Returns
    -------
    ndarray of bool, shape (S, M) (or (M,) for a single segment)
        True where the segment has at least one point in the closed box (touching counts).
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    a = np.atleast_2d(p0)[:, None, :]
    d = np.atleast_2d(p1)[:, None, :] - a
    lo = np.asarray(box_min, dtype=float).reshape(-1, 3)[None, :, :]
    hi = np.asarray(box_max, dtype=float).reshape(-1, 3)[None, :, :]
    hit = _pairs_hit(a, d, lo, hi)
    return hit[0] if p0.ndim == 1 else hit


def segments_miss_boxes(p0, p1, box_min, box_max, chunk=100000):
    """Return which segments miss every closed box (exact; broad phase, then slab test).

    An axis-aligned bounding-box overlap test selects the (segment, box) pairs that can meet;
    the slab test runs on those pairs only, in chunks of about ``chunk`` pairs.

    Parameters
    ----------
    p0, p1 : array_like, shape (S, 3)
        Segment end points [m].
    box_min, box_max : array_like, shape (M, 3)
        Box corners [m].
    chunk : int
        Work size of one vectorised pass (memory bound).

    Returns
    -------
    ndarray of bool, shape (S,)
        True where the segment has no point in any of the boxes.
    """
    p0 = np.asarray(p0, dtype=float).reshape(-1, 3)
    p1 = np.asarray(p1, dtype=float).reshape(-1, 3)
    box_min = np.asarray(box_min, dtype=float).reshape(-1, 3)
    box_max = np.asarray(box_max, dtype=float).reshape(-1, 3)
    out = np.ones(len(p0), dtype=bool)
    if len(box_min) == 0:
        return out
    step = max(1, chunk // len(box_min))
    for k in range(0, len(p0), step):
        a, b = p0[k:k + step], p1[k:k + step]
        lo = np.minimum(a, b)[:, None, :]
        hi = np.maximum(a, b)[:, None, :]
        near = ((hi >= box_min[None]) & (lo <= box_max[None])).all(axis=2)
        s, m = np.nonzero(near)
        if s.size:
            hit = _pairs_hit(a[s], b[s] - a[s], box_min[m], box_max[m])
            out[k + s[hit]] = False
    return out


def _point_text(what, p):
    """Return ``"start (x, y, z) m"`` for messages."""
    return f'{what} ({p[0]:g}, {p[1]:g}, {p[2]:g}) m'


def path_length(points):
    """Return the length of a polyline ``points`` (N, 3) [m] (0 for fewer than 2 points)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def densify(points, spacing):
    """Return ``points`` (N, 3) with extra vertices so that no edge is longer than ``spacing``."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) < 2:
        return pts.copy()
    pieces = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:]):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / spacing)))
        t = np.arange(1, n + 1)[:, None] / n
        pieces.append(a + t * (b - a))
    return np.vstack(pieces)


def shortest_through_vertices(points, edge_free):
    """Return the shortest chain of free straight edges among a path's vertices (Sec. IV.B).

    The visibility graph of the vertices (an edge wherever ``edge_free`` accepts the straight
    segment) is searched with Dijkstra from the first to the last vertex. The input's own
    consecutive edges are always kept, so the result is never longer than the input.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Path vertices [m], start first.
    edge_free : callable
        ``edge_free(p0, p1) -> ndarray of bool (S,)`` for segment arrays of shape (S, 3).

    Returns
    -------
    ndarray, shape (K, 3)
        The shortened path: some of the input's vertices (in any order), same end points.
    ndarray of int, shape (K,)
        Indices of its vertices in ``points``.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    n = len(pts)
    if n <= 2:
        return pts.copy(), np.arange(n)
    i, j = np.triu_indices(n, k=2)
    weight = np.full((n, n), np.inf)
    free = np.asarray(edge_free(pts[i], pts[j]), dtype=bool)
    dist = np.linalg.norm(pts[j] - pts[i], axis=1)
    weight[i[free], j[free]] = dist[free]
    k = np.arange(n - 1)
    weight[k, k + 1] = np.linalg.norm(pts[k + 1] - pts[k], axis=1)
    weight = np.minimum(weight, weight.T)
    # Dense Dijkstra: n is the number of path vertices (tens), so O(n^2) is cheap.
    best = np.full(n, np.inf)
    best[0] = 0.0
    previous = np.full(n, -1)
    done = np.zeros(n, dtype=bool)
    for _ in range(n):
        u = int(np.argmin(np.where(done, np.inf, best)))
        if u == n - 1 or not math.isfinite(best[u]):
            break
        done[u] = True
        via = best[u] + weight[u]
        better = (via < best) & ~done
        best[better] = via[better]
        previous[better] = u
    if not math.isfinite(best[n - 1]):  # pragma: no cover - consecutive edges are kept
        raise RuntimeError('internal error: the path end is unreachable in its own graph')
    order = [n - 1]
    while order[-1] != 0:
        order.append(int(previous[order[-1]]))
    order = np.array(order[::-1])
    return pts[order], order


# --------------------------------------------------------------------------------------------
# OMPL glue
# --------------------------------------------------------------------------------------------

def _ompl():
    """Import the OMPL modules (kept out of module import time)."""
    from ompl import base as ob, geometric as og, util as ou
    return ob, og, ou


@contextmanager
def _ompl_log_level(level):
    """Temporarily set OMPL's global log level."""
    _ob, _og, ou = _ompl()
    previous = ou.getLogLevel()
    ou.setLogLevel(level)
    try:
        yield
    finally:
        ou.setLogLevel(previous)


def seed_ompl(seed):
    """Seed OMPL's global RNG seed generator so the next planner objects repeat their samples.

    OMPL derives every RNG instance's seed from one global generator. Re-seeding it after
    instances exist is legal but logs an error ("Changing seed now will not lead to
    deterministic sampling", true only for instances already created); :meth:`Planner.plan`
    creates all of its OMPL objects after this call, so the message is silenced here.

    Parameters
    ----------
    seed : int
        Non-negative seed; OMPL rejects 0, so ``seed + 1`` is passed on.
    """
    _ob, _og, ou = _ompl()
    seed = int(seed)
    if seed < 0:
        raise ValueError(f'seed must be >= 0, got {seed}')
    with _ompl_log_level(ou.LOG_NONE):
        ou.RNG.setSeed(seed % 0xFFFFFFFE + 1)


@functools.lru_cache(maxsize=None)
def _motion_validator_class():
    """Return the exact motion-validator class (defined lazily: it subclasses an OMPL type)."""
    ob, _og, _ou = _ompl()

    class ExactMotionValidator(ob.MotionValidator):
        """Check a straight motion exactly against the inflated boxes."""

        def __init__(self, si, segment_free):
            super().__init__(si)
            self._segment_free = segment_free
            self.calls = 0

        def checkMotion(self, s1, s2, *_last_valid):  # noqa: N802 (OMPL's name)
            """Return True if the straight segment s1 -> s2 is collision-free."""
            self.calls += 1
            return self._segment_free((s1[0], s1[1], s1[2]), (s2[0], s2[1], s2[2]))

    return ExactMotionValidator


def _to_array(states):
    """Return OMPL 3-D states as an (N, 3) array."""
    return np.array([(s[0], s[1], s[2]) for s in states], dtype=float).reshape(-1, 3)


# --------------------------------------------------------------------------------------------
# Planner
# --------------------------------------------------------------------------------------------

class Planner:
    """Plan collision-free paths on one obstacle map (paper Sec. IV.B).

    Built once per map (the inflated boxes and bounds are precomputed); :meth:`plan` answers
    one query and creates its OMPL objects locally, so nothing OMPL outlives a query.

    Parameters
    ----------
    obstacle_map : quad_emergency.core.maps.ObstacleMap
        Bounds and cuboid obstacles [m; world ENU].
    config : PlannerConfig, optional
        Settings; keyword arguments override its fields (e.g. ``margin=5.0``).

    Raises
    ------
    ValueError
        If the floor clearance leaves no room below the top of the map.
    """

    def __init__(self, obstacle_map, config=None, **overrides):
        self.map = obstacle_map
        self.config = replace(config or PlannerConfig(), **overrides)
        m = self.config.margin
        self.box_min = obstacle_map.box_min - m  # (M, 3) [m]
        self.box_max = obstacle_map.box_max + m  # (M, 3) [m]
        self.names = tuple(b.name for b in obstacle_map.obstacles)
        self.bounds_min = np.asarray(obstacle_map.bounds.min, dtype=float)
        self.bounds_max = np.asarray(obstacle_map.bounds.max, dtype=float)
        self.floor_z = float(self.bounds_min[2] + self.config.floor_clearance)  # [m]
        if self.floor_z >= self.bounds_max[2]:
            raise ValueError(f'floor clearance {self.config.floor_clearance} m leaves no room '
                             f'below the map top z = {self.bounds_max[2]} m')
        self._origin = (float(self.bounds_min[0]), float(self.bounds_min[1]))
        self._build_grid()
        self._by_margin = {self.config.margin: self}   # see with_margin

    # ---- collision checking -----------------------------------------------------------------

    def _build_grid(self):
        """Bin the inflated boxes into x-y columns for the per-motion broad phase."""
        extent = self.bounds_max[:2] - self.bounds_min[:2]
        self._cell = float(max(self.config.step, extent.max() / 128.0))  # [m]
        self._shape = tuple(int(n) for n in np.maximum(np.ceil(extent / self._cell), 1))
        nx, ny = self._shape
        cells = [[[] for _ in range(ny)] for _ in range(nx)]
        first = np.floor((self.box_min[:, :2] - self.bounds_min[:2]) / self._cell).astype(int)
        last = np.floor((self.box_max[:, :2] - self.bounds_min[:2]) / self._cell).astype(int)
        first = np.clip(first, 0, [nx - 1, ny - 1])
        last = np.clip(last, 0, [nx - 1, ny - 1])
        for k in range(len(self.box_min)):
            corners = tuple(float(v) for v in self.box_min[k]) + tuple(
                float(v) for v in self.box_max[k])
            for i in range(first[k, 0], last[k, 0] + 1):
                for j in range(first[k, 1], last[k, 1] + 1):
                    cells[i][j].append(corners)
        self._cells = [[tuple(c) for c in column] for column in cells]

    def segment_free(self, p0, p1):
        """Return True if the segment p0 -> p1 [m] misses every inflated box (exact).

        The motion validator's hot path: the segment's x-y extent selects grid columns and
        each box listed there gets a scalar slab test (cheaper than numpy for the one to four
        boxes a 50 m motion meets); a segment spanning more than four columns goes to the
        vectorised :meth:`segments_free`.
        """
        ax, ay, az = p0
        bx, by, bz = p1
        ox, oy = self._origin
        cell = self._cell
        nx, ny = self._shape
        i0 = min(max(int((min(ax, bx) - ox) // cell), 0), nx - 1)
        i1 = min(max(int((max(ax, bx) - ox) // cell), 0), nx - 1)
        j0 = min(max(int((min(ay, by) - oy) // cell), 0), ny - 1)
        j1 = min(max(int((max(ay, by) - oy) // cell), 0), ny - 1)
        if (i1 - i0 + 1) * (j1 - j0 + 1) > 4:
            return bool(self.segments_free(np.array([p0], dtype=float),
                                           np.array([p1], dtype=float))[0])
        dx = bx - ax
        dy = by - ay
        dz = bz - az
        for i in range(i0, i1 + 1):
            column = self._cells[i]
            for j in range(j0, j1 + 1):
                for box in column[j]:
                    if _segment_meets_box(ax, ay, az, dx, dy, dz, box):
                        return False
        return True

    def segments_free(self, p0, p1, chunk=100000):
        """Return which segments (S, 3) -> (S, 3) [m] miss every inflated box (exact).

        Vectorised (:func:`segments_miss_boxes`): an axis-aligned bounding-box overlap test
        selects (segment, box) pairs, the slab test runs on those pairs only.
        """
        return segments_miss_boxes(p0, p1, self.box_min, self.box_max, chunk)

    def point_free(self, p):
        """Return True if the point p [m] is in bounds, above the floor and outside the boxes."""
        q = np.asarray(p, dtype=float)
        if np.any(q < self.bounds_min) or np.any(q > self.bounds_max) or q[2] < self.floor_z:
            return False
        return not bool(((q >= self.box_min) & (q <= self.box_max)).all(axis=1).any())

    def path_free(self, path):
        """Return True if every segment of ``path`` (N, 3) [m] misses every inflated box."""
        pts = np.asarray(path, dtype=float).reshape(-1, 3)
        return bool(len(pts) < 2 or self.segments_free(pts[:-1], pts[1:]).all())

    def shorten(self, path):
        """Return the paper's shortening of ``path`` (N, 3) [m] (Sec. IV.B).

        The shortest chain of collision-free straight edges among the path's vertices
        (:func:`shortest_through_vertices`); a vertical first or last leg below the floor
        clearance is kept as it is, so no shortcut dips under the floor.
        """
        pts = np.asarray(path, dtype=float).reshape(-1, 3)
        first = 1 if len(pts) > 2 and pts[0, 2] < self.floor_z - 1e-9 else 0
        last = len(pts) - 1 if len(pts) > 2 and pts[-1, 2] < self.floor_z - 1e-9 else len(pts)
        mid, _ = shortest_through_vertices(pts[first:last], self.segments_free)
        return np.vstack([pts[:first], mid, pts[last:]])

    def tighten(self, path, spacing=None, rounds=6, tol=1e-4):
        """Return ``path`` pulled taut: the paper's shortening repeated on densified vertices.

        The paper's vertex search can only cut corners at the planner's vertices. Adding
        vertices every ``spacing`` metres (default: a fifth of the step) along the current path
        and searching again lets the corners slide along the obstacles; repeated until the
        length improves by less than ``tol`` (relative), it approaches the shortest path in the
        same homotopy class. Never longer than its input (each round keeps the input's edges).
        """
        spacing = self.config.step / 5.0 if spacing is None else float(spacing)
        if not spacing > 0.0:
            raise ValueError(f'spacing must be > 0 m, got {spacing!r}')
        best = self.shorten(path)
        length = path_length(best)
        for _ in range(rounds):
            candidate = self.shorten(densify(best, spacing))
            new = path_length(candidate)
            if new >= length * (1.0 - tol):
                if new < length:
                    best, length = candidate, new
                break
            best, length = candidate, new
        return best

    # ---- query end points -------------------------------------------------------------------

    def _diagnose(self, point, what):
        """Classify a query end point; return ``(p, top, kind, message)`` [m].

        ``top`` is the point lifted to the floor clearance (the planner's end of a vertical
        leg). ``kind`` is None if the point can be planned from/to, else one of the keys of
        ``_ENDPOINT_CODES`` (``outside``, ``inside``, ``margin``, ``leg``).
        """
        p = np.asarray(point, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            return p, None, 'outside', f'{what} must be 3 finite coordinates [m], got {point!r}'
        text = _point_text(what, p)
        if np.any(p < self.bounds_min) or np.any(p > self.bounds_max):
            lo = ', '.join(f'{v:g}' for v in self.bounds_min)
            hi = ', '.join(f'{v:g}' for v in self.bounds_max)
            return p, None, 'outside', f'{text} is outside the map bounds ({lo}) .. ({hi}) m'
        top = np.array([p[0], p[1], max(p[2], self.floor_z)])
        raw = self.map.obstacle_at(p)
        inside = np.flatnonzero(((p >= self.box_min) & (p <= self.box_max)).all(axis=1))
        if raw is not None or inside.size:
            box = raw if raw is not None else self.map.obstacles[inside[0]]
            where = 'inside' if raw is not None else \
                f'within the {self.config.margin:g} m margin of'
            return p, top, 'inside' if raw is not None else 'margin', (
                f"{text} lies {where} obstacle '{box.name}' (min {box.min}, max {box.max})")
        if top[2] > p[2]:
            hit = segments_hit_boxes(p, top, self.box_min, self.box_max)
            if hit.any():
                box = self.map.obstacles[int(np.flatnonzero(hit)[0])]
                return p, top, 'leg', (f'{text}: the vertical leg to the floor clearance '
                                       f'z = {self.floor_z:g} m meets obstacle '
                                       f"'{box.name}' (grown by {self.config.margin:g} m)")
        return p, top, None, ''

    def _check_endpoint(self, point, what):
        """Validate a query end point; return it and its floor-level projection [m].

        Raises
        ------
        PlanningError
            With the code of :data:`_ENDPOINT_CODES` for ``what`` ('start' or 'goal').
        """
        p, top, kind, message = self._diagnose(point, what)
        if kind is not None:
            raise PlanningError(message, _ENDPOINT_CODES[what][kind])
        return p, top

    def escape_point(self, p_w):
        """Return where a start within the margin can leave it by one straight leg.

        The escape point is the nearest point of the planner's free space (outside every
        inflated box, in the bounds, at or above the floor clearance) whose straight leg from
        ``p_w`` misses the raw obstacles grown by a clearance: ``config.escape_clearance``,
        at most half the start's own (axis-wise) distance to the raw obstacles, and 0 (the raw
        closed boxes) if nothing is reachable with that. A climb straight up is preferred
        while it is at most ``config.escape_climb_factor`` times as long as the nearest escape
        (over a roof the vehicle goes up, beside a wall sideways).

        Candidates: the exact nearest point outside a union of closed boxes has, on each axis,
        either the start's coordinate or a face coordinate of a box it touches. The search
        therefore takes every combination of the start's coordinates and the faces (pushed
        out by ``config.escape_overshoot``) of a set of nearby inflated boxes, starting with
        those containing the start or standing in its column, and grows the set with every
        box as near as the best candidate until it no longer changes (so leaving one box into
        an overlapping one is handled), or with the next-nearest boxes while no candidate is
        valid (at most 16 boxes). Each candidate is verified with the exact point and segment
        checks.

        Parameters
        ----------
        p_w : array_like, shape (3,)
            The start [m; world ENU].

        Returns
        -------
        Escape
            ``point_w`` the escape point with code ``OK``; for a start that needs no escape,
            its planner start (itself, or lifted to the floor clearance) with ``OK``; None
            with ``START_OUTSIDE_MAP``, ``START_IN_OBSTACLE`` (nothing to escape to from inside
            the raw geometry) or ``START_BLOCKED`` (no valid candidate).
        """
        p, top, kind, message = self._diagnose(p_w, 'start')
        if kind is None:
            return Escape(top, PlanCode.OK, f'{_point_text("start", p)} needs no escape',
                          math.inf)
        if kind not in ('margin', 'leg'):
            return Escape(None, _ENDPOINT_CODES['start'][kind], message)
        gap = np.max(np.maximum(self.map.box_min - p, p - self.map.box_max), axis=1)
        own = float(gap.min()) if gap.size else math.inf      # > 0: p is outside the raw boxes
        clearance = min(self.config.escape_clearance, 0.5 * own)
        for leg_clearance in dict.fromkeys((clearance, 0.0)):
            q = self._escape_search(p, leg_clearance)
            if q is not None:
                how = 'climb' if np.array_equal(q[:2], p[:2]) and q[2] > p[2] else 'leg'
                return Escape(q, PlanCode.OK, (
                    f'{message}; escape by a {np.linalg.norm(q - p):.2f} m {how} to '
                    f'({q[0]:.2f}, {q[1]:.2f}, {q[2]:.2f}) m, {leg_clearance:g} m clear of '
                    f'the raw obstacles'), leg_clearance)
        return Escape(None, PlanCode.START_BLOCKED, (
            f'{message}; no point outside the {self.config.margin:g} m margins is reachable by '
            f'a straight leg clear of the raw obstacles'))

    def _escape_search(self, p, leg_clearance, max_boxes=16):
        """Return the escape point from ``p`` [m] with a leg ``leg_clearance`` [m] clear, or None.

        See :meth:`escape_point` for the candidate set and the growth of the box set.
        """
        gap = np.maximum(np.maximum(self.box_min - p, p - self.box_max), 0.0)
        dist = np.linalg.norm(gap, axis=1)                     # p to each inflated box [m]
        column = (gap[:, 0] == 0.0) & (gap[:, 1] == 0.0) & (self.box_max[:, 2] >= p[2])
        chosen = (dist == 0.0) | column
        by_distance = np.argsort(dist, kind='stable')
        while True:
            found = self._escape_candidate(p, np.flatnonzero(chosen), leg_clearance)
            if found is None:
                extra = by_distance[~chosen[by_distance]][:4]
                if not extra.size or chosen.sum() >= max_boxes:
                    return None
                chosen[extra] = True
                continue
            q, nearest = found
            near = dist <= nearest + 1e-9
            if not (near & ~chosen).any() or chosen.sum() >= max_boxes:
                return q
            chosen |= near

    def _escape_candidate(self, p, boxes, leg_clearance):
        """Return (escape point, distance of the nearest valid candidate) [m] or None.

        Candidates combine, per axis, ``p``'s coordinate and the faces of the inflated
        ``boxes`` (indices) pushed out by the overshoot; they must lie in the bounds, at or
        above the floor clearance, outside every inflated box, and their legs from ``p`` must
        miss the raw boxes grown by ``leg_clearance``.
        """
        cfg = self.config
        lo = self.box_min[boxes] - cfg.escape_overshoot
        hi = self.box_max[boxes] + cfg.escape_overshoot
        low = (self.bounds_min[0], self.bounds_min[1], self.floor_z)
        axes = []
        for axis in range(3):
            values = np.concatenate([[p[axis], low[axis]], lo[:, axis], hi[:, axis]])
            keep = (values >= low[axis]) & (values <= self.bounds_max[axis])
            axes.append(np.unique(values[keep]))
        q = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, 3)
        inside = ((q[:, None, :] >= self.box_min) & (q[:, None, :] <= self.box_max)).all(axis=2)
        q = q[~inside.any(axis=1)]
        d = np.linalg.norm(q - p, axis=1)
        order = np.argsort(d, kind='stable')
        q, d = q[order], d[order]
        free = segments_miss_boxes(np.broadcast_to(p, q.shape), q,
                                   self.map.box_min - leg_clearance,
                                   self.map.box_max + leg_clearance)
        q, d = q[free], d[free]
        if not len(q):
            return None
        best = 0
        climb = np.flatnonzero((q[:, 0] == p[0]) & (q[:, 1] == p[1]) & (q[:, 2] > p[2]))
        if climb.size and d[climb[0]] <= cfg.escape_climb_factor * d[0]:
            best = climb[0]
        return q[best].copy(), float(d[0])

    def descent_free(self, p_w, lateral_margin=None):
        """Return whether descending vertically from ``p_w`` to the ground is free.

        The column from the point straight down to the ground (the map's lowest z) is checked
        exactly against the raw obstacles grown by ``lateral_margin`` in x and y only (closed
        boxes: touching counts). A guidance descends in place only if it is free.

        Parameters
        ----------
        p_w : array_like, shape (3,)
            The point [m; world ENU].
        lateral_margin : float, optional
            Horizontal distance the column keeps from every obstacle [m] (default: the
            planner's margin).

        Returns
        -------
        Descent
            ``free``, the first obstacle met (the highest contact) and its height.

        Raises
        ------
        PlanningError
            ``START_OUTSIDE_MAP`` if ``p_w`` is not 3 finite coordinates.
        ValueError
            If ``lateral_margin`` is negative or not finite.
        """
        p = np.asarray(p_w, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise PlanningError(f'point must be 3 finite coordinates [m], got {p_w!r}',
                                PlanCode.START_OUTSIDE_MAP)
        m = self.config.margin if lateral_margin is None else float(lateral_margin)
        if not (math.isfinite(m) and m >= 0.0):
            raise ValueError(f'lateral_margin must be finite and >= 0 m, got {lateral_margin!r}')
        grow = np.array([m, m, 0.0])
        lo, hi = self.map.box_min - grow, self.map.box_max + grow
        ground_z = float(self.bounds_min[2])
        text = f'the column below ({p[0]:g}, {p[1]:g}, {p[2]:g}) m'
        hit = np.flatnonzero(segments_hit_boxes(p, (p[0], p[1], ground_z), lo, hi))
        if not hit.size:
            return Descent(True, None, ground_z, f'{text} is free to the ground z = '
                                                 f'{ground_z:g} m ({m:g} m laterally)')
        contact = np.minimum(hi[hit, 2], p[2])
        k = int(np.argmax(contact))
        box = self.map.obstacles[hit[k]]
        return Descent(False, box, float(contact[k]), (
            f"{text} meets obstacle '{box.name}' (grown {m:g} m laterally) at z = "
            f'{contact[k]:g} m'))

    # ---- planning ---------------------------------------------------------------------------

    def with_margin(self, margin):
        """Return the planner for this map and config with another ``margin`` [m] (cached).

        Built on first use and shared among all planners derived from one another, so each
        (map, margin) pair is built once.
        """
        margin = float(margin)
        if margin not in self._by_margin:
            sibling = Planner(self.map, self.config, margin=margin)
            sibling._by_margin = self._by_margin
            self._by_margin[margin] = sibling
        return self._by_margin[margin]

    def plan(self, start_w, goal_w, *, planner='rrtstar', samples=None, until_found=False,
             time_s=None, seed=None, shortening='taut', keep_tree=False, escape=False):
        """Plan a path from ``start_w`` to ``goal_w`` (paper Sec. IV.B, scenarios (i)/(ii)).

        Parameters
        ----------
        start_w, goal_w : array_like, shape (3,)
            Start (vehicle position) and goal (landing spot) [m; world ENU]. End points below
            the floor clearance are joined to it by a vertical leg.
        planner : str
            One of :data:`PLANNERS` (default RRT*).
        samples : int, optional
            Iteration budget. Scenario (i) (``until_found=False``): run exactly this many
            iterations and return the best path in the tree (default ``config.samples``,
            2000); RRT*/RRT draw one sample per iteration. Scenario (ii): a cap (default
            ``config.max_samples``). BIT* counts its own iterations (edge expansions);
            RRTConnect counts loop passes.
        until_found : bool
            Scenario (ii): stop at the first path found.
        time_s : float, optional
            Wall-time budget [s]; alone (no ``samples``, not ``until_found``) it is an anytime
            run for that long. Always capped by ``config.max_time_s``.
        seed : int, optional
            Seed for OMPL's RNG (re-seeded for this query; repeatable with an iteration budget).
        shortening : str
            ``'taut'`` (default: the paper's vertex search, repeated on vertices added along
            the path, :meth:`tighten`), ``'paper'`` (the vertex search alone), ``'ompl'``
            (``PathSimplifier.simplifyMax``) or ``'none'``.
        keep_tree : bool
            Return the planner's graph edges in :attr:`PlanResult.tree` (ignored for BIT*).
        escape : bool
            Accept a start within the margin (or with a blocked vertical leg): plan from its
            :meth:`escape_point`; the path then starts ``start, escape point, ...``, the first
            leg clear of the raw obstacles, the rest of the inflated ones, and
            :attr:`PlanResult.escape` is the escape point. Off by default (such a start is
            refused with ``START_BLOCKED``).

        Returns
        -------
        PlanResult
            ``code=OK`` if found; ``found=False`` with ``code`` ``NO_VALID_PATH`` (iteration
            budget) or ``TIMEOUT`` (wall time) and a ``reason`` otherwise.

        Raises
        ------
        PlanningError
            If the start or goal lies outside the bounds, inside an inflated obstacle, or under
            one (vertical leg blocked); ``.code`` says which (:class:`PlanCode`). With
            ``escape``, only if no escape point exists.
        ValueError
            On an unknown planner or shortening name, or a bad budget.
        """
        if planner not in PLANNERS:
            raise ValueError(f'unknown planner {planner!r}; known: {list(PLANNERS)}')
        if shortening not in SHORTENINGS:
            raise ValueError(f'unknown shortening {shortening!r}; known: {list(SHORTENINGS)}')
        start, start_top, kind, message = self._diagnose(start_w, 'start')
        escape_w = None
        if kind is not None and escape and kind in ('margin', 'leg'):
            found = self.escape_point(start)
            if found.point_w is None:
                raise PlanningError(found.message, found.code)
            start_top = escape_w = found.point_w
        elif kind is not None:
            raise PlanningError(message, _ENDPOINT_CODES['start'][kind])
        goal, goal_top = self._check_endpoint(goal_w, 'goal')
        cfg = self.config
        if samples is not None and int(samples) < 1:
            raise ValueError(f'samples must be >= 1, got {samples!r}')
        if time_s is not None and not (time_s > 0):
            raise ValueError(f'time_s must be > 0 s, got {time_s!r}')
        if until_found:
            budget = int(samples) if samples is not None else cfg.max_samples
        elif samples is not None:
            budget = int(samples)
        elif time_s is not None:
            budget = None
        else:
            budget = cfg.samples
        deadline_s = min(time_s, cfg.max_time_s) if time_s is not None else cfg.max_time_s
        if seed is not None:
            seed_ompl(seed)
        _ob, _og, ou = _ompl()
        with _ompl_log_level(ou.LOG_WARN):
            out = self._solve(start_top, goal_top, planner, budget, until_found, deadline_s,
                              shortening == 'ompl', keep_tree)
        common = dict(iterations=out['iterations'], tree=out['tree'], seed=seed,
                      shortening=shortening, motion_checks=out['motion_checks'],
                      solve_ms=out['solve_ms'], margin=cfg.margin)
        if out['raw'] is None:
            return PlanResult.failure(out['code'], out['reason'], planner,
                                      time_ms=out['solve_ms'], **common)
        t1 = time.perf_counter()
        # The escape leg (checked against the raw obstacles) stays out of the shortening.
        head = [start] if escape_w is not None else []
        legs_start = [start] if escape_w is None and start_top[2] > start[2] else []
        legs_goal = [goal] if goal_top[2] > goal[2] else []
        body = np.vstack(legs_start + [out['raw']] + legs_goal)
        if shortening == 'paper':
            body_path = self.shorten(body)
        elif shortening == 'taut':
            body_path = self.tighten(body)
        else:
            mid = out['simplified'] if shortening == 'ompl' else out['raw']
            body_path = np.vstack(legs_start + [mid] + legs_goal)
        raw = np.vstack(head + [body])
        path = np.vstack(head + [body_path])
        shorten_ms = (time.perf_counter() - t1) * 1e3 + out['simplify_ms']
        if not self.path_free(body_path) or (head and segments_hit_boxes(
                start, escape_w, self.map.box_min, self.map.box_max).any()):
            # pragma: no cover - would be a bug in the checker
            raise RuntimeError('internal error: the returned path meets an obstacle')
        return PlanResult(True, path, raw, path_length(path), path_length(raw),
                          time_ms=out['solve_ms'] + shorten_ms, planner=planner,
                          shorten_ms=shorten_ms, escape=escape_w, **common)

    def plan_with_fallback(self, start_w, goal_w, *, margins=None, escape=True, **query):
        """Plan with this planner's margin, then with smaller ones until a path is found.

        Each margin is one :meth:`plan` query on a planner built once per margin
        (:meth:`with_margin`). A query is retried with the next margin after ``START_BLOCKED``
        (no escape point), ``GOAL_OCCUPIED`` (only if the goal is outside the raw obstacles),
        ``GOAL_BLOCKED``, ``TIMEOUT`` or ``NO_VALID_PATH``; the other codes end the search
        (no margin helps). Every query gets the full budget of ``query``, so the worst case
        costs ``len(margins)`` budgets.

        Parameters
        ----------
        start_w, goal_w : array_like, shape (3,)
            Start and goal [m; world ENU].
        margins : sequence of float, optional
            Margins to try after this planner's own [m]; only those below it are used, in
            decreasing order (default ``config.fallback_margins``; 0 = the raw geometry).
        escape : bool
            Passed on to :meth:`plan` (default on: a start within a margin escapes first).
        **query
            Further :meth:`plan` arguments (planner, samples, until_found, time_s, seed, ...).

        Returns
        -------
        PlanResult
            The first path found: ``margin`` says which margin it keeps and ``attempts`` lists
            (margin, code, message) of every query tried. If none succeeds, ``found=False``,
            ``code`` and ``reason`` of the last attempt and the same ``attempts``; this method
            returns refusals as results instead of raising :class:`PlanningError`.

        Raises
        ------
        ValueError
            On a negative or non-finite margin, or the bad arguments :meth:`plan` rejects.
        """
        extra = self.config.fallback_margins if margins is None else margins
        extra = [float(m) for m in extra]
        if not all(math.isfinite(m) and m >= 0.0 for m in extra):
            raise ValueError(f'margins must be finite and >= 0 m, got {margins!r}')
        own = self.config.margin
        order = [own] + sorted({m for m in extra if m < own}, reverse=True)
        attempts = []
        name = query.get('planner', PLANNERS[0])
        for margin in order:
            try:
                result = self.with_margin(margin).plan(start_w, goal_w, escape=escape,
                                                       **query)
            except PlanningError as exc:
                attempts.append((margin, exc.code, str(exc)))
                result = PlanResult.failure(exc.code, str(exc), name, margin=margin)
            else:
                attempts.append((margin, result.code, result.reason))
            if result.found:
                break
            raw_goal = result.code is PlanCode.GOAL_OCCUPIED and \
                self.map.obstacle_at(np.asarray(goal_w, dtype=float)) is not None
            if result.code not in _RETRY_CODES or raw_goal:
                break
        result.attempts = tuple(attempts)
        if not result.found and len(attempts) > 1:
            result.reason = '; '.join(f'margin {m:g} m: {text}' for m, _code, text in attempts)
        return result

    def _solve(self, start_top, goal_top, name, budget, until_found, deadline_s, simplify,
               keep_tree):
        """Run one OMPL planner between floor-level end points; return a dict of outputs."""
        ob, og, _ou = _ompl()
        began = time.perf_counter()
        space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        low = (self.bounds_min[0], self.bounds_min[1], self.floor_z)
        for axis in range(3):
            bounds.setLow(axis, float(low[axis]))
            bounds.setHigh(axis, float(self.bounds_max[axis]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(lambda s: self.point_free((s[0], s[1], s[2])))
        validator = _motion_validator_class()(si, self.segment_free)
        si.setMotionValidator(validator)
        si.setup()
        start = space.allocState()
        goal = space.allocState()
        for axis in range(3):
            start[axis] = float(start_top[axis])
            goal[axis] = float(goal_top[axis])
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(start, goal)
        objective = ob.PathLengthOptimizationObjective(si)
        if until_found:
            # Any finite cost satisfies the objective: the RRT* family stops at its first path.
            objective.setCostThreshold(ob.Cost(math.inf))
        pdef.setOptimizationObjective(objective)
        planner = self._make_planner(name, si)
        planner.setProblemDefinition(pdef)
        planner.setup()

        counter = planner.numIterations if hasattr(planner, 'numIterations') else None
        passes = [0]
        deadline = time.perf_counter() + deadline_s

        def stop():
            # RRTConnect/RRT stop at their first path by themselves, the RRT* family and BIT*
            # through the objective's infinite cost threshold; this adds the budgets.
            passes[0] += 1
            done = counter() if counter is not None else passes[0] - 1
            return (budget is not None and done >= budget) or time.perf_counter() >= deadline

        planner.solve(ob.PlannerTerminationCondition(stop))
        iterations = int(counter()) if counter is not None else passes[0] - 1
        found = pdef.hasExactSolution()
        out = dict(iterations=iterations, motion_checks=validator.calls, reason='',
                   raw=_to_array(pdef.getSolutionPath().getStates()) if found else None,
                   simplified=None, simplify_ms=0.0)
        spent = time.perf_counter() - began
        out['solve_ms'] = spent * 1e3
        # BIT*'s getPlannerData after a solve leaves a reference cycle in C++ (space, si and
        # planner are never freed; nanobind reports them at exit): no tree for BIT*.
        out['tree'] = self._tree(planner, si) if keep_tree and name != 'bitstar' else None
        if not found:
            if budget is not None and iterations >= budget:
                limit = f'{budget} iterations ({spent * 1e3:.0f} ms)'
                out['code'] = PlanCode.NO_VALID_PATH
            else:
                limit = f'{deadline_s:g} s ({iterations} iterations)'
                out['code'] = PlanCode.TIMEOUT
            gap = pdef.getSolutionDifference() if pdef.hasApproximateSolution() else math.nan
            reason = f'no path within {limit} of {name}'
            if math.isfinite(gap):
                reason += f'; the tree came within {gap:.1f} m of the goal'
            out['reason'] = reason
            return out
        if simplify:
            t0 = time.perf_counter()
            copy = og.PathGeometric(pdef.getSolutionPath())
            og.PathSimplifier(si).simplifyMax(copy)
            out['simplified'] = _to_array(copy.getStates())
            out['simplify_ms'] = (time.perf_counter() - t0) * 1e3
        return out

    def _make_planner(self, name, si):
        """Return a configured OMPL planner by name."""
        _ob, og, _ou = _ompl()
        cfg = self.config
        if name in ('rrtstar', 'informedrrtstar'):
            planner = og.RRTstar(si) if name == 'rrtstar' else og.InformedRRTstar(si)
            planner.setRange(cfg.step)
            planner.setRewireFactor(cfg.rewire_factor)
            planner.setKNearest(cfg.k_nearest)
            planner.setGoalBias(cfg.goal_bias)
        elif name == 'rrt':
            planner = og.RRT(si)
            planner.setRange(cfg.step)
            planner.setGoalBias(cfg.goal_bias)
        elif name == 'rrtconnect':
            planner = og.RRTConnect(si)
            planner.setRange(cfg.step)
        else:
            planner = og.BITstar(si)
            planner.setName('kBITstar' if cfg.k_nearest else 'BITstar')
            planner.setRewireFactor(cfg.rewire_factor)
            planner.setUseKNearest(cfg.k_nearest)
        return planner

    @staticmethod
    def _tree(planner, si):
        """Return the planner's graph edges as an (E, 2, 3) array [m]."""
        ob, _og, _ou = _ompl()
        data = ob.PlannerData(si)
        planner.getPlannerData(data)
        n = data.numVertices()
        vertices = _to_array([data.getVertex(i).getState() for i in range(n)])
        pairs = [(i, j) for i in range(n) for j in data.getEdges(i)]
        if not pairs:
            return np.zeros((0, 2, 3))
        index = np.array(pairs, dtype=int)
        return np.stack([vertices[index[:, 0]], vertices[index[:, 1]]], axis=1)
