"""One campaign run: draw its parameters, fly the emergency landing, score it as a table row.

:func:`run_one` is what a worker executes for each run index. It reuses what a
:class:`RunCache` built once per process: the nominal vehicle and configs, each map, its GVD
landing-site grid and the controller's gain schedules (keyed by the files they come from), so
that a worker pays for them once, not once per run. The dispersed plant
(:func:`~.sampling.plant_of`) reaches the simulator only; the controller, the trims, the
detector and the energy horizon use the nominal vehicle.

The row (:data:`ROW_COLUMNS`) is the run's parameters (:data:`~.sampling.PARAMETER_COLUMNS`)
followed by :data:`RESULT_COLUMNS` (SI units, world ENU; NaN or '' where not applicable).
Every column but those of :data:`WALL_COLUMNS` (wall-clock times) is a function of the
campaign file, the seed and the run index alone.
"""

import math
import os
import time

import numpy as np

from .sampling import PARAMETER_COLUMNS, plant_of, rotor_label, rotor_set, sample_run

#: The result columns of a row: (name, unit, what).
RESULTS = (
    ('outcome', '-', 'landed, crashed, collision, diverged, airborne (core.scenario); error: '
                     'the run raised (error says what)'),
    ('phase', '-', 'last phase of the guidance (HOLD ... TOUCHDOWN, SAFE_HOLD)'),
    ('refusal', '-', 'code of the last refusal of the spot selector or planner, or empty'),
    ('fault_injected_at', 's', 'time the rotor failed in the simulator'),
    ('fault_detected_at', 's', 'time of the declaration (NaN: none)'),
    ('detection_latency', 's', 'fault_detected_at - failure_time'),
    ('isolated_rotor', '-', 'rotor(s) of the first declaration, e.g. "4" or "1+3", or empty'),
    ('declared_rotors', '-', 'every rotor the detector declared failed by the end'),
    ('declared_early', '-', 'a declaration before the failure (bool)'),
    ('wrong_isolation', '-', 'declared_rotors differ from the failed ones (bool)'),
    ('altitude_loss', 'm', 'largest drop below the altitude at the failure'),
    ('altitude_loss_before_planning', 'm', 'drop during the spin-up'),
    ('peak_tilt', 'deg', 'largest tilt of the spin axis after the failure'),
    ('spot_x', 'm', 'landing spot chosen, world ENU'),
    ('spot_y', 'm', ''),
    ('final_x', 'm', 'position at the end of the run'),
    ('final_y', 'm', ''),
    ('final_z', 'm', ''),
    ('path_length', 'm', 'planned path after shortening'),
    ('straight_distance', 'm', 'straight line from the path start to the spot'),
    ('path_ratio', '-', 'path_length / straight_distance'),
    ('min_clearance', 'm', 'smallest distance to an obstacle along the flight (20 Hz)'),
    ('touchdown_speed', 'm/s', '|v| at ground contact'),
    ('energy_used', 'J', 'motor energy of the whole run'),
    ('battery_left', 'J', 'battery_energy - energy_used at the end'),
    ('sim_time', 's', 'simulated time'),
    ('error', '-', 'message of a divergence or of what the run raised, or empty'),
    ('planning_ms', 'ms', 'wall time of the spot selector and the planner'),
    ('wall_time', 's', 'wall time of the run (set-up included)'),
)
RESULT_COLUMNS = tuple(name for name, _, _ in RESULTS)
ROW_COLUMNS = PARAMETER_COLUMNS + RESULT_COLUMNS
#: Columns stored as strings, booleans and 64-bit integers; every other one is float64.
STRING_COLUMNS = ('map', 'failed_rotor', 'outcome', 'phase', 'refusal', 'isolated_rotor',
                  'declared_rotors', 'error')
BOOL_COLUMNS = ('declared_early', 'wrong_isolation')
INT_COLUMNS = ('run', 'sim_seed')
#: Columns that depend on the machine's wall clock (left out when tables are compared).
WALL_COLUMNS = ('planning_ms', 'wall_time')
#: The outcome of a successful run.
SUCCESS = 'landed'


