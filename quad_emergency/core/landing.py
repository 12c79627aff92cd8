"""Best landing spot on the Generalized Voronoi Diagram of a cuboid map (paper sec. IV-A).

The ground (the map's lowest z, world ENU) is sampled on a lattice of nodes with spacing
``resolution`` that includes the map edges: node ``(j, i)`` sits at
``(x_min + i * hx, y_min + j * hy)``. Nodes, not cell centres, are used so that on the paper's
1 m grid the candidate spots have integer coordinates and a footprint face or map edge at an
integer coordinate is at an exact lattice distance.

Discretisation (see docs/landing.md):

* **Blocked nodes.** A node is blocked if it lies within half a cell of an obstacle's closed
  footprint (each face is moved outward to the nearest node; a footprint thinner than a cell
  still blocks at least one node). Faces on lattice lines are exact; otherwise the footprint
  grows by less than half a cell, never shrinks. Footprints that touch or overlap, or whose
  blocked nodes are 8-neighbours, are one obstacle (connected-component labels).
* **Boundary.** The outermost ring of nodes lies on the map edges; it is blocked (what lies
  outside is unknown) and carries four labels of its own, one per edge (south/north rows take
  the corners), so the GVD also separates the map edges from each other and from obstacles.
* **Clearance** ``r`` is the Euclidean distance from a node to the nearest blocked node: one
  exact EDT (``scipy.ndimage.distance_transform_edt`` with ``return_indices``). It is exact for
  faces and edges on lattice lines; with off-lattice faces it is within half a cell of the
  distance to the true footprint.
* **GVD.** The EDT's nearest blocked node gives every node its nearest obstacle's label (its
  region of the Voronoi partition). A landable node is on the GVD if one of its 4-neighbours
  has a different label. Both nodes of such a pair are marked, so the true bisector runs
  between two marked nodes: every marked node is within one cell of the true GVD and every
  crossing of the true GVD by a lattice line is caught. 4-neighbours suffice: two regions
  that meet only diagonally at a node still differ across one of that node's 4-neighbour
  pairs, and 8-neighbours would only thicken the lines without adding accuracy.

Known limitation: a courtyard enclosed by a single (connected) obstacle has only one nearest
label and so no GVD; it yields no candidates.
"""

from dataclasses import dataclass
import functools
import math
import os

import numpy as np
from scipy import ndimage

from .fileio import ConfigError, Fields, load_yaml_mapping

DEFAULT_A = 50000.0        # [m] clearance weight a of eq. (path_cost), paper sec. V
DEFAULT_B = 1.0            # [-] distance weight b of eq. (path_cost), paper sec. V
MAX_NODES = 25_000_000     # refuse grids larger than this (about 5 km x 5 km at 1 m)
TIE_RTOL = 1e-9            # relative tolerance under which two costs J count as a tie


class LandingError(ValueError):
    """The landing-spot problem is ill-posed (bad resolution, position or weights)."""


class PositionOutsideMap(LandingError):
    """The vehicle position lies outside the map bounds."""


class NoLandingSpot(LandingError):
    """No landing spot satisfies the constraints; the message says which one failed."""


class InsufficientEnergy(NoLandingSpot):
    """The usable energy does not even cover the descent to the ground."""


class LandingConfigError(ConfigError):
    """A landing parameter file is invalid; the message names the key and the value."""


@dataclass(frozen=True)
class LandingSpot:
    """Result of :meth:`LandingSiteMap.select`.

    Attributes
    ----------
    spot_w : tuple of float
        The landing spot ``(x, y, z_ground)`` [m; world ENU].
    clearance : float
        ``r``: distance from the spot to the nearest obstacle footprint or map edge [m].
    distance : float
        ``d``: straight-line 3-D distance from the vehicle position to the spot [m].
    cost : float
        ``J = a / r + b d``, eq. (path_cost).
    candidates : int
        Number of GVD nodes that met the horizon and minimum-clearance constraints.
    horizon : float
        The horizon the candidates were held to (3-D distance [m]; ``inf`` if none).
    position_w : tuple of float
        The vehicle position of the query [m; world ENU].
    """

    spot_w: tuple
    clearance: float
    distance: float
    cost: float
    candidates: int
    horizon: float
    position_w: tuple

    def as_dict(self):
        """Return the result as plain values (keys of the CLI's JSON output)."""
        return {'spot': list(self.spot_w), 'clearance': self.clearance,
                'distance': self.distance, 'cost': self.cost,
                'candidates': self.candidates, 'horizon': self.horizon}


