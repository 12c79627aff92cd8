"""Regenerate the figures and tables of docs/control.md.

Run from the repository root:  .venv/bin/python docs/img/control_figures.py
Uses the closed-loop test helper of test/test_control_closed_loop.py (RK4 at 1 kHz on
dynamics.QuadrotorModel) until the simulator (core/sim.py) replaces it. Prints the Markdown
tables; writes the PNGs next to this file.
"""

from dataclasses import replace
import os
import sys

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', '..', 'test'))

from test_control_closed_loop import (FIG5_GOAL, failure_metrics, failure_run,  # noqa
                                      fig5_step, tilt_deg)
from quad_emergency.core.control import (ControllerConfig, FaultTolerantConfig,  # noqa: E402
                                         FlightController, GainSchedule, LqrPreset,
                                         sampled_poles)
from quad_emergency.core.vehicle import load_vehicle  # noqa: E402

VEHICLE = load_vehicle()
RATE = 500.0


def fmt(z):
    return f'{z.real:.2f} {"+" if z.imag >= 0 else "-"} {abs(z.imag):.2f}j' if abs(
        z.imag) > 1e-9 else f'{z.real:.2f}'


def linear_tables():
    sched = {p: GainSchedule(VEHICLE, (4,), FaultTolerantConfig(preset=p, hover_preset=None))
             for p in ('paper', 'lag_aware')}
    lin, _ = sched['paper'].design_at_hover()
    np.set_printoptions(precision=4, suppress=True, linewidth=120)
    print('trim r =', lin.trim.r)
    print('A =\n', lin.a, '\nB =\n', lin.b, '\nE =\n', lin.e)
    a6, b6 = lin.with_thrust_lag(VEHICLE.motor_time_constant)
    for name, s in sched.items():
        _, d = s.design_at_hover()
        k = d.k if d.k.shape[1] == 6 else np.hstack([d.k, np.zeros((2, 2))])
        true = sampled_poles(a6, b6[:, :1], k, 1.0 / RATE)
        print(f'\n{name}: K =', d.k[0])
        print('design poles:', ', '.join(fmt(z) for z in np.sort_complex(d.poles)))
        print('lag plant @500 Hz:', ', '.join(fmt(z) for z in np.sort_complex(true)))
    return sched


def step_runs():
    goal = FIG5_GOAL
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for ax, preset in zip(axes, ('paper', 'lag_aware')):
        ft = FaultTolerantConfig(preset=preset, hover_preset=None)
        cfg = ControllerConfig(precompute_failures=(4,), fault_tolerant=ft)
        log = fig5_step(VEHICLE, FlightController(VEHICLE, cfg), 20.0)
        err = np.linalg.norm(log[:, 1:4] - goal, axis=1)
        out = np.where(err > 0.5)[0]
        settle = log[out[-1], 0] if len(out) else 0.0
        print(f'step {preset}: final error {err[-1]:.3f} m, within 0.5 m after {settle:.2f} s,'
              f' peak tilt {tilt_deg(log).max():.1f} deg')
        for j, lab in enumerate('xyz'):
            ax.plot(log[:, 0], log[:, 1 + j], label=lab)
            ax.axhline(goal[j], color=f'C{j}', ls=':', lw=0.8)
        ax.set_ylabel('position [m]')
        ax.set_title(f'preset {preset}: d0 = (0, 0, 10) -> d_des = (-5, 2, 16), rotor 4 failed')
        ax.legend(loc='right')
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('t [s]')
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'control_step.png'), dpi=110)


