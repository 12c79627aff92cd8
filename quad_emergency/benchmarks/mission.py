"""Benchmark: the whole emergency landing on paper_city, for each failed rotor."""

from ..core.mission import run_mission
from ..core.vehicle import load_vehicle
from .timing import md_table

TITLE = 'Emergency landing on paper_city (failure in hover at (500, 500, 550) m)'


def run(quick=False):
    """Fly the paper's mission for rotors 1-4 (noise on); return the Markdown section."""
    vehicle = load_vehicle()
    rotors = (4,) if quick else (1, 2, 3, 4)
    rows = []
    for rotor in rotors:
        result, _ = run_mission(failed_rotors=(rotor,), vehicle=vehicle, noise=True,
                                seed=rotor)
        s, m = result.summary, result.summary['mission']
        latency = (s['fault_detected_at'] - s['fault_injected_at']) * 1e3 \
            if s['fault_detected_at'] is not None else float('nan')
        spot = m.get('landing_spot', [float('nan')] * 3)
        rows.append((
            rotor, s['outcome'], s['isolated_rotor'], f'{latency:.0f}',
            f'{m.get("altitude_loss_before_planning", float("nan")):.3f}',
            f'({spot[0]:g}, {spot[1]:g})', f'{m.get("path_length", float("nan")):.0f}',
            f'{m["planning_ms"]:.0f}', f'{m["max_tracking_error"]:.2f}',
            f'{m["min_obstacle_clearance"]:.1f}', f'{s["peak_tilt"]:.1f}',
            f'{s["touchdown_speed"]:.2f}' if s['touchdown_speed'] is not None else '-',
            f'{s["energy_used"] / 1e3:.2f}', f'{s["sim_time"]:.0f}',
            f'{s["real_time_factor"]:.1f}'))
    table = md_table(('rotor', 'outcome', 'isolated', 'detection ms',
                      'alt. loss before planning m', 'spot', 'path m', 'spot + plan ms',
                      'max tracking error m', 'min clearance m', 'peak tilt deg',
                      'touchdown m/s', 'energy kJ', 'sim s', 'x real time'), rows)
    return (table + '\n\nEach run: 4-rotor hover, the rotor stops at 2 s (motor-lag spin-down), '
            'sensor noise on (config/sim.yaml, seed = rotor), the detector in the loop, '
            'config/mission.yaml and config/landing.yaml. "min clearance" is the smallest '
            'distance of the logged (20 Hz) positions to any obstacle (the planner keeps '
            '10 m); "energy" is the motor energy of eq. (motor_power) over the whole run, '
            'against the 20 kJ battery of config/sim.yaml (80 % usable). "spot + plan" is '
            'the wall time of the selector and the planner, which the in-process bus also '
            'charges in simulated time while the vehicle holds.\n')
