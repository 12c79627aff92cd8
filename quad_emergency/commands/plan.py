"""``quad-emergency plan``: collision-free path to a landing spot (RRT*, paper Sec. IV.B)."""

from .common import (MAX_SEED, UsageError, bounded_float, bounded_int, finite_float, input_file,
                     plot_file, print_json)

#: Longest --time [s] of one query.
MAX_TIME_S = 600.0

NAME = 'plan'


def register(subparsers):
    """Add the ``plan`` subcommand."""
    from ..core.planning import PLANNERS, PlannerConfig, SHORTENINGS
    defaults = PlannerConfig()
    p = subparsers.add_parser(
        NAME, help='plan a collision-free path (OMPL RRT*, then the paper\'s shortening)',
        description='Plan a path from --start to --goal around the map\'s cuboids grown by '
                    '--margin, with OMPL (RRT* by default: step 50 m, paper sec. V), then '
                    'shorten it by the shortest chain of free straight edges among its '
                    'vertices. Scenario (i): a fixed --samples budget (default 2000, may '
                    'fail); scenario (ii): --until-found. An end point below the floor '
                    'clearance is joined to it by a vertical leg.')
    p.add_argument('--map', required=True, metavar='FILE', type=input_file,
                   help='obstacle map (maps/*.yaml)')
    p.add_argument('--start', required=True, nargs=3, type=finite_float, metavar=('X', 'Y', 'Z'),
                   help='start position [m; world ENU]')
    p.add_argument('--goal', required=True, nargs=3, type=finite_float, metavar=('X', 'Y', 'Z'),
                   help='goal (landing spot) [m; world ENU]')
    p.add_argument('--planner', choices=PLANNERS, default=PLANNERS[0],
                   help=f'OMPL planner (default: {PLANNERS[0]})')
    budget = p.add_mutually_exclusive_group()
    budget.add_argument('--samples', type=bounded_int(1, defaults.max_samples), metavar='N',
                        help=f'scenario (i): iteration budget, 1-{defaults.max_samples} '
                             f'(default: {defaults.samples})')
    budget.add_argument('--until-found', action='store_true',
                        help=f'scenario (ii): stop at the first path (caps: '
                             f'{defaults.max_samples} iterations, --time)')
    p.add_argument('--time', type=bounded_float(0.0, MAX_TIME_S, open_minimum=True, unit=' s'),
                   metavar='S', dest='time_s',
                   help=f'wall-time budget [s], at most {MAX_TIME_S:g} (default cap: '
                        f'{defaults.max_time_s:g} s)')
    p.add_argument('--seed', type=bounded_int(0, MAX_SEED), metavar='S',
                   help='seed for OMPL\'s RNG (repeatable)')
    p.add_argument('--margin', type=bounded_float(0.0, unit=' m'), default=defaults.margin,
                   metavar='M', help=f'obstacle safety margin [m] (default: {defaults.margin:g})')
    p.add_argument('--floor', type=bounded_float(0.0, unit=' m'),
                   default=defaults.floor_clearance, metavar='M',
                   help=f'floor clearance [m] (default: {defaults.floor_clearance:g})')
    p.add_argument('--step', type=bounded_float(0.0, open_minimum=True, unit=' m'),
                   default=defaults.step, metavar='M',
                   help=f'planner range / RRT* step [m] (default: {defaults.step:g})')
    p.add_argument('--shortening', choices=SHORTENINGS, default=SHORTENINGS[0],
                   help='taut: the paper\'s vertex search repeated on densified vertices '
                        '(default); paper: vertex search; ompl: PathSimplifier; none')
    p.add_argument('--plot', metavar='FILE', type=plot_file,
                   help='write a figure like the paper\'s Fig. 4 (.png, .pdf or .svg)')
    p.add_argument('--json', action='store_true', help='print the result as JSON')
    p.set_defaults(func=_run)


def _run(args):
    from ..core.maps import load_map
    from ..core.planning import Planner, PlannerConfig
    obstacle_map = load_map(args.map)
    config = PlannerConfig(margin=args.margin, floor_clearance=args.floor, step=args.step)
    try:
        planner = Planner(obstacle_map, config)
    except ValueError as exc:       # the one check the types cannot make: floor vs map top
        raise UsageError(f'--floor {args.floor:g}: {exc}') from None
    result = planner.plan(args.start, args.goal, planner=args.planner,
                          samples=args.samples, until_found=args.until_found,
                          time_s=args.time_s, seed=args.seed,
                          shortening=args.shortening, keep_tree=bool(args.plot))
    if args.plot:
        from ..plotting import save
        from ..plotting.planning import plot_plan
        save(plot_plan(obstacle_map, result, margin=config.margin,
                       start_w=args.start, goal_w=args.goal), args.plot)
    if args.json:
        print_json(result.to_dict())
    else:
        _print_text(obstacle_map, result, args)
    return 0 if result.found else 1


def _print_text(obstacle_map, result, args):
    """Print a short human-readable summary."""
    if not result.found:
        print(f'map {obstacle_map.name}: no path: {result.reason}')
        return
    print(f'map {obstacle_map.name}: {result.planner} found a path of {result.length:.1f} m '
          f'({len(result.path)} points; raw {result.raw_length:.1f} m, '
          f'{len(result.raw_path)} points) in {result.iterations} iterations, '
          f'{result.time_ms:.1f} ms')
    for x, y, z in result.path:
        print(f'  ({x:8.2f}, {y:8.2f}, {z:7.2f})')
    if args.plot:
        print(f'figure: {args.plot}')
