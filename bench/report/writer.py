"""The one contract between the report and its sections: the ``Writer`` protocol.

Every section is ``section(w: Writer) -> None`` (``bench.report.build.SECTIONS`` lists them
in order): it reads the results and the report's settings from ``w`` and adds its blocks
and figures to it. ``build._Writer`` is the writer ``write_report`` hands them; a test may
hand a smaller stand-in with the attributes a section reads.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Protocol, Sequence

if TYPE_CHECKING:  # types only: the section modules import this one
    import pandas as pd

    from bench.results.claims import Claim, Verdict
    from bench.results.reader import Results

    from .document import Block
    from .findings import Finding
    from .groups import SolverGroups
    from .scenario_figures import Budget

#: the folder beside report.md that holds the figure files
FIGURES = "figures"


class Writer(Protocol):
    """What a report section reads (the results, the settings, the claims' verdicts) and
    the two ways it writes (``add`` blocks, save a ``figure``)."""

    #: the results folder's tables and meta.json (a focused report: the selection)
    res: Results
    #: the report's folder and its ``figures/`` folder
    folder: Path
    fig_dir: Path
    #: figure files this report wrote (the others in ``fig_dir`` are removed at the end)
    written: set[Path]
    #: the solver groups, each group's solvers, and each solver's line style
    groups: SolverGroups
    by_group: dict[str, list[str]]
    styles: dict[str, dict[str, Any]]
    #: the link targets findings point at (``build.ANCHORS``)
    anchors: dict[str, str]
    #: simulation steps per animation frame, steps between stick figures, GIFs at all
    gif_stride: int
    pose_every: int
    animate: bool
    #: the paper's claims, the file they came from, and their verdicts on the reference run
    claims_file: Path
    claim_list: list[Claim]
    verdicts: list[Verdict]
    #: the findings the summary section computed (empty before it ran)
    findings: list[Finding]
    #: a work-precision summary and its file (``bench work-precision``), or None
    wp: pd.DataFrame | None
    wp_source: Path | None
    #: the figure budget and the scenarios within and past it (``scenario_figures``)
    budget: Budget
    drawn: list[str]
    left: list[str]

    def add(self, *blocks: Block | None) -> None:
        """Append ``blocks`` to the report (None: nothing)."""
        ...

    def figure(
        self, fig: Any, stem: str, caption: str, solvers: Sequence[str] = (), anchor: str = ""
    ) -> None:
        """Save matplotlib figure ``fig`` as ``figures/<stem>.png`` and ``.svg`` and add it."""
        ...

    def headline_names(self, profile: str) -> list[str]:
        """The solvers the headline figures of ``profile`` draw."""
        ...

    def judge(
        self, claims: list[Claim], trajectory: Callable[[str], pd.DataFrame | None]
    ) -> list[Verdict]:
        """The verdicts of ``claims`` on the trajectories ``trajectory`` gives by scenario."""
        ...


def display_path(p: Path) -> str:
    """``p`` relative to the repository (the folder above ``bench``) when inside it."""
    try:
        return str(Path(p).resolve().relative_to(Path(__file__).resolve().parents[2]))
    except ValueError:
        return str(p)