@dataclass(frozen=True, eq=False)
class LandingSiteMap:
    """Clearance and GVD of a map's ground, built once per map by :meth:`from_map`.

    Grid arrays have shape ``(ny + 1, nx + 1)`` and are indexed ``[j, i]`` (row = y) and are
    read-only; node ``[j, i]`` is at ``(x[i], y[j])`` [m; world ENU].

    Attributes
    ----------
    obstacle_map : ObstacleMap
        The source map.
    spacing : tuple of float
        Node spacing ``(hx, hy)`` [m]; each axis' extent divided by a whole number of cells
        closest to the requested resolution.
    x, y : ndarray
        Node coordinates along x and y [m; world ENU].
    ground_z : float
        Height of the ground, the map's lowest z [m; world ENU].
    blocked : ndarray of bool
        Nodes under a footprint or on the map edge (not landable).
    gvd : ndarray of bool
        Landable nodes on the GVD.
    labels : ndarray of int
        Label of each node's nearest obstacle (obstacles ``1..K``, edges S, N, W, E ``K+1..``).
    nearest : ndarray of int, shape (2, ny + 1, nx + 1)
        Row and column of each node's nearest blocked node (the EDT's feature transform).
    """

    obstacle_map: object
    spacing: tuple
    x: np.ndarray
    y: np.ndarray
    ground_z: float
    blocked: np.ndarray
    gvd: np.ndarray
    labels: np.ndarray
    nearest: np.ndarray
    _cand_x: np.ndarray
    _cand_y: np.ndarray
    _cand_r: np.ndarray

    @classmethod
    def from_map(cls, obstacle_map, resolution=1.0):
        """Rasterise ``obstacle_map``'s footprints and compute clearance and GVD.

        Parameters
        ----------
        obstacle_map : ObstacleMap
            Map with bounds and cuboid obstacles [m; world ENU].
        resolution : float
            Requested node spacing [m] (the paper uses 1 m).

        Raises
        ------
        LandingError
            If ``resolution`` is not a positive finite number, is too coarse for the map
            (fewer than two cells per axis) or too fine (more than ``MAX_NODES`` nodes).
        """
        try:
            h = float(resolution)
        except (TypeError, ValueError):
            raise LandingError(f'resolution must be a number [m], got {resolution!r}') from None
        if not math.isfinite(h) or h <= 0.0:
            raise LandingError(f'resolution must be a positive finite number [m], got {h!r}')
        lo = np.asarray(obstacle_map.bounds.min, dtype=float)
        hi = np.asarray(obstacle_map.bounds.max, dtype=float)
        extent = hi[:2] - lo[:2]
        cells = np.rint(extent / h).astype(np.int64)
        if np.any(cells < 2):
            raise LandingError(
                f'resolution {h} m is too coarse for map {obstacle_map.name!r} of '
                f'{extent[0]:g} m x {extent[1]:g} m: need at least two cells per axis')
        nodes = int((cells[0] + 1) * (cells[1] + 1))
        if nodes > MAX_NODES:
            raise LandingError(
                f'resolution {h} m gives {nodes} nodes on map {obstacle_map.name!r}, '
                f'more than the limit of {MAX_NODES}; use a coarser resolution')
        nx, ny = int(cells[0]), int(cells[1])
        hx, hy = float(extent[0] / nx), float(extent[1] / ny)
        x = lo[0] + hx * np.arange(nx + 1)
        y = lo[1] + hy * np.arange(ny + 1)

        blocked = np.zeros((ny + 1, nx + 1), dtype=bool)
        if obstacle_map.obstacles:
            bmin = (obstacle_map.box_min[:, :2] - lo[:2]) / (hx, hy)
            bmax = (obstacle_map.box_max[:, :2] - lo[:2]) / (hx, hy)
            first = np.clip(np.ceil(bmin - 0.5 - 1e-9), 0, (nx, ny)).astype(np.int64)
            last = np.clip(np.floor(bmax + 0.5 + 1e-9), 0, (nx, ny)).astype(np.int64)
            for (i0, j0), (i1, j1) in zip(first, last):  # one slice per obstacle
                blocked[j0:j1 + 1, i0:i1 + 1] = True
        labels, count = ndimage.label(blocked, structure=np.ones((3, 3), dtype=bool))
        labels[0, :] = count + 1          # south edge (with the corners)
        labels[ny, :] = count + 2         # north edge (with the corners)
        labels[1:ny, 0] = count + 3       # west edge
        labels[1:ny, nx] = count + 4      # east edge
        blocked[[0, ny], :] = True
        blocked[:, [0, nx]] = True

        # Feature transform only: distances are needed at the GVD nodes alone, and computing
        # them there (and on demand for the grid, see `clearance`) saves a third of the time.
        nearest = ndimage.distance_transform_edt(~blocked, return_distances=False,
                                                 return_indices=True)
        region = np.take(labels.ravel(), nearest[0] * (nx + 1) + nearest[1])
        gvd = np.zeros_like(blocked)
        step = region[:, 1:] != region[:, :-1]
        gvd[:, 1:] |= step
        gvd[:, :-1] |= step
        step = region[1:, :] != region[:-1, :]
        gvd[1:, :] |= step
        gvd[:-1, :] |= step
        gvd &= ~blocked

        rows, cols = np.nonzero(gvd)
        cand_r = np.hypot((nearest[0][rows, cols] - rows) * hy,
                          (nearest[1][rows, cols] - cols) * hx)
        arrays = dict(x=x, y=y, blocked=blocked, gvd=gvd, labels=region, nearest=nearest,
                      _cand_x=x[cols], _cand_y=y[rows], _cand_r=cand_r)
        for value in arrays.values():
            value.flags.writeable = False
        return cls(obstacle_map=obstacle_map, spacing=(hx, hy), ground_z=float(lo[2]),
                   **arrays)

    @functools.cached_property
    def clearance(self):
        """Return ``r`` at every node [m] (0 on blocked nodes), computed on first use."""
        rows, cols = np.indices(self.blocked.shape, sparse=True)
        hx, hy = self.spacing
        r = np.hypot((self.nearest[0] - rows) * hy, (self.nearest[1] - cols) * hx)
        r.flags.writeable = False
        return r

    @property
    def landable_count(self):
        """Return the number of landable (not blocked) nodes."""
        return int(self.blocked.size - np.count_nonzero(self.blocked))

    @property
    def gvd_count(self):
        """Return the number of GVD nodes (candidates before horizon and clearance limits)."""
        return int(self._cand_r.size)

    def select(self, position_w, horizon=math.inf, a=DEFAULT_A, b=DEFAULT_B,
               min_clearance=0.0):
        """Return the GVD node of minimum cost ``J = a / r + b d``, eq. (path_cost).

        Ties (costs within ``TIE_RTOL`` relative, i.e. equal up to floating-point rounding of
        the two terms) go to the smaller ``d`` as in the paper, then to the node with the
        smaller ``y``, then ``x``.

        Parameters
        ----------
        position_w : array_like, shape (3,)
            Vehicle position [m; world ENU]; must lie inside the map bounds.
        horizon : float
            Largest admissible 3-D distance ``d`` from the vehicle to the spot [m]
            (see :func:`energy_horizon`); ``inf`` for none.
        a : float
            Clearance weight [m] (> 0).
        b : float
            Distance weight [-] (>= 0).
        min_clearance : float
            Smallest admissible clearance ``r`` [m] (>= 0).

        Returns
        -------
        LandingSpot

        Raises
        ------
        PositionOutsideMap
            If the position lies outside the map bounds.
        NoLandingSpot
            If the map has no landable node or GVD node, or none meets the horizon and the
            minimum clearance.
        LandingError
            On a non-finite position or a bad weight, horizon or minimum clearance.
        """
        p = _position(position_w)
        a = _weight('a', a, positive=True)
        b = _weight('b', b)
        min_clearance = _weight('min_clearance', min_clearance)
        try:
            horizon = float(horizon)
        except (TypeError, ValueError):
            raise LandingError(f'horizon must be a number [m], got {horizon!r}') from None
        if math.isnan(horizon) or horizon <= 0.0:
            raise LandingError(f'horizon must be > 0 m, got {horizon!r}')
        name = self.obstacle_map.name
        if not self.obstacle_map.in_bounds(p):
            b_lo, b_hi = self.obstacle_map.bounds.min, self.obstacle_map.bounds.max
            raise PositionOutsideMap(
                f'vehicle position {tuple(float(v) for v in p)} m lies outside map '
                f'{name!r} (bounds {tuple(b_lo)} .. {tuple(b_hi)} m)')
        if self.landable_count == 0:
            raise NoLandingSpot(f'map {name!r} has no landable cell: obstacle footprints '
                                f'cover the whole ground')
        if self.gvd_count == 0:
            raise NoLandingSpot(f'map {name!r} has no GVD cell (every landable cell has the '
                                f'same nearest obstacle)')
        dz = self.ground_z - p[2]
        d = np.sqrt((self._cand_x - p[0]) ** 2 + (self._cand_y - p[1]) ** 2 + dz * dz)
        ok = d <= horizon
        if not ok.any():
            raise NoLandingSpot(f'no GVD cell of map {name!r} within the horizon of '
                                f'{horizon:.1f} m (nearest is {d.min():.1f} m away)')
        if min_clearance > 0.0:
            wide = self._cand_r >= min_clearance
            if not (ok & wide).any():
                best = self._cand_r[ok].max()
                raise NoLandingSpot(
                    f'no GVD cell of map {name!r} within the horizon of {horizon:.1f} m has '
                    f'clearance >= {min_clearance} m (the largest there is {best:.2f} m)')
            ok &= wide
        index = np.flatnonzero(ok)
        r, d = self._cand_r[index], d[index]
        cost = a / r + b * d
        best = cost.min()
        tied = np.flatnonzero(cost <= best + TIE_RTOL * max(1.0, abs(best)))
        pick = tied[np.argmin(d[tied])]   # first minimum: candidates are in (y, x) order
        k = index[pick]
        return LandingSpot(
            spot_w=(float(self._cand_x[k]), float(self._cand_y[k]), self.ground_z),
            clearance=float(r[pick]), distance=float(d[pick]), cost=float(cost[pick]),
            candidates=int(index.size), horizon=horizon,
            position_w=tuple(float(v) for v in p))


