"""``quad-emergency landing-spot``: best landing spot on a map's GVD, eq. (path_cost)."""

import sys
import time

from .common import (add_failed_rotor_option, add_vehicle_option, bounded_float, finite_float,
                     input_file, plot_file, print_json)

NAME = 'landing-spot'


def register(subparsers):
    """Add the ``landing-spot`` subcommand."""
    p = subparsers.add_parser(
        NAME, help='best landing spot of a map (GVD, cost a/r + b d)',
        description='Find the landing spot of minimum cost J = a/r + b d on the map\'s '
                    'Generalized Voronoi Diagram within the horizon. Without --horizon the '
                    'energy horizon is computed from --config and the relaxed-hover power '
                    'of the trim with the failed rotor. A --position inside an obstacle or '
                    'outside the map is refused.')
    p.add_argument('--map', required=True, metavar='FILE', type=input_file,
                   help='obstacle map (maps/*.yaml)')
    p.add_argument('--position', required=True, nargs=3, type=finite_float,
                   metavar=('X', 'Y', 'Z'), help='vehicle position [m; world ENU], in free space')
    p.add_argument('--horizon', type=bounded_float(0.0, open_minimum=True, unit=' m'),
                   metavar='M',
                   help='largest 3-D distance to the spot [m] (default: energy horizon)')
    p.add_argument('--a', type=bounded_float(0.0, unit=' m'),
                   help='clearance weight a [m] (default: from --config)')
    p.add_argument('--b', type=bounded_float(0.0),
                   help='distance weight b (default: from --config)')
    p.add_argument('--resolution', type=bounded_float(0.0, open_minimum=True, unit=' m'),
                   metavar='R', help='ground grid spacing [m] (default: from --config)')
    p.add_argument('--min-clearance', type=bounded_float(0.0, unit=' m'), metavar='M',
                   help='smallest admissible clearance [m] (default: from --config)')
    p.add_argument('--config', metavar='FILE', default=None, type=input_file,
                   help='landing parameters (default: config/landing.yaml)')
    add_vehicle_option(p)
    add_failed_rotor_option(p, several=False, help='failed rotor 1..4 for the trim power '
                                                   '(default: 4)')
    p.add_argument('--energy', type=bounded_float(0.0, open_minimum=True, unit=' J'),
                   default=None, metavar='J',
                   help="battery energy left for the energy horizon [J] (default: "
                        "config/sim.yaml's battery_energy)")
    p.add_argument('--plot', metavar='FILE', type=plot_file,
                   help='write a figure like the paper\'s Fig. 3 (.png, .pdf or .svg)')
    p.add_argument('--json', action='store_true', help='print the result as JSON')
    p.set_defaults(func=_run)


def _run(args):
    from ..core.landing import LandingSiteMap, NoLandingSpot, load_landing_config
    from ..core.maps import load_map
    from ..core.sim import load_sim_config
    config = load_landing_config(args.config)
    obstacle_map = load_map(args.map)
    obstacle_map.check_position(args.position, '--position')
    a = config.a if args.a is None else args.a
    b = config.b if args.b is None else args.b
    resolution = config.resolution if args.resolution is None else args.resolution
    min_clearance = config.min_clearance if args.min_clearance is None else args.min_clearance
    power = None
    try:
        if args.horizon is None:
            power = _hover_power(args.vehicle, args.failed_rotor)
            altitude = args.position[2] - obstacle_map.bounds.min[2]
            energy = args.energy if args.energy is not None else load_sim_config().battery_energy
            horizon = config.horizon(power, altitude, energy)
        else:
            horizon = args.horizon
        t0 = time.perf_counter()
        site = LandingSiteMap.from_map(obstacle_map, resolution)
        spot = site.select(args.position, horizon=horizon, a=a, b=b,
                           min_clearance=min_clearance)
        time_ms = (time.perf_counter() - t0) * 1e3
    except NoLandingSpot as exc:         # a valid query without an answer: exit 1
        print(f'quad-emergency {NAME}: error: {exc}', file=sys.stderr)
        return 1
    result = dict(spot.as_dict(), time_ms=time_ms)
    if args.plot:
        from ..plotting.landing import plot_landing
        from ..plotting import save
        save(plot_landing(site, spot), args.plot)
    if args.json:
        print_json(result)
    else:
        x, y, z = spot.spot_w
        source = 'given' if power is None else f'energy, hover power {power:.2f} W'
        print(f'map {obstacle_map.name}: landing spot ({x:g}, {y:g}, {z:g}) m, '
              f'clearance {spot.clearance:.2f} m, distance {spot.distance:.2f} m, '
              f'cost {spot.cost:.2f}')
        print(f'{spot.candidates} candidates within the horizon {horizon:.1f} m ({source}); '
              f'{time_ms:.1f} ms')
        if args.plot:
            print(f'figure: {args.plot}')
    return 0


def _hover_power(vehicle_path, failed_rotor):
    """Return the relaxed-hover power [W] of the best trim with ``failed_rotor`` failed."""
    from ..core.trim import InfeasibleVehicle, best_relaxed_hover
    from ..core.vehicle import load_vehicle
    solution = best_relaxed_hover(load_vehicle(vehicle_path), failed_rotors=(failed_rotor,))
    if not solution.feasible:
        raise InfeasibleVehicle(f'no feasible relaxed hover with rotor {failed_rotor} failed '
                                f'({solution.reason}); give --horizon instead')
    return float(solution.power)
