"""The formulation axis of a run: each selected scenario under each chosen formulation kind.

``python -m bench run --formulation KIND[,KIND]`` (or a suite's ``formulations``) runs every
selected scenario once per kind (``scenarios.FORMULATIONS``: ``fuzzy_weighting``,
``velocity_damper``, ``both``). The variant is ``scenarios.with_formulation(sc, kind)``:
named ``<scenario>@<kind>``, except under the scenario's own kind, where it is the scenario
itself under its own name (so ``case_i`` under ``fuzzy_weighting`` is the paper suite's
``case_i``, job for job). Without the option nothing changes: every scenario runs under
the kind its file sets.

The variants are recorded in meta.json's ``plan.formulations`` as
``{variant name: [scenario as given (shipped name or file), kind]}``; ``--resume``
rebuilds them from there (``rebuild``).
"""

from __future__ import annotations

from typing import Any, Sequence

from bench.errors import SelectionError
from bench.plan.scenario_api import ScenarioAPI
from scenarios import FORMULATIONS as KINDS

__all__ = ["KINDS", "check_kinds", "expand", "rebuild"]


def check_kinds(kinds: Sequence[str]) -> list[str]:
    """``kinds`` without repeats, in order; SelectionError naming a kind that is not one."""
    bad = [k for k in kinds if k not in KINDS]
    if bad:
        raise SelectionError(
            f"--formulation: unknown kind {', '.join(map(repr, bad))}; valid: {', '.join(KINDS)}"
        )
    return list(dict.fromkeys(kinds))


def expand(
    keys: Sequence[str],
    given: Sequence[str],
    loaded: dict[str, Any],
    kinds: Sequence[str],
    api: ScenarioAPI,
) -> tuple[list[str], dict[str, Any], dict[str, list[str]]]:
    """Every scenario of ``keys`` under every kind of ``kinds``.

    Parameters
    ----------
    keys : sequence of str
        The loaded scenarios' names (``loaded``'s keys, in the selection's order).
    given : sequence of str
        What the user named for each key (shipped name or file path), same order.
    loaded : dict
        name -> scenario object.
    kinds : sequence of str
        Formulation kinds (checked by ``check_kinds``).
    api : module-like
        ``scenarios`` (its ``with_formulation``).

    Returns
    -------
    (names, scenarios, variants)
        The variant names scenario by scenario, kind by kind; name -> variant; and the
        record for meta.json: variant name -> [scenario as given, kind].
    """
    kinds = check_kinds(kinds)
    names: list[str] = []
    out: dict[str, Any] = {}
    variants: dict[str, list[str]] = {}
    for key, value in zip(keys, given):
        for kind in kinds:
            v = api.with_formulation(loaded[key], kind)
            if v.name in out and out[v.name] is not v:
                raise SelectionError(f"two scenario variants are named {v.name!r}; rename one")
            out[v.name] = v
            names.append(v.name)
            variants[v.name] = [value, kind]
    return list(dict.fromkeys(names)), out, variants


def rebuild(variants: dict[str, list[str]], api: ScenarioAPI) -> dict[str, Any]:
    """The variants recorded by ``expand`` (meta.json ``plan.formulations``), loaded again:
    name -> scenario. SelectionError when one no longer gets its recorded name."""
    out: dict[str, Any] = {}
    for name, (value, kind) in variants.items():
        v = api.with_formulation(api.load(value), check_kinds([kind])[0])
        if v.name != name:
            raise SelectionError(
                f"--resume: scenario {value!r} under {kind} is now named {v.name!r}, the run "
                f"recorded {name!r}; start a new run"
            )
        out[name] = v
    return out
