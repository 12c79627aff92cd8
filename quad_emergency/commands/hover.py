"""``quad-emergency hover`` and ``hover-table``: relaxed-hover trims (paper sec. III-A, C)."""

import math

from ..core import trim
from ..core.vehicle import load_vehicle
from .common import (add_failed_rotor_option, add_vehicle_option, bounded_float, finite_float,
                     print_json)


def register(subparsers):
    """Add the ``hover`` and ``hover-table`` subcommands."""
    p = subparsers.add_parser('hover', help='solve the relaxed hover after a rotor failure')
    add_vehicle_option(p)
    add_failed_rotor_option(p, allow_adjacent=True, help=(
        'failed rotor(s), 1-4: one rotor or two opposing (default 4); two adjacent ones are '
        'answered with "no relaxed hover"'))
    group = p.add_mutually_exclusive_group()
    group.add_argument('--rho', type=bounded_float(0.0), default=None,
                       help='(omega_opposite / omega_adjacent)^2 >= 0, eq. (add_constraints); '
                            'default 0')
    group.add_argument('--best-rho', action='store_true',
                       help='choose rho for minimum power (online choice)')
    p.add_argument('--tilt', type=finite_float, default=None,
                   metavar='A', help='override rotor_tilt with [A, -A, A, -A] rad')
    p.add_argument('--sensitivity', action='store_true',
                   help='also print the elasticities of power, yaw rate and rotor speed '
                        'with respect to the vehicle parameters')
    p.add_argument('--json', action='store_true', help='print JSON')
    p.set_defaults(func=_hover)

    t = subparsers.add_parser('hover-table',
                              help="the paper's three relaxed-hover cases vs. its values")
    add_vehicle_option(t)
    t.add_argument('--json', action='store_true', help='print JSON')
    t.set_defaults(func=_table)


def _hover(args):
    vehicle = load_vehicle(args.vehicle)
    if args.best_rho:
        sol = trim.best_relaxed_hover(vehicle, args.failed_rotor, tilt=args.tilt)
    else:
        rho = 0.0 if args.rho is None else args.rho
        sol = trim.solve_relaxed_hover(vehicle, args.failed_rotor, rho, tilt=args.tilt)
    result = sol.as_dict()
    if args.sensitivity:
        # No hover, nothing to differentiate: an infeasible vehicle is a negative result
        # (exit 1, the reason printed with the solution), not bad input.
        tilted = vehicle if args.tilt is None else vehicle.with_tilt(args.tilt)
        result['sensitivity'] = (trim.sensitivity(tilted, args.failed_rotor, sol.rho)
                                 if sol.feasible else None)
    if args.json:
        print_json(result)
    else:
        print(format_solution(sol))
        if args.sensitivity and not sol.feasible:
            print('  elasticities : none (no relaxed hover to differentiate)')
        elif args.sensitivity:
            print('  elasticities d ln(y) / d ln(parameter):')
            print(f'    {"parameter":28s} {"power":>7s} {"r":>7s} {"omega":>7s}')
            for name, e in result['sensitivity'].items():
                print(f'    {name:28s} {e["power"]:7.3f} {e["yaw_rate"]:7.3f} '
                      f'{e["rotor_speed"]:7.3f}')
    return 0 if sol.feasible else 1


def format_solution(sol):
    """Return a human-readable multi-line description of a HoverSolution."""
    def vec(values, fmt='{:.4g}'):
        return '(' + ', '.join(fmt.format(v) for v in values) + ')'
    lines = [f'relaxed hover, failed rotor(s) {list(sol.failed_rotors)}, rho = {sol.rho:.4g}, '
             f'tilt = {vec(sol.tilt)} rad',
             f'  feasible     : {sol.feasible} ({sol.reason})']
    if not math.isnan(sol.power):
        lines += [
            f'  n            : {vec(sol.n)}',
            f'  omega_body   : {vec(sol.omega_body)} rad/s',
            f'  rotor speeds : {vec(sol.rotor_speeds)} rad/s',
            f'  thrusts      : {vec(sol.thrusts)} N',
            '  tau_p (M_i)  : ' + ', '.join(vec(t, '{:.3g}') for t in sol.tau_p) + ' N m',
            f'  power        : {sol.power:.4f} W',
            f'  residual max : {sol.residual_max:.2e}']
    return '\n'.join(lines)


def paper_table(vehicle):
    """Return rows (label, paper W, ours W, diff %, rho, r, rotor speeds, feasible, reason).

    An infeasible case (speed limit, advance ratio, no convergence) has ``feasible`` False
    and the trim's ``reason``; its numbers are those of the rejected solution (NaN if none).
    """
    rows = []
    for case in trim.PAPER_CASES:
        if case['rho'] is None:
            sol = trim.best_relaxed_hover(vehicle, (4,), tilt=case['tilt'])
        else:
            sol = trim.solve_relaxed_hover(vehicle, (4,), case['rho'], tilt=case['tilt'])
        rows.append(dict(case=case['label'], paper_power=case['power'], power=sol.power,
                         diff_percent=100.0 * (sol.power - case['power']) / case['power'],
                         rho=sol.rho, r=sol.omega_body[2], rotor_speeds=sol.rotor_speeds,
                         thrusts=sol.thrusts, feasible=sol.feasible, reason=sol.reason))
    return rows


def _table(args):
    rows = paper_table(load_vehicle(args.vehicle))
    code = 0 if all(row['feasible'] for row in rows) else 1
    if args.json:
        print_json(rows)
        return code
    print(f'{"case":24s} {"paper W":>8s} {"ours W":>9s} {"diff %":>7s} {"rho":>7s} '
          f'{"r rad/s":>8s}  rotor speeds rad/s')
    for row in rows:
        if not row['feasible']:
            print(f'{row["case"]:24s} {row["paper_power"]:8.2f}  infeasible: {row["reason"]}')
            continue
        speeds = ', '.join(f'{w:.1f}' for w in row['rotor_speeds'])
        print(f'{row["case"]:24s} {row["paper_power"]:8.2f} {row["power"]:9.3f} '
              f'{row["diff_percent"]:+7.2f} {row["rho"]:7.3f} {row["r"]:8.2f}  ({speeds})')
    return code
