"""``lagrangian``: the paper's network, Platt & Barr's basic differential multiplier method.

Eqs (7)-(10) of the paper (Eq (8) read as ``z_j' = -2 gamma_j z_j``, see NOTES.md), with
``L = f + beta.g + gamma.(h + z^2)``; u and z descend L, the multipliers ascend it:

    u'      = -2G(u - uhat) - A^T beta - sum_j gamma_j grad h_j      (7)
    z_j'    = -2 gamma_j z_j                                          (8)
    beta'   = k_beta (A u - b)                                        (9)
    gamma_j'= k_gamma (h_j(u) + z_j^2)                                (10)

``h`` holds one row per finite bound, in the paper's order (``u_i - ub_i``, then
``lb_i - u_i``, for each i), then one row per general inequality ``C_k u - d_k`` of the
problem (the paper's own device for h(u) <= 0: a multiplier neuron and a slack neuron per
row); the gains k are 1 in the paper. Integrated in time by a
compiled kernel (``solvers.networks.multiplier_kernel``): explicit Euler by default, or symplectic
Euler or RK4. ``lagrangian-mdmm`` (``solvers.networks.lagrangian_mdmm``) adds Platt & Barr's
penalty.

Initial state: ``u(0) = clip(uhat, lb, ub)`` (or 0), multipliers 0. A slack starting at 0
would stay 0 forever (z' is proportional to z), pinning its bound active, so z(0) = 0 is
refused; by default (``z0 = "auto"``) ``z_j(0) = max(sqrt(-h_j(u(0))), z_min)``, which
starts every slack constraint satisfied where it can be. A warm start (the default) takes
the previous step's settled state, with ``|z_j|`` raised to at least ``z_min``.

Stopping rule, from the network's own state only (``multiplier_kernel.residuals``, every
``check_every`` steps): the equality residual mapped into units of u, ``|h + z^2|``,
``|dL/du| / 2G``, complementarity ``min(|gamma| / 2G, z^2)`` and wrong-signed bound
multipliers, all below ``tol`` (``tol_factor`` = 0.1 of the profile's tolerance, because a
residual of r left an error in u of up to about 5 r on 200 random problems). Settled:
``optimal``; the step cap: ``max_iter`` (residuals in info); a non-finite or exploding
state: ``error``. ``info["network_time"]`` = steps x dt, the settling time an analog
circuit with unit time constants would need.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from ..base import clock
from ..errors import SettingCheckError
from ..problem import StepQP
from ..registry import register
from ..solution import Solution, Status
from . import multiplier_kernel as K
from .base import (
    NetworkSolver,
    Setting,
    choice,
    positive_float,
    positive_int,
    tiny_problem,
)
from .duals import multiplier_duals
from .packing import pack


def _z0(v: Any) -> Any:
    if v == "auto":
        return "auto"
    x = float(v)
    if not math.isfinite(x) or x == 0.0:
        raise SettingCheckError(
            "'auto' or a finite non-zero number (z = 0 is a fixed point of z' = -2 gamma z)"
        )
    return x


def general_rows(qp: StepQP) -> tuple[np.ndarray, np.ndarray]:
    """The rows ``C u <= d`` as read-only float arrays ((p, n), (p,)); (0, n) and (0,)
    without rows (read-only like StepQP's, so that the kernel has one signature)."""
    if qp.C is None or qp.d is None:
        C, d = np.zeros((0, qp.n)), np.zeros(0)
        C.setflags(write=False)
        d.setflags(write=False)
        return C, d
    return qp.C, qp.d


def bound_rows(qp: StepQP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inequality rows h_j(u) = sgn_j (u[idx_j] - bnd_j) <= 0 for every finite bound, in
    the paper's order (Eq 6): for each i, ``u_i - ub_i`` then ``lb_i - u_i``.
    Returns (idx int64 (p,), sgn float (p,), bnd float (p,))."""
    n = qp.n
    idx = np.repeat(np.arange(n, dtype=np.int64), 2)
    sgn = np.tile(np.array([1.0, -1.0]), n)
    bnd = np.column_stack([qp.ub, qp.lb]).ravel()
    keep = np.isfinite(bnd)
    return idx[keep], sgn[keep], bnd[keep]


class LagrangianNetwork(NetworkSolver):
    """Basic differential multiplier method (see module docstring); ``c`` = 0."""

    name = "lagrangian"
    packages = ("numpy", "numba")
    how = (
        "the paper's Lagrangian network (Platt & Barr BDMM, slack neurons), numba kernel, "
        "explicit Euler; warm start from the previous step's settled state"
    )

    SETTINGS: ClassVar[dict[str, Setting]] = {
        "scheme": Setting(
            "euler",
            choice(*K.SCHEMES),
            "euler (the default, as an analog network is usually simulated), "
            "symplectic (semi-implicit Euler: primal first, multipliers at the "
            "new primal), rk4",
        ),
        "dt": Setting(3e-3, positive_float, "integration step, network time units"),
        "max_steps": Setting(300_000, positive_int, "cap on integration steps"),
        "gain_beta": Setting(1.0, positive_float, "k_beta in beta' = k_beta g (1 in the paper)"),
        "gain_gamma": Setting(
            1.0, positive_float, "k_gamma in gamma' = k_gamma (h + z^2) (1 in the paper)"
        ),
        "u0": Setting(
            "uhat", choice("uhat", "zero"), "cold-start u: uhat or 0, clipped into the box"
        ),
        "z0": Setting(
            "auto",
            _z0,
            "cold-start slacks: auto = max(sqrt(-h(u0)), z_min), or one non-zero value for all",
        ),
        "z_min": Setting(
            1e-3, positive_float, "floor on |z| at a cold start (auto) and at a warm start"
        ),
        "check_every": Setting(
            10, positive_int, "steps between stopping checks (a check costs about one step)"
        ),
        "row_scaling": Setting(
            "none",
            choice("none", "unit"),
            "none: A u = b as given (the paper); unit: each "
            "row divided by its norm (the same constraint; beta is reported "
            "in the given units)",
        ),
    }

    def _penalty(self) -> float:
        """Penalty weight c: 0 for the basic method (the MDMM subclass makes it a setting)."""
        return 0.0

    def _row_penalty(self) -> float:
        """Penalty weight on the slack constraints of the bound (and general) rows: the
        same c as the equality rows' here and in MDMM; ``lagrangian-damped`` sets it alone."""
        return self._penalty()

    def _validate(self) -> None:
        self._scheme = K.SCHEMES[self.cfg["scheme"]]
        self._res = np.zeros(6)
        self._packed: np.ndarray | None = None
        self._packed_version = -1

    def _reset(self) -> None:
        self._x: np.ndarray | None = None
        self._key: tuple | None = None

    @classmethod
    def _compile(cls) -> None:
        qp = tiny_problem()
        idx, sgn, bnd = bound_rows(qp)
        Cm, dm = general_rows(qp)
        x = np.concatenate([qp.uhat, np.zeros(qp.m), np.zeros(idx.size), np.ones(idx.size)])
        for scheme in K.SCHEMES.values():
            settings = K.Settings(
                c=0.0,
                k_beta=1.0,
                k_gamma=1.0,
                dt=1e-3,
                max_steps=5,
                scheme=scheme,
                tol_primal=1e-9,
                tol_dual=1e-9,
                blowup=1e12,
                check_every=2,
                c_rows=0.0,
            )
            K.integrate_packed(
                x.copy(),
                qp.G,
                qp.uhat,
                qp.A,
                qp.b,
                idx,
                sgn,
                bnd,
                Cm,
                dm,
                pack(settings),
                np.zeros(6),
            )

    def _cold_state(
        self, qp: StepQP, idx: np.ndarray, sgn: np.ndarray, bnd: np.ndarray
    ) -> np.ndarray:
        c = self.cfg
        u0 = np.clip(qp.uhat if c["u0"] == "uhat" else np.zeros(qp.n), qp.lb, qp.ub)
        p = idx.size + qp.p
        if c["z0"] == "auto":
            h = sgn * (u0[idx] - bnd)
            if qp.p:
                assert qp.C is not None and qp.d is not None
                h = np.concatenate([h, qp.C @ u0 - qp.d])
            z = np.maximum(np.sqrt(np.maximum(-h, 0.0)), c["z_min"])
        else:
            z = np.full(p, c["z0"])
        return np.concatenate([u0, np.zeros(qp.m), np.zeros(p), z])

    def _solve(self, qp: StepQP) -> Solution:
        c = self.cfg
        t0 = clock()
        idx, sgn, bnd = bound_rows(qp)
        Cm, dm = general_rows(qp)
        key = (qp.n, qp.m, idx.tobytes(), sgn.tobytes(), qp.p)
        if c["warm_start"] and self._x is not None and key == self._key:
            x = self._x
            oz = qp.n + qp.m + idx.size + qp.p
            z = x[oz:]
            z[:] = np.where(z < 0, -1.0, 1.0) * np.maximum(np.abs(z), c["z_min"])
            warm = True
        else:
            x = self._cold_state(qp, idx, sgn, bnd)
            warm = False
        A, b, rs = qp.A, qp.b, None
        if c["row_scaling"] == "unit" and qp.m:
            rs = np.linalg.norm(A, axis=1)
            rs[rs == 0] = 1.0
            A, b = A / rs[:, None], b / rs
            A.setflags(write=False)  # read-only like StepQP's: one compiled signature
            b.setflags(write=False)
        rc = None
        if c["row_scaling"] == "unit" and qp.p:
            rc = np.linalg.norm(Cm, axis=1)
            rc[rc == 0] = 1.0
            Cm, dm = Cm / rc[:, None], dm / rc
            Cm.setflags(write=False)
            dm.setflags(write=False)
        if self._packed is None or self._packed_version != c.version:  # packed (packing.pack)
            self._packed = pack(
                K.Settings(
                    c=self._penalty(),
                    k_beta=c["gain_beta"],
                    k_gamma=c["gain_gamma"],
                    dt=c["dt"],
                    max_steps=c["max_steps"],
                    scheme=self._scheme,
                    tol_primal=self.tol,
                    tol_dual=self.tol,
                    blowup=c["blowup"],
                    check_every=c["check_every"],
                    c_rows=self._row_penalty(),
                )
            )
            self._packed_version = c.version
        outcome, steps = K.integrate_packed(
            x, qp.G, qp.uhat, A, b, idx, sgn, bnd, Cm, dm, self._packed, self._res
        )
        solve_time = clock() - t0  # the whole network run; nothing is set up per problem
        r = self._res
        n = qp.n
        info = self._first_info(
            {
                "network_time": steps * c["dt"],
                "residual": {
                    "equality": float(r[0]),
                    "slack": float(r[1]),
                    "stationarity": float(r[2]),
                    "complementarity": float(r[3]),
                    "multiplier_sign": float(r[4]),
                },
                "warm": warm,
                "scheme": c["scheme"],
            }
        )
        if outcome == K.CONVERGED:
            self._x, self._key = x, key
            p = idx.size + qp.p
            beta = x[n : n + qp.m] if rs is None else x[n : n + qp.m] / rs
            info["multipliers"] = {
                "beta": beta.tolist(),
                "gamma": x[n + qp.m : n + qp.m + p].tolist(),
                "z": x[n + qp.m + p :].tolist(),
            }
            if qp.p:
                nu = x[n + qp.m + idx.size : n + qp.m + p]
                info["multipliers"]["row_gamma"] = (nu if rc is None else nu / rc).tolist()
            gam = x[n + qp.m : n + qp.m + p]
            duals = multiplier_duals(qp, x[n : n + qp.m], gam, idx, sgn, rc, rs)
            return Solution(
                Status.OPTIMAL,
                u=x[:n],
                iterations=steps,
                solve_time=solve_time,
                info=info,
                duals=duals,
            )
        self._x = self._key = None  # never warm-start from a failed run
        if outcome == K.MAX_STEPS:
            info["reason"] = f"not settled within max_steps={c['max_steps']} (dt={c['dt']})"
            return Solution(Status.MAX_ITER, iterations=steps, solve_time=solve_time, info=info)
        info["reason"] = (
            f"diverged: state non-finite or beyond blowup={c['blowup']:g} (dt={c['dt']})"
        )
        return Solution(Status.ERROR, iterations=steps, solve_time=solve_time, info=info)


register(LagrangianNetwork)
