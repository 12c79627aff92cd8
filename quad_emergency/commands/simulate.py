"""``quad-emergency simulate``: run a scenario in closed loop, write summary, trajectory, plot."""

import argparse
import json
import os

from .common import (MAX_SEED, add_failed_rotor_option, add_vehicle_option, bounded_float,
                     bounded_int, check_vehicle_can_fly, exit_code, finite_float, input_file,
                     output_dir, to_jsonable)

#: Longest --duration [s] (the real-time factor is about 10: an hour takes minutes).
MAX_DURATION = 3600.0
#: Argparse type of --duration [s].
duration_s = bounded_float(0.0, MAX_DURATION, open_minimum=True, unit=' s')


def register(subparsers):
    """Add the ``simulate`` subcommand."""
    p = subparsers.add_parser(
        'simulate', help='simulate a scenario; write summary.json, trajectory.csv, plot.png',
        description='Simulate a scenario (config/scenarios/*.yaml or the default hover) in '
                    'closed loop. Flags override the scenario file.')
    add_vehicle_option(p)
    p.add_argument('--scenario', metavar='FILE', default=None,
                   help='scenario file, or the name of a shipped one (step, failure_at_hover, '
                        'failure_in_cruise, nominal_hover); default: hover at (0, 0, 10), '
                        'no failure')
    p.add_argument('--sim-config', metavar='FILE', default=None, type=input_file,
                   help='simulator file (default: config/sim.yaml)')
    p.add_argument('--start', type=finite_float, nargs=3, metavar=('X', 'Y', 'Z'),
                   help='initial position [m, world ENU]')
    p.add_argument('--goal', type=finite_float, nargs=3, metavar=('X', 'Y', 'Z'),
                   help='position setpoint [m, world ENU]')
    add_failed_rotor_option(p, default=None, allow_none=True)
    p.add_argument('--failure-time', type=bounded_float(0.0, unit=' s'), metavar='T',
                   help='failure time [s], before the end of the run')
    p.add_argument('--detection', choices=('detector', 'oracle', 'none'), default=None,
                   help='how the controller learns of a failure: the rotor-failure detector '
                        '(default), the injected truth after --detection-delay, or never')
    p.add_argument('--detection-delay', type=bounded_float(0.0, unit=' s'), metavar='T',
                   help='oracle detection delay [s] (default 0.02)')
    p.add_argument('--duration', type=duration_s,
                   metavar='T', help=f'simulated time [s], at most {MAX_DURATION:g}')
    p.add_argument('--seed', type=bounded_int(0, MAX_SEED), metavar='S', help='random seed')
    p.add_argument('--noise', action=argparse.BooleanOptionalAction, default=None,
                   help='sensor noise and biases on/off (default: the scenario or sim file)')
    p.add_argument('--wind', type=finite_float, nargs=3, metavar=('VX', 'VY', 'VZ'),
                   help='constant wind [m/s, world ENU]')
    p.add_argument('--open-loop', action='store_true',
                   help='hold the initial trim commands instead of running the controller')
    p.add_argument('--no-plot', action='store_true', help='skip plot.png')
    p.add_argument('--out', metavar='DIR', required=True, type=output_dir,
                   help='output folder')
    p.set_defaults(func=_run)


def scenario_from_args(args):
    """Return the Scenario given by ``--scenario`` and the overriding flags."""
    from ..core.scenario import ScenarioError, default_scenario, load_scenario
    scenario = load_scenario(args.scenario) if args.scenario else default_scenario()
    changes = dict(start=args.start, goal=args.goal, failure_time=args.failure_time,
                   detection=args.detection, detection_delay=args.detection_delay,
                   duration=args.duration,
                   seed=args.seed, noise=args.noise, wind=args.wind)
    if args.failed_rotor is not None:
        rotors = tuple(k for k in args.failed_rotor if k != 0)
        changes['failed_rotor'] = rotors
        if not rotors and scenario.initial_trim == 'relaxed_hover':
            changes['initial_trim'] = 'hover'
    if args.open_loop:
        changes['controller'] = 'open_loop'
    changes = {k: tuple(v) if isinstance(v, list) else v for k, v in changes.items()}
    try:
        return scenario.with_overrides(**changes)
    except ScenarioError as exc:
        raise ScenarioError(f'command-line override: {exc}') from None


def check_before_run(scenario, vehicle, sim_config, vehicle_file=None):
    """Refuse a scenario that could not run meaningfully, before simulating it.

    Raises
    ------
    quad_emergency.core.scenario.ScenarioError
        If the start lies below the ground plane.
    quad_emergency.core.maps.PositionNotFree
        If the start lies inside an obstacle of the scenario's map or outside it.
    quad_emergency.core.trim.InfeasibleVehicle
        If the controller cannot be built for this vehicle (no relaxed hover for a failure
        it prepares for).
    """
    from ..core.scenario import check_start_above_ground, make_sim_config
    check_start_above_ground(scenario, make_sim_config(scenario, sim_config))
    if scenario.map is not None:
        from ..core.maps import load_map
        load_map(scenario.map).check_position(scenario.start, 'start')
    if scenario.controller != 'open_loop':
        check_vehicle_can_fly(vehicle, scenario.failure_rotors, scenario.controller_config,
                              vehicle_file or 'vehicle')


def _run(args):
    from ..core.scenario import run_scenario, write_outputs
    from ..core.sim import load_sim_config
    from ..core.vehicle import load_vehicle
    vehicle = load_vehicle(args.vehicle)
    scenario = scenario_from_args(args)
    sim_config = load_sim_config(args.sim_config)
    check_before_run(scenario, vehicle, sim_config, args.vehicle)
    result = run_scenario(scenario, vehicle, sim_config)
    paths = write_outputs(result, args.out)
    if not args.no_plot:
        from ..plotting.simulation import plot_run
        paths.append(plot_run(result, os.path.join(args.out, 'plot.png')))
    print(json.dumps(to_jsonable(result.summary), indent=2))
    if result.error:
        print(f'simulation stopped: {result.error}')
    print('wrote ' + ', '.join(paths))
    return exit_code(result.summary['outcome'])
