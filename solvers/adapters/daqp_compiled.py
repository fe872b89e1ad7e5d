"""The ``daqp`` adapter's batch as one compiled loop over DAQP's C API, from the shared
library of the installed ``daqp`` wheel (no code of DAQP's copied, nothing built).

C entry points used (declared in DAQP's ``include/api.h``; DAQP's documentation, "C
interface", https://darnstrom.github.io/daqp/; both exported by the wheel's
``daqp.cpython-*.so``, checked with ``nm -D``)::

    void daqp_quadprog(DAQPResult* res, DAQPProblem* qp, DAQPSettings* settings);
    void daqp_default_settings(DAQPSettings* settings);

``daqp_quadprog`` sets up a workspace, solves and frees it: one self-contained call per
problem, so slots share nothing and numba's threads may run them side by side. The
structs (``include/types.h`` and ``include/api.h``), as this module fills them:

- ``DAQPProblem``: ``int n, m, ms; double *H, *f, *A, *bupper, *blower; int *sense;``
  then the hierarchical / problem-type fields, left zero (one plain QP). ``A`` is
  row-major (m - ms) x n, the first ``ms`` entries of the bounds are simple bounds.
- ``DAQPResult``: ``double *x, *lam; double fval, soft_slack; int exitflag, iter, nodes;
  double solve_time, setup_time;``.
- ``DAQPSettings``: filled by ``daqp_default_settings``, then the adapter's settings written
  at the offsets of ``SETTING_OFFSETS`` (the order of the struct's fields). The wheel's
  layout is checked when the library is loaded: the defaults the C function writes must
  equal ``daqp.Model().settings`` at every offset used, else the batch is not compiled
  (``load`` says why) and the adapter falls back to its loop.

Warm start: the C call keeps no workspace between calls, but it takes a starting working
set through ``sense`` (DAQP's flags: 1 active, 2 at the lower side, 4 immutable; an
equality row is 5). A slot that succeeded starts its next problem from the constraints its
multipliers ``lam`` marked active (nonzero; lower side where negative), the set the
``daqp.Model`` of ``solve`` keeps in its workspace from one step to the next; a slot that
did not starts cold (equalities only). The problem is strictly convex (H = 2 diag(G),
G > 0), so the warm start changes the path, not the answer.

Compiled on the first call in each process (seconds): numba cannot cache a function that
calls a ctypes pointer, so ``cache`` is off.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from numba import njit, prange

from ..claims import claim_residuals_into, claim_work_size
from ..kernel_cache import compile_notice

#: the double (d) and int (i) fields of DAQPSettings this module writes: byte offsets
SETTING_OFFSETS: dict[str, tuple[str, int]] = {
    "primal_tol": ("d", 0),
    "dual_tol": ("d", 8),
    "zero_tol": ("d", 16),
    "pivot_tol": ("d", 24),
    "progress_tol": ("d", 32),
    "cycle_tol": ("i", 40),
    "iter_limit": ("i", 44),
    "fval_bound": ("d", 48),
    "eps_prox": ("d", 56),
    "eta_prox": ("d", 64),
    "rho_soft": ("d", 72),
    "rel_subopt": ("d", 80),
    "abs_subopt": ("d", 88),
    "sing_tol": ("d", 96),
    "refactor_tol": ("d", 104),
    "time_limit": ("d", 112),
}
#: bytes reserved per struct (more than any version's struct needs; the tail stays zero)
SETTINGS_BYTES, PROBLEM_BYTES, RESULT_BYTES = 512, 128, 128
#: DAQPResult's fields (byte offsets): exitflag, iter (int), solve_time, setup_time (double)
_EXITFLAG, _ITER, _SOLVE_TIME, _SETUP_TIME = 32, 36, 48, 56
#: DAQP's sense flags
ACTIVE, LOWER, EQUALITY = 1, 2, 5


def _library() -> tuple[Any, Any] | str:
    """The wheel's two C functions, or why they cannot be had."""
    try:
        import daqp

        lib = ctypes.CDLL(daqp.__file__)
        quadprog, defaults = lib.daqp_quadprog, lib.daqp_default_settings
    except (ImportError, OSError, AttributeError) as exc:
        return f"DAQP's C library not loaded ({type(exc).__name__}: {exc})"
    quadprog.restype = defaults.restype = None
    quadprog.argtypes = [ctypes.c_void_p] * 3
    defaults.argtypes = [ctypes.c_void_p]
    return quadprog, defaults


_LIB = _library()
#: why the compiled batch is unavailable ("" when it is available)
UNAVAILABLE: str = _LIB if isinstance(_LIB, str) else ""


def default_settings() -> np.ndarray:
    """The bytes of a DAQPSettings as ``daqp_default_settings`` fills it."""
    assert not isinstance(_LIB, str)
    buf = np.zeros(SETTINGS_BYTES, dtype=np.uint8)
    _LIB[1](buf.ctypes.data)
    return buf


