"""The projection network on a batch of same-shape problems: one compiled call, parallel
across the problems (numba ``prange``), each problem integrated by the very kernel a single
``solve`` runs (``projection_kernel.integrate``) and its answer claim-checked by the very
function ``Solver.solve`` uses (``solvers.claims.claim_residuals``), inside the same loop.

The problems arrive packed as stacked arrays (``stack``): K problems with n variables and
m equality rows give G, uhat, lb, ub of shape (K, n), A of shape (K, m, n) and b of shape
(K, m). Numba's threads (``numba.get_num_threads()``, by default one per core) share the
K problems; each problem's arithmetic is the single kernel's, so a batch answer equals the
single solve's from the same start.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..claims import claim_residuals
from ..problem import StepQP, packed_slices
from . import projection_kernel as K

#: claim[] columns written by ``integrate_batch`` (``claim_residuals``' four results)
N_CLAIM = 4


class Stacked(NamedTuple):
    """K same-shape problems as stacked float64 arrays (see module docstring)."""

    G: np.ndarray
    uhat: np.ndarray
    A: np.ndarray
    b: np.ndarray
    lb: np.ndarray
    ub: np.ndarray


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
    # A's shape is (m, n) (StepQP checks the rest against it); attributes, not the n / m
    # / p properties: 0.1 us a problem instead of 0.4
    shape = qps[0].A.shape
    return all(qp.A.shape == shape and (qp.C is None or not qp.C.shape[0]) for qp in qps)


def stack(qps: Sequence[StepQP]) -> Stacked:
    """The problems' arrays stacked along a new first axis (shapes in the module
    docstring, each C-contiguous); the problems must pass ``same_shape``."""
    # one copy per problem of its packed vector, then one copy per field of a column
    # block: measured at K = 4096, n = 7 about 0.2 us a problem, against 0.9 us for
    # np.array over each field's K arrays and 3 us for np.empty and a loop of assignments
    k, (n, m) = len(qps), (qps[0].n, qps[0].m)
    P = np.array([qp.packed for qp in qps])
    f = {name: np.ascontiguousarray(P[:, sl]) for name, sl in packed_slices(n, m).items()}
    return Stacked(f["G"], f["uhat"], f["A"].reshape(k, m, n), f["b"], f["lb"], f["ub"])


@njit(cache=True)
def _one(k, lam, u, G, uhat, A, b, lb, ub, packed, dt0, prime, tol, res, claim, outcome, steps):
    """Problem k of ``integrate_batch`` (its parameters there)."""  # pragma: no cover
    s = K.settings_of(packed, dt0[k], prime[k])
    o, st = K.integrate(lam[k], u[k], G[k], uhat[k], A[k], b[k], lb[k], ub[k], s, res[k])
    outcome[k] = o
    steps[k] = st
    if o == K.CONVERGED:
        e, bd, sr, stol = claim_residuals(G[k], uhat[k], A[k], b[k], lb[k], ub[k], u[k], tol)
        claim[k, 0] = e
        claim[k, 1] = bd
        claim[k, 2] = sr
        claim[k, 3] = stol


@njit(parallel=True, cache=True)
def integrate_batch(
    lam, u, G, uhat, A, b, lb, ub, packed, dt0, prime, tol, res, claim, outcome, steps
):  # pragma: no cover - compiled
    """Integrate K networks, problem k from ``lam[k]`` (updated in place), in parallel.

    Parameters
    ----------
    lam : float64 array (K, m)
        The multipliers; each row the final state of its problem on return.
    u : float64 array (K, n)
        Receives each problem's output (holds the previous output where ``prime[k]``).
    G, uhat, lb, ub : float64 arrays (K, n); A : (K, m, n); b : (K, m)
        The stacked problems.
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
    for k in prange(G.shape[0]):
        _one(k, lam, u, G, uhat, A, b, lb, ub, packed, dt0, prime, tol, res, claim, outcome, steps)


@njit(cache=True)
def integrate_batch_serial(
    lam, u, G, uhat, A, b, lb, ub, packed, dt0, prime, tol, res, claim, outcome, steps
):  # pragma: no cover - compiled
    """``integrate_batch`` on the calling thread (small batches, where waking numba's
    threads costs more than it saves: milliseconds on a loaded machine)."""
    for k in range(G.shape[0]):
        _one(k, lam, u, G, uhat, A, b, lb, ub, packed, dt0, prime, tol, res, claim, outcome, steps)
