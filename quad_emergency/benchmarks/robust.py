"""Benchmark: the fault-tolerant flight on plants that are not the vehicle file (issue 13).

Flies :mod:`quad_emergency.core.robustness`: every mismatch of the band alone and the combined
corners, all four rotors, failure from hover and from 5 m/s cruise, the real detector, noise
on and the gyro clipping at +-2000 deg/s; then the margin of each parameter and the linearised
multi-model check. The tables also go into docs/control.md ("Robustness").
"""

import math
import time

from ..core import robustness as rb
from .timing import md_table

TITLE = 'Robustness of the fault-tolerant flight (plant != vehicle file)'
#: docs/<EMBED> gets this section between the markers of the suite
EMBED = 'control.md'

#: (parameter, Mismatch factory, values ordered outwards from the vehicle file)
MARGINS = (
    ('Ixx, Iyy (x file)', lambda v: rb.Mismatch(f'I_xy x{v}', inertia_scale=(v, v, 1.0)),
     (0.9, 0.88, 0.86)),
    ('Izz (x file)', lambda v: rb.Mismatch(f'I_z x{v}', inertia_scale=(1.0, 1.0, v)),
     (1.1, 1.12, 1.14, 1.16)),
    ('thrust, weaker (x file)', lambda v: rb.Mismatch(f'thrust x{v}', thrust_scale=v),
     (0.95, 0.92, 0.9, 0.85, 0.8)),
    ('thrust, stronger (x file)', lambda v: rb.Mismatch(f'thrust x{v}', thrust_scale=v),
     (1.05, 1.1, 1.15, 1.2)),
    ('CoM towards the failed rotor [m]',
     lambda v: rb.Mismatch(f'CoM {v} m', com_to_failed=v), (0.002, 0.004, 0.006, 0.008, 0.01)),
    ('CoM away from it [m]', lambda v: rb.Mismatch(f'CoM {-v} m', com_to_failed=-v),
     (0.01, 0.015, 0.02, 0.03)),
    ('motor lag, slower [s]', lambda v: rb.Mismatch(f'lag {v} s', motor_time_constant=v),
     (0.025, 0.03, 0.035, 0.04, 0.05)),
    ('motor lag, faster [s]', lambda v: rb.Mismatch(f'lag {v} s', motor_time_constant=v),
     (0.01, 0.005)),
    ('odometry latency [s]', lambda v: rb.Mismatch(f'latency {v} s', odometry_latency=v),
     (0.005, 0.01, 0.015, 0.02)),
)


def _fmt(x, digits=2):
    return '-' if x is None or (isinstance(x, float) and math.isnan(x)) else f'{x:.{digits}f}'


def _row_table(results):
    rows = []
    for name, r in rb.summarise(results).items():
        failed = '; '.join(f'{s} R{k}: {", ".join(m)}' for s, k, m in r['failed'])
        rows.append((name, r['cases'], f'{r["loss"]:.3f}', f'{r["tilt"]:.1f}',
                     '-' if math.isinf(r['settle']) else f'{r["settle"]:.1f}',
                     f'{r["max_error"]:.1f}', 'yes' if not failed else f'**no**: {failed}'))
    return md_table(('plant', 'flights', 'worst loss m', 'worst tilt deg',
                     'worst back within 1 m s', 'worst distance m', 'all goals met'), rows)


