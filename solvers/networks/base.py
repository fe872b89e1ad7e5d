"""What the neural-network solvers share: settings validation, tolerance, compile timing.

The networks (``lagrangian``, ``lagrangian-mdmm``, ``projection-network``) are
continuous-time dynamical systems whose equilibria are the QP's KKT points; each adapter
integrates its network in time with a compiled (numba) kernel. This module holds only the
plumbing around those kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar

import numpy as np

from ..base import Solver, clock
from ..errors import SettingCheckError, SettingError, UnknownSettingError
from ..problem import StepQP
from ..profiles import get as get_profile


@dataclass(frozen=True)
class Setting:
    """One setting: its default, a check that returns the normalised value or raises
    ``ValueError`` (with a message saying what is expected), and a one-line reason."""

    default: Any
    check: Callable[[Any], Any]
    doc: str


def positive_float(v: Any) -> float:
    x = float(v)
    if not (math.isfinite(x) and x > 0):
        raise SettingCheckError("a finite number > 0")
    return x


def nonnegative_float(v: Any) -> float:
    x = float(v)
    if not (math.isfinite(x) and x >= 0):
        raise SettingCheckError("a finite number >= 0")
    return x


def positive_int(v: Any) -> int:
    if isinstance(v, bool) or int(v) != v or int(v) < 1:
        raise SettingCheckError("an integer >= 1")
    return int(v)


def boolean(v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise SettingCheckError("true or false")
    return bool(v)


def choice(*options: str) -> Callable[[Any], str]:
    def check(v: Any) -> str:
        if v not in options:
            raise SettingCheckError(f"one of {', '.join(map(repr, options))}")
        return str(v)

    return check


def optional(check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def wrapped(v: Any) -> Any:
        return None if v is None else check(v)

    return wrapped


def in_open_interval(lo: float, hi: float) -> Callable[[Any], float]:
    def check(v: Any) -> float:
        x = float(v)
        if not (lo < x < hi):
            raise SettingCheckError(f"a number strictly between {lo} and {hi}")
        return x

    return check


#: settings every network has
COMMON_SETTINGS: dict[str, Setting] = {
    "tol": Setting(
        None,
        optional(positive_float),
        "settling tolerance on the network's residuals (units of u); "
        "None: tol_factor x the profile's tolerance",
    ),
    "tol_factor": Setting(
        0.1,
        positive_float,
        "residual tolerance as a fraction of the profile's tolerance, "
        "so that a settled answer meets the profile",
    ),
    "warm_start": Setting(
        True, boolean, "start from the previous step's state (reset() clears it)"
    ),
    "blowup": Setting(
        1e12, positive_float, "a state component beyond this magnitude counts as divergence"
    ),
}


class NetworkSettings(dict[str, Any]):
    """A network's validated settings (``Network.cfg``); ``version`` counts the changes
    made after construction, so an adapter that packed them for its kernel (``pack``)
    sees a change with one integer comparison per solve."""

    version: int = 0

    def __setitem__(self, key: str, value: Any) -> None:
        super().__setitem__(key, value)
        self.version += 1


class NetworkSolver(Solver):
    """Base of the network adapters: validates ``self.settings`` against ``SETTINGS``.

    Subclasses define ``SETTINGS`` (merged over ``COMMON_SETTINGS``) and ``_compile`` (a
    warm-up call of their kernel). ``self.cfg`` holds the validated settings;
    ``self.tol`` the residual tolerance in units of u.
    """

    family: ClassVar[str] = "network"
    SETTINGS: ClassVar[dict[str, Setting]] = {}
    _compile_times: ClassVar[dict[str, float]] = {}

    def __init__(self, profile: str = "default", **settings: Any) -> None:
        super().__init__(profile, **settings)
        spec = {**COMMON_SETTINGS, **self.SETTINGS}
        unknown = sorted(set(self.settings) - set(spec))
        if unknown:
            raise UnknownSettingError(
                f"{self.name}: unknown setting(s) {unknown}; valid: {', '.join(sorted(spec))}"
            )
        cfg = NetworkSettings()
        for key, s in spec.items():
            value = self.settings.get(key, s.default)
            try:
                cfg[key] = s.check(value)
            except (TypeError, ValueError) as exc:
                raise SettingError(self.name, key, value, str(exc)) from None
        self.cfg = cfg
        self.tol = (
            cfg["tol"]
            if cfg["tol"] is not None
            else cfg["tol_factor"] * get_profile(profile).tolerance
        )
        self._validate()
        self._compile_time = self.compile_time()
        self._first = True

    def _validate(self) -> None:
        """Cross-setting checks (subclasses)."""

    @classmethod
    def compile_time(cls) -> float:
        """Seconds the first call of this class's kernel took in this process (numba
        compiles it, or loads it from its on-disk cache); measured once, then reused."""
        key = cls.__qualname__
        if key not in NetworkSolver._compile_times:
            from ..kernel_cache import compile_notice

            t0 = clock()
            with compile_notice(f"{cls.name}'s kernels"):
                cls._compile()
            NetworkSolver._compile_times[key] = clock() - t0
        return NetworkSolver._compile_times[key]

    @classmethod
    def _compile(cls) -> None:
        raise NotImplementedError

    def _first_info(self, info: dict[str, Any]) -> dict[str, Any]:
        """Add the one-off kernel compile/load time (``jit_compile_time``, seconds) to the
        first solve's info only."""
        if self._first:
            info["jit_compile_time"] = self._compile_time
            self._first = False
        return info


def tiny_problem() -> StepQP:
    """A 2-variable, 1-row problem used to compile kernels (read-only arrays, as StepQP
    always has, so that the compiled signature is the one real calls use)."""
    return StepQP(
        G=np.array([1.0, 2.0]),
        uhat=np.array([0.5, -0.5]),
        A=np.array([[1.0, 1.0]]),
        b=np.array([0.2]),
        lb=np.array([-1.0, -1.0]),
        ub=np.array([1.0, 1.0]),
    )
