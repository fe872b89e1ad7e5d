"""What every solver returns: a ``Solution`` with a status from a small fixed vocabulary,
and, when the solver gives them, its Lagrange multipliers (``Duals``).

Sign convention of ``Duals`` (one for every solver; docs/SOLVERS.md, "Duals"). For the
standard form of ``StepQP``

    minimise    1/2 u^T H u + g^T u      H = qp.P = 2 diag(G),  g = qp.q = -2 G uhat
    subject to  A u = b,   lb <= u <= ub,   C u <= d

(the paper's cost ``sum G_i (u_i - uhat_i)^2`` minus its constant: its gradient is
``2 G (u - uhat) = H u + g``, so the multipliers are those of the cost as written, with no
factor 1/2 anywhere), the multipliers satisfy at an optimum

    stationarity     H u + g + A^T eq + upper - lower + C^T rows = 0
    dual feasibility lower >= 0,  upper >= 0,  rows >= 0
    complementarity  lower_i (u_i - lb_i) = 0,  upper_i (ub_i - u_i) = 0,
                     rows_j (d_j - C_j u) = 0

``eq`` has either sign. This is qpsolvers' convention with its combined box multiplier
``z_box = upper - lower`` split in two (``split_box``), and OSQP's / CasADi's with their
``y`` / ``lam_x`` likewise. Each library's own convention is converted by its adapter; a
solver that gives no multipliers returns ``duals=None``, never an estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Callable

import numpy as np

from .errors import ProblemError

_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


_FIELDS = ("eq", "lower", "upper", "rows")


def _vector(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float).reshape(-1)


class Duals:
    """The Lagrange multipliers of one answer, in the module's sign convention.

    Parameters
    ----------
    eq : array, shape (m,)
        Multipliers of ``A u = b`` (cost-gradient units, either sign).
    lower, upper : array, shape (n,)
        Multipliers of ``lb <= u`` and ``u <= ub`` (>= 0 at a dual-feasible answer; 0 on
        an infinite bound).
    rows : array, shape (p,)
        Multipliers of ``C u <= d`` (>= 0 at a dual-feasible answer; empty without rows).

    Values are kept as the solver returned them (converted, never corrected): a
    wrong-signed multiplier stays wrong-signed, and ``solvers.kkt`` reports it. The arrays
    are copied once into one packed, read-only array (the fields are views of it), and
    checked finite (``ValueError`` otherwise). Immutable. ``box_duals`` builds one from a
    combined box multiplier, splitting it into ``lower`` / ``upper`` only when they are
    read: a solver's ``Solution`` is built after every solve, and the fastest solves take
    2 us.
    """

    __slots__ = ("_data", "_m", "_n", "_combined", "_split")
    _data: np.ndarray
    _m: int
    _n: int
    _combined: bool
    _split: tuple[np.ndarray, np.ndarray] | None

    def __init__(self, eq: Any, lower: Any, upper: Any, rows: Any) -> None:
        parts = [_vector(eq), _vector(lower), _vector(upper), _vector(rows)]
        if parts[1].size != parts[2].size:
            raise ProblemError(
                "Duals.lower/upper", f"lengths differ ({parts[1].size} vs {parts[2].size})"
            )
        self._bind(np.concatenate(parts), parts[0].size, parts[1].size, combined=False)

    def _bind(self, data: np.ndarray, m: int, n: int, combined: bool) -> None:
        """Hold ``data`` = [eq; lower; upper; rows] (or [eq; z_box; rows] when
        ``combined``), checked finite and made read-only."""
        if not np.isfinite(data).all():
            bad = int(np.argmax(~np.isfinite(data)))
            cuts = [m, m + n] if combined else [m, m + n, m + 2 * n]
            names = ("eq", "z_box", "rows") if combined else _FIELDS
            name = names[int(np.searchsorted(cuts, bad, side="right"))]
            raise ProblemError(f"Duals.{name}", f"non-finite multiplier {data[bad]}")
        data.setflags(write=False)
        object.__setattr__(self, "_data", data)
        object.__setattr__(self, "_m", m)
        object.__setattr__(self, "_n", n)
        object.__setattr__(self, "_combined", combined)
        object.__setattr__(self, "_split", None)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"Duals is immutable (cannot set {name})")

    def __reduce__(self) -> tuple[Any, ...]:
        return (Duals, (self.eq, self.lower, self.upper, self.rows))

    def __repr__(self) -> str:
        return (
            f"Duals(eq={self.eq!r}, lower={self.lower!r}, upper={self.upper!r}, rows={self.rows!r})"
        )

    def _lower_upper(self) -> tuple[np.ndarray, np.ndarray]:
        m, n = self._m, self._n
        if not self._combined:
            return self._data[m : m + n], self._data[m + n : m + 2 * n]
        if self._split is None:
            lower, upper = split_box(self._data[m : m + n])
            lower.setflags(write=False)
            upper.setflags(write=False)
            object.__setattr__(self, "_split", (lower, upper))
        assert self._split is not None
        return self._split

    @property
    def eq(self) -> np.ndarray:
        """Multipliers of ``A u = b``, (m,)."""
        return self._data[: self._m]

    @property
    def lower(self) -> np.ndarray:
        """Multipliers of ``lb <= u``, (n,)."""
        return self._lower_upper()[0]

    @property
    def upper(self) -> np.ndarray:
        """Multipliers of ``u <= ub``, (n,)."""
        return self._lower_upper()[1]

    @property
    def rows(self) -> np.ndarray:
        """Multipliers of ``C u <= d``, (p,)."""
        return self._data[self._m + (1 if self._combined else 2) * self._n :]

    @property
    def box(self) -> np.ndarray:
        """The combined box multiplier ``z_box = upper - lower`` (qpsolvers' ``z_box``), (n,)."""
        if self._combined:
            return self._data[self._m : self._m + self._n]
        lower, upper = self._lower_upper()
        combined: np.ndarray = upper - lower
        return combined

    def fits(self, n: int, m: int, p: int) -> bool:
        """True when the shapes are those of a problem with (n, m, p)."""
        return self._m == m and self._n == n and self.rows.size == p


class _DeferredDuals(Duals):
    """``Duals`` built from a solver's raw multipliers when first read (``deferred_duals``)."""

    __slots__ = ("_make", "_shape")
    _make: Callable[[], Duals | None]
    _shape: tuple[int, int, int]

    def __getattr__(self, name: str) -> Any:
        # called only while a slot of Duals is still unset: build the multipliers once
        if name not in Duals.__slots__:
            raise AttributeError(name)
        d = self._make()
        if d is None:
            raise RuntimeError("deferred duals: the multipliers turned out non-finite")
        for slot in Duals.__slots__:
            object.__setattr__(self, slot, object.__getattribute__(d, slot))
        return object.__getattribute__(self, name)

    def fits(self, n: int, m: int, p: int) -> bool:
        return self._shape == (n, m, p)


def deferred_duals(make: Callable[[], Duals | None], n: int, m: int, p: int) -> Duals:
    """``Duals`` of shape (n, m, p) that ``make()`` builds when a field is first read.

    For a solver whose multipliers cost more to convert than its solve (the projection
    network's box multipliers come from a projection, ~20 us in numpy against a 5 us
    solve): a caller that never reads them does not pay. ``make`` must give finite
    multipliers (use it only where they are known finite, e.g. after convergence); a
    ``None`` from it raises ``RuntimeError`` when read.
    """
    d = object.__new__(_DeferredDuals)
    object.__setattr__(d, "_make", make)
    object.__setattr__(d, "_shape", (n, m, p))
    return d


def make_duals(
    eq: np.ndarray | None,
    lower: np.ndarray,
    upper: np.ndarray,
    rows: np.ndarray | None = None,
) -> Duals | None:
    """``Duals`` from a solver's multipliers, or None when any is non-finite (a library
    that left NaN in its multipliers gave none: the vector itself is judged apart).
    ``eq`` / ``rows`` None mean no equality rows / no inequality rows."""
    try:
        return Duals(
            eq=_EMPTY if eq is None else eq,
            lower=lower,
            upper=upper,
            rows=_EMPTY if rows is None else rows,
        )
    except ValueError:
        return None


def box_duals(
    eq: np.ndarray | None, z_box: np.ndarray, rows: np.ndarray | None = None
) -> Duals | None:
    """``Duals`` from a combined box multiplier ``z_box = upper - lower`` (qpsolvers'
    ``z_box``, OSQP's bound rows of ``y``, CasADi's ``lam_x``; see ``split_box``), or None
    when any multiplier is non-finite. One copy and one check (it runs after every solve);
    ``lower`` / ``upper`` are split from ``z_box`` when first read.

    Parameters
    ----------
    eq : array (m,) or None
        Equality multipliers (None: no equality rows).
    z_box : array (n,)
        Combined box multiplier: > 0 where an upper bound pushes, < 0 at a lower one.
    rows : array (p,) or None
        Row multipliers (None: no rows).
    """
    e = _EMPTY if eq is None else eq
    z = np.asarray(z_box, dtype=float)
    data = np.concatenate((e, z, _EMPTY if rows is None else rows)).astype(float, copy=False)
    d = object.__new__(Duals)
    try:
        d._bind(data, int(np.size(e)), z.size, True)
    except ValueError:
        return None
    return d


def split_box(z_box: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) = (max(-z, 0), max(z, 0)) of a combined box multiplier ``z`` (n,).

    The one converter for the libraries that report one multiplier per variable for both
    of its bounds (positive: the upper bound pushes, negative: the lower one)."""
    z = np.asarray(z_box, dtype=float).reshape(-1)
    return np.maximum(-z, 0.0), np.maximum(z, 0.0)


class Status(str, Enum):
    """Outcome of one solve. Only ``OPTIMAL`` and ``INACCURATE`` carry a vector ``u``."""

    OPTIMAL = "optimal"  # the solver's own criterion was met
    INACCURATE = "inaccurate"  # the solver returned a vector but says it is not fully converged
    INFEASIBLE = "infeasible"  # the solver proved (or claims) the problem infeasible
    MAX_ITER = "max_iter"  # iteration cap hit without convergence
    TIME_LIMIT = "time_limit"  # time cap hit
    ERROR = "error"  # exception, crash, NaN output, or an unrecognised status

    @property
    def has_solution(self) -> bool:
        return self in (Status.OPTIMAL, Status.INACCURATE)


@dataclass
class Solution:
    """Result of ``Solver.solve``.

    ``u`` is None unless ``status.has_solution``; ``setup_time`` / ``solve_time`` are
    seconds measured around the library's own calls only (``setup_time`` is 0 when
    nothing was set up for this call); ``call_time`` (s) is the whole adapter call, the
    same region for every solver: from handing ``Solver.solve`` the StepQP to holding u
    and the status (data hand-off, set-up when it happens, the solve, reading the status,
    a network's warm-start choice), the claim check excluded; NaN when the Solution did
    not come from ``Solver.solve`` (a batch's items).
    ``info`` holds the solver's raw status and anything else it reports. ``duals`` holds
    the solver's multipliers (``Duals``, the module's sign convention) when it returned
    them with a vector; None otherwise (never an estimate of this project's).
    """

    status: Status
    u: np.ndarray | None = None
    iterations: int | None = None
    setup_time: float = 0.0
    solve_time: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)
    duals: Duals | None = None
    call_time: float = math.nan

    def __post_init__(self) -> None:
        if type(self.status) is not Status:
            self.status = Status(self.status)
        if self.u is not None:
            self.u = np.asarray(self.u, dtype=float).copy()
            # A finite float sum proves every entry finite (0.3 us, against 1.8 us for
            # np.isfinite(u).all() on a 3-vector); only a NaN, an inf or an overflowing
            # sum takes the exact test.
            total = sum(self.u.tolist())
            if not total - total == 0.0 and not np.isfinite(self.u).all():
                # A non-finite vector is never a solution, whatever the solver said.
                self.info.setdefault("raw_status_before_nan_check", self.status.value)
                self.status = Status.ERROR
                self.u = None
        if not self.status.has_solution:
            self.u = None
            self.duals = None
        elif self.u is None:
            self.status = Status.ERROR
            self.info.setdefault("reason", "solver reported success but returned no vector")

    @property
    def ok(self) -> bool:
        return self.status.has_solution