def _read(buf: np.ndarray, kind: str, offset: int) -> float:
    dtype = np.float64 if kind == "d" else np.int32
    return float(buf[offset : offset + 8 if kind == "d" else offset + 4].view(dtype)[0])


def _write(buf: np.ndarray, kind: str, offset: int, value: float) -> None:
    dtype = np.float64 if kind == "d" else np.int32
    buf[offset : offset + (8 if kind == "d" else 4)].view(dtype)[0] = value


def _layout_problem() -> str:
    """Empty when the wheel's DAQPSettings matches ``SETTING_OFFSETS`` (its C defaults equal
    the Python package's), else what differs."""
    if UNAVAILABLE:
        return UNAVAILABLE
    import daqp

    python = daqp.Model().settings
    c = default_settings()
    wrong = [
        f"{key} (C {_read(c, kind, off)!r}, Python {python[key]!r})"
        for key, (kind, off) in SETTING_OFFSETS.items()
        if key not in python or _read(c, kind, off) != float(python[key])
    ]
    return f"DAQPSettings layout differs from the one assumed: {', '.join(wrong)}" if wrong else ""


#: why the compiled batch cannot run here ("" when it can): library or layout
REASON: str = _layout_problem()


def settings_block(settings: Mapping[str, Any]) -> np.ndarray | str:
    """A DAQPSettings (bytes) with ``settings`` written over the C defaults, or why not:
    a setting this module cannot place, set to other than the library default."""
    if REASON:
        return REASON
    import daqp

    python = daqp.Model().settings
    buf = default_settings()
    for key, value in settings.items():
        if key in SETTING_OFFSETS:
            _write(buf, *SETTING_OFFSETS[key], float(value))
        elif value != python.get(key):
            return f"setting {key!r} = {value!r} has no known place in DAQPSettings"
    return buf


class Slots(NamedTuple):
    """K slots' C structs and the arrays their pointers name (kept alive together)."""

    H: np.ndarray  # (K, n n) row-major, diagonal written per call
    f: np.ndarray  # (K, n)
    A: np.ndarray  # (K, m n)
    bupper: np.ndarray  # (K, n + m)
    blower: np.ndarray  # (K, n + m)
    sense: np.ndarray  # (K, n + m) int32
    x: np.ndarray  # (K, n) DAQP's answers
    lam: np.ndarray  # (K, n + m) DAQP's multipliers; the next call's warm start
    problem: np.ndarray  # (K, PROBLEM_BYTES) DAQPProblem structs
    result: np.ndarray  # (K, RESULT_BYTES) DAQPResult structs
    work: np.ndarray  # (K, claim_work_size(n, m)) the claim check's scratch


def _pointers(a: np.ndarray) -> np.ndarray:
    """Each row's address."""
    return np.uint64(a.ctypes.data) + np.arange(a.shape[0], dtype=np.uint64) * np.uint64(
        a.strides[0]
    )


def slots(k: int, n: int, m: int) -> Slots:
    """Structs for K problems of n variables and m equality rows, every pointer set."""
    s = Slots(
        np.zeros((k, n * n)),
        np.zeros((k, n)),
        np.zeros((k, max(m * n, 1))),
        np.zeros((k, n + m)),
        np.zeros((k, n + m)),
        np.zeros((k, n + m), dtype=np.int32),
        np.zeros((k, n)),
        np.zeros((k, n + m)),
        np.zeros((k, PROBLEM_BYTES), dtype=np.uint8),
        np.zeros((k, RESULT_BYTES), dtype=np.uint8),
        np.zeros((k, claim_work_size(n, m))),
    )
    ints = s.problem.view(np.int32)
    ints[:, 0], ints[:, 1], ints[:, 2] = n, n + m, n
    ptr = s.problem.view(np.uint64)
    for j, a in enumerate((s.H, s.f, s.A, s.bupper, s.blower, s.sense)):
        ptr[:, 2 + j] = _pointers(a)
    rptr = s.result.view(np.uint64)
    rptr[:, 0], rptr[:, 1] = _pointers(s.x), _pointers(s.lam)
    return s


