"""``projection-network``: a one-layer dual projection network, compiled and warm-started.

A continuous-time network in the line of Xia & Wang's dual networks, specialised to this
QP's structure (diagonal G, box bounds, few equality rows): m multiplier neurons ``lam``
for ``A u = b`` drive an instantaneous output layer ``u = clip(uhat - W A^T lam, lb, ub)``
with ``W = diag(1/2G)``, and

    lam' = M^-1 (A u - b),     M = A W A^T + delta I.

Equations, schemes and the stability argument: ``solvers.networks.projection_kernel``. By default
it is integrated by pseudo-transient continuation (linearly implicit Euler with a growing
dt; a step that lowers the network's Lyapunov function is cut back to the maximum along it
by an exact line search, or failing that retried smaller), so it reaches the equilibrium
in a handful of steps; ``scheme="euler"`` integrates the same
network by explicit Euler at a fixed dt. Warm start (default): the previous step's
multipliers, re-fitted to its output, and the step size reached. docs/NETWORKS.md has the
measurements. A solve is one compiled call on ``StepQP.packed`` and one state array the
adapter keeps (``projection_kernel.solve_packed``); ``solve_time`` times that call alone,
as CasADi's adapters time their ``evaluate()``.

With rows ``C u <= d`` (``qp.has_inequalities``) the network gains one multiplier neuron
per row, kept >= 0 by a projection: the primal-dual projection network of
``solvers.networks.primal_dual_kernel`` (settings ``pd_scheme``, ``pd_max_steps``), warm-
started from the previous step's (lam, nu). Without rows the original kernel runs, unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any, ClassVar

import numba
import numpy as np

from ..base import clock
from ..batch import CODE, BatchSolutions, decide, has_solution, settle
from ..errors import ProblemError, SettingError
from ..problem import StepQP
from ..registry import register
from ..solution import Solution, Status, deferred_duals
from . import primal_dual_kernel as PD
from . import projection_batch as B
from . import projection_kernel as K
from .base import (
    NetworkSolver,
    Setting,
    boolean,
    choice,
    in_open_interval,
    nonnegative_float,
    positive_float,
    positive_int,
    tiny_problem,
)
from .duals import projection_duals
from .packing import pack

_P_DT, _P_PRIME = K.FIELD["dt"], K.FIELD["prime"]
_S_LAST_DT = K.S_X + K.R_LAST_DT
#: the status code (``solvers.batch.CODE``) of each kernel outcome, as ``_solution`` maps
#: it (a batch maps its outcome array through this table)
_OUTCOME_CODES = np.full(
    max(K.CONVERGED, K.MAX_STEPS, K.DIVERGED, K.BAD_SHAPE, K.INFEASIBLE) + 1, CODE[Status.ERROR]
)
_OUTCOME_CODES[K.CONVERGED] = CODE[Status.OPTIMAL]
_OUTCOME_CODES[K.MAX_STEPS] = CODE[Status.MAX_ITER]
_OUTCOME_CODES[K.INFEASIBLE] = CODE[Status.INFEASIBLE]


class ProjectionNetwork(NetworkSolver):
    """Dual projection network (see module docstring)."""

    name = "projection-network"
    packages = ("numpy", "numba")
    how = (
        "dual projection network (m multiplier neurons, box-projection output layer), "
        "numba kernel, pseudo-transient continuation; "
        "warm start from the previous step's multipliers"
    )

    SETTINGS: ClassVar[dict[str, Setting]] = {
        "scheme": Setting(
            "adaptive",
            choice(*K.SCHEMES),
            "adaptive: pseudo-transient continuation; "
            "linear-implicit: fixed-dt linearly implicit Euler; "
            "euler: explicit Euler",
        ),
        "dt": Setting(
            10.0,
            positive_float,
            "step (adaptive: first step) in units of the network's fastest time constant",
        ),
        "dt_min": Setting(
            1.0,
            in_open_interval(0.0, 2.0),
            "adaptive: smallest step; below 2 every step raises the Lyapunov function",
        ),
        "dt_max": Setting(
            1e9,
            positive_float,
            "adaptive: largest step (large: a bound whose weight 1/2G is tiny "
            "needs the multipliers to travel far; the Lyapunov check, not this cap, "
            "guards the step)",
        ),
        "grow": Setting(4.0, positive_float, "adaptive: step multiplier after every accepted step"),
        "shrink": Setting(
            0.25, in_open_interval(0.0, 1.0), "adaptive: step multiplier after a rejected step"
        ),
        "line_search": Setting(
            True,
            boolean,
            "adaptive: cut a step that lowers the Lyapunov function back to the maximum "
            "along it (exact: the dual is piecewise quadratic along a line) instead of "
            "retrying it with a smaller dt",
        ),
        "max_steps": Setting(500, positive_int, "cap on evaluated steps (rejected ones included)"),
        "warm_prime": Setting(
            True, boolean, "warm start: re-fit the multipliers to the previous output (see kernel)"
        ),
        "warm_dt": Setting(True, boolean, "warm start (adaptive): resume at the step size reached"),
        "delta_rel": Setting(
            1e-12,
            nonnegative_float,
            "regularisation of M relative to its mean diagonal (rank-deficient A)",
        ),
        "pd_scheme": Setting(
            "accelerated",
            choice(*PD.SCHEMES),
            "with rows C u <= d: accelerated (momentum with restart) or euler (projected "
            "dual ascent) integration of the primal-dual network",
        ),
        "batch_threads_min": Setting(
            64,
            positive_int,
            "solve_batch: batches of at least this many problems run on numba's threads, "
            "smaller ones on the calling thread",
        ),
        "pd_max_steps": Setting(
            50_000, positive_int, "with rows C u <= d: cap on the primal-dual network's steps"
        ),
    }

    def _validate(self) -> None:
        c = self.cfg
        if c["scheme"] == "adaptive" and not c["dt_min"] <= c["dt"] <= c["dt_max"]:
            raise SettingError(
                self.name,
                "dt",
                c["dt"],
                f"within [dt_min, dt_max] = [{c['dt_min']}, {c['dt_max']}] for scheme 'adaptive'",
            )
        if c["scheme"] == "adaptive" and c["grow"] < 1.0:
            raise SettingError(self.name, "grow", c["grow"], ">= 1")
        if c["scheme"] == "euler" and not c["dt"] < 2.0:
            raise SettingError(
                self.name,
                "dt",
                c["dt"],
                "< 2 for scheme 'euler' (the explicit step is unstable beyond)",
            )
        self._scheme = K.SCHEMES[c["scheme"]]
        self._packed_version = -1  # packed on the first solve (_pack)
        self._u = np.empty(0)
        self._compiled: set[str] = set()

    def _pack(self) -> np.ndarray:
        """The kernel's settings packed (``packing.pack``), again only after ``cfg`` changed; the
        single solve copies them into its state array, the batch takes dt and prime apart."""
        c = self.cfg
        if self._packed_version != c.version:
            self._packed = pack(
                K.Settings(
                    scheme=self._scheme,
                    dt=c["dt"],
                    dt_min=c["dt_min"],
                    dt_max=c["dt_max"],
                    grow=c["grow"],
                    shrink=c["shrink"],
                    max_steps=c["max_steps"],
                    delta_rel=c["delta_rel"],
                    tol_primal=self.tol,
                    tol_u=self.tol,
                    blowup=c["blowup"],
                    prime=False,
                    line_search=c["line_search"],
                )
            )
            self._packed_version = c.version
        return self._packed

    def _reset(self) -> None:
        self._warm = False  # the state holds a settled step to warm-start from
        self._dt_next = 0.0
        self._state_key: tuple[int, int, int] | None = None  # (n, m, cfg version)
        self._y: np.ndarray | None = None  # (lam, nu) of the primal-dual network
        self._y_shape: tuple[int, int, int] | None = None
        # solve_batch's per-slot warm start: ((K, n, m), lam, u, next dt, settled)
        self._batch: tuple[tuple[int, int, int], Any, Any, Any, Any] | None = None

    @classmethod
    def _compile(cls) -> None:
        qp = tiny_problem()
        settings = K.Settings(
            scheme=K.ADAPTIVE,
            dt=10.0,
            dt_min=1.0,
            dt_max=1e3,
            grow=4.0,
            shrink=0.25,
            max_steps=50,
            delta_rel=1e-12,
            tol_primal=1e-9,
            tol_u=1e-9,
            blowup=1e12,
            prime=True,
            line_search=True,
        )
        state = np.zeros(K.state_size(qp.n, qp.m))
        state[: len(K.FIELD)] = pack(settings)
        state[K.S_N], state[K.S_M], state[K.S_COLD] = qp.n, qp.m, 1.0
        K.solve_packed(qp.packed, state)

    def _state_for(self, n: int, m: int) -> np.ndarray:
        """The kernel's state array (``projection_kernel.solve_packed``) for this shape and
        these settings, made anew (and the warm start dropped) when either changed; views
        of its lam, u and residual slots kept beside it."""
        key = (n, m, self.cfg.version)
        if self._state_key != key:
            st = np.zeros(K.state_size(n, m))
            st[: len(K.FIELD)] = self._pack()
            st[K.S_N], st[K.S_M] = n, m
            self._state = st
            lay, x = K.layout(n, m), st[K.S_X :]
            self._lam_v = x[lay.lam : lay.lam + m]
            self._u_v = x[lay.u : lay.u + n]
            self._res_v = x[: K.N_RES]
            self._state_key = key
            self._warm = False
        return self._state

    @staticmethod
    def _compile_pd() -> None:
        qp = tiny_problem()
        R = np.vstack([qp.A, [[1.0, 0.0]]])
        R.setflags(write=False)
        e = np.array([qp.b[0], 0.1])
        w = 0.5 / qp.G
        settings = PD.Settings(
            scheme=PD.ACCELERATED, step=0.5, max_steps=5, tol_primal=1e-9, tol_u=1e-9, blowup=1e12
        )
        for scheme in PD.SCHEMES.values():
            PD.integrate(
                np.zeros(2),
                np.empty(2),
                qp.uhat,
                w,
                R,
                e,
                qp.lb,
                qp.ub,
                np.ones(2),
                1,
                settings._replace(scheme=scheme),
                np.zeros(PD.N_RES),
            )

    def _solve_rows(self, qp: StepQP) -> Solution:
        """The primal-dual projection network on a problem with rows (module docstring)."""
        assert qp.C is not None and qp.d is not None
        c = self.cfg
        t0 = clock()
        m, p = qp.m, qp.p
        shape = (qp.n, m, p)
        if c["warm_start"] and self._y is not None and self._y_shape == shape:
            y = self._y
        else:
            y = np.zeros(m + p)
        R = np.vstack([qp.A, qp.C])
        e = np.concatenate([qp.b, qp.d])
        w = 0.5 / qp.G
        M = (R * w) @ R.T
        diag = np.diag(M).copy()
        diag += c["delta_rel"] * max(float(diag.mean()), 1e-300) + 1e-300
        dinv = 1.0 / diag
        Ms = M * np.sqrt(dinv)[:, None] * np.sqrt(dinv)[None, :]
        lmax = float(np.linalg.eigvalsh(Ms)[-1]) if Ms.size else 1.0
        settings = PD.Settings(
            scheme=PD.SCHEMES[c["pd_scheme"]],
            step=1.0 / max(lmax, 1e-12),
            max_steps=c["pd_max_steps"],
            tol_primal=self.tol,
            tol_u=self.tol,
            blowup=c["blowup"],
        )
        if self._u.shape[0] != qp.n:
            self._u = np.empty(qp.n)
        res = np.zeros(PD.N_RES)
        outcome, steps = PD.integrate(
            y, self._u, qp.uhat, w, R, e, qp.lb, qp.ub, dinv, m, settings, res
        )
        solve_time = clock() - t0
        info = self._first_info(
            {
                "residual": {
                    "primal": float(res[PD.R_PRIMAL]),
                    "predicted_du": float(res[PD.R_PREDICTED]),
                },
                "restarts": int(res[PD.R_RESTARTS]),
                "scheme": f"primal-dual {c['pd_scheme']}",
            }
        )
        if outcome == PD.CONVERGED:
            self._y, self._y_shape = y, shape
            info["multipliers"] = {"lam": y[:m].tolist(), "nu": y[m:].tolist()}
            return Solution(
                Status.OPTIMAL,
                u=self._u,
                iterations=steps,
                solve_time=solve_time,
                info=info,
                duals=projection_duals(qp, y),
            )
        self._y = self._y_shape = None  # never warm-start from a failed run
        if outcome == PD.MAX_STEPS:
            info["reason"] = f"not settled within pd_max_steps={c['pd_max_steps']}"
            return Solution(Status.MAX_ITER, iterations=steps, solve_time=solve_time, info=info)
        info["reason"] = "diverged (multipliers beyond blowup: the problem may be infeasible)"
        return Solution(Status.ERROR, iterations=steps, solve_time=solve_time, info=info)

    def _solve(self, qp: StepQP) -> Solution:
        if qp.has_inequalities:
            if "pd" not in self._compiled:
                self._compile_pd()
                self._compiled.add("pd")
            return self._solve_rows(qp)
        c = self.cfg
        st = self._state_for(qp.n, qp.m)
        warm = self._warm and c["warm_start"]
        st[_P_PRIME] = warm and c["warm_prime"]
        # warm, the continuation resumes at the step size it had reached
        st[_P_DT] = (
            self._dt_next if warm and c["scheme"] == "adaptive" and c["warm_dt"] else c["dt"]
        )
        st[K.S_COLD] = not warm
        # Timed: the compiled call alone, as CasADi's evaluate() is (the Python above is
        # the adapter's, measured apart by ``bench overhead``); nothing is set up per
        # problem, so all of it is solve time.
        t0 = clock()
        outcome, steps = K.solve_packed(qp.packed, st)
        solve_time = clock() - t0
        self._warm = outcome == K.CONVERGED  # never warm-start from a failed run
        if self._warm:
            self._dt_next = float(st[_S_LAST_DT])
        return self._solution(
            qp, outcome, steps, self._res_v, self._lam_v, self._u_v, solve_time, None
        )

    def _solution(
        self,
        qp: StepQP,
        outcome: int,
        steps: int,
        res: Any,
        lam: Any,
        u: np.ndarray,
        solve_time: float,
        batch: dict[str, Any] | None,
        cfg: dict[str, Any] | None = None,
    ) -> Solution:
        """The ``Solution`` of one kernel run on ``qp``: outcome code, evaluated steps, its
        ``res`` slots (an array or list of N_RES floats), final multipliers (m,) (the duals
        are built from them) and output (n,); ``batch`` (``solve_batch``'s record) joins
        its info; ``cfg``: the settings it ran with (default: the current ones)."""
        c = self.cfg if cfg is None else cfg
        r = res if isinstance(res, list) else res.tolist()  # floats in one call
        info = {
            "network_time": r[K.R_TIME],
            "residual": {"primal": r[K.R_PRIMAL], "predicted_du": r[K.R_PREDICTED]},
            "rejected_steps": int(r[K.R_REJECTED]),
            "cut_steps": int(r[K.R_CUTS]),
            "scheme": c["scheme"],
        }
        if self._first:
            self._first_info(info)
        if batch is not None:
            info["batch"] = batch
        if outcome == K.CONVERGED:
            info["multipliers"] = lam if isinstance(lam, list) else lam.tolist()
            return Solution(
                Status.OPTIMAL,
                u=u,
                iterations=steps,
                solve_time=solve_time,
                info=info,
                # built when read: converting them costs more than this solve did
                duals=deferred_duals(
                    partial(projection_duals, qp, info["multipliers"]), qp.n, qp.m, qp.p
                ),
            )
        if outcome == K.MAX_STEPS:
            info["reason"] = f"not settled within max_steps={c['max_steps']}"
            return Solution(Status.MAX_ITER, iterations=steps, solve_time=solve_time, info=info)
        if outcome == K.INFEASIBLE:
            info["reason"] = (
                "infeasible: the multipliers certify max |A u - b| >= "
                f"{r[K.R_CERT]:.3g} for every u within the bounds (Farkas)"
            )
            return Solution(Status.INFEASIBLE, iterations=steps, solve_time=solve_time, info=info)
        if outcome == K.BAD_SHAPE:  # a bug of this adapter's, never a property of the problem
            info["reason"] = f"kernel state not made for n = {qp.n}, m = {qp.m}"
            return Solution(Status.ERROR, iterations=steps, solve_time=solve_time, info=info)
        info["reason"] = (
            "diverged (non-finite or exploding multipliers; the problem may be infeasible)"
        )
        return Solution(Status.ERROR, iterations=steps, solve_time=solve_time, info=info)

    def solve_batch(self, qps: Sequence[StepQP]) -> BatchSolutions:
        """K same-shape problems without rows in one compiled call, parallel across them
        (``projection_batch``); anything else goes through ``Solver.solve_batch``'s loop.

        Warm start per slot: with ``warm_start``, problem k starts from where problem k of
        the previous ``solve_batch`` call settled (its multipliers, output and step size,
        exactly as ``solve`` carries them from one step to the next) when that call had
        the same K, n and m; so K episodes advanced in lockstep each warm-start from their
        own previous step. A slot that did not settle starts cold. ``solve``'s own warm
        start is neither used nor changed.

        Returns
        -------
        BatchSolutions
            The answers as arrays (``u`` (K, n) with NaN rows where there is no solution,
            ``status``, ``ok``, ``iterations``, ``solve_time``), the claim decision of
            ``Solver.solve`` taken on them from the residuals the parallel loop computed
            (``solvers.batch.decide``); item i's ``Solution`` is built when first read,
            as ``solve`` would have built it. Each ``solve_time`` is the batch's time
            (stacking the arrays and the compiled call) over K, the whole in each
            Solution's ``info["batch"]``.
        """
        qps = list(qps)
        for qp in qps:
            if not isinstance(qp, StepQP):
                raise TypeError(
                    f"{self.name}.solve_batch: expected StepQPs, got {type(qp).__name__}"
                )
        if not qps or not B.same_shape(qps):
            return super().solve_batch(qps)
        return self._batch_solutions(qps, self._run_batch(qps))

    def _batch_solutions(self, qps: list[StepQP], run: B.BatchRun) -> BatchSolutions:
        """``run``'s answers to ``qps`` as a ``BatchSolutions``: statuses decided on the
        arrays, item i built by ``_solution`` (then ``settle``) when first read, from
        copies of the arrays (the run's ``lam`` / ``u`` are the next call's warm start)."""
        k = len(qps)
        share = run.time / k
        batch = {"size": k, "time": run.time, "threads": run.threads}
        outcome, steps = run.outcome.copy(), run.steps.copy()
        res, claim, lam, u = run.res.copy(), run.claim.copy(), run.lam.copy(), run.u.copy()
        # the statuses _solution gives each outcome; a non-finite vector is no solution
        # (as Solution makes it): error
        codes = _OUTCOME_CODES[outcome]
        codes[(outcome == K.CONVERGED) & ~np.isfinite(u).all(axis=1)] = CODE[Status.ERROR]
        tol, limit = self.tolerance, self.time_limit
        codes = decide(codes, claim, tol, share, limit)
        u[~has_solution(codes)] = np.nan
        cfg = dict(self.cfg)  # an item built later reads the settings of this call

        lists: list[list[Any]] = []  # the arrays as Python lists, made on the first read

        def make(i: int) -> Solution:
            if not lists:  # one tolist per array: a numpy scalar or row per field costs more
                lists.extend(a.tolist() for a in (outcome, steps, res, lam, codes))
            o_l, st_l, res_l, lam_l, code_l = lists
            sol = self._solution(
                qps[i], o_l[i], st_l[i], res_l[i], lam_l[i], u[i], share, batch, cfg
            )
            return settle(sol, code_l[i], claim[i], tol, limit)

        out = BatchSolutions(codes, u, steps, np.full(k, share), make)
        if self._first:
            out[0]  # built now: the solver's first answer carries the compile time
        return out

    def run_batch(self, qps: Sequence[StepQP]) -> B.BatchRun:
        """The compiled part of ``solve_batch`` alone: the problems stacked and integrated
        in one call, arrays out (no ``Solution`` objects, no claim decision; the claim
        residuals computed), the per-slot warm start kept as ``solve_batch`` keeps it.

        Parameters
        ----------
        qps : sequence of StepQP
            K problems of one shape without rows (``projection_batch.same_shape``).

        Returns
        -------
        projection_batch.BatchRun

        Raises
        ------
        ValueError
            If the problems differ in shape or have rows ``C u <= d``.
        """
        if not qps or not B.same_shape(qps):
            raise ProblemError(
                f"{self.name}.run_batch",
                "needs one or more problems of one shape without rows C u <= d "
                "(solve_batch takes any)",
            )
        return self._run_batch(qps)

    def _run_batch(self, qps: Sequence[StepQP]) -> B.BatchRun:
        """``run_batch`` on problems already checked (``solve_batch`` checks them once)."""
        if "batch" not in self._compiled:
            from ..kernel_cache import compile_notice

            with compile_notice(f"{self.name}'s batched kernels"):
                self._compile_batch()
            self._compiled.add("batch")
        c = self.cfg
        t0 = clock()
        P = B.stack(qps)
        k, (n, m) = len(qps), (qps[0].n, qps[0].m)
        st = self._batch
        if c["warm_start"] and st is not None and st[0] == (k, n, m):
            _, lam, u, dt_next, ok = st
            lam[~ok] = 0.0
            prime = ok & c["warm_prime"]
            if c["scheme"] == "adaptive" and c["warm_dt"]:
                dt0 = np.where(ok, dt_next, c["dt"])
            else:
                dt0 = np.full(k, c["dt"])
        else:
            lam, u = np.zeros((k, m)), np.empty((k, n))
            prime, dt0 = np.zeros(k, dtype=np.bool_), np.full(k, c["dt"])
        res = np.zeros((k, K.N_RES))
        claim = np.zeros((k, B.N_CLAIM))
        outcome = np.empty(k, dtype=np.int64)
        steps = np.empty(k, dtype=np.int64)
        kernel = B.integrate_batch if k >= c["batch_threads_min"] else B.integrate_batch_serial
        kernel(lam, u, *P, self._pack(), dt0, prime, self.tolerance, res, claim, outcome, steps)
        batch_time = clock() - t0
        ok = outcome == K.CONVERGED
        self._batch = ((k, n, m), lam, u, res[:, K.R_LAST_DT].copy(), ok)
        threads = numba.get_num_threads() if kernel is B.integrate_batch else 1
        return B.BatchRun(lam, u, res, claim, outcome, steps, batch_time, threads)

    def _compile_batch(self) -> None:
        """Compile (or load from numba's cache) the batched kernel for this solver's
        settings, on a batch of two tiny problems."""
        qp = tiny_problem()
        P = B.stack([qp, qp])
        for kernel in (B.integrate_batch, B.integrate_batch_serial):
            kernel(
                np.zeros((2, qp.m)),
                np.empty((2, qp.n)),
                *P,
                self._pack(),
                np.full(2, 10.0),
                np.zeros(2, dtype=np.bool_),
                1e-6,
                np.zeros((2, K.N_RES)),
                np.zeros((2, B.N_CLAIM)),
                np.empty(2, dtype=np.int64),
                np.empty(2, dtype=np.int64),
            )


register(ProjectionNetwork)
