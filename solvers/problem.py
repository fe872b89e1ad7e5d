"""The per-step QP shared by every solver and produced by ``scenarios``.

    minimise    sum_i G_i (u_i - uhat_i)^2
    subject to  A u = b,   lb <= u <= ub,   C u <= d   (C, d optional)

``u`` is dimensionless: the multiple of the scenario's differential joint motion
(joint increment = u * delta, see ``scenarios.step_problem``).  Shapes: G, uhat, lb,
ub are (n,); A is (m, n); b is (m,); C is (p, n) and d is (p,) (general inequality
rows, e.g. a velocity damper per link-obstacle pair; both ``None`` by default, which is
the paper's problem and is stored and solved exactly as before: ``qp.p == 0`` and
``qp.has_inequalities`` is False). The cost in the standard form
``1/2 u^T P u + q^T u`` is ``P = 2 diag(G)``, ``q = -2 G * uhat`` (constant dropped).

Storage: the fields G, uhat, lb, ub, b and A are read-only views of one contiguous float64
array ``StepQP.packed`` laid out as ``PACKED_ORDER`` (A row-major), length
``packed_size(n, m)``, so a compiled kernel takes a whole problem as one argument (each
array handed from Python to numba costs ~0.1 us of dispatch; a read-only one more).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from .errors import ProblemError

#: the fields ``StepQP.packed`` holds, in order (each of length n, b of m, A of m x n)
PACKED_ORDER = ("G", "uhat", "lb", "ub", "b", "A")


def packed_size(n: int, m: int) -> int:
    """Length of ``StepQP.packed`` for n variables and m equality rows."""
    return 4 * n + m + m * n


@lru_cache(maxsize=256)
def packed_slices(n: int, m: int) -> dict[str, slice]:
    """Where each field of a problem with n variables and m equality rows lies in its
    ``StepQP.packed`` (``PACKED_ORDER``; A row-major, m n entries). The dict is shared
    (cached): do not change it."""
    sizes = {"G": n, "uhat": n, "lb": n, "ub": n, "b": m, "A": m * n}
    out, start = {}, 0
    for name in PACKED_ORDER:
        out[name] = slice(start, start + sizes[name])
        start += sizes[name]
    return out


def _as_vector(name: str, value: object, n: int | None) -> np.ndarray:
    arr = np.array(value, dtype=float, copy=True)
    if arr.ndim != 1:
        raise ProblemError(f"StepQP.{name}", f"expected a 1-D array, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ProblemError(f"StepQP.{name}", f"expected length {n}, got {arr.shape[0]}")
    return arr


@dataclass(frozen=True, eq=False)
class StepQP:
    """One control step's QP (see module docstring). Validated on construction.

    Bounds may be infinite (``-inf``/``+inf``) but never NaN; every other field must be
    finite. ``lb == ub`` (a zero-width bound) is allowed. ``C`` and ``d`` come together
    (both given or both None); given, they are stored as read-only (p, n) and (p,) arrays
    (``p = 0`` allowed); None is kept as None, so a problem without inequality rows is
    the same object as before they existed.
    """

    G: np.ndarray
    uhat: np.ndarray
    A: np.ndarray
    b: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    C: np.ndarray | None = None
    d: np.ndarray | None = None
    #: the fields of ``PACKED_ORDER`` in one read-only array (module docstring)
    packed: np.ndarray = field(init=False, repr=False)
    #: number of variables (joints), of equality rows, of rows ``C u <= d`` (0 when C is
    #: None): plain attributes, read by every adapter on every step
    n: int = field(init=False, repr=False)
    m: int = field(init=False, repr=False)
    p: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        G = _as_vector("G", self.G, None)
        n = G.shape[0]
        if n == 0:
            raise ProblemError("StepQP.G", "the problem has no variables")
        uhat = _as_vector("uhat", self.uhat, n)
        A = np.array(self.A, dtype=float, copy=True)
        if A.ndim == 1 and A.size == 0:
            A = A.reshape(0, n)
        if A.ndim != 2 or A.shape[1] != n:
            raise ProblemError("StepQP.A", f"expected shape (m, {n}), got {A.shape}")
        b = _as_vector("b", self.b, A.shape[0])
        lb = _as_vector("lb", self.lb, n)
        ub = _as_vector("ub", self.ub, n)
        for name, arr in (("G", G), ("uhat", uhat), ("A", A), ("b", b)):
            bad = ~np.isfinite(arr)
            if bad.any():
                idx = tuple(int(i) for i in np.argwhere(bad)[0])
                raise ProblemError(f"StepQP.{name}", f"non-finite value {arr[idx]} at index {idx}")
        for name, arr in (("lb", lb), ("ub", ub)):
            if np.isnan(arr).any():
                i = int(np.argwhere(np.isnan(arr))[0][0])
                raise ProblemError(f"StepQP.{name}", f"NaN at index {i}")
        if (G <= 0).any():
            i = int(np.argmax(G <= 0))
            raise ProblemError("StepQP.G", f"weights must be > 0, got G[{i}] = {G[i]}")
        if (lb > ub).any():
            i = int(np.argmax(lb > ub))
            raise ProblemError("StepQP.lb", f"lb[{i}] = {lb[i]} > ub[{i}] = {ub[i]}")
        if (lb == np.inf).any() or (ub == -np.inf).any():
            raise ProblemError(
                "StepQP.lb/ub", "a lower bound of +inf or upper bound of -inf is empty"
            )
        self._store(n, A.shape[0], {"G": G, "uhat": uhat, "lb": lb, "ub": ub, "b": b, "A": A})
        self._check_inequalities(n)
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "m", int(A.shape[0]))
        object.__setattr__(self, "p", 0 if self.C is None else int(self.C.shape[0]))

    def _store(self, n: int, m: int, arrays: dict[str, np.ndarray]) -> None:
        """Copy the validated arrays into one read-only ``packed`` array and make the
        fields views of it (``PACKED_ORDER``)."""
        buf = np.empty(packed_size(n, m))
        where = packed_slices(n, m)
        for name, sl in where.items():
            buf[sl] = arrays[name].reshape(-1)
        buf.setflags(write=False)  # views taken after this are read-only too
        for name, sl in where.items():
            object.__setattr__(self, name, buf[sl].reshape(arrays[name].shape))
        object.__setattr__(self, "packed", buf)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Rebuilt through the constructor, so the fields are views of ``packed`` again
        # after pickling (Dask, multiprocessing), not separate copies.
        return (type(self), (self.G, self.uhat, self.A, self.b, self.lb, self.ub, self.C, self.d))

    def _check_inequalities(self, n: int) -> None:
        """Validate and freeze ``C`` (p, n) and ``d`` (p,): both or neither, finite."""
        if self.C is None and self.d is None:
            return
        if self.C is None or self.d is None:
            missing = "C" if self.C is None else "d"
            raise ProblemError(f"StepQP.{missing}", f"C and d come together; {missing} is None")
        C = np.array(self.C, dtype=float, copy=True)
        if C.ndim == 1 and C.size == 0:
            C = C.reshape(0, n)
        if C.ndim != 2 or C.shape[1] != n:
            raise ProblemError("StepQP.C", f"expected shape (p, {n}), got {C.shape}")
        d = _as_vector("d", self.d, C.shape[0])
        for name, arr in (("C", C), ("d", d)):
            bad = ~np.isfinite(arr)
            if bad.any():
                idx = tuple(int(i) for i in np.argwhere(bad)[0])
                raise ProblemError(f"StepQP.{name}", f"non-finite value {arr[idx]} at index {idx}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def has_inequalities(self) -> bool:
        """True when the problem has at least one row ``C u <= d``."""
        return self.p > 0

    @property
    def P(self) -> np.ndarray:
        """Hessian of the standard form 1/2 u'Pu + q'u: 2 diag(G), shape (n, n)."""
        return np.diag(2.0 * self.G)

    @property
    def q(self) -> np.ndarray:
        """Linear term of the standard form: -2 G * uhat, shape (n,)."""
        q: np.ndarray = -2.0 * self.G * self.uhat
        return q

    def objective(self, u: np.ndarray) -> float:
        """f(u) = sum G (u - uhat)^2, the paper's Eq (5)."""
        d = np.asarray(u, dtype=float) - self.uhat
        return float(np.dot(self.G, d * d))

    def inequality_violation(self, u: np.ndarray) -> float:
        """max(C u - d, 0) over the rows (0 when there are none), units of C u."""
        if self.C is None or self.d is None or self.p == 0:
            return 0.0
        return float(max(np.max(self.C @ np.asarray(u, dtype=float) - self.d), 0.0))

    def to_dict(self) -> dict[str, list[Any]]:
        """Plain lists, for storage (parquet / JSON); ``C`` and ``d`` only when given."""
        out = {k: getattr(self, k).tolist() for k in ("G", "uhat", "A", "b", "lb", "ub")}
        if self.C is not None and self.d is not None:
            out["C"], out["d"] = self.C.tolist(), self.d.tolist()
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "StepQP":
        """Inverse of ``to_dict``; A and C may be stored flattened (row-major)."""
        n = len(d["G"])
        A = np.array(d["A"], dtype=float)
        if A.ndim == 1:  # stored flattened
            A = A.reshape(-1, n)
        C, dd = d.get("C"), d.get("d")
        if C is not None:
            C = np.array(C, dtype=float)
            if C.ndim == 1:
                C = C.reshape(-1, n)
        return cls(G=d["G"], uhat=d["uhat"], A=A, b=d["b"], lb=d["lb"], ub=d["ub"], C=C, d=dd)
