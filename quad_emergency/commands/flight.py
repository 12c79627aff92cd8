"""Options and up-front checks shared by the commands that fly the emergency landing.

``mission`` (in one process) and ``launch`` (through the node graph) take the same scenario:
where the vehicle hovers on which map, which rotor fails when, the seed and the wind; both
refuse what cannot fly before building anything (exit 2).
"""

from .common import (MAX_SEED, add_failed_rotor_option, add_vehicle_option, bounded_float,
                     bounded_int, check_vehicle_can_fly, finite_float, input_file)
from .simulate import MAX_DURATION, duration_s


def add_flight_options(p, failure_time):
    """Add the scenario options: vehicle, map, start, failed rotors, times, seed, wind."""
    add_vehicle_option(p)
    p.add_argument('--map', metavar='FILE', default=None, type=input_file,
                   help='obstacle map (default: maps/paper_city.yaml)')
    p.add_argument('--start', type=finite_float, nargs=3, metavar=('X', 'Y', 'Z'),
                   default=None,
                   help='hover position at the failure [m, world ENU], in free space of the '
                        "map (default: the paper's (500, 500, 550))")
    add_failed_rotor_option(p)
    p.add_argument('--failure-time', type=bounded_float(0.0, unit=' s'),
                   default=failure_time, metavar='T',
                   help=f'failure time [s], before --duration (default {failure_time:g})')
    p.add_argument('--duration', type=duration_s, default=900.0, metavar='T',
                   help=f'cap on simulated time [s], at most {MAX_DURATION:g} (default 900)')
    p.add_argument('--seed', type=bounded_int(0, MAX_SEED), default=None)
    p.add_argument('--wind', type=finite_float, nargs=3, metavar=('VX', 'VY', 'VZ'),
                   default=None, help='constant wind [m/s, world ENU] (default: sim.yaml)')


def check_flight(args, command):
    """Refuse up front what cannot fly; return (vehicle, map path, ObstacleMap).

    Fills in ``args.start`` (default: the paper's start, ``core.mission.PAPER_START_W``).

    Raises
    ------
    ConfigError, ValueError
        A failure time not before the duration, a start inside an obstacle, below the ground
        or outside the map, a vehicle without the relaxed hover the controller needs.
    """
    from ..core.maps import load_map
    from ..core.mission import PAPER_START_W
    from ..core.scenario import check_failure_time
    from ..core.vehicle import _find_data_file, load_vehicle
    vehicle = load_vehicle(args.vehicle)
    check_failure_time(args.failure_time, args.duration,
                       f'{command} --failure-time/--duration')
    map_file = args.map or _find_data_file('maps', 'paper_city.yaml')
    obstacle_map = load_map(map_file)
    args.start = tuple(args.start or PAPER_START_W)
    obstacle_map.check_position(args.start, '--start')
    check_vehicle_can_fly(vehicle, args.failed_rotor, where=args.vehicle or 'vehicle')
    return vehicle, map_file, obstacle_map
