"""What the three networks from the redundancy-resolution literature share.

``dual-neural-network``, ``simplified-dual-neural-network`` and
``lvi-primal-dual-neural-network`` (one module each, with its paper's equations) are
integrated by explicit Euler in ``solvers.networks.literature_kernel``. The papers give
the continuous-time dynamics; the Euler step ``h`` and the design constant (epsilon of the
dual networks, gamma of the LVI network) are settings here, and only their product
``rate = h / epsilon`` (or ``h gamma``) enters the discrete iteration: ``h`` alone sets
``info["network_time"] = steps x h``, the settling time of the simulated network.

Cold start: every neuron at 0 (the papers' networks converge from any initial state).
Warm start (default): the previous step's settled neuron state, when the shape (n, m, p)
is the same. Stopping: the network's own residual (``max |F|``, the right-hand side of the
dynamics before the gain; for the LVI network ``max |e|``, the projection residual) at
most ``tol`` (0.1 x the profile's tolerance, as for the other networks): ``optimal``; the
step cap: ``max_iter``; a neuron non-finite or beyond ``blowup``: ``error``. A failed run
is never used as the next warm start. ``solve_batch`` is the base class's loop over
``solve`` (no compiled batch for these three).

Noise robustness, as that literature tests it (settings ``noise``, ``noise_level``,
``noise_frequency``, ``noise_seed``; off by default, and off the kernels run as without
them): ``constant`` adds a constant vector delta to the network's field at every Euler
step, entry j drawn once per problem shape uniformly in [-level, level] from
``noise_seed``; ``bounded`` adds ``level sin(phi_j + omega t)``, t the network time
(steps x h) of this solve, phases phi_j drawn from ``noise_seed``, omega =
``noise_frequency`` (rad per network time unit). The field's units: the rows' for the
dual networks' row neurons, u's for their bound neurons and for the LVI network's
residual. The stopping rule sees the disturbed field, so a constant noise moves the
equilibrium the network settles at (the claim check then judges that answer as any
other), and a time-varying one may keep it from settling (``max_iter``). Each solve
restarts the noise with the network (t = 0): the same disturbance every control step.
"""

from __future__ import annotations

from typing import Any, Callable, ClassVar

import numpy as np

from ..base import clock
from ..errors import SettingCheckError
from ..problem import StepQP
from ..solution import Duals, Solution, Status
from . import literature_kernel as K
from .base import (
    NetworkSolver,
    Setting,
    choice,
    nonnegative_float,
    positive_float,
    positive_int,
    tiny_problem,
)
from .lagrangian import general_rows


