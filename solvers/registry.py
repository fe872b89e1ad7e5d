"""Which solvers exist, which are usable here, and how to build one by name."""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import Any, Callable

from .base import FAMILIES, Solver
from .errors import RegistrationError, SolverError
from .problem import StepQP
from .solution import Solution

Factory = Callable[..., Solver]

#: the modules whose import registers the shipped solvers: imported on the first question
#: asked of the registry (``load_plugins``), not when ``solvers`` is imported, so that a
#: program using only its types (the command line's help, a report) loads no solver library
PLUGIN_MODULES = ("solvers.reference", "solvers.adapters", "solvers.networks")
#: the entry-point group through which an installed package adds its own solvers: each
#: entry point names a module (or an object in one) whose import calls ``register``
#: (docs/SOLVERS.md, "Your own solver"); loaded after the shipped ones
ENTRY_POINT_GROUP = "fuzzy_nn_qp_bench.solvers"
_loaded = False

_FACTORIES: dict[str, Factory] = {}
_CLASSES: dict[str, type[Solver]] = {}
_UNAVAILABLE: dict[str, str] = {}


class UnknownSolverError(SolverError, ValueError):
    """A solver name that is not registered, or registered but not usable here; or a
    family name that is not one of ``FAMILIES``."""


def register(cls: type[Solver], name: str | None = None, **fixed: Any) -> type[Solver]:
    """Register a solver class so that ``make`` can build it by name.

    Parameters
    ----------
    cls : type[Solver]
        The class; its ``family``, if declared, must be one of ``FAMILIES``.
    name : str, optional
        Register under this name instead of ``cls.name``.
    **fixed
        Settings every instance built under this name gets.

    Returns
    -------
    type[Solver]
        ``cls`` (so that it can be used as a decorator).

    Raises
    ------
    RegistrationError
        If the class has no name, an unknown family, or the name is taken.
    """
    key = name or cls.name
    if not key:
        raise RegistrationError(f"{cls.__name__} has no name")
    family = getattr(cls, "family", None)
    if family is not None and family not in FAMILIES:
        raise RegistrationError(f"{cls.__name__}: family {family!r} is not one of {FAMILIES}")
    if key in _FACTORIES:
        raise RegistrationError(f"solver {key!r} registered twice")
    _FACTORIES[key] = (lambda **kw: cls(**fixed, **kw)) if fixed else cls
    _CLASSES[key] = cls
    _UNAVAILABLE.pop(key, None)
    return cls


def load_plugins() -> None:
    """Import ``PLUGIN_MODULES`` once (each registers its solvers, or registers them
    unavailable with the reason), then the installed packages' ``ENTRY_POINT_GROUP``
    entry points; every query below calls it first. An entry point that fails to load is
    registered unavailable under its name, with the reason."""
    global _loaded
    if not _loaded:
        _loaded = True
        for module in PLUGIN_MODULES:
            importlib.import_module(module)
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            try:
                ep.load()
            except Exception as exc:  # a broken plug-in is a result, not a crash
                reason = f"plug-in {ep.value!r} failed to load: {type(exc).__name__}: {exc}"
                register_unavailable(ep.name, reason)


def unregister(name: str) -> None:
    """Remove a solver (used by tests that register fakes)."""
    _FACTORIES.pop(name, None)
    _CLASSES.pop(name, None)
    _UNAVAILABLE.pop(name, None)


def register_unavailable(name: str, reason: str) -> None:
    """Record that solver ``name`` exists but cannot run here, and why."""
    if name not in _FACTORIES:
        _UNAVAILABLE[name] = reason


def available() -> list[str]:
    """The solvers usable on this machine.

    Returns
    -------
    list of str
        Registered names, sorted.
    """
    load_plugins()
    return sorted(_FACTORIES)


def unavailable() -> dict[str, str]:
    """Known solvers that cannot run here, and why.

    Returns
    -------
    dict of str to str
        Name -> reason (e.g. a plugin missing from this CasADi build), sorted by name.
    """
    load_plugins()
    return dict(sorted(_UNAVAILABLE.items()))


def solver_class(name: str) -> type[Solver]:
    """The class registered as ``name`` (for its metadata: family, packages, how, bare_loop).

    Raises
    ------
    UnknownSolverError
        If ``name`` is not registered here.
    """
    load_plugins()
    _check(name)
    return _CLASSES[name]


def family_of(name: str) -> str | None:
    """The family of solver ``name``: ``"exact"``, ``"library"`` or ``"network"``
    (None for a class that declares none, such as a test's fake).

    Raises
    ------
    UnknownSolverError
        If ``name`` is not registered here.
    """
    load_plugins()
    return getattr(solver_class(name), "family", None)


def names(family: str | None = None) -> list[str]:
    """Registered solver names, sorted; only those of ``family`` if given.

    Parameters
    ----------
    family : str, optional
        ``"exact"``, ``"library"`` or ``"network"``.

    Returns
    -------
    list of str

    Raises
    ------
    UnknownSolverError
        If ``family`` is not one of ``FAMILIES``.
    """
    load_plugins()
    if family is None:
        return available()
    if family not in FAMILIES:
        raise UnknownSolverError(f"unknown solver family {family!r}; valid: {', '.join(FAMILIES)}")
    return [n for n in available() if getattr(_CLASSES[n], "family", None) == family]


def _check(name: str) -> None:
    load_plugins()
    if name in _FACTORIES:
        return
    if name in _UNAVAILABLE:
        raise UnknownSolverError(f"solver {name!r} is not available here: {_UNAVAILABLE[name]}")
    raise UnknownSolverError(f"unknown solver {name!r}; available: {', '.join(available())}")


def make(name: str, profile: str = "default", **settings: Any) -> Solver:
    """Build solver ``name`` with tolerance ``profile``.

    Parameters
    ----------
    name : str
        A name from ``available()``.
    profile : str
        Tolerance profile: ``"default"``, ``"low"``, ``"mid"`` or ``"high"``.
    **settings
        The solver's own parameters; they override the profile's.

    Returns
    -------
    Solver
        A fresh solver, to be fed the steps in order.

    Raises
    ------
    UnknownSolverError
        If ``name`` is unknown or unavailable here.
    ProfileError
        If ``profile`` is unknown.
    ValueError
        If a setting is unknown or invalid for this solver.
    """
    _check(name)
    return _FACTORIES[name](profile=profile, **settings)


def solve(qp: StepQP, name: str, profile: str = "default", **settings: Any) -> Solution:
    """One-shot form of ``make(name, profile, **settings).solve(qp)``: build, solve, discard.

    Parameters
    ----------
    qp : StepQP
        The problem (n variables, m equality rows).
    name, profile, **settings
        As for ``make``.

    Returns
    -------
    Solution
        As ``Solver.solve`` returns it: status, ``u`` of shape (n,) or None, times in
        seconds, ``info``.
    """
    return make(name, profile, **settings).solve(qp)
