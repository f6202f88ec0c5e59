"""Time plots of wrench estimates (matplotlib, no display needed)."""
from pathlib import Path

import numpy as np

from msg_conventions.names import WRENCH_AXES, WRENCH_UNITS

# The baseline drawn wide and light under our estimate, so that both show where they agree.
STYLES = {'ground truth': dict(color='black', lw=1.2),
          'baseline (authors)': dict(color='tab:red', lw=2.2, alpha=0.45)}


def plot_wrenches(path, t, series: dict, title: str = '', file_format: str | None = None):
    """series: label -> (n, 3) array or None, drawn in that order. One panel per wrench axis."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    for i, (ax, axis) in enumerate(zip(axes, WRENCH_AXES)):
        for label, values in series.items():
            if values is not None:
                ax.plot(t, np.asarray(values)[:, i], label=label,
                        **STYLES.get(label, dict(color='tab:blue', lw=0.8)))
        ax.set_ylabel(f'{axis} [{WRENCH_UNITS[axis]}]')
        ax.grid(alpha=0.3)
    axes[0].legend(loc='upper right')
    axes[0].set_title(title)
    axes[-1].set_xlabel('time [s]')
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90, format=file_format)
    plt.close(fig)
