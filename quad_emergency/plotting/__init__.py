"""Figures (matplotlib, headless Agg backend); one module per area.

Plotting is kept out of ``quad_emergency.core`` so that the algorithms import no GUI toolkit.
"""

import matplotlib

matplotlib.use('Agg')


def save(fig, path):
    """Save ``fig`` to ``path`` (PNG by extension), creating the folder, and close it."""
    import os

    import matplotlib.pyplot as plt
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches='tight')
    plt.close(fig)
    return path