def find_landing_spot(obstacle_map, position_w, horizon=math.inf, a=DEFAULT_A, b=DEFAULT_B,
                      resolution=1.0, min_clearance=0.0):
    """Build the :class:`LandingSiteMap` and select once (see :meth:`LandingSiteMap.select`)."""
    site = LandingSiteMap.from_map(obstacle_map, resolution)
    return site.select(position_w, horizon=horizon, a=a, b=b, min_clearance=min_clearance)


def energy_horizon(hover_power, altitude, remaining_energy, energy_reserve=0.2,
                   cruise_speed=5.0, descent_speed=3.0):
    """Return the farthest 3-D distance to a reachable landing spot [m].

    Model: the vehicle draws the relaxed-hover power ``P`` throughout, flies level at
    ``cruise_speed`` and then descends vertically at ``descent_speed`` through ``altitude``.
    The flight time is ``t = (1 - energy_reserve) E / P``; the descent takes ``h / v_d``, the
    level leg ``s = v_c (t - h / v_d)``. A spot at horizontal distance ``s`` from the vehicle
    is at 3-D distance ``sqrt(s^2 + h^2)``, which is returned, so comparing ``d`` of eq.
    (path_cost) with it is the same as comparing the level leg with ``s``.

    Parameters
    ----------
    hover_power : float
        Relaxed-hover power of the trim ``P`` [W] (> 0).
    altitude : float
        Height of the vehicle above the ground ``h`` [m] (>= 0).
    remaining_energy : float
        Battery energy left ``E`` [J] (> 0).
    energy_reserve : float
        Fraction of ``E`` kept in reserve, in [0, 1).
    cruise_speed, descent_speed : float
        ``v_c`` and ``v_d`` [m/s] (> 0).

    Raises
    ------
    InsufficientEnergy
        If the usable energy does not cover the descent.
    LandingError
        On a non-finite or out-of-range argument.
    """
    power = _weight('hover_power', hover_power, positive=True)
    h = _weight('altitude', altitude)
    energy = _weight('remaining_energy', remaining_energy, positive=True)
    reserve = _weight('energy_reserve', energy_reserve)
    if reserve >= 1.0:
        raise LandingError(f'energy_reserve must be in [0, 1), got {reserve!r}')
    v_c = _weight('cruise_speed', cruise_speed, positive=True)
    v_d = _weight('descent_speed', descent_speed, positive=True)
    flight_time = (1.0 - reserve) * energy / power
    descent_time = h / v_d
    if flight_time < descent_time:
        raise InsufficientEnergy(
            f'usable energy {(1.0 - reserve) * energy:.0f} J at {power:.1f} W lasts '
            f'{flight_time:.1f} s, less than the {descent_time:.1f} s needed to descend '
            f'{h:.1f} m at {v_d} m/s')
    level = v_c * (flight_time - descent_time)
    return math.hypot(level, h)


