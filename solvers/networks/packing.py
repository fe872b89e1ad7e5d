"""The kernels' scalar settings passed to numba as one float64 array.

Numba unboxes one array argument in well under a microsecond, but a ``NamedTuple`` in
about 2 us, and building the tuple in Python costs another 1.3 us (measured on this
project's machine): at 3-5 us a solve that was half the projection network's time. So an
adapter packs its kernel's ``Settings`` once (``pack``), writes the few per-step fields in
place (their positions from ``field_index``), and calls the kernel's ``integrate_packed``,
which rebuilds the same ``Settings`` record inside compiled code.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np


def pack(settings: NamedTuple) -> np.ndarray:
    """``settings`` as one float64 array, in field order (ints and bools as floats).

    Parameters
    ----------
    settings : NamedTuple
        A kernel's ``Settings`` record.

    Returns
    -------
    ndarray, shape (number of fields,)
    """
    return np.array([float(v) for v in settings], dtype=np.float64)


def field_index(record: Any) -> dict[str, int]:
    """Position of each field of the ``NamedTuple`` class ``record`` in its packed array."""
    return {name: i for i, name in enumerate(record._fields)}
