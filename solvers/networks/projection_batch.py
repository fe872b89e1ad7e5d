"""The projection network on a batch of same-shape problems: one compiled call, parallel
across the problems (numba ``prange``), each problem integrated by the very kernel a single
``solve`` runs (``projection_kernel.integrate``) and its answer claim-checked by the very
function ``Solver.solve`` uses (``solvers.claims.claim_residuals_into``), inside the same loop.

The problems arrive stacked (``stack``): K problems with n variables and m equality rows
give one (K, packed_size(n, m)) array whose row k is problem k's ``StepQP.packed``.
Numba's threads (``numba.get_num_threads()``, by default one per core) share the K
problems; each problem's arithmetic is the single kernel's, so a batch answer equals the
single solve's from the same start.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..claims import claim_residuals_into, claim_work_size
from ..problem import StepQP
from . import projection_kernel as K

#: claim[] columns written by ``integrate_batch`` (``claim_residuals``' four results)
N_CLAIM = 4


class Stacked(NamedTuple):
    """K same-shape problems stacked (see module docstring)."""

    data: np.ndarray  # (K, packed_size(n, m)): row k is problem k's ``StepQP.packed``


class BatchRun(NamedTuple):
    """What one batched call left (``ProjectionNetwork.run_batch``); arrays as in
    ``integrate_batch``, in the problems' order."""

    lam: np.ndarray  # (K, m) final multipliers
    u: np.ndarray  # (K, n) outputs (meaningful where outcome is CONVERGED)
    res: np.ndarray  # (K, N_RES) the kernel's residual slots
    claim: np.ndarray  # (K, N_CLAIM) claim residuals of the converged outputs
    outcome: np.ndarray  # (K,) projection_kernel outcome codes
    steps: np.ndarray  # (K,) evaluated steps
    time: float  # seconds: stacking and the compiled call
    threads: int  # numba threads the call ran on (1: the calling thread)


def same_shape(qps: Sequence[StepQP]) -> bool:
    """True if every problem has the first one's n and m and none has rows ``C u <= d``
    (the batched kernel's case)."""
    n, m = qps[0].n, qps[0].m
    return all(qp.n == n and qp.m == m and not qp.has_inequalities for qp in qps)


def stack(qps: Sequence[StepQP]) -> Stacked:
    """The problems' ``StepQP.packed`` arrays stacked into rows (module docstring); the
    problems must pass ``same_shape``."""
    # np.array over a list of same-length arrays: one copy, a third of np.stack's time
    return Stacked(np.array([qp.packed for qp in qps]))


@njit(cache=True)
def _one(k, lam, u, data, packed, dt0, prime, tol, res, claim, outcome, steps, X):
    """Problem k of ``integrate_batch`` (its parameters there; ``X`` (K, W) the problems'
    state rows: ``projection_kernel.layout(n, m).size`` slots of the network, then
    ``claims.claim_work_size(n, m)`` of the claim check's scratch)."""  # pragma: no cover
    n, m = u.shape[1], lam.shape[1]
    L = K.layout(n, m)  # here, not passed in: a parfor cannot take a NamedTuple through
    x = X[k]
    for j in range(m):
        x[L.lam + j] = lam[k, j]
    for i in range(n):
        x[L.u + i] = u[k, i]
    q = data[k]
    o, st = K.integrate(q, x, L, K.settings_of(packed, dt0[k], prime[k]))
    for j in range(m):
        lam[k, j] = x[L.lam + j]
    for i in range(n):
        u[k, i] = x[L.u + i]
    for j in range(K.N_RES):
        res[k, j] = x[j]
    outcome[k] = o
    steps[k] = st
    if o == K.CONVERGED:
        # the claim check's scratch: the state row's tail, past the network's own slots
        e, bd, sr, stol = claim_residuals_into(q, u[k], tol, x[L.size :])
        claim[k, 0] = e
        claim[k, 1] = bd
        claim[k, 2] = sr
        claim[k, 3] = stol


@njit(parallel=True, cache=True)
def integrate_batch(
    lam, u, data, packed, dt0, prime, tol, res, claim, outcome, steps
):  # pragma: no cover - compiled
    """Integrate K networks, problem k from ``lam[k]`` (updated in place), in parallel.

    Parameters
    ----------
    lam : float64 array (K, m)
        The multipliers; each row the final state of its problem on return.
    u : float64 array (K, n)
        Receives each problem's output (holds the previous output where ``prime[k]``).
    data : float64 array (K, packed_size(n, m))
        The stacked problems (``stack``).
    packed : float64 array
        The kernel settings packed by ``packing.pack`` (dt and prime taken from below).
    dt0 : float64 array (K,)
        Each problem's first step size.
    prime : bool array (K,)
        Each problem's warm-start re-fit (``projection_kernel``'s ``prime``).
    tol : float
        The profile's tolerance, for the claim check.
    res : float64 array (K, N_RES)
        Receives each problem's ``projection_kernel.R_*`` slots.
    claim : float64 array (K, N_CLAIM)
        Receives ``claim_residuals`` of each converged problem's output (equality, bound,
        stationarity, stationarity tolerance); untouched where it did not converge.
    outcome, steps : int64 arrays (K,)
        Receive each problem's outcome code and evaluated steps.
    """
    # the state rows (the network's slots, then the claim check's scratch): one allocation
    n, m = u.shape[1], lam.shape[1]
    X = np.empty((data.shape[0], K.layout(n, m).size + claim_work_size(n, m)))
    for k in prange(data.shape[0]):
        _one(k, lam, u, data, packed, dt0, prime, tol, res, claim, outcome, steps, X)


@njit(cache=True)
def integrate_batch_serial(
    lam, u, data, packed, dt0, prime, tol, res, claim, outcome, steps
):  # pragma: no cover - compiled
    """``integrate_batch`` on the calling thread (small batches, where waking numba's
    threads costs more than it saves: milliseconds on a loaded machine)."""
    n, m = u.shape[1], lam.shape[1]
    X = np.empty((data.shape[0], K.layout(n, m).size + claim_work_size(n, m)))
    for k in range(data.shape[0]):
        _one(k, lam, u, data, packed, dt0, prime, tol, res, claim, outcome, steps, X)
