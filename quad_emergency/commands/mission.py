"""``quad-emergency mission``: the whole emergency landing in the nonlinear simulator."""

import argparse
import json
import os

from .common import add_vehicle_option, to_jsonable


def register(subparsers):
    """Add the ``mission`` subcommand."""
    p = subparsers.add_parser(
        'mission', help='simulate the emergency landing: failure, detection, spot, path, landing',
        description='A rotor fails in hover; the detector isolates it, the fault-tolerant '
                    'controller spins up to the relaxed hover, the GVD landing spot and an '
                    'RRT* path are chosen, and the vehicle flies down to touchdown.')
    add_vehicle_option(p)
    p.add_argument('--map', metavar='FILE', default=None,
                   help='obstacle map (default: maps/paper_city.yaml)')
    p.add_argument('--start', type=float, nargs=3, metavar=('X', 'Y', 'Z'), default=None,
                   help='hover position at the failure [m, world ENU] (default: the '
                        "paper's (500, 500, 550))")
    p.add_argument('--failed-rotor', type=int, nargs='+', default=[4], metavar='N',
                   help='failed rotor(s), 1-4 (default 4)')
    p.add_argument('--failure-time', type=float, default=2.0, metavar='T')
    p.add_argument('--duration', type=float, default=900.0, metavar='T',
                   help='cap on simulated time [s]')
    p.add_argument('--detection', choices=('detector', 'oracle'), default='detector')
    p.add_argument('--noise', action=argparse.BooleanOptionalAction, default=None,
                   help='sensor noise on/off (default: config/sim.yaml)')
    p.add_argument('--seed', type=int, default=None)
    p.add_argument('--wind', type=float, nargs=3, metavar=('VX', 'VY', 'VZ'), default=None)
    p.add_argument('--mission-config', metavar='FILE', default=None,
                   help='mission parameters (default: config/mission.yaml)')
    p.add_argument('--landing-config', metavar='FILE', default=None,
                   help='landing parameters (default: config/landing.yaml)')
    p.add_argument('--out', metavar='DIR', required=True, help='output folder')
    p.set_defaults(func=run)


def run(args):
    """Run the mission; write summary.json, trajectory.csv, plot.png, mission.png."""
    from ..core.landing import load_landing_config
    from ..core.mission import PAPER_START_W, load_mission_config, run_mission
    from ..core.scenario import write_outputs
    from ..core.vehicle import load_vehicle
    vehicle = load_vehicle(args.vehicle)
    result, mission = run_mission(
        args.map, args.start or PAPER_START_W, tuple(args.failed_rotor), args.failure_time,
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
    return 0 if summary['outcome'] == 'landed' else 1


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
