"""Saving figures and the per-solver styles shared by every figure of a report."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Iterable

import matplotlib

matplotlib.use("Agg")  # no display; must precede pyplot
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

#: PNG resolution, dots per inch
DPI = 100
#: SVG text stays text (smaller files); a fixed hash salt keeps SVG ids stable between runs
plt.rcParams.update(
    {
        "svg.fonttype": "none",
        "svg.hashsalt": "bench-report",
        "font.size": 9,
        "axes.grid": True,
        "grid.alpha": 0.3,
    }
)


def save(fig: Figure, folder: Path, stem: str) -> tuple[Path, Path]:
    """Write ``fig`` as ``folder/stem.png`` and ``.svg`` (no timestamps in the files); close it."""
    folder.mkdir(parents=True, exist_ok=True)
    png, svg = folder / f"{stem}.png", folder / f"{stem}.svg"
    fig.savefig(png, dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    fig.savefig(svg, bbox_inches="tight", metadata={"Date": None, "Creator": None})
    plt.close(fig)
    return png, svg


def solver_styles(names: Iterable[str]) -> dict[str, dict]:
    """A fixed colour / line style / marker per solver (by sorted name), so one solver looks
    the same in every figure of a report."""
    colours = [plt.get_cmap("tab20")(i) for i in range(0, 20, 2)] + [
        plt.get_cmap("tab20")(i) for i in range(1, 20, 2)
    ]
    styles = itertools.cycle(itertools.product(["-", "--", ":", "-."], colours))
    markers = itertools.cycle("osD^v<>pPX*h")
    out = {}
    for name in sorted(set(names)):
        ls, c = next(styles)
        out[name] = {"color": c, "linestyle": ls, "marker": next(markers)}
    return out