def weight_sweep():
    goal = FIG5_GOAL
    print('\n| Qn | lag state | slowest design pole | error 15-25 s max [m] |'
          ' within 0.5 m after |')
    for qn in (20.0, 200.0, 1e3, 3e3, 1e4, 2e4, 5e4):
        for lag in (False, True):
            pr = LqrPreset('x', q=(10.0, 1.0, qn, qn), r=(5.0, 1.0), thrust_lag=lag)
            ft = replace(FaultTolerantConfig(), presets=(pr,), preset='x')
            fc = FlightController(VEHICLE, ControllerConfig(fault_tolerant=ft,
                                                            precompute_failures=(4,)))
            try:
                log = fig5_step(VEHICLE, fc, 25.0)
                err = np.linalg.norm(log[:, 1:4] - goal, axis=1)
                late = err[log[:, 0] > 15.0].max()
                out = np.where(err > 0.5)[0]
                settle = 'never' if out[-1] == len(err) - 1 else f'{log[out[-1], 0]:.1f} s'
            except AssertionError:
                late, settle = float('inf'), 'diverged'
            _, d = fc.schedules[(4,)].design_at_hover()
            print(f'| {qn:g} | {lag} | {d.poles.real.max():.2f} | {late:.2f} | {settle} |')


def failure_runs():
    rows = []
    logs = {}
    for cruise in (False, True):
        for rotor in (1, 2, 3, 4):
            t_fail = 3.0
            log, hold = failure_run(VEHICLE, rotor, cruise, t_fail=t_fail)
            loss, peak, settle = failure_metrics(log, t_fail, hold)
            err = np.linalg.norm(log[:, 1:4] - hold, axis=1)
            over = err[log[:, 0] > t_fail].max()
            last = err[log[:, 0] > 15.0].max()
            rows.append((('cruise 5 m/s' if cruise else 'hover'), rotor, loss, peak, settle,
                         over, last, log[-1, 13]))
            logs[(cruise, rotor)] = log
    print('\n| start | rotor | altitude loss [m] | peak tilt [deg] | held within 1 m after [s] |'
          ' max distance [m] | error 15-20 s [m] | r at 20 s [rad/s] |')
    for row in rows:
        print('| {} | {} | {:.3f} | {:.1f} | {:.2f} | {:.2f} | {:.3f} | {:.2f} |'.format(*row))
    fig, axes = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    for cruise, ls in ((False, '-'), (True, '--')):
        log = logs[(cruise, 4)]
        t = log[:, 0]
        lab = 'cruise 5 m/s' if cruise else 'hover'
        axes[0].plot(t, tilt_deg(log), ls, label=lab)
        axes[1].plot(t, log[:, 13], ls, label=lab)
        axes[2].plot(t, log[:, 3] - 50.0, ls, label=lab)
        for j in range(4):
            axes[3].plot(t, log[:, 14 + j], ls, color=f'C{j}',
                         label=f'rotor {j + 1}' if not cruise else None)
    axes[0].set_ylabel('tilt of n [deg]')
    axes[1].set_ylabel('r [rad/s]')
    axes[2].set_ylabel('z - 50 [m]')
    axes[3].set_ylabel('rotor speed [rad/s]')
    axes[3].set_xlabel('t [s] (rotor 4 fails at 3 s, declared at 3.02 s)')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc='right', fontsize=8)
    for ax in axes:
        ax.set_xlim(2.5, 12.0)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'control_spin_up.png'), dpi=110)


def schedule_plot(sched):
    s = sched['lag_aware']
    r = np.array([t.r for t in s.trims])
    k = np.array([d.k for d in s.designs])
    slow = np.array([-d.poles.real.max() for d in s.designs])
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    names = ('p', 'q', 'n_x', 'n_y', 'phi1', 'phi2')
    for j in range(6):
        axes[0].plot(r, k[:, 0, j], label=f'K1 {names[j]}')
        axes[1].plot(r, k[:, 1, j], label=f'K2 {names[j]}')
    axes[2].plot(r, slow, 'k')
    axes[2].axhline(4 * 0.8, color='r', ls=':', label='4 omega_n')
    axes[0].set_ylabel('u1 gains')
    axes[1].set_ylabel('u2 gains')
    axes[2].set_ylabel('slowest decay [1/s]')
    axes[2].set_xlabel('yaw rate r [rad/s] (rotor 4 failed; r_bar = -95.47)')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'control_schedule.png'), dpi=110)


if __name__ == '__main__':
    schedules = linear_tables()
    schedule_plot(schedules)
    step_runs()
    failure_runs()
    if '--sweep' in sys.argv:
        weight_sweep()