class RunCache:
    """What a process builds once and reuses across runs (keyed by the files it came from).

    ``maps``: ``{map file: ObstacleMap}``; ``sites``: ``{(map file, resolution):
    LandingSiteMap}``; ``schedules``: ``{(vehicle file, controller): {rotors: GainSchedule}}``
    (filled in as the controller builds them); ``configs``: the nominal vehicle, the
    simulator, mission and landing configs by file.
    """

    def __init__(self):
        self.maps, self.sites, self.schedules, self.configs = {}, {}, {}, {}
        self.builds = 0                          # how many maps and configs were built here

    def context(self, config):
        """Return (vehicle, base sim config, mission config, landing config) of ``config``."""
        key = (config.vehicle, config.sim_config, config.mission_config, config.landing_config)
        if key not in self.configs:
            from ..landing import load_landing_config
            from ..mission import load_mission_config
            from ..sim import load_sim_config
            from ..vehicle import load_vehicle
            self.builds += 1
            self.configs[key] = (load_vehicle(config.vehicle), load_sim_config(config.sim_config),
                                 load_mission_config(config.mission_config),
                                 load_landing_config(config.landing_config))
        return self.configs[key]

    def obstacle_maps(self, config):
        """Return ``{map file: ObstacleMap}`` of the campaign's maps."""
        from ..maps import load_map
        for path in config.map_files:
            if path not in self.maps:
                self.builds += 1
                self.maps[path] = load_map(path)
        return {path: self.maps[path] for path in config.map_files}

    def site(self, map_file, resolution):
        """Return the map's GVD landing-site grid at ``resolution`` [m] (built once)."""
        key = (map_file, float(resolution))
        if key not in self.sites:
            from ..landing import LandingSiteMap
            self.builds += 1
            self.sites[key] = LandingSiteMap.from_map(self.maps[map_file], resolution)
        return self.sites[key]

    def gain_schedules(self, config):
        """Return the (shared, growing) gain-schedule dict of the campaign's nominal vehicle."""
        return self.schedules.setdefault((config.vehicle, 'controller.yaml'), {})


#: The cache of this process (a Dask worker keeps it between tasks).
WORKER_CACHE = RunCache()


def sample(config, seed, index, cache=None):
    """Return the parameters of run ``index`` (:func:`~.sampling.sample_run`)."""
    cache = cache or WORKER_CACHE
    vehicle = cache.context(config)[0]
    return sample_run(config, seed, index, cache.obstacle_maps(config), vehicle.inertia)


def map_file_of(config, map_name, cache=None):
    """Return the file of the campaign map named ``map_name``."""
    cache = cache or WORKER_CACHE
    for path, obstacle_map in cache.obstacle_maps(config).items():
        if obstacle_map.name == map_name:
            return path
    raise KeyError(f'no map named {map_name!r} in the campaign')


def run_one(config, seed, index, cache=None):
    """Fly run ``index`` of the campaign (``config``, ``seed``); return its row (a dict).

    Parameters
    ----------
    config : CampaignConfig
    seed : int
    index : int
    cache : RunCache, optional
        Default: this process's :data:`WORKER_CACHE`.

    Returns
    -------
    dict
        :data:`ROW_COLUMNS` -> value (floats, ints, strs, bools).
    """
    from ..mission import run_mission
    wall0 = time.perf_counter()
    cache = cache or WORKER_CACHE
    params = sample(config, seed, index, cache)
    vehicle, base_sim, mission_cfg, landing_cfg = cache.context(config)
    row = dict(params)
    try:
        plant = plant_of(params, vehicle, base_sim)
        map_file = map_file_of(config, params['map'], cache)
        rotors = rotor_set(params['failed_rotor'])
        result, mission = run_mission(
            map_file, (params['start_x'], params['start_y'], params['start_z']), rotors,
            params['failure_time'], config.duration, vehicle, mission_cfg, landing_cfg,
            sim_config=plant.sim, seed=params['sim_seed'],
            slow_latency=config.planning_latency, plant_vehicle=plant.vehicle,
            site=cache.site(map_file, landing_cfg.resolution),
            schedules=cache.gain_schedules(config), obstacle_map=cache.maps[map_file])
        row.update(score(result, mission, params, rotors))
    except Exception as exc:       # noqa: BLE001 - the run is recorded as failed, not lost
        # A run that raises (a bug, or a sampled plant the code cannot handle) would end the
        # campaign, and --resume would raise on it again: it becomes a row of its own.
        row.update(failed_run(exc))
    row['wall_time'] = time.perf_counter() - wall0
    return row


#: The outcome of a run whose code raised (see :func:`failed_run`).
ERROR = 'error'


def failed_run(exc):
    """Return the result columns of a run that raised ``exc``: outcome 'error', the message in
    ``error``, no figures (NaN, empty text, False)."""
    out = {name: ('' if name in STRING_COLUMNS else False if name in BOOL_COLUMNS else math.nan)
           for name in RESULT_COLUMNS if name != 'wall_time'}
    out['outcome'] = ERROR
    out['error'] = f'{type(exc).__name__}: {" ".join(str(exc).split())}'
    return out


