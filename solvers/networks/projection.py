"""``projection-network``: a one-layer dual projection network, compiled and warm-started.

A continuous-time network in the line of Xia & Wang's dual networks, specialised to this
QP's structure (diagonal G, box bounds, few equality rows): m multiplier neurons ``lam``
for ``A u = b`` drive an instantaneous output layer ``u = clip(uhat - W A^T lam, lb, ub)``
with ``W = diag(1/2G)``, and

    lam' = M^-1 (A u - b),     M = A W A^T + delta I.

Equations, schemes and the stability argument: ``solvers.networks.projection_kernel``. By default
it is integrated by pseudo-transient continuation (linearly implicit Euler with a growing
dt; a step that lowers the network's Lyapunov function is rejected and retried smaller),
so it reaches the equilibrium in a handful of steps; ``scheme="euler"`` integrates the same
network by explicit Euler at a fixed dt. Warm start (default): the previous step's
multipliers, re-fitted to its output, and the step size reached. docs/NETWORKS.md has the
measurements.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..base import clock
from ..problem import StepQP
from ..registry import register
from ..solution import Solution, Status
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
    }

    def _validate(self) -> None:
        c = self.cfg
        if c["scheme"] == "adaptive" and not c["dt_min"] <= c["dt"] <= c["dt_max"]:
            raise ValueError(
                f"{self.name}: settings need dt_min <= dt <= dt_max, got "
                f"dt_min={c['dt_min']}, dt={c['dt']}, dt_max={c['dt_max']}"
            )
        if c["scheme"] == "adaptive" and c["grow"] < 1.0:
            raise ValueError(f"{self.name}: setting 'grow' must be >= 1, got {c['grow']}")
        if c["scheme"] == "euler" and not c["dt"] < 2.0:
            raise ValueError(
                f"{self.name}: setting 'dt' must be < 2 for scheme 'euler' "
                f"(the explicit step is unstable beyond), got {c['dt']}"
            )
        self._scheme = K.SCHEMES[c["scheme"]]
        self._res = np.zeros(K.N_RES)
        self._u = np.empty(0)

    def _reset(self) -> None:
        self._lam: np.ndarray | None = None
        self._dt_next = 0.0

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
        )
        K.integrate(
            np.zeros(qp.m),
            np.empty(qp.n),
            qp.G,
            qp.uhat,
            qp.A,
            qp.b,
            qp.lb,
            qp.ub,
            settings,
            np.zeros(K.N_RES),
        )

    def _solve(self, qp: StepQP) -> Solution:
        c = self.cfg
        t0 = clock()
        lam = self._lam
        dt0 = c["dt"]
        prime = False
        if lam is None or not c["warm_start"] or lam.shape[0] != qp.m or self._u.shape[0] != qp.n:
            lam = np.zeros(qp.m)
        else:
            prime = c["warm_prime"]
            if c["scheme"] == "adaptive" and c["warm_dt"]:
                dt0 = self._dt_next  # the continuation resumes at the step size it had reached
        if self._u.shape[0] != qp.n:
            self._u = np.empty(qp.n)
        settings = K.Settings(
            scheme=self._scheme,
            dt=dt0,
            dt_min=c["dt_min"],
            dt_max=c["dt_max"],
            grow=c["grow"],
            shrink=c["shrink"],
            max_steps=c["max_steps"],
            delta_rel=c["delta_rel"],
            tol_primal=self.tol,
            tol_u=self.tol,
            blowup=c["blowup"],
            prime=prime,
        )
        outcome, steps = K.integrate(
            lam, self._u, qp.G, qp.uhat, qp.A, qp.b, qp.lb, qp.ub, settings, self._res
        )
        solve_time = clock() - t0  # nothing is set up per problem: all of it is solve time
        res = self._res
        info = self._first_info(
            {
                "network_time": float(res[K.R_TIME]),
                "residual": {
                    "primal": float(res[K.R_PRIMAL]),
                    "predicted_du": float(res[K.R_PREDICTED]),
                },
                "rejected_steps": int(res[K.R_REJECTED]),
                "scheme": c["scheme"],
            }
        )
        if outcome == K.CONVERGED:
            self._lam = lam
            self._dt_next = float(res[K.R_LAST_DT])
            info["multipliers"] = lam.tolist()
            return Solution(
                Status.OPTIMAL, u=self._u, iterations=steps, solve_time=solve_time, info=info
            )
        self._lam = None  # never warm-start from a failed run
        if outcome == K.MAX_STEPS:
            info["reason"] = f"not settled within max_steps={c['max_steps']}"
            return Solution(Status.MAX_ITER, iterations=steps, solve_time=solve_time, info=info)
        info["reason"] = (
            "diverged (non-finite or exploding multipliers; the problem may be infeasible)"
        )
        return Solution(Status.ERROR, iterations=steps, solve_time=solve_time, info=info)


register(ProjectionNetwork)