def run(quick=False):
    """Fly the band, the corners, the margins and the linear check; return the section."""
    flights = rb.Flights()
    wall0 = time.perf_counter()
    rotors = (4,) if quick else rb.ROTORS
    band = rb.fly_rows(rb.band_rows(), flights, rotors=rotors)
    corners = rb.corner_rows()
    if quick:
        corners = corners[:2]
    corner_results = rb.fly_rows(corners, flights, rotors=(4,))
    # the three worst corners (most goals missed, then the largest loss) on every rotor
    by_name = rb.summarise(corner_results)
    worst = sorted(corners, key=lambda m: (-len(by_name[m.name]['failed']),
                                           -by_name[m.name]['loss']))[:3]
    worst_results = [] if quick else rb.fly_rows(worst, flights, rotors=(1, 2, 3))
    margins = []
    for name, make, values in (MARGINS[:2] if quick else MARGINS):
        value, case = rb.margin(make, values, flights)
        if value is None:
            margins.append((name, f'none up to {values[-1]:g}', '-'))
        else:
            missed = ', '.join(k for k, ok in case.goals.items() if not ok)
            first = (f'{case.start}: {missed} (loss {case.loss:.2f} m, tilt '
                     f'{case.tilt:.1f} deg, back {_fmt(case.settle, 1)} s)')
            margins.append((name, f'{value:g}', first))
    linear = rb.linear_check()
    wall = time.perf_counter() - wall0
    flown = len(band) + len(corner_results) + len(worst_results)
    n_band_ok = sum(r.ok for r in band)
    n_corner_ok = sum(r.ok for r in corner_results + worst_results)

    def rate(x, fmt='.2f'):
        return '-' if math.isnan(x) else format(x, fmt)
    lin_rows = [(n, rate(w), rate(a, '.1f'), rate(h), *(rate(x) for x in delayed))
                for n, w, a, h, delayed in linear]
    lines = [
        'Every flight: config/scenarios/failure_at_hover.yaml or failure_in_cruise.yaml (5 m/s '
        'along +x), the failed rotor as listed, the real detector (no oracle), sensor noise on '
        '(config/sim.yaml, seed 0), the gyro clipping at +-2000 deg/s, '
        f'{rb.AFTER_FAILURE:g} s after the failure. The controller, its schedules and the '
        'detector keep config/vehicle.yaml; only the simulated plant differs. Goals: altitude '
        f'loss <= {rb.MAX_LOSS} m, peak tilt of n <= {rb.MAX_TILT:g} deg, back within '
        f'{rb.RADIUS:g} m of the setpoint and held there for {rb.HOLD:g} s (to the end).',
        '',
        f'{flown} flights in {wall:.0f} s of wall time (linear check included); band: '
        f'{n_band_ok} of {len(band)} meet every goal, corners: {n_corner_ok} of '
        f'{len(corner_results) + len(worst_results)}.',
        '',
        f'### Each mismatch alone (rotors {", ".join(map(str, rotors))}, hover and cruise)',
        '',
        _row_table(band),
        '',
        '### Combined corners (rotor 4, hover and cruise; the three worst also on rotors 1-3)',
        '',
        _row_table(corner_results + worst_results),
        '',
        '### Margins (rotor 4, hover and cruise: the first value where a goal breaks)',
        '',
        md_table(('parameter', 'breaks at', 'first failing flight'), margins),
        '',
        '### Linearised multi-model check (rotor 4)',
        '',
        'Slowest closed-loop decay rate (1/s, min of -Re of the eigenvalues) of the shipped '
        'gains on each perturbed plant, trimmed and linearised at every node of the r '
        'schedule with its own inertia, thrust and motor lag (`robustness.linear_check`); '
        'at r_bar also with a dead time on both inputs: the band\'s '
        f'{rb.CHECK_DELAYS[0] * 1e3:g} ms odometry latency, and that plus the loop\'s own '
        f'{(rb.CHECK_DELAYS[1] - rb.CHECK_DELAYS[0]) * 1e3:g} ms (the 500 Hz hold, the ESC '
        'telemetry a period old), third-order Pade; "-": no rigid body has that inertia '
        '(Ixx + Iyy < Izz).',
        '',
        md_table(('plant', 'slowest over the schedule 1/s', 'at r rad/s', 'at r_bar 1/s',
                  *(f'at r_bar, {d * 1e3:g} ms delay 1/s' for d in rb.CHECK_DELAYS)),
                 lin_rows),
    ]
    return '\n'.join(lines) + '\n'
