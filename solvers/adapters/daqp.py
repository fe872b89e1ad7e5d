"""``daqp``: DAQP (dual active set) through its own Python API, ``daqp.Model``, set up once
per structure and updated per step.

Form passed to DAQP: ``min 1/2 u'Hu + f'u  s.t.  blower <= [I; A; C] u <= bupper`` with
``H = 2 diag(G)`` (dense), ``f = -2 G uhat``; the first n entries of ``bupper`` /
``blower`` are DAQP's simple bounds (``ub`` / ``lb``, infinite ones as given), then the m
equality rows (``blower = bupper = b``, ``sense`` 5: equality), then the p rows
``C u <= d`` (``blower = -inf``). ``A`` and ``C`` are dense, so no entry crossing zero
changes anything.

Life cycle: the first step, and any step whose (n, m, p) differs from the last, builds a
``daqp.Model`` and calls ``setup`` (timed as ``setup_time``); every other step calls
``update(f, A, bupper, blower)`` (and ``H`` when G changed) then ``solve`` (both timed as
``solve_time``). Warm start: ``update`` without ``sense`` keeps the working set of the
previous solve, so DAQP starts from the last step's active set; after a step that did not
succeed the next update passes the initial ``sense`` (equalities only), a cold start.

Duals: DAQP's ``lam`` (one per entry of ``[I; A; C]``) satisfies ``H u + f + [I; A; C]^T
lam = 0`` with ``lam`` > 0 where an upper side is active, < 0 at a lower side: the
convention of ``solvers.solution`` already, so ``lam[:n]`` is the combined box multiplier,
``eq = lam[n:n+m]``, ``rows = lam[n+m:]``. They are converted into ``Duals`` when first
read (``deferred_duals``): the call holds DAQP's ``lam`` and checks it finite, and a caller
that never reads the multipliers does not pay for the conversion (as the networks'
``Solution`` does).

Per step the adapter refills one set of arrays per (n, m, p) (``_Buffers``) and builds
``H`` only when G changed; DAQP copies what it is handed, so the answers are those of
fresh arrays.

Times: DAQP's own ``info["solve_time"]`` (seconds) is kept in
``info["backend_reported_solve_time"]``. A time limit: DAQP's ``time_limit`` (seconds,
0 = none), set by ``[limits]``.

Batch: ``solve_batch`` on K problems of one (n, m) without rows is one compiled loop over
DAQP's C function ``daqp_quadprog`` (``daqp_compiled``), slot k warm-started from its own
previous answer's active set when the last batch had the same K, n and m; the setting
``batch_threads`` (1, the default: the calling thread; 2 or more: numba's threads) is the
batch's alone (never passed to DAQP). Anything else (mixed shapes, rows, the C library not
loadable, a setting the compiled call cannot place) runs ``Solver.solve_batch``'s loop, and
every Solution says so: ``info["batch"]["compiled"]`` False and ``["reason"]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import daqp
import numpy as np

from ..base import Solver, clock
from ..batch import CODE, BatchSolutions, decide, has_solution, settle
from ..errors import UnknownSettingError
from ..problem import StepQP
from ..registry import register
from ..solution import Duals, Solution, Status, box_duals, deferred_duals
from . import daqp_compiled as C
from .base import BareLoop, LibrarySolver, finite

#: DAQP exit flag -> the status vocabulary (DAQP's include/constants.h); anything else
#: (-2 cycling, -5 non-convex, -6 overdetermined initial active set, -8 unsupported) is an
#: error
STATUS = {
    1: Status.OPTIMAL,
    2: Status.INACCURATE,  # soft optimal: soft constraints violated (none are set here)
    -1: Status.INFEASIBLE,
    -3: Status.INFEASIBLE,  # unbounded (dual infeasible), as OSQP's is mapped
    -4: Status.MAX_ITER,
    -7: Status.TIME_LIMIT,
}

_EQUALITY = 5  # DAQP sense flag: an equality row
#: the batch's own setting (``solve_batch``'s threads), beside DAQP's
BATCH_THREADS = "batch_threads"
_KNOWN = frozenset(daqp.Model().settings) | {BATCH_THREADS}
#: DAQP exit flag -> status code, for the flags of ``STATUS`` (others: error)
_FLAG_CODES = {flag: CODE[s] for flag, s in STATUS.items()}


def daqp_status(exitflag: int) -> Status:
    """DAQP's exit flag as a ``Status`` (``STATUS``; unknown flags are errors)."""
    return STATUS.get(int(exitflag), Status.ERROR)