@dataclass(frozen=True)
class LandingConfig:
    """Parameters of the landing-spot search (``config/landing.yaml``), SI units."""

    a: float = DEFAULT_A              # [m] clearance weight of eq. (path_cost)
    b: float = DEFAULT_B              # [-] distance weight of eq. (path_cost)
    resolution: float = 1.0           # [m] ground grid spacing
    energy_reserve: float = 0.2       # [-] fraction of the battery's energy kept in reserve
    cruise_speed: float = 5.0         # [m/s] level flight speed of the horizon model
    descent_speed: float = 3.0        # [m/s] vertical descent speed of the horizon model
    min_clearance: float = 0.0        # [m] smallest admissible clearance r

    def horizon(self, hover_power, altitude, remaining_energy):
        """Return :func:`energy_horizon` [m] for these parameters and the battery's energy
        ``remaining_energy`` [J] (on the vehicle: /quad/battery; config/sim.yaml's
        ``battery_energy`` for the simulator)."""
        return energy_horizon(hover_power, altitude, remaining_energy,
                              self.energy_reserve, self.cruise_speed, self.descent_speed)


_CONFIG_KEYS = ('a', 'b', 'resolution', 'energy_reserve', 'cruise_speed', 'descent_speed',
                'min_clearance')


def landing_config_from_mapping(data, where='landing'):
    """Build a :class:`LandingConfig` from a mapping of the ``config/landing.yaml`` keys.

    Raises
    ------
    LandingConfigError
        On a missing or unknown key, a non-number, or a value out of range.
    """
    f = Fields(data, where, LandingConfigError)
    f.check_keys(_CONFIG_KEYS)
    positive = ('a', 'resolution', 'cruise_speed', 'descent_speed')
    values = {k: f.real(k, positive=k in positive, nonnegative=True) for k in _CONFIG_KEYS}
    if values['energy_reserve'] >= 1.0:
        f.fail('energy_reserve', f'must be < 1, got {values["energy_reserve"]!r}')
    return LandingConfig(**values)


def load_landing_config(path=None):
    """Load and validate a landing parameter file (default: the shipped one)."""
    from .vehicle import _find_data_file
    path = os.path.normpath(path or _find_data_file('config', 'landing.yaml'))
    return landing_config_from_mapping(load_yaml_mapping(path, LandingConfigError), where=path)


def _weight(name, value, positive=False):
    """Return ``value`` as a finite float >= 0 (> 0 if ``positive``) or raise LandingError."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise LandingError(f'{name} must be a number, got {value!r}') from None
    if not math.isfinite(v) or v < 0.0 or (positive and v == 0.0):
        bound = '> 0' if positive else '>= 0'
        raise LandingError(f'{name} must be a finite number {bound}, got {value!r}')
    return v


def _position(position_w):
    """Return the position as a finite float array of shape (3,) or raise LandingError."""
    try:
        p = np.asarray(position_w, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise LandingError(f'position must be 3 numbers [m], got {position_w!r}') from None
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise LandingError(f'position must be 3 finite numbers [m], got {position_w!r}')
    return p
