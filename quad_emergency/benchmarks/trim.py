"""Benchmark: one relaxed-hover solve and the online best-rho search (goal <= 5 ms/solve)."""

from ..core.aero import RotorModel
from ..core.trim import best_relaxed_hover, solve_relaxed_hover
from ..core.vehicle import load_vehicle
from .timing import md_table, median_time

TITLE = 'Relaxed-hover trim'


def run(quick=False):
    """Time the trim solver on the paper vehicle; return the Markdown section."""
    vehicle = load_vehicle()
    repeat = 7 if quick else 41
    rotors = RotorModel(vehicle)
    speeds, omega = (-499.22, 0.0, -499.22, 0.0), (0.0, 0.0, -95.47)
    cases = [
        ('rotor wrench, eqs. (prop_f), (prop_tau), per call',
         lambda: [rotors.wrench(speeds, omega) for _ in range(1000)], 1000),
        ('trim solve, R4 failed, rho = 0, alpha = 0.4',
         lambda: solve_relaxed_hover(vehicle, (4,), 0.0), 1),
        ('trim solve, R4 failed, rho = 0.33, alpha = 0 (p, q != 0)',
         lambda: solve_relaxed_hover(vehicle, (4,), 0.33, tilt=0.0), 1),
        ('trim solve, R1 failed, rho = 0.65, alpha = 0.4',
         lambda: solve_relaxed_hover(vehicle, (1,), 0.65), 1),
        ('best-rho search, R4 failed, alpha = 0.4',
         lambda: best_relaxed_hover(vehicle, (4,)), 1),
    ]
    rows = []
    for label, fn, per in cases:
        slow = 'search' in label
        med, lo, hi = median_time(fn, repeat=max(5, repeat // 5) if slow else repeat)
        rows.append((label, f'{med / per * 1e3:.4f}', f'{lo / per * 1e3:.4f}',
                     f'{hi / per * 1e3:.4f}'))
    best = best_relaxed_hover(vehicle, (4,))
    text = md_table(('case', 'median ms', 'min ms', 'max ms'), rows)
    return (text + '\n\nGoal: <= 5 ms per trim solve. The best-rho search runs a continuation '
            'scan of 41 solves over rho in (0, 2] and a bounded Brent refinement; it found '
            f'rho = {best.rho:.4f}, P = {best.power:.3f} W for the shipped vehicle.\n')
