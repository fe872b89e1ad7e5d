"""Saving figures and the per-solver styles shared by every figure of a report."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Iterable, Mapping, Sequence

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


def solver_styles(
    names: Iterable[str],
    groups: Mapping[str, Sequence[str]] | None = None,
    colour_maps: Mapping[str, str] | None = None,
) -> dict[str, dict]:
    """A fixed colour / line style / marker per solver, so one solver looks the same in
    every figure of a report.

    Parameters
    ----------
    names : iterable of str
        Every solver of the report.
    groups : mapping, optional
        Group name -> its solvers (``groups.SolverGroups.by_group``). With it, the solvers
        of one group take shades of that group's colour map (``colour_maps[group]``, a
        matplotlib name) and differ by line style and marker; without it, colours cycle
        over tab20 by sorted name.
    colour_maps : mapping, optional
        Group name -> matplotlib colour map name (default ``viridis``).
    """
    markers = "osD^v<>pPXh"
    if groups is not None:
        out = {}
        j = 0  # markers run on across groups, so few solvers share one
        for g, members in groups.items():
            cmap = plt.get_cmap((colour_maps or {}).get(g, "viridis"))
            k = len(members)
            spread = min(0.45, 0.15 * (k - 1))
            for i, name in enumerate(members):
                # dark to mid shades: the light end of a sequential map is unreadable
                shade = 0.95 - (spread * i / (k - 1) if k > 1 else 0.0)
                out[name] = {
                    "color": cmap(shade),
                    "linestyle": ["-", "--", "-.", ":"][i % 4],
                    "marker": markers[j % len(markers)],
                }
                j += 1
        rest = sorted(set(names) - set(out))
        out.update(solver_styles(rest) if rest else {})
        return out
    colours = [plt.get_cmap("tab20")(i) for i in range(0, 20, 2)] + [
        plt.get_cmap("tab20")(i) for i in range(1, 20, 2)
    ]
    styles = itertools.cycle(itertools.product(["-", "--", ":", "-."], colours))
    cyc = itertools.cycle(markers)
    out = {}
    for name in sorted(set(names)):
        ls, c = next(styles)
        out[name] = {"color": c, "linestyle": ls, "marker": next(cyc)}
    return out
