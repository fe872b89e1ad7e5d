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
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=256)
def packed_slices(n: int, m: int) -> dict[str, slice]:
    """Where each array of a problem with n variables and m equality rows lies in its
    ``StepQP.packed`` vector: G, uhat, lb, ub (n each), b (m), then A row-major (m n).
    The dict is shared (cached): do not change it."""
    out, start = {}, 0
    for name, size in (("G", n), ("uhat", n), ("lb", n), ("ub", n), ("b", m), ("A", m * n)):
        out[name] = slice(start, start + size)
        start += size
    return out


def _as_vector(name: str, value: object, n: int | None) -> np.ndarray:
    arr = np.array(value, dtype=float, copy=True)
    if arr.ndim != 1:
        raise ValueError(f"StepQP.{name}: expected a 1-D array, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"StepQP.{name}: expected length {n}, got {arr.shape[0]}")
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

    def __post_init__(self) -> None:
        G = _as_vector("G", self.G, None)
        n = G.shape[0]
        if n == 0:
            raise ValueError("StepQP.G: the problem has no variables")
        uhat = _as_vector("uhat", self.uhat, n)
        A = np.array(self.A, dtype=float, copy=True)
        if A.ndim == 1 and A.size == 0:
            A = A.reshape(0, n)
        if A.ndim != 2 or A.shape[1] != n:
            raise ValueError(f"StepQP.A: expected shape (m, {n}), got {A.shape}")
        b = _as_vector("b", self.b, A.shape[0])
        lb = _as_vector("lb", self.lb, n)
        ub = _as_vector("ub", self.ub, n)
        for name, arr in (("G", G), ("uhat", uhat), ("A", A), ("b", b)):
            bad = ~np.isfinite(arr)
            if bad.any():
                idx = tuple(int(i) for i in np.argwhere(bad)[0])
                raise ValueError(f"StepQP.{name}: non-finite value {arr[idx]} at index {idx}")
        for name, arr in (("lb", lb), ("ub", ub)):
            if np.isnan(arr).any():
                i = int(np.argwhere(np.isnan(arr))[0][0])
                raise ValueError(f"StepQP.{name}: NaN at index {i}")
        if (G <= 0).any():
            i = int(np.argmax(G <= 0))
            raise ValueError(f"StepQP.G: weights must be > 0, got G[{i}] = {G[i]}")
        if (lb > ub).any():
            i = int(np.argmax(lb > ub))
            raise ValueError(f"StepQP.lb: lb[{i}] = {lb[i]} > ub[{i}] = {ub[i]}")
        if (lb == np.inf).any() or (ub == -np.inf).any():
            raise ValueError("StepQP.lb/ub: a lower bound of +inf or upper bound of -inf is empty")
        self._bind_packed(np.concatenate([G, uhat, lb, ub, b, A.reshape(-1)]), n, A.shape[0])
        self._check_inequalities(n)

    def _bind_packed(self, packed: np.ndarray, n: int, m: int) -> None:
        """Hold ``packed`` (read-only) and G, uhat, A, b, lb, ub as views of it."""
        packed.setflags(write=False)
        object.__setattr__(self, "_packed", packed)
        for name, sl in packed_slices(n, m).items():
            view = packed[sl].reshape(m, n) if name == "A" else packed[sl]
            object.__setattr__(self, name, view)

    def __getstate__(self) -> dict:
        # the packed vector is rebuilt on load (its views would be pickled as copies)
        return {k: v for k, v in self.__dict__.items() if k != "_packed"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        A = np.asarray(state["A"], dtype=float)
        parts = [np.asarray(state[k], dtype=float) for k in ("G", "uhat", "lb", "ub", "b")]
        self._bind_packed(np.concatenate([*parts, A.reshape(-1)]), A.shape[1], A.shape[0])
        for name in ("C", "d"):
            if isinstance(state.get(name), np.ndarray):
                state[name].setflags(write=False)

    @property
    def packed(self) -> np.ndarray:
        """The problem's arrays in one read-only float64 vector of length 4n + m + m n
        (layout: ``packed_slices``); G, uhat, A, b, lb and ub are views of it, so that a
        batch of problems stacks with one copy per problem (``projection_batch.stack``)."""
        return self._packed  # type: ignore[attr-defined]

    def _check_inequalities(self, n: int) -> None:
        """Validate and freeze ``C`` (p, n) and ``d`` (p,): both or neither, finite."""
        if self.C is None and self.d is None:
            return
        if self.C is None or self.d is None:
            missing = "C" if self.C is None else "d"
            raise ValueError(f"StepQP.{missing}: C and d come together; {missing} is None")
        C = np.array(self.C, dtype=float, copy=True)
        if C.ndim == 1 and C.size == 0:
            C = C.reshape(0, n)
        if C.ndim != 2 or C.shape[1] != n:
            raise ValueError(f"StepQP.C: expected shape (p, {n}), got {C.shape}")
        d = _as_vector("d", self.d, C.shape[0])
        for name, arr in (("C", C), ("d", d)):
            bad = ~np.isfinite(arr)
            if bad.any():
                idx = tuple(int(i) for i in np.argwhere(bad)[0])
                raise ValueError(f"StepQP.{name}: non-finite value {arr[idx]} at index {idx}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n(self) -> int:
        """Number of variables (joints)."""
        return int(self.G.shape[0])

    @property
    def m(self) -> int:
        """Number of equality rows."""
        return int(self.A.shape[0])

    @property
    def p(self) -> int:
        """Number of general inequality rows ``C u <= d`` (0 when C is None)."""
        return 0 if self.C is None else int(self.C.shape[0])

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
        return -2.0 * self.G * self.uhat

    def objective(self, u: np.ndarray) -> float:
        """f(u) = sum G (u - uhat)^2, the paper's Eq (5)."""
        d = np.asarray(u, dtype=float) - self.uhat
        return float(np.dot(self.G, d * d))

    def inequality_violation(self, u: np.ndarray) -> float:
        """max(C u - d, 0) over the rows (0 when there are none), units of C u."""
        if self.C is None or self.d is None or self.p == 0:
            return 0.0
        return float(max(np.max(self.C @ np.asarray(u, dtype=float) - self.d), 0.0))

    def to_dict(self) -> dict[str, list]:
        """Plain lists, for storage (parquet / JSON); ``C`` and ``d`` only when given."""
        out = {k: getattr(self, k).tolist() for k in ("G", "uhat", "A", "b", "lb", "ub")}
        if self.C is not None and self.d is not None:
            out["C"], out["d"] = self.C.tolist(), self.d.tolist()
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "StepQP":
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
