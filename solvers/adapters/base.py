"""What the library adapters share: the family name and the overhead study's bare loop.

``BareLoop`` is the base of the loops ``bench.experiments.overhead`` times against each adapter: the
library calls an adapter makes per step, on inputs converted before timing starts, with
nothing of the adapter's own (no ``StepQP`` read, no status mapping, no ``Solution``).
Each adapter module defines its loop beside the adapter whose calls it mirrors, and the
adapter class names it in ``bare_loop``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from ..base import Solver
from ..errors import ProblemError, UnknownSettingError
from ..problem import StepQP


def finite(a: np.ndarray) -> bool:
    """True when every entry of the float array ``a`` is finite: a finite float sum proves
    it (0.3 us on a few entries, against 2 us for ``np.isfinite(a).all()``); only a
    non-finite or overflowing sum takes the exact test. For an adapter's check of a
    library's multipliers inside the timed call."""
    total = sum(a.tolist())
    return total - total == 0.0 or bool(np.isfinite(a).all())


class BareLoop:
    """The library calls an adapter makes, on pre-converted inputs.

    Parameters
    ----------
    qps : sequence of StepQP
        The steps to solve, in order; all of one shape (n, m).
    solver : Solver
        The adapter whose calls this loop mirrors; its ``settings`` (the profile's, plus
        overrides) are passed to the library as the adapter passes them.

    Raises
    ------
    ValueError
        If the steps do not all have the same (n, m).
    """

    def __init__(self, qps: Sequence[StepQP], solver: Solver) -> None:
        shapes = {(qp.n, qp.m) for qp in qps}
        if len(shapes) != 1:
            raise ProblemError(
                "overhead", f"the sequence must keep one (n, m), got {sorted(shapes)}"
            )
        self.settings = dict(solver.settings)

    def step(self, k: int) -> np.ndarray | None:  # pragma: no cover - abstract
        """Solve step ``k`` (``k = 0`` also sets up).

        Returns
        -------
        numpy.ndarray of shape (n,) or None
            The solution vector (dimensionless, like u), or None if the library did not
            report success.
        """
        raise NotImplementedError


class LibrarySolver(Solver):
    """Base of the adapters around a QP library (family ``"library"``).

    ``bare_loop`` is the ``BareLoop`` subclass that makes the same library calls without
    the adapter (for ``bench.experiments.overhead``).
    """

    family: ClassVar[str] = "library"
    bare_loop: ClassVar[type[BareLoop] | None] = None
    #: the library's own setting names (None: not checked here): a setting outside them
    #: is refused when the solver is made, naming it and the valid ones
    known_settings: ClassVar[frozenset[str] | None] = None

    def __init__(self, profile: str = "default", **settings: Any) -> None:
        super().__init__(profile, **settings)
        if self.known_settings is not None:
            unknown = sorted(set(self.settings) - self.known_settings)
            if unknown:
                valid = sorted(self.known_settings) or "none"
                raise UnknownSettingError(
                    f"{self.name}: unknown setting(s) {unknown}; valid: {valid}"
                )
