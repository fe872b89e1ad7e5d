"""The one interface every solver implements, and its life cycle.

``make(name)`` builds a ``Solver``; ``solve(qp)`` is called once per control step, in
order, and may keep state between calls (set-up, factorisations, warm start); ``reset()``
forgets it. Subclasses implement ``_solve`` and, if they keep state, ``_reset``.
``solve`` never raises on a numerical failure: any exception from the library becomes a
``Solution`` with status ``error`` and the message in ``info``.

``solve`` never passes a library's claim through unchecked: an ``optimal`` whose
independent residuals (``solvers.kkt``) exceed the profile's tolerance becomes
``inaccurate`` (the claim kept in ``info["claimed_status"]``, the residuals in
``info["claim_check"]``). Every solve runs under the per-solve limits of ``profiles.toml``
(``[limits]``); a failure that used up the time limit is reported as ``time_limit``.

Every solver belongs to one family (``Solver.family``): ``"exact"`` (the reference, the
yardstick), ``"library"`` (the adapters in ``solvers.adapters``) or ``"network"`` (the
neural networks in ``solvers.networks``).
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .batch import BatchSolutions
from .claims import (
    LIMITED_FAILURES,
    claim_kept,
    claim_residuals,
    compile_ahead,
    mark_inaccurate,
    mark_time_limit,
    stopped_at_time_limit,
)
from .kkt import residuals
from .problem import StepQP
from .solution import Solution, Status

if TYPE_CHECKING:
    from .adapters.base import BareLoop

#: the solver families, in the order reports list them
FAMILIES = ("exact", "library", "network")

clock = time.perf_counter  # one clock for every adapter's timings


#: a vector reported as a solution of a problem with rows C u <= d that violates a row by
#: more than this (relative to max(1, |d_j|)) is a wrong claim, not an inaccuracy: measured,
#: casadi-daqp reports success on 0 u <= -1 and returns a point (it drops zero rows)
ROW_CLAIM_TOL = 1e-3


class Solver(ABC):
    """One solver of the per-step QP, kept between steps (set-up, warm start).

    Build one with ``solvers.make(name, profile)``; call ``solve`` once per step, in
    order. The class attributes describe the solver for ``bench list`` and reports.

    Parameters
    ----------
    profile : str
        Tolerance profile (``profiles.toml``): ``"default"`` (the solver's own settings),
        ``"low"``, ``"mid"`` or ``"high"``.
    **settings
        The solver's own parameters; they override the profile's.

    Attributes
    ----------
    name : str
        Registered name, e.g. ``"osqp"``.
    family : str
        ``"exact"``, ``"library"`` or ``"network"`` (declared by each family's base).
    packages : tuple of str
        Distribution names whose versions the results record.
    how : str
        One line: how it is set up, updated and warm-started.
    bare_loop : type[BareLoop] or None
        Library adapters: the loop making the same library calls without the adapter
        (``bench.experiments.overhead``); None for the other families.
    profile : str
        The profile it was built with.
    settings : dict
        The effective settings (the profile's, then the overrides).
    """

    name: ClassVar[str] = ""
    #: "exact", "library" or "network"; set by each family's base class
    family: ClassVar[str]
    #: distribution names whose versions the results record
    packages: ClassVar[tuple[str, ...]] = ()
    #: one line: how it is set up, updated and warm-started
    how: ClassVar[str] = ""
    #: library adapters: the overhead study's bare loop; None for exact and network solvers
    bare_loop: ClassVar[type[BareLoop] | None] = None

    def __init__(self, profile: str = "default", **settings: Any) -> None:
        from .profiles import get, limit_settings, settings_for

        self.profile = profile
        self.tolerance = get(profile).tolerance
        bounds = limit_settings(self.name)
        self.settings: dict[str, Any] = {
            **bounds,
            **settings_for(self.name, profile),
            **settings,
        }
        # the effective time limit (s): the time options among the limit options, as set
        times = [
            float(self.settings[k])
            for k in bounds
            if "time" in k.lower() and isinstance(self.settings.get(k), (int, float))
        ]
        self.time_limit: float | None = max(times) if times else None
        compile_ahead()  # the claim check of solve(), compiled here rather than in a solve
        self.reset()

    def reset(self) -> None:
        """Forget everything kept between steps (set-up, warm start)."""
        self._reset()

    def _reset(self) -> None:  # pragma: no cover - stateless solvers keep nothing
        pass

    def solve(self, qp: StepQP) -> Solution:
        """Solve one step's QP, using (and updating) what was kept from earlier steps.

        Parameters
        ----------
        qp : StepQP
            The step's problem: n variables (dimensionless), m equality rows.

        Returns
        -------
        Solution
            The status, ``u`` (shape (n,), dimensionless; None unless the status carries
            a solution), iterations, ``setup_time`` / ``solve_time`` (seconds, around the
            library's own calls only) and solver-specific ``info``. A library failure is
            returned as status ``error`` (message in ``info["exception"]``), never raised.

        Raises
        ------
        TypeError
            If ``qp`` is not a ``StepQP``.
        """
        if not isinstance(qp, StepQP):
            raise TypeError(f"{self.name}.solve: expected a StepQP, got {type(qp).__name__}")
        start = clock()
        try:
            sol = self._solve(qp)
        except Exception as exc:  # a library failure is a result, not a crash
            spent = clock() - start
            self.reset()
            return Solution(
                Status.ERROR, info={"exception": f"{type(exc).__name__}: {exc}"}, call_time=spent
            )
        # the call a user pays, the same region for every solver (Solution.call_time)
        sol.call_time = clock() - start
        return self._checked(qp, sol)

    def solve_batch(self, qps: Sequence[StepQP]) -> BatchSolutions:
        """Solve many independent QPs (the same control step of K episodes, Monte Carlo
        over seeds) in one call; here a plain loop over ``solve``, in order, which the
        networks replace by one compiled call parallel across the problems.

        Parameters
        ----------
        qps : sequence of StepQP
            The problems, K of them (any shapes here; a compiled override may need one
            shape and fall back to this loop otherwise).

        Returns
        -------
        BatchSolutions
            A ``Sequence[Solution]``: one per problem, in order, each as ``solve`` returns
            it (claim checked), and the batch as arrays (``u``, ``status``, ``ok``, ...;
            ``solvers.batch``). Here built from the loop's Solutions; an override may
            build its Solutions when first read. The solver's state after the call is
            what the loop left (the last problem's warm start); overrides say what they
            keep.

        Raises
        ------
        TypeError
            If an item is not a ``StepQP``.
        """
        qps = list(qps)
        return BatchSolutions.of(qps, [self.solve(qp) for qp in qps])

    def _checked(
        self,
        qp: StepQP,
        sol: Solution,
        claim: tuple[float, float, float, float] | None = None,
    ) -> Solution:
        sol = _duals_fitted(qp, sol)
        return self._claim_checked(qp, sol, claim)

    def _claim_checked(
        self,
        qp: StepQP,
        sol: Solution,
        claim: tuple[float, float, float, float] | None = None,
    ) -> Solution:
        """The library's claim held against the independent residuals (see module doc).

        An ``optimal`` is kept only if the equality and bound residuals are within the
        profile's tolerance and so is the stationarity residual, measured per variable in
        units of u with multipliers of the right signs fitted (``solvers.claims``), plus
        its rounding floor; otherwise the status becomes ``inaccurate``. A failure
        (``error`` or ``max_iter``) whose solve time reached the solver's time limit
        becomes ``time_limit``. With rows ``C u <= d``, a vector that violates a row
        grossly (``ROW_CLAIM_TOL``) is no solution at all: the status becomes ``error``,
        the library's word kept in ``info["claimed_status"]``.
        ``claim``: the compiled ``claim_residuals`` of ``sol.u`` when the caller already has
        them (a batched network computes them in its parallel kernel), else computed here.
        """
        if sol.ok and sol.u is not None and qp.has_inequalities:
            gross = _gross_row_violation(qp, sol.u)
            if gross:
                info = {**sol.info, "claimed_status": sol.status.value, "reason": gross}
                return Solution(
                    Status.ERROR,
                    iterations=sol.iterations,
                    setup_time=sol.setup_time,
                    solve_time=sol.solve_time,
                    info=info,
                )
        if sol.status is Status.OPTIMAL and sol.u is not None:
            tol = self.tolerance
            if claim is None:
                claim = claim_residuals(qp.packed, sol.u, tol)
            eq, bound, stat, stat_tol = claim
            rows = 0.0
            if qp.has_inequalities:
                # rows C u <= d: the compiled kernel knows none, so the independent
                # residuals (row multipliers >= 0 estimated with the bound ones) judge
                res = residuals(qp, sol.u, active_tol=tol)
                eq, bound, rows = res.equality, res.bound, res.inequality
                stat, stat_tol = res.scaled_stationarity, tol + res.scaled_floor
            if not claim_kept(eq, bound, rows, stat, stat_tol, tol):
                mark_inaccurate(sol, eq, bound, rows, stat, tol)
        elif (
            sol.status in LIMITED_FAILURES
            and self.time_limit is not None
            and stopped_at_time_limit(sol.solve_time, self.time_limit)
        ):
            mark_time_limit(sol, self.time_limit)
        return sol

    @abstractmethod
    def _solve(self, qp: StepQP) -> Solution:
        """Solve one step. Time only the library's own calls."""

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(name={self.name!r}, profile={self.profile!r}, "
            f"settings={self.settings!r})"
        )


def _duals_fitted(qp: StepQP, sol: Solution) -> Solution:
    """``sol`` with its duals dropped (the reason in ``info["duals_dropped"]``) when their
    shapes do not fit ``qp``: a solver's multipliers are kept only as they were given."""
    d = sol.duals
    if d is not None and not d.fits(qp.n, qp.m, qp.p):
        sol.info["duals_dropped"] = (
            f"shapes eq {d.eq.size}, lower {d.lower.size}, upper {d.upper.size}, rows "
            f"{d.rows.size} do not fit n = {qp.n}, m = {qp.m}, p = {qp.p}"
        )
        sol.duals = None
    return sol


def _gross_row_violation(qp: StepQP, u: np.ndarray) -> str:
    """Why ``u`` is no solution of ``qp``'s rows ``C u <= d`` at all (a row violated by
    more than ``ROW_CLAIM_TOL`` relative to ``max(1, |d_j|)``), or "" when it is not."""
    assert qp.C is not None and qp.d is not None
    excess = (qp.C @ u - qp.d) / np.maximum(1.0, np.abs(qp.d))
    j = int(np.argmax(excess))
    if excess[j] <= ROW_CLAIM_TOL:
        return ""
    size = float(qp.C[j] @ u - qp.d[j])
    return f"reported as a solution but violates row {j} of C u <= d by {size:.3g}"
