"""``quad-emergency design-sweep``: hover power over tilt alpha and rho (paper sec. III-C)."""

import csv
import os

import numpy as np

from ..core import trim
from ..core.vehicle import load_vehicle
from .common import add_vehicle_option


def register(subparsers):
    """Add the ``design-sweep`` subcommand."""
    p = subparsers.add_parser('design-sweep',
                              help='sweep hover power over tilt and rho; write PNG and CSV')
    add_vehicle_option(p)
    p.add_argument('--failed-rotor', type=int, nargs='+', default=[4], metavar='N')
    p.add_argument('--tilts', type=float, nargs='+', default=[0.0, 0.1, 0.2, 0.3, 0.4, 0.5],
                   metavar='A', help='tilt magnitudes [rad]')
    p.add_argument('--rho-max', type=float, default=1.5)
    p.add_argument('--rho-points', type=int, default=61)
    p.add_argument('--out', required=True, metavar='DIR', help='output folder')
    p.set_defaults(func=_run)


def _run(args):
    vehicle = load_vehicle(args.vehicle)
    if args.rho_points < 2 or not args.rho_max > 0:
        raise ValueError('--rho-points must be >= 2 and --rho-max > 0')
    rhos = np.linspace(0.0, args.rho_max, args.rho_points)
    power, raw = trim.power_sweep(vehicle, args.failed_rotor, args.tilts, rhos)
    best = [trim.best_relaxed_hover(vehicle, args.failed_rotor, tilt=a) for a in args.tilts]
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
        print(f'{a:8.3f} {sol.rho:9.4f} {sol.power:9.3f}   ({_num(raw[i, 0])}, '
              f'{bool(np.isfinite(power[i, 0]))})')
    print(f'wrote {csv_path}\nwrote {png_path}')
    return 0


def _num(value):
    return '' if not np.isfinite(value) else f'{value:.6f}'
