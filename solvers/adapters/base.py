"""What the library adapters share: the family name and the overhead study's bare loop.

``BareLoop`` is the base of the loops ``bench.experiments.overhead`` times against each adapter: the
library calls an adapter makes per step, on inputs converted before timing starts, with
nothing of the adapter's own (no ``StepQP`` read, no status mapping, no ``Solution``).
Each adapter module defines its loop beside the adapter whose calls it mirrors, and the
adapter class names it in ``bare_loop``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from ..base import Solver
from ..problem import StepQP
from ..solution import Solution, Status

#: a vector reported as a solution of a problem with rows C u <= d that violates a row by
#: more than this (relative to max(1, |d_j|)) is a wrong claim, not an inaccuracy: measured,
#: casadi-daqp reports success on 0 u <= -1 and returns a point (it drops zero rows)
ROW_CLAIM_TOL = 1e-3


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
            raise ValueError(f"overhead: the sequence must keep one (n, m), got {sorted(shapes)}")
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

    def solve(self, qp: StepQP) -> Solution:
        """``Solver.solve``, then, on a problem with rows ``C u <= d``, a vector that
        violates a row grossly (``ROW_CLAIM_TOL``) is turned into status ``error`` (the
        library's status kept in ``info["claimed_status"]``). Without rows: unchanged."""
        sol = super().solve(qp)
        if not (qp.has_inequalities and sol.ok and sol.u is not None):
            return sol
        assert qp.C is not None and qp.d is not None
        excess = (qp.C @ sol.u - qp.d) / np.maximum(1.0, np.abs(qp.d))
        j = int(np.argmax(excess))
        if excess[j] <= ROW_CLAIM_TOL:
            return sol
        info = {
            **sol.info,
            "claimed_status": sol.status.value,
            "reason": f"reported {sol.status.value} but violates row {j} of C u <= d by "
            f"{float(qp.C[j] @ sol.u - qp.d[j]):.3g}",
        }
        return Solution(
            Status.ERROR,
            iterations=sol.iterations,
            setup_time=sol.setup_time,
            solve_time=sol.solve_time,
            info=info,
        )
