"""Figure of a simulated run: position like the paper's Fig. 5, error, tilt, yaw rate, rotors."""

import matplotlib.pyplot as plt
import numpy as np

from . import save


def plot_run(result, path):
    """Plot a :class:`~quad_emergency.core.scenario.ScenarioResult` to ``path`` (PNG)."""
    # A diverged run may end in inf, which matplotlib cannot scale an axis to; NaN is skipped.
    log, sp = (np.where(np.isfinite(a), a, np.nan) for a in (result.log, result.setpoints))
    t = log[:, 0]
    s = result.summary
    fig, axes = plt.subplots(5, 1, figsize=(8.0, 11.0), sharex=True,
                             gridspec_kw={'height_ratios': [2.2, 1, 1, 1, 1.2]})
    ax = axes[0]
    for i, (name, color) in enumerate(zip('xyz', ('tab:blue', 'tab:orange', 'tab:green'))):
        ax.plot(t, log[:, 1 + i], color=color, label=name)
        ax.plot(t, sp[:, i], '--', color=color, lw=0.9, alpha=0.8)
    ax.set_ylabel('position [m]')
    ax.legend(loc='best', fontsize=8, ncol=3, title='solid: vehicle, dashed: setpoint',
              title_fontsize=7)
    err = np.linalg.norm(log[:, 1:4] - sp, axis=1)
    axes[1].semilogy(t, np.maximum(err, 1e-4), color='k', lw=1.0)
    axes[1].axhline(result.scenario.settle_radius, color='tab:gray', ls='--', lw=0.8)
    axes[1].set_ylabel('|d - d_sp| [m]')
    axes[2].plot(t, np.where(np.isfinite(result.tilt), result.tilt, np.nan), color='tab:red')
    axes[2].set_ylabel('tilt of n [deg]')
    axes[3].plot(t, log[:, 13], color='tab:purple')
    axes[3].set_ylabel('yaw rate r [rad/s]')
    for i in range(4):
        axes[4].plot(t, np.abs(log[:, 14 + i]), label=f'|w{i + 1}|', lw=0.9)
    axes[4].set_ylabel('rotor speed [rad/s]')
    axes[4].set_xlabel('t [s]')
    axes[4].legend(loc='best', fontsize=8, ncol=4)
    t_inj = s.get('fault_injected_at')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if t_inj is not None:
            ax.axvline(t_inj, color='k', lw=0.8, ls=':')
    rotor = s.get('failed_rotor')
    title = f'{result.scenario.name}: outcome {s.get("outcome")}'
    if rotor is not None and t_inj is not None:
        title += f', rotor {rotor} failed at {t_inj:.2f} s (dotted)'
    elif rotor is not None:
        title += f', rotor {rotor} scheduled but not failed (the run ended before)'
    if s.get('max_altitude_loss') is not None and s.get('peak_tilt') is not None:
        title += f'\naltitude loss {s["max_altitude_loss"]:.2f} m, peak tilt ' \
                 f'{s["peak_tilt"]:.1f} deg'
    final = np.linalg.norm(log[-1, 1:4] - sp[-1])
    title += f', final error {final:.2f} m'
    axes[0].set_title(title, fontsize=9)
    return save(fig, path)