def score(result, mission, params, rotors):
    """Return the result columns of a finished run (all but ``wall_time``)."""
    s, report = result.summary, result.summary['mission']
    detected = _num(s['fault_detected_at'])
    isolated = result.declared_rotors
    declared = final_declaration(result) or isolated
    path = report.get('path')
    length = _num(report.get('path_length'))
    straight = math.nan
    if path:
        straight = float(np.linalg.norm(np.subtract(path[-1], path[0])))
    spot = report.get('landing_spot') or (math.nan, math.nan, math.nan)
    final = s['final_position'] or (math.nan, math.nan, math.nan)
    refusal = report.get('refusal') or {}
    energy = _num(s['energy_used'])
    return {
        'outcome': s['outcome'], 'phase': report['phase'], 'refusal': refusal.get('code', ''),
        'fault_injected_at': _num(s['fault_injected_at']), 'fault_detected_at': detected,
        'detection_latency': detected - params['failure_time'],
        'isolated_rotor': rotor_label(isolated) if isolated else '',
        'declared_rotors': rotor_label(declared) if declared else '',
        'declared_early': bool(detected < params['failure_time']),
        'wrong_isolation': bool(declared) and tuple(sorted(declared)) != tuple(sorted(rotors)),
        'altitude_loss': _num(s['max_altitude_loss']),
        'altitude_loss_before_planning': _num(report.get('altitude_loss_before_planning')),
        'peak_tilt': _num(s['peak_tilt']), 'spot_x': float(spot[0]), 'spot_y': float(spot[1]),
        'final_x': _num(final[0]), 'final_y': _num(final[1]), 'final_z': _num(final[2]),
        'path_length': length, 'straight_distance': straight,
        'path_ratio': length / straight if straight > 0.0 else math.nan,
        'min_clearance': _num(report.get('min_obstacle_clearance')),
        'touchdown_speed': _num(s['touchdown_speed']), 'energy_used': energy,
        'battery_left': params['battery_energy'] - energy, 'sim_time': _num(s['sim_time']),
        'error': result.error or '', 'planning_ms': _num(report.get('planning_ms'))}


def final_declaration(result):
    """Return the rotors of the detector's last published status (() if none)."""
    from ..topics import DETECTOR
    for component in result.bus.components:
        if component.name == DETECTOR and getattr(component, 'published', None):
            return tuple(sorted(component.published.failed_rotors))
    return ()


def _num(value):
    """Return ``value`` as a float (None -> NaN)."""
    return math.nan if value is None else float(value)


def reproduction(config, params, plant_file, out_dir='out/repro'):
    """Return the ``quad-emergency mission`` command line that flies run ``params`` again.

    ``plant_file`` is where the run's plant (:func:`write_plant`) lies. The command takes the
    campaign's nominal files, the map, the start, the rotors, the failure time, the duration,
    the seed and the fixed planning latency; it flies the same flight as the campaign run.
    """
    from .config import map_path
    run = int(params['run'])
    map_file = map_file_of(config, params['map'])
    shipped = map_path(params['map'])
    map_arg = (f'maps/{params["map"]}.yaml' if shipped and os.path.samefile(shipped, map_file)
               else map_file)
    parts = ['quad-emergency', 'mission', '--map', map_arg, '--start',
             *(repr(float(params[k])) for k in ('start_x', 'start_y', 'start_z')),
             '--failed-rotor', *(str(k) for k in rotor_set(params['failed_rotor'])),
             '--failure-time', repr(float(params['failure_time'])),
             '--duration', repr(float(config.duration)), '--seed', str(int(params['sim_seed'])),
             '--plant', plant_file, '--planning-latency', repr(float(config.planning_latency))]
    for flag, value in (('--vehicle', config.vehicle), ('--mission-config', config.mission_config),
                        ('--landing-config', config.landing_config)):
        if value is not None:
            parts += [flag, value]
    parts += ['--out', f'{out_dir}/run_{run:05d}']
    return ' '.join(parts)


def write_plant(config, params, path, cache=None):
    """Write run ``params``' dispersed plant as a plant file (``mission --plant``)."""
    from ..plant import write_plant_file
    cache = cache or WORKER_CACHE
    vehicle, base_sim = cache.context(config)[:2]
    plant = plant_of(params, vehicle, base_sim)
    header = (f'Dispersed plant of campaign run {int(params["run"])} ({params["map"]}, rotor '
              f'{params["failed_rotor"]}): overrides of the nominal vehicle and sim files,\n'
              f'for the simulator only (quad-emergency mission --plant).')
    # The differences from the shipped sim.yaml: what ``mission --plant`` applies them to.
    return write_plant_file(plant, path, header, vehicle, None)


__all__ = ['BOOL_COLUMNS', 'ERROR', 'INT_COLUMNS', 'RESULTS', 'RESULT_COLUMNS', 'ROW_COLUMNS',
           'RunCache', 'STRING_COLUMNS', 'SUCCESS', 'WALL_COLUMNS', 'WORKER_CACHE', 'failed_run',
           'map_file_of', 'reproduction', 'run_one', 'sample', 'score', 'write_plant']