class LiteratureNetwork(NetworkSolver):
    """Base of the three literature networks: warm start, settings packing, statuses.

    Subclasses set ``name``, ``how``, ``SETTINGS`` (``h``, ``max_steps`` and their gain,
    named by ``GAIN``), ``_kernel`` and implement ``_size`` (neurons for n, m, p),
    ``_output`` (the vector the state gives) and ``_duals``.
    """

    packages = ("numpy", "numba")
    #: the setting holding the design constant, and whether the rate is h / it (epsilon)
    #: or h x it (gamma)
    GAIN: ClassVar[str] = "epsilon"
    GAIN_DIVIDES: ClassVar[bool] = True
    #: the compiled integrator (``literature_kernel``), set by each subclass
    _kernel: ClassVar[Callable[..., tuple[int, int]]]

    def _validate(self) -> None:
        self._prm = np.zeros(K.N_PRM)
        self._prm_version = -1
        self._res = np.zeros(K.N_RES)
        self._x = np.empty(0)
        self._noise: dict[tuple[int, int], np.ndarray] = {}  # (neurons, cfg.version) -> vector

    def _reset(self) -> None:
        self._y: np.ndarray | None = None  # the last settled neuron state
        self._shape: tuple[int, int, int] | None = None

    def rate(self) -> float:
        """The dimensionless Euler step of the iteration: h / epsilon or h x gamma."""
        h, g = self.cfg["h"], self.cfg[self.GAIN]
        return h / g if self.GAIN_DIVIDES else h * g

    def _packed(self) -> np.ndarray:
        if self._prm_version != self.cfg.version:
            self._prm[:] = (self.rate(), self.cfg["max_steps"], self.tol, self.cfg["blowup"])
            self._prm_version = self.cfg.version
        return self._prm

    def noise_vector(self, k: int) -> np.ndarray:
        """The kernels' ``noise`` argument for a network of ``k`` neurons (module
        docstring): ``K.NO_NOISE`` when off or at level 0; else seeded, the same for the
        same settings and k."""
        c = self.cfg
        if c["noise"] == "none" or c["noise_level"] == 0.0:
            return K.NO_NOISE
        key = (k, c.version)
        if key not in self._noise:
            rng = np.random.default_rng(c["noise_seed"])
            level = c["noise_level"]
            constant = c["noise"] == "constant"
            amp = level * rng.uniform(-1.0, 1.0, k) if constant else np.full(k, level)
            phase = rng.uniform(0.0, 2.0 * np.pi, k)
            kind = K.NOISE_CONSTANT if constant else K.NOISE_BOUNDED
            head = [float(kind), c["noise_frequency"] * c["h"]]
            self._noise = {key: np.concatenate([head, amp, phase])}
        return self._noise[key]

    @staticmethod
    def _size(n: int, m: int, p: int) -> int:
        raise NotImplementedError

    def _output(self, qp: StepQP, y: np.ndarray) -> np.ndarray:
        return self._x

    def _duals(self, qp: StepQP, y: np.ndarray) -> Duals | None:
        raise NotImplementedError

    @classmethod
    def _compile(cls) -> None:
        qp = tiny_problem()
        C, d = general_rows(qp)
        prm = np.array([0.1, 3.0, 1e-9, 1e12])
        y = np.zeros(cls._size(qp.n, qp.m, 0))
        cls._kernel_call(qp, C, d, y, np.empty(qp.n), prm, np.zeros(K.N_RES))

    @classmethod
    def _kernel_call(
        cls,
        qp: StepQP,
        C: np.ndarray,
        d: np.ndarray,
        y: np.ndarray,
        x: np.ndarray,
        prm: np.ndarray,
        res: np.ndarray,
        noise: np.ndarray = K.NO_NOISE,
    ) -> tuple[int, int]:
        """One compiled run from state ``y`` (in place), the output into ``x``; ``noise``
        as ``literature_kernel``'s."""
        return cls._kernel(qp.G, qp.uhat, qp.lb, qp.ub, qp.A, qp.b, C, d, y, x, prm, res, noise)

    def _solve(self, qp: StepQP) -> Solution:
        c = self.cfg
        shape = (qp.n, qp.m, qp.p)
        warm = bool(c["warm_start"] and self._y is not None and self._shape == shape)
        y = self._y if warm and self._y is not None else np.zeros(self._size(*shape))
        if self._x.shape[0] != qp.n:
            self._x = np.empty(qp.n)
        C, d = general_rows(qp)
        packed = self._packed()
        t0 = clock()
        noise = self.noise_vector(y.shape[0])
        outcome, steps = self._kernel_call(qp, C, d, y, self._x, packed, self._res, noise)
        solve_time = clock() - t0  # the compiled run alone; nothing is set up per problem
        info: dict[str, Any] = self._first_info(
            {
                "network_time": steps * c["h"],
                "residual": {"field": float(self._res[K.R_RESIDUAL])},
                "warm": warm,
                "rate": self.rate(),
            }
        )
        if noise is not K.NO_NOISE:
            info["noise"] = {"kind": c["noise"], "level": c["noise_level"]}
        if outcome == K.CONVERGED:
            self._y, self._shape = y, shape
            info["multipliers"] = {"y": y.tolist()}
            return Solution(
                Status.OPTIMAL,
                u=self._output(qp, y),
                iterations=steps,
                solve_time=solve_time,
                info=info,
                duals=self._duals(qp, y),
            )
        self._y = self._shape = None  # never warm-start from a failed run
        if outcome == K.MAX_STEPS:
            info["reason"] = f"not settled within max_steps={c['max_steps']} (h={c['h']})"
            return Solution(Status.MAX_ITER, iterations=steps, solve_time=solve_time, info=info)
        info["reason"] = (
            f"diverged: a neuron non-finite or beyond blowup={c['blowup']:g} "
            f"(rate {self.rate():g}: h above the Euler limit, or the problem infeasible)"
        )
        return Solution(Status.ERROR, iterations=steps, solve_time=solve_time, info=info)


def _seed(v: Any) -> int:
    if isinstance(v, bool) or int(v) != v or int(v) < 0:
        raise SettingCheckError("an integer >= 0")
    return int(v)


def step_settings(h: float, max_steps: int, gain: str, gain_default: float, gain_doc: str) -> dict:
    """The settings every literature network has: ``h``, ``max_steps``, its gain and the
    injected noise (module docstring)."""
    return {
        "h": Setting(h, positive_float, "explicit-Euler step, in the network's time units"),
        "max_steps": Setting(max_steps, positive_int, "cap on Euler steps"),
        gain: Setting(gain_default, positive_float, gain_doc),
        "noise": Setting(
            "none",
            choice("none", "constant", "bounded"),
            "noise injected into the dynamics: none, a constant vector, or bounded "
            "sinusoids (module docstring)",
        ),
        "noise_level": Setting(
            0.0, nonnegative_float, "the noise's bound per neuron, in the field's units"
        ),
        "noise_frequency": Setting(
            1.0, positive_float, "omega of the bounded noise, rad per network time unit"
        ),
        "noise_seed": Setting(0, _seed, "seed of the noise's draws (amplitudes, phases)"),
    }


#: the design constant of the two dual networks (``eps dy/dt = ...``), one text for both
EPSILON_DOC = (
    "the design constant eps of eps dy/dt = ... (network time units); the Euler "
    "iteration sees only h / epsilon"
)