def daqp_duals(lam: np.ndarray, n: int, m: int) -> Duals | None:
    """DAQP's ``lam`` over ``[I (n); A (m); C (p)]`` as ``Duals`` (module docstring); None
    if any is non-finite."""
    lam = np.asarray(lam, dtype=float)
    return box_duals(lam[n : n + m], lam[:n], lam[n + m :])


def _sense(n: int, m: int, p: int) -> np.ndarray:
    """The cold-start constraint types: bounds and rows inactive, equalities equalities."""
    sense = np.zeros(n + m + p, dtype=np.intc)
    sense[n : n + m] = _EQUALITY
    return sense


def _data(qp: StepQP) -> dict[str, np.ndarray]:
    """DAQP's arrays for ``qp`` (module docstring), freshly built (the bare loop's)."""
    rows = qp.A if qp.C is None else np.vstack([qp.A, qp.C])
    lower = np.concatenate([qp.lb, qp.b, np.full(qp.p, -np.inf)])
    upper = np.concatenate([qp.ub, qp.b] + ([] if qp.d is None else [qp.d]))
    return dict(
        H=np.diag(2.0 * qp.G),
        f=-2.0 * qp.G * qp.uhat,
        A=np.array(rows, dtype=float, order="C").reshape(qp.m + qp.p, qp.n),
        bupper=upper,
        blower=lower,
    )


class _Buffers:
    """The arrays handed to DAQP for one (n, m, p), allocated once and refilled per step.

    DAQP copies what ``setup`` / ``update`` are given into its own workspace (refilling a
    buffer changes nothing until the next ``update``), so one set per shape serves every
    step; the lower sides of the rows (``-inf``) never change and are written once. The
    data are those of ``_data`` (module docstring), entry for entry.
    """

    __slots__ = ("n", "m", "p", "f", "A", "upper", "lower", "G")

    def __init__(self, n: int, m: int, p: int) -> None:
        self.n, self.m, self.p = n, m, p
        self.f = np.empty(n)
        self.A = np.empty((m + p, n))
        self.upper = np.empty(n + m + p)
        self.lower = np.full(n + m + p, -np.inf)
        #: G (as a list) of the last H handed over (None: none yet)
        self.G: list[float] | None = None

    def fill(self, qp: StepQP) -> None:
        """Write ``qp``'s f, [A; C] and both sides of [I; A; C] into the buffers."""
        n, m = self.n, self.m
        np.multiply(qp.G, qp.uhat, out=self.f)
        self.f *= -2.0
        self.A[:m] = qp.A
        # ub and b lie side by side in qp.packed (PACKED_ORDER): one copy for both
        self.upper[: n + m] = qp.packed[3 * n : 4 * n + m]
        self.lower[:n] = qp.lb
        self.lower[n : n + m] = qp.b
        if self.p:
            self.A[m:] = qp.C
            self.upper[n + m :] = qp.d

    def hessian(self, qp: StepQP) -> np.ndarray | None:
        """``H = 2 diag(G)`` when G differs from the last one handed over, else None."""
        G = qp.G.tolist()
        if G == self.G:
            return None
        self.G = G
        return np.diag(2.0 * qp.G)


