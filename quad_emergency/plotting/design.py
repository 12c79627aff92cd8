"""Figure of hover power over rho for several tilts (the paper's sec. III-C comparison)."""

import matplotlib.pyplot as plt
import numpy as np

from . import save


def plot_power_sweep(path, tilts, rhos, power, raw, best):
    """Plot P(rho) per tilt: solid where valid, dotted where outside the rotor model."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for i, tilt in enumerate(tilts):
        line, = ax.plot(rhos, power[i], '-', label=f'alpha = {tilt:.2f} rad')
        ax.plot(rhos, raw[i], ':', color=line.get_color(), alpha=0.7)
        if np.isfinite(power[i, 0]):
            ax.plot([0.0], [power[i, 0]], 'o', color=line.get_color())
        sol = best[i]
        if sol.feasible:
            ax.plot([sol.rho], [sol.power], '*', ms=11, color=line.get_color())
    raw_ok, power_ok = raw[np.isfinite(raw)], power[np.isfinite(power)]
    if raw_ok.size and power_ok.size:       # else matplotlib's own limits (nothing feasible)
        ax.set_ylim(0.9 * raw_ok.min(), 1.5 * power_ok.min())
    ax.set_xlabel('rho = (omega_opposite / omega_adjacent)^2')
    ax.set_ylabel('total motor power [W]')
    ax.set_title('Relaxed-hover power, rotor 4 failed (dotted: outside the rotor model; '
                 '* = best)', fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)
