"""What ``Solver.solve_batch`` returns: ``BatchSolutions``, the answers to K problems as a
``Sequence[Solution]`` and, beside it, as arrays.

A lockstep controller advancing K episodes needs the K vectors and whether each is a
solution, not K Python objects: building one ``Solution`` (its info, its deferred duals,
its claim decision) costs about as much as the projection network's whole batched solve of
one problem. So a batched solver hands over arrays (``u``, ``status``, ``ok``,
``iterations``, ``solve_time``) with the claim decision already taken on them
(``decide``: the rule of ``solvers.claims``, vectorised), and builds item i's ``Solution``
only when it is first read, exactly as its eager loop would have built it
(``settle``: the same marks in its info). The base class's loop builds the same record
from its Solutions (``BatchSolutions.of``), so every caller sees one type.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, NamedTuple, overload

import numpy as np

from .claims import (
    LIMITED_FAILURES,
    claim_kept,
    mark_inaccurate,
    mark_time_limit,
    stopped_at_time_limit,
)
from .errors import ProblemError
from .solution import Solution, Status

if TYPE_CHECKING:
    from .problem import StepQP

#: every status, in the order of the codes ``decide`` and ``BatchSolutions`` hold
STATUSES: tuple[Status, ...] = tuple(Status)
#: a status's code (its index in ``STATUSES``)
CODE: dict[Status, int] = {s: i for i, s in enumerate(STATUSES)}
_OBJECTS = np.empty(len(STATUSES), dtype=object)
_OBJECTS[:] = STATUSES
_HAS_SOLUTION = np.array([s.has_solution for s in STATUSES])
# tables indexed by code, not np.isin (tens of us a call: it dominated a batch of one)
_LIMITED = np.array([s in LIMITED_FAILURES for s in STATUSES])


class _Arrays(NamedTuple):
    """A record's arrays (``BatchSolutions``' properties of the same names)."""

    codes: np.ndarray
    u: np.ndarray | None  # None: problems of mixed n
    iterations: np.ndarray
    solve_time: np.ndarray


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def has_solution(codes: np.ndarray) -> np.ndarray:
    """Bool (K,): the status codes (``CODE``) that carry a vector (``Status.has_solution``)."""
    return _HAS_SOLUTION[codes]


def decide(
    codes: np.ndarray,
    claim: np.ndarray,
    tol: float,
    solve_time: float | np.ndarray,
    time_limit: float | None,
) -> np.ndarray:
    """The claim decision of ``Solver._claim_checked`` on a batch without rows, vectorised.

    Parameters
    ----------
    codes : int array (K,)
        Each answer's status code (``CODE``) as its solver reported it.
    claim : float array (K, 4)
        ``solvers.claims.claim_residuals`` of each ``optimal`` answer's vector (equality,
        bound, stationarity, stationarity tolerance); rows of other answers are not read.
    tol : float
        The profile's tolerance.
    solve_time : float or float array (K,)
        Seconds each answer's solve took (a batched solver's share of the call).
    time_limit : float or None
        The solver's time limit (s).

    Returns
    -------
    int array (K,)
        The codes after the decision: an ``optimal`` whose residuals ``claim_kept``
        rejects becomes ``inaccurate``; an ``error`` / ``max_iter`` that
        ``stopped_at_time_limit`` becomes ``time_limit``.
    """
    out = np.array(codes, dtype=np.int8)
    eq, bound, stat, stat_tol = np.asarray(claim, dtype=float).T
    kept = claim_kept(eq, bound, 0.0, stat, stat_tol, tol)
    out[(out == CODE[Status.OPTIMAL]) & ~kept] = CODE[Status.INACCURATE]
    if time_limit is not None:
        stopped = stopped_at_time_limit(np.asarray(solve_time, dtype=float), time_limit)
        out[_LIMITED[out] & stopped] = CODE[Status.TIME_LIMIT]
    return out


def settle(
    sol: Solution, code: int, claim: Sequence[float], tol: float, time_limit: float | None
) -> Solution:
    """``sol`` (a solver's raw answer) given the status ``decide`` took for it, with the
    marks ``Solver._claim_checked`` leaves in its info (``claims.mark_inaccurate`` /
    ``mark_time_limit``); ``claim`` is its row of ``decide``'s ``claim``.

    Raises
    ------
    RuntimeError
        If the decided status cannot follow from ``sol``'s (a bug, never a result).
    """
    status = STATUSES[code]
    if status is sol.status:
        return sol
    if status is Status.INACCURATE and sol.status is Status.OPTIMAL:
        mark_inaccurate(sol, float(claim[0]), float(claim[1]), 0.0, float(claim[2]), tol)
    elif status is Status.TIME_LIMIT and sol.status in LIMITED_FAILURES and time_limit:
        mark_time_limit(sol, time_limit)
    else:
        raise RuntimeError(f"batch: status {status.value} decided for a {sol.status.value} answer")
    return sol


class BatchSolutions(Sequence[Solution]):
    """The answers to K problems: a ``Sequence[Solution]`` (``len``, indexing with negative
    indices and slices, iteration: as a list of them) and the same answers as arrays.

    Build one with ``BatchSolutions.of`` (from Solutions already made) or, in a batched
    solver, with the arrays and ``make(i)``, which builds item i's ``Solution`` when it is
    first read (then kept: reading it again gives the same object).

    Parameters
    ----------
    codes : int array (K,)
        Status codes after the claim decision (``CODE``).
    u : float array (K, n)
        The vectors; rows of answers without a solution must be NaN.
    iterations : int array (K,)
        Iterations (-1: the solver reported none).
    solve_time : float array (K,)
        Seconds (a batched solver: its call's time over K).
    make : callable
        ``make(i)`` -> item i's ``Solution``, whose status must be ``STATUSES[codes[i]]``.
    """

    __slots__ = ("_items", "_make", "_arrays", "_qps", "_status")

    def __init__(
        self,
        codes: np.ndarray,
        u: np.ndarray,
        iterations: np.ndarray,
        solve_time: np.ndarray,
        make: Callable[[int], Solution],
    ) -> None:
        self._arrays: _Arrays | None = _Arrays(
            _frozen(np.asarray(codes, dtype=np.int8)),
            _frozen(u),
            _frozen(np.asarray(iterations, dtype=np.int64)),
            _frozen(np.asarray(solve_time, dtype=float)),
        )
        self._make: Callable[[int], Solution] | None = make
        self._items: list[Solution | None] = [None] * self._arrays.codes.shape[0]
        self._qps: Sequence[StepQP] = ()
        self._status: np.ndarray | None = None

    @classmethod
    def of(cls, qps: Sequence[StepQP], solutions: Sequence[Solution]) -> BatchSolutions:
        """The record of Solutions already made, one per problem of ``qps`` (in order);
        its arrays are built when first read (a loop that times its calls pays nothing
        for them)."""
        if len(qps) != len(solutions):
            raise ProblemError(
                "BatchSolutions.of", f"{len(qps)} problems but {len(solutions)} solutions"
            )
        self = object.__new__(cls)
        self._items = list(solutions)
        self._make = None
        self._arrays = None
        self._qps = qps
        self._status = None
        return self

    def _get(self) -> _Arrays:
        """The arrays (built from the Solutions on the first read of a record of ``of``)."""
        if self._arrays is None:
            sols = [s for s in self._items if s is not None]
            codes = np.array([CODE[s.status] for s in sols], dtype=np.int8)
            its = [-1 if s.iterations is None else s.iterations for s in sols]
            times = np.array([s.solve_time for s in sols], dtype=float)
            sizes = {qp.n for qp in self._qps}
            u: np.ndarray | None = None  # problems of mixed n: no (K, n) array, ``u`` says why
            if len(sizes) <= 1:
                u = np.full((len(sols), sizes.pop() if sizes else 0), np.nan)
                for i, s in enumerate(sols):
                    if s.u is not None:
                        u[i] = s.u
                u = _frozen(u)
            self._arrays = _Arrays(
                _frozen(codes), u, _frozen(np.array(its, dtype=np.int64)), _frozen(times)
            )
        return self._arrays

    def __len__(self) -> int:
        return len(self._items)

    def _item(self, i: int) -> Solution:
        sol = self._items[i]
        if sol is None:
            assert self._make is not None
            sol = self._items[i] = self._make(i)
        return sol

    @overload
    def __getitem__(self, index: int) -> Solution: ...

    @overload
    def __getitem__(self, index: slice) -> list[Solution]: ...

    def __getitem__(self, index: int | slice) -> Solution | list[Solution]:
        if isinstance(index, slice):
            return [self._item(i) for i in range(*index.indices(len(self._items)))]
        try:
            i = operator.index(index)
        except TypeError:
            raise TypeError(
                f"BatchSolutions indices must be integers or slices, not {type(index).__name__}"
            ) from None
        k = len(self._items)
        if not -k <= i < k:
            raise IndexError(f"BatchSolutions index {i} out of range for {k} problems")
        return self._item(i + k if i < 0 else i)

    def __iter__(self) -> Iterator[Solution]:
        for i in range(len(self._items)):
            yield self._item(i)

    def __repr__(self) -> str:
        counts = {
            s.value: int(c)
            for s, c in zip(STATUSES, np.bincount(self._get().codes, minlength=len(STATUSES)))
        }
        shown = ", ".join(f"{k} {v}" for k, v in counts.items() if v)
        return f"BatchSolutions({len(self)} problems: {shown or 'none'})"

    @property
    def u(self) -> np.ndarray:
        """The vectors, read-only float64 (K, n), dimensionless; the rows of answers
        without a solution (``~ok``) are NaN.

        Raises
        ------
        ValueError
            When the problems differ in n (a loop over mixed shapes): read the Solutions.
        """
        u = self._get().u
        if u is None:
            sizes = sorted({s.u.size for s in self._items if s is not None and s.u is not None})
            raise ProblemError(
                "BatchSolutions.u",
                "the problems differ in their number of variables "
                f"(solution lengths {sizes}); read the Solutions one by one",
            )
        return u

    @property
    def status(self) -> np.ndarray:
        """Each answer's ``Status`` after the claim decision, a read-only object array
        (K,) of the members. For a mask use ``mask(Status.OPTIMAL)`` (or
        ``status == "optimal"``): ``status == Status.OPTIMAL`` is all False, since numpy
        turns the member into the string ``str()`` gives ("Status.OPTIMAL", cut)."""
        if self._status is None:
            self._status = _frozen(_OBJECTS[self._get().codes])
        return self._status

    def mask(self, *statuses: Status) -> np.ndarray:
        """Bool (K,): the answers whose status is one of ``statuses``."""
        table = np.zeros(len(STATUSES), dtype=bool)
        table[[CODE[Status(s)] for s in statuses]] = True
        return table[self._get().codes]

    @property
    def codes(self) -> np.ndarray:
        """The statuses as int8 codes (K,), read-only: ``STATUSES[code]`` is the status."""
        return self._get().codes

    @property
    def ok(self) -> np.ndarray:
        """Bool (K,): the answer carries a solution (``optimal`` or ``inaccurate``, as
        ``Solution.ok``); exactly the rows of ``u`` that are not NaN."""
        return has_solution(self._get().codes)

    @property
    def iterations(self) -> np.ndarray:
        """Iterations (K,), int64, read-only; -1 where the solver reported none."""
        return self._get().iterations

    @property
    def solve_time(self) -> np.ndarray:
        """Seconds (K,), read-only, as each ``Solution.solve_time`` (a batched call's
        time over K for every item)."""
        return self._get().solve_time