if not UNAVAILABLE:
    _QUADPROG = _LIB[0]

    @njit(cache=False)
    def _one(k, data, n, m, s_H, s_f, s_A, s_bu, s_bl, s_sense, s_lam, s_x, s_prob, s_res,
             settings, warm, tol, flag, iters, times, claim, work):  # fmt: skip
        """Slot k: DAQP's arrays from problem k's packed row, the sense (warm or cold),
        the C call, its result and the claim residuals of an answer that succeeded."""
        q = data[k]
        for i in range(n):
            s_H[k, i * n + i] = 2.0 * q[i]
            s_f[k, i] = -2.0 * q[i] * q[n + i]
            s_bl[k, i] = q[2 * n + i]
            s_bu[k, i] = q[3 * n + i]
        for j in range(m):
            s_bl[k, n + j] = q[4 * n + j]
            s_bu[k, n + j] = q[4 * n + j]
        for t in range(m * n):
            s_A[k, t] = q[4 * n + m + t]
        for i in range(n):
            s = 0
            if warm[k] and s_lam[k, i] != 0.0:
                s = ACTIVE + LOWER if s_lam[k, i] < 0.0 else ACTIVE
            s_sense[k, i] = s
        for j in range(m):
            s_sense[k, n + j] = EQUALITY
        _QUADPROG(s_res[k].ctypes, s_prob[k].ctypes, settings.ctypes)
        r = s_res[k]
        flag[k] = r[_EXITFLAG : _EXITFLAG + 4].view(np.int32)[0]
        iters[k] = r[_ITER : _ITER + 4].view(np.int32)[0]
        times[k] = r[_SOLVE_TIME : _SOLVE_TIME + 8].view(np.float64)[0]
        if flag[k] == 1:
            e, bd, sr, stol = claim_residuals_into(q, s_x[k], tol, work[k])
            claim[k, 0] = e
            claim[k, 1] = bd
            claim[k, 2] = sr
            claim[k, 3] = stol

    @njit(parallel=True, cache=False)
    def solve_parallel(data, n, m, s_H, s_f, s_A, s_bu, s_bl, s_sense, s_lam, s_x, s_prob,
                       s_res, settings, warm, tol, flag, iters, times, claim, work):  # fmt: skip
        """Every slot, numba's threads sharing them (``prange``)."""
        for k in prange(data.shape[0]):
            _one(k, data, n, m, s_H, s_f, s_A, s_bu, s_bl, s_sense, s_lam, s_x, s_prob,
                 s_res, settings, warm, tol, flag, iters, times, claim, work)  # fmt: skip

    @njit(cache=False)
    def solve_serial(data, n, m, s_H, s_f, s_A, s_bu, s_bl, s_sense, s_lam, s_x, s_prob,
                     s_res, settings, warm, tol, flag, iters, times, claim, work):  # fmt: skip
        """Every slot, in order, on the calling thread."""
        for k in range(data.shape[0]):
            _one(k, data, n, m, s_H, s_f, s_A, s_bu, s_bl, s_sense, s_lam, s_x, s_prob,
                 s_res, settings, warm, tol, flag, iters, times, claim, work)  # fmt: skip


class Run(NamedTuple):
    """One compiled call's arrays (``run``), in the problems' order."""

    flag: np.ndarray  # (K,) DAQP exit flags
    iterations: np.ndarray  # (K,)
    native: np.ndarray  # (K,) DAQP's own solve time per problem (s)
    claim: np.ndarray  # (K, 4) claim residuals of the answers with flag 1
    x: np.ndarray  # (K, n) DAQP's x (the slots' own array: copy before the next call)
    lam: np.ndarray  # (K, n + m) DAQP's lam (idem)


def run(
    data: np.ndarray,
    n: int,
    m: int,
    s: Slots,
    settings: np.ndarray,
    warm: np.ndarray,
    tol: float,
    threads: int,
) -> Run:
    """Solve the K stacked problems ``data`` (rows ``StepQP.packed``) in the slots ``s``;
    slot k starts from its previous answer's active set where ``warm[k]``. ``threads``:
    1 runs on the calling thread, more on numba's threads (``numba.set_num_threads``)."""
    k = data.shape[0]
    flag = np.zeros(k, dtype=np.int64)
    iters = np.zeros(k, dtype=np.int64)
    times = np.zeros(k)
    claim = np.zeros((k, 4))
    args = (data, n, m, s.H, s.f, s.A, s.bupper, s.blower, s.sense, s.lam, s.x, s.problem,
            s.result, settings, warm, tol, flag, iters, times, claim, s.work)  # fmt: skip
    kernel = solve_serial if threads <= 1 else solve_parallel
    if not kernel.signatures:  # its first call in this process compiles it
        loop = "serial" if kernel is solve_serial else "parallel"
        with compile_notice(f"the daqp batch's {loop} loop over DAQP's C API", cacheable=False):
            _call(kernel, threads, args)
    else:
        _call(kernel, threads, args)
    return Run(flag, iters, times, claim, s.x, s.lam)


def _call(kernel: Any, threads: int, args: tuple) -> None:
    """``kernel(*args)``, on ``threads`` of numba's threads where it is the parallel loop."""
    import numba

    if kernel is solve_serial:
        kernel(*args)
        return
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        kernel(*args)
    finally:
        numba.set_num_threads(before)
