"""What every figure shares: a headless backend, one style, atomic PNG files."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display on servers and in CI

import matplotlib.pyplot as plt  # noqa: E402

from src.common.atomic import atomic_path  # noqa: E402

DPI = 120
plt.rcParams.update({"figure.dpi": DPI, "axes.grid": True, "grid.alpha": 0.3, "legend.fontsize": 8})


def save_png(fig: plt.Figure, path: Path, layout: bool = True) -> Path:
    """Write ``fig`` to ``path`` under a temporary name first, then close it."""
    if layout:  # tight_layout cannot place a colour bar shared by several axes
        fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path