class BareDAQP(BareLoop):
    """``DAQPSolver``'s calls on pre-converted data: setup at step 0, update + solve after."""

    def __init__(self, qps: Sequence[StepQP], solver: Solver) -> None:
        super().__init__(qps, solver)
        self.data = [_data(qp) for qp in qps]
        self.sense = _sense(qps[0].n, qps[0].m, qps[0].p)
        self.model = daqp.Model()

    def step(self, k: int) -> np.ndarray | None:
        d = self.data[k]
        if k == 0:
            self.model.settings = self.settings
            self.model.setup(d["H"], d["f"], d["A"], d["bupper"], d["blower"], self.sense.copy())
        else:
            self.model.update(H=d["H"], f=d["f"], A=d["A"], bupper=d["bupper"], blower=d["blower"])
        x, _, flag, _ = self.model.solve()
        return np.asarray(x) if flag == 1 else None


class DAQPSolver(LibrarySolver):
    """DAQP's ``Model`` set up once per (n, m, p), then update + solve from the last
    active set (module docstring)."""

    name = "daqp"
    packages = ("daqp", "numpy")
    how = (
        "daqp.Model setup() once per (n, m, p), bounds as simple bounds; per step "
        "update(f, A, bupper, blower) + solve(), warm-started from the last working set"
    )
    bare_loop = BareDAQP
    known_settings = _KNOWN

    def __init__(self, profile: str = "default", **settings: Any) -> None:
        super().__init__(profile, **settings)
        threads = self.settings.pop(BATCH_THREADS, 1)
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise UnknownSettingError(
                f"{self.name}: setting {BATCH_THREADS!r} must be an integer >= 1, got {threads!r}"
            )
        #: threads of ``solve_batch``'s compiled loop (1: the calling thread)
        self.batch_threads = threads

    def _reset(self) -> None:
        self._model: Any = None
        self._buf: _Buffers | None = None
        self._cold = True
        # solve_batch's slots: ((K, n, m), C.Slots, warm flags)
        self._slots: tuple[tuple[int, int, int], C.Slots, np.ndarray] | None = None

    def _solve(self, qp: StepQP) -> Solution:
        n, m, p = qp.n, qp.m, qp.p
        buf = self._buf
        setup_time = 0.0
        if buf is None or buf.n != n or buf.m != m or buf.p != p:
            buf = _Buffers(n, m, p)
            buf.fill(qp)
            H = buf.hessian(qp)
            t0 = clock()
            model = daqp.Model()
            model.settings = dict(self.settings)
            flag, _ = model.setup(H, buf.f, buf.A, buf.upper, buf.lower, _sense(n, m, p))
            setup_time = clock() - t0
            if flag < 0:  # e.g. -6: dependent equality rows, refused at set-up
                self._reset()
                return Solution(
                    daqp_status(flag), setup_time=setup_time, info={"raw_status": int(flag)}
                )
            self._model, self._buf = model, buf
            t0 = clock()
            x, _, flag, info = model.solve()
            solve_time = clock() - t0
        else:
            model = self._model
            buf.fill(qp)
            H = buf.hessian(qp)  # None: G unchanged, DAQP keeps its H
            sense = _sense(n, m, p) if self._cold else None
            t0 = clock()
            model.update(H, buf.f, buf.A, buf.upper, buf.lower, sense)
            x, _, flag, info = model.solve()
            solve_time = clock() - t0
        status = STATUS.get(flag, Status.ERROR)
        ok = status is Status.OPTIMAL or status is Status.INACCURATE
        self._cold = not ok
        lam = info["lam"]
        return Solution(
            status,
            u=x if ok else None,
            iterations=info["iterations"],
            setup_time=setup_time,
            solve_time=solve_time,
            info={"raw_status": flag, "backend_reported_solve_time": info["solve_time"]},
            # converted when read (the claim check, a caller); DAQP's lam is already held
            duals=deferred_duals(partial(daqp_duals, lam, n, m), n, m, p)
            if ok and finite(lam)
            else None,
        )

    def solve_batch(self, qps: Sequence[StepQP]) -> BatchSolutions:
        """K problems of one (n, m) without rows in one compiled loop over DAQP's C API
        (module docstring; ``daqp_compiled``); anything else through the plain loop, each
        Solution's ``info["batch"]`` saying why.

        Warm start per slot: problem k starts from the active set of problem k of the
        previous call when that call had the same K, n and m and slot k succeeded (K
        episodes in lockstep each warm-start from their own last step); else cold.
        ``solve``'s own model is neither used nor changed.

        Returns
        -------
        BatchSolutions
            As ``Solver.solve_batch``; the statuses decided as ``solve`` decides them
            (``solvers.batch.decide`` on the claim residuals the loop computed). Each
            ``solve_time`` is the call's time over K; DAQP's own time per problem is in
            ``info["backend_reported_solve_time"]``, the call in ``info["batch"]``.
        """
        qps = list(qps)
        for qp in qps:
            if not isinstance(qp, StepQP):
                raise TypeError(
                    f"{self.name}.solve_batch: expected StepQPs, got {type(qp).__name__}"
                )
        why = self._not_compiled(qps)
        settings = "" if why else C.settings_block(self.settings)
        if isinstance(settings, str):
            why = why or settings
        if why or not isinstance(settings, np.ndarray):
            out = super().solve_batch(qps)
            for sol in out:
                sol.info["batch"] = {"compiled": False, "reason": why}
            return out
        return self._compiled_batch(qps, settings)

    @staticmethod
    def _not_compiled(qps: list[StepQP]) -> str:
        """Why these problems go through the loop ("" when the compiled call takes them)."""
        if C.REASON:
            return C.REASON
        if not qps:
            return "no problems"
        n, m = qps[0].n, qps[0].m
        if not all(qp.n == n and qp.m == m and not qp.has_inequalities for qp in qps):
            return "the problems differ in (n, m) or have rows C u <= d"
        return ""

    def _compiled_batch(self, qps: list[StepQP], settings: np.ndarray) -> BatchSolutions:
        """The compiled call on checked problems, its answers as a ``BatchSolutions``."""
        k, n, m = len(qps), qps[0].n, qps[0].m
        t0 = clock()
        data = np.array([qp.packed for qp in qps])
        key = (k, n, m)
        if self._slots is None or self._slots[0] != key:
            self._slots = (key, C.slots(k, n, m), np.zeros(k, dtype=np.bool_))
        _, slots, warm = self._slots
        r = C.run(data, n, m, slots, settings, warm, self.tolerance, self.batch_threads)
        elapsed = clock() - t0
        warm[:] = r.flag == 1
        threads = self.batch_threads
        share = elapsed / k
        batch = {"compiled": True, "size": k, "time": elapsed, "threads": threads}
        flag = r.flag.copy()
        codes = np.full(k, CODE[Status.ERROR], dtype=np.int8)
        for f, c in _FLAG_CODES.items():
            codes[flag == f] = c
        x, lam, claim = r.x.copy(), r.lam.copy(), r.claim
        codes[has_solution(codes) & ~np.isfinite(x).all(axis=1)] = CODE[Status.ERROR]
        tol, limit = self.tolerance, self.time_limit
        codes = decide(codes, claim, tol, share, limit)
        u = x.copy()
        u[~has_solution(codes)] = np.nan
        iterations, native = r.iterations, r.native

        def make(i: int) -> Solution:
            status = daqp_status(int(flag[i]))
            ok = status.has_solution
            sol = Solution(
                status,
                u=x[i].copy() if ok else None,
                iterations=int(iterations[i]),
                solve_time=share,
                call_time=share,
                info={
                    "raw_status": int(flag[i]),
                    "backend_reported_solve_time": float(native[i]),
                    "batch": batch,
                },
                duals=daqp_duals(lam[i], n, m) if ok else None,
            )
            return settle(sol, int(codes[i]), claim[i], tol, limit)

        return BatchSolutions(codes, u, iterations, np.full(k, share), make)


register(DAQPSolver)
