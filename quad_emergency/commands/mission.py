"""``quad-emergency mission``: the whole emergency landing in the nonlinear simulator."""

import argparse
import json
import os

from .common import (MAX_SEED, add_failed_rotor_option, add_vehicle_option, bounded_float,
                     bounded_int, check_vehicle_can_fly, exit_code, finite_float, input_file,
                     output_dir, to_jsonable)
from .simulate import MAX_DURATION, duration_s


def register(subparsers):
    """Add the ``mission`` subcommand."""
    p = subparsers.add_parser(
        'mission', help='simulate the emergency landing: failure, detection, spot, path, landing',
        description='A rotor fails in hover; the detector isolates it, the fault-tolerant '
                    'controller spins up to the relaxed hover, the GVD landing spot and an '
                    'RRT* path are chosen, and the vehicle flies down to touchdown.')
    add_vehicle_option(p)
    p.add_argument('--map', metavar='FILE', default=None, type=input_file,
                   help='obstacle map (default: maps/paper_city.yaml)')
    p.add_argument('--start', type=finite_float, nargs=3, metavar=('X', 'Y', 'Z'), default=None,
                   help='hover position at the failure [m, world ENU], in free space of the '
                        "map (default: the paper's (500, 500, 550))")
    add_failed_rotor_option(p)
    p.add_argument('--failure-time', type=bounded_float(0.0, unit=' s'), default=2.0,
                   metavar='T', help='failure time [s], before --duration (default 2)')
    p.add_argument('--duration', type=duration_s,
                   default=900.0, metavar='T',
                   help=f'cap on simulated time [s], at most {MAX_DURATION:g} (default 900)')
    p.add_argument('--detection', choices=('detector', 'oracle'), default='detector')
    p.add_argument('--noise', action=argparse.BooleanOptionalAction, default=None,
                   help='sensor noise on/off (default: config/sim.yaml)')
    p.add_argument('--seed', type=bounded_int(0, MAX_SEED), default=None)
    p.add_argument('--wind', type=finite_float, nargs=3, metavar=('VX', 'VY', 'VZ'),
                   default=None)
    p.add_argument('--mission-config', metavar='FILE', default=None, type=input_file,
                   help='mission parameters (default: config/mission.yaml)')
    p.add_argument('--landing-config', metavar='FILE', default=None, type=input_file,
                   help='landing parameters (default: config/landing.yaml)')
    p.add_argument('--out', metavar='DIR', required=True, type=output_dir,
                   help='output folder')
    p.set_defaults(func=run)


def run(args):
    """Run the mission; write summary.json, trajectory.csv, plot.png, mission.png."""
    from ..core.landing import load_landing_config
    from ..core.maps import load_map
    from ..core.mission import PAPER_START_W, load_mission_config, run_mission
    from ..core.scenario import check_failure_time, write_outputs
    from ..core.vehicle import _find_data_file, load_vehicle
    # Refuse up front (before the GVD, the gain schedules and the flight) what cannot run.
    vehicle = load_vehicle(args.vehicle)
    check_failure_time(args.failure_time, args.duration, 'mission --failure-time/--duration')
    start_w = args.start or PAPER_START_W
    load_map(args.map or _find_data_file('maps', 'paper_city.yaml')).check_position(
        start_w, '--start')
    check_vehicle_can_fly(vehicle, args.failed_rotor, where=args.vehicle or 'vehicle')
    result, mission = run_mission(
        args.map, start_w, tuple(args.failed_rotor), args.failure_time,
        args.duration, vehicle, load_mission_config(args.mission_config),
        load_landing_config(args.landing_config), detection=args.detection, noise=args.noise,
        seed=args.seed, wind=args.wind)
    paths = write_outputs(result, args.out)
    paths += plot_mission(result, mission, args.out)
    summary = dict(result.summary)
    report = summary.pop('mission')
    print(json.dumps(to_jsonable(summary), indent=2))
    for event in report['events']:
        print(f'  t = {event["t"]:7.2f} s  {event["phase"]:10s} {event["message"]}')
    if result.error:
        print(f'simulation stopped: {result.error}')
    print('wrote ' + ', '.join(paths))
    return exit_code(summary['outcome'])


def plot_mission(result, mission, out_dir):
    """Draw plot.png, mission.png (planned and flown path) and landing_spot.png; return paths."""
    from ..plotting import save
    from ..plotting.simulation import plot_run
    paths = [plot_run(result, os.path.join(out_dir, 'plot.png'))]
    plan = mission.planner.result
    if plan is not None and plan.found:
        from ..plotting.planning import plot_plan
        fig = plot_plan(mission.map, plan, margin=mission.planner.planner.config.margin,
                        flown_w=result.log[:, 1:4],
                        title=f'emergency landing on {mission.map.name}: planned (yellow) '
                              f'and flown (dashed)')
        paths.append(save(fig, os.path.join(out_dir, 'mission.png')))
    if mission.selector.spot is not None:
        from ..plotting.landing import plot_landing
        paths.append(save(plot_landing(mission.selector.site, mission.selector.spot),
                          os.path.join(out_dir, 'landing_spot.png')))
    return paths
