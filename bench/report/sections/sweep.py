"""The appendix of the network work-precision sweep (``python -m bench work-precision``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ..document import Details, Heading, Para, Table
from ..writer import Writer


def section(w: Writer) -> None:
    """Every row of the sweep's summary.csv; nothing without one."""
    wp, wp_source = w.wp, w.wp_source
    if wp is not None and wp_source is not None:
        w.add(
            Heading(2, "Appendix: network work-precision sweep"),
            Para(f"From `{wp_source.name}` (written by `python -m bench work-precision`)."),
            Details(
                f"Every row of {wp_source.name}",
                [generic_table(f"{wp_source.name}: {len(wp)} rows", wp)],
            ),
        )


def generic_table(title: str, df: pd.DataFrame) -> Table:
    """Every row and column of ``df`` as text (floats to 3 significant digits), sorted by
    its first three columns."""

    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return f"{float(v):.3g}"
        return str(v)

    df = df.sort_values(list(df.columns[: min(3, len(df.columns))]), kind="stable")
    return Table(
        title,
        [str(c) for c in df.columns],
        [[cell(v) for v in r] for r in df.itertuples(index=False)],
    )
