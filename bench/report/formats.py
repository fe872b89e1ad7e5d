"""Fixed number formats of the report and the comparison (so two runs diff line by line).

Each takes a value in SI units (s, m) or a plain number and returns its text; anything not
finite is written ``NA`` ("-"). Times in us with one decimal, ratios with two, errors and
residuals as %.1e, lengths in mm with three decimals, rates in % with one.
"""

from __future__ import annotations

import math
from typing import Any

NA = "-"


def finite(x: Any) -> bool:
    """Whether ``x`` converts to a finite float."""
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def us(x: Any) -> str:
    return f"{float(x) * 1e6:.1f}" if finite(x) else NA


def ratio(x: Any) -> str:
    return f"{float(x):.2f}" if finite(x) else NA


def sci(x: Any) -> str:
    return f"{float(x):.1e}" if finite(x) else NA


def pct(x: Any) -> str:
    return f"{float(x) * 100:.1f}%" if finite(x) else NA


def mm(x: Any) -> str:
    if x is not None and isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{float(x) * 1e3:.3f}" if finite(x) else NA


def count(x: Any) -> str:
    return str(int(x)) if finite(x) else NA


def iters(x: Any) -> str:
    return f"{float(x):.0f}" if finite(x) else NA
