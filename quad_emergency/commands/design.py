"""``quad-emergency design-sweep``: hover power over tilt alpha and rho (paper sec. III-C)."""

import csv
import os

import numpy as np

from ..core import trim
from ..core.vehicle import load_vehicle
from .common import (UsageError, add_failed_rotor_option, add_vehicle_option, bounded_float,
                     bounded_int, output_dir)

#: Largest --rho-points and number of --tilts (each point is a Newton solve, about 1 ms).
MAX_RHO_POINTS = 1001
MAX_TILTS = 50


def register(subparsers):
    """Add the ``design-sweep`` subcommand."""
    p = subparsers.add_parser('design-sweep',
                              help='sweep hover power over tilt and rho; write PNG and CSV')
    add_vehicle_option(p)
    add_failed_rotor_option(p)
    p.add_argument('--tilts', type=bounded_float(0.0, 1.5, unit=' rad'), nargs='+',
                   default=[0.0, 0.1, 0.2, 0.3, 0.4, 0.5], metavar='A',
                   help=f'tilt magnitudes in [0, 1.5] rad (at most {MAX_TILTS})')
    p.add_argument('--rho-max', type=bounded_float(0.0, 100.0, open_minimum=True),
                   default=1.5, help='largest rho, in (0, 100] (default 1.5)')
    p.add_argument('--rho-points', type=bounded_int(2, MAX_RHO_POINTS), default=61,
                   help=f'number of rho values, 2-{MAX_RHO_POINTS} (default 61)')
    p.add_argument('--out', required=True, metavar='DIR', type=output_dir,
                   help='output folder')
    p.set_defaults(func=_run)


def _run(args):
    if len(args.tilts) > MAX_TILTS:
        raise UsageError(f'--tilts: at most {MAX_TILTS} values, got {len(args.tilts)}')
    vehicle = load_vehicle(args.vehicle)
    trim.check_hover_capability(vehicle, where=args.vehicle or 'vehicle')
    best = [trim.best_relaxed_hover(vehicle, args.failed_rotor, tilt=a) for a in args.tilts]
    if not any(sol.feasible for sol in best):
        raise trim.InfeasibleVehicle(
            f'no relaxed hover with rotor(s) {args.failed_rotor} failed at any tilt of --tilts '
            f'(mass {vehicle.mass:g} kg), e.g. tilt {args.tilts[0]:g} rad: {best[0].reason}')
    rhos = np.linspace(0.0, args.rho_max, args.rho_points)
    power, raw = trim.power_sweep(vehicle, args.failed_rotor, args.tilts, rhos)
    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, 'design_sweep.csv')
    with open(csv_path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(['tilt', 'rho', 'power', 'power_unbounded', 'feasible'])
        for i, a in enumerate(args.tilts):
            for j, rho in enumerate(rhos):
                writer.writerow([f'{a:.6g}', f'{rho:.6g}', _num(power[i, j]), _num(raw[i, j]),
                                 int(np.isfinite(power[i, j]))])
    from ..plotting.design import plot_power_sweep
    png_path = plot_power_sweep(os.path.join(args.out, 'design_sweep.png'), args.tilts, rhos,
                                power, raw, best)
    print(f'{"tilt rad":>8s} {"best rho":>9s} {"power W":>9s}   (rho = 0: power W, feasible)')
    for a, sol, i in zip(args.tilts, best, range(len(best))):
        if not sol.feasible:
            print(f'{a:8.3f}  infeasible: {sol.reason}')
            continue
        print(f'{a:8.3f} {sol.rho:9.4f} {sol.power:9.3f}   ({_num(raw[i, 0])}, '
              f'{bool(np.isfinite(power[i, 0]))})')
    print(f'wrote {csv_path}\nwrote {png_path}')
    return 0


def _num(value):
    return '' if not np.isfinite(value) else f'{value:.6f}'
