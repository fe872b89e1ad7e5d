"""The one reader of a results folder, shared by ``bench report`` and ``bench compare``.

Everything stays in the stored SI units (s, m, rad); the report and the comparison convert
to us, mm and degrees when they write. Summaries come from ``bench.results.metrics`` only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, cast, get_args

import numpy as np
import pandas as pd

import solvers

from bench.results import folder as results_folder, metrics, storage
from bench.errors import ReportError
from bench.results.meta import content_sha256
from bench.results.meta import read as read_meta

#: The run every scenario's paper figures are drawn from: the reference solver's closed
#: loop that produced the replay sequence (docs/RESULTS.md).
SOURCE = (storage.REFERENCE, storage.REFERENCE_PROFILE, "replay")
#: Solvers that are neural networks (drawn per profile/setting in work-precision plots).
NETWORKS = tuple(solvers.names(family="network"))
#: A scenario named ``<base>_free`` is the obstacle-free twin of ``<base>``.
FREE_SUFFIX = "_free"
#: the tables of a results folder that have a ``mode`` and a ``profile`` column
Table = Literal["steps", "runs", "jobs", "summary", "trajectories"]


@dataclass
class Results:
    """The tables and meta.json of one results folder (SI units, as stored)."""

    path: Path
    meta: dict[str, Any]
    jobs: pd.DataFrame
    steps: pd.DataFrame
    trajectories: pd.DataFrame
    runs: pd.DataFrame
    _scenarios: dict[str, Any] = field(default_factory=dict, repr=False)
    _shipped: dict[str, bool] = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------ summaries

    @cached_property
    def summary(self) -> pd.DataFrame:
        """``bench.results.metrics.summarise_steps`` of the steps table (one row per job with steps)."""
        return metrics.summarise_steps(self.steps)

    def replay(self, profile: str | None = None, table: Table = "steps") -> pd.DataFrame:
        """The rows of ``table`` (``steps``, ``runs``, ``jobs``, ``summary`` or
        ``trajectories``) from replay jobs, of one ``profile`` or (None) of every profile;
        the rows keep their index."""
        return self._of_mode("replay", profile, table)

    def closed_loop(self, profile: str | None = None, table: Table = "steps") -> pd.DataFrame:
        """``replay``'s counterpart: the rows of ``table`` from closed-loop jobs."""
        return self._of_mode("closed_loop", profile, table)

    def _of_mode(self, mode: str, profile: str | None, table: Table) -> pd.DataFrame:
        if table not in _TABLES:
            raise ReportError(f"table {table!r}: not one of {', '.join(_TABLES)}")
        df: pd.DataFrame = getattr(self, table)
        keep = df["mode"] == mode
        if profile is not None:
            keep &= df["profile"] == profile
        return df[keep]

    @property
    def solver_families(self) -> dict[str, str | None]:
        """Each solver's family (``exact``, ``library``, ``network``; None: it declares
        none) as meta.json recorded it at run time; a folder written before it did
        records none, and its solvers are absent here."""
        recorded = self.meta.get("solvers", {})
        return {
            str(n): d.get("family")
            for n, d in recorded.items()
            if isinstance(d, dict) and "family" in d
        }

    @property
    def unrecorded_families(self) -> list[str]:
        """The ledger's solvers whose family meta.json does not record (sorted)."""
        known = self.solver_families
        return sorted({str(s) for s in self.jobs["solver"]} - set(known))

    @property
    def networks(self) -> tuple[str, ...]:
        """The run's network solvers (sorted): recorded in meta.json as such, and, for a
        solver it records no family of, those of this machine's registry."""
        known = self.solver_families
        ours = {n for n, f in known.items() if f == "network"}
        return tuple(sorted(ours | {n for n in NETWORKS if n not in known}))

    @property
    def scenario_names(self) -> list[str]:
        """Scenarios of the run in the plan's order (then any others found in the ledger)."""
        planned = list(self.meta.get("scenarios", {}))
        seen = list(dict.fromkeys(self.jobs["scenario"].tolist()))
        return list(dict.fromkeys(planned + seen))

    @property
    def planned_jobs(self) -> list[str]:
        """The job ids of meta.json's plan, in its order (the ledger's jobs when meta.json
        records no plan: folders written before it did)."""
        plan = self.meta.get("plan") or {}
        if "jobs" not in plan:
            return [str(j) for j in self.jobs["job_id"]]
        return list(dict.fromkeys(str(j) for j in plan["jobs"]))

    @property
    def missing_jobs(self) -> list[str]:
        """The plan's jobs with no ledger row (never run: an interrupted run, a folder read
        mid-run), in the plan's order."""
        seen = set(self.jobs["job_id"].astype(str))
        return [j for j in self.planned_jobs if j not in seen]

    @property
    def profiles(self) -> list[str]:
        return sorted(self.jobs["profile"].unique().tolist()) if len(self.jobs) else []

    def tolerance(self, profile: str) -> float:
        """The profile's tolerance as recorded in meta.json (NaN if not recorded)."""
        return float(self.meta.get("profiles", {}).get(profile, np.nan))

    # ------------------------------------------------------------ trajectories / scenarios

    def trajectory(
        self,
        scenario: str,
        solver: str = SOURCE[0],
        profile: str = SOURCE[1],
        mode: str = SOURCE[2],
    ) -> pd.DataFrame | None:
        """Rows of one run's trajectory sorted by step (None when absent); SI units."""
        t = self.trajectories
        if t.empty:
            return None
        sel = t[
            (t["scenario"] == scenario)
            & (t["solver"] == solver)
            & (t["profile"] == profile)
            & (t["mode"] == mode)
        ]
        if sel.empty:
            return None
        return sel.sort_values("step").reset_index(drop=True)

    def scenario(self, name: str) -> Any:
        """The scenario object (``scenarios.load``): from the folder's own copy of its file
        (``storage.scenario_file``: found relative to the folder wherever it was moved, and
        never a file outside it that meta.json names), else, for a folder written before it
        kept copies, the shipped scenario of that name; under the formulation kind meta.json
        records for it (a variant ``<scenario>@<kind>`` of ``--formulation``)."""
        if name not in self._scenarios:
            import scenarios

            info = self.meta.get("scenarios", {}).get(name, {})
            copy = storage.scenario_file(self.path, name)
            sc = None
            if copy.is_file():
                try:
                    sc = _load_copy(copy, name)
                except (scenarios.ScenarioError, OSError, ValueError) as exc:
                    raise ReportError(f"{copy}: scenario {name!r} unreadable ({exc})") from None
            elif name.partition("@")[0] in scenarios.names():
                # a shipped scenario, or a variant of one (``<scenario>@<kind>``): the kind
                # meta.json records is applied below
                sc = scenarios.load(name.partition("@")[0])
            kind = info.get("formulation")
            if sc is not None and kind and kind != sc.formulation.variant:
                sc = scenarios.with_formulation(sc, kind)  # a variant of the formulation axis
            if sc is None:
                raise ReportError(
                    f"scenario {name!r}: the results folder has no copy of its file ({copy}) "
                    "and no shipped scenario has that name"
                )
            self._scenarios[name] = sc
        return self._scenarios[name]

    def is_shipped(self, name: str) -> bool:
        """Whether scenario ``name`` of the run is the shipped scenario of that name: the
        same content (``scenarios.content_sha256``) in the folder's copy of its file
        (or, without a copy, as meta.json records it), not merely the same name."""
        if name not in self._shipped:
            import scenarios

            ok = False
            if name in scenarios.names():
                copy = storage.scenario_file(self.path, name)
                recorded = self.meta.get("scenarios", {}).get(name, {}).get("content_sha256")
                mine = content_sha256(copy) if copy.is_file() else recorded
                ok = mine is not None and mine == content_sha256(name)
            self._shipped[name] = ok
        return self._shipped[name]

    def case_groups(self) -> list[tuple[str, list[str]]]:
        """Scenarios grouped by case: (base name, [free twin first if present, then base])."""
        groups: dict[str, list[str]] = {}
        for name in self.scenario_names:
            base = name[: -len(FREE_SUFFIX)] if name.endswith(FREE_SUFFIX) else name
            groups.setdefault(base, []).append(name)
        out = []
        for base, names in groups.items():
            names.sort(key=lambda n: (not n.endswith(FREE_SUFFIX), n))
            out.append((base, names))
        return out


_TABLES: tuple[str, ...] = get_args(Table)


def _load_copy(copy: Path, name: str) -> Any:
    """The scenario of a kept file. A formulation variant's file (``<scenario>@<kind>``,
    written by ``scenarios.with_formulation``) carries its ``@`` name, which a scenario
    file may not have: it is loaded under its base name and given its own back."""
    import dataclasses
    import tomllib

    import scenarios

    base, at, _ = name.partition("@")
    if not at:
        return scenarios.load(copy)
    text = copy.read_text()
    data = tomllib.loads(text)
    data["name"] = base
    from scenarios.config import to_text

    sc = scenarios.from_text(to_text(data), copy)
    # both kinds are frozen dataclasses (the protocol cannot say so)
    return dataclasses.replace(cast(Any, sc), name=name, text=text)


def read_results(path: Path | str) -> Results:
    """Read a results folder written by ``python -m bench run``.

    Parameters
    ----------
    path : Path or str
        The results folder (it holds ``jobs.parquet`` and ``meta.json``).

    Returns
    -------
    Results
        Its ledger, steps, trajectories and runs tables and its meta.json, SI units as
        stored (times s, lengths m, angles rad).

    Raises
    ------
    ReportError
        When ``path`` has no ``jobs.parquet`` or its ``meta.json`` cannot be read.
    """
    path = Path(path)
    if not (path / "jobs.parquet").is_file():
        raise ReportError(f"{path}: not a results folder (no jobs.parquet)")
    meta = read_meta(path, ReportError)
    resume = f"; finish it with `python -m bench run --resume --out {path}`"
    ledger = results_folder.verified_ledger(path, ReportError, hint=resume)
    keys = results_folder.done_keys(ledger)
    try:
        tables = {storage.JOBS: storage.read_table(path, storage.JOBS)}
        for name in (storage.STEPS, storage.TRAJECTORIES, storage.RUNS):
            tables[name] = storage.read_table(path, name, keys=keys)
    except Exception as exc:  # a part that changed under us, a foreign file
        raise ReportError(f"{path}: unreadable results ({type(exc).__name__}: {exc})") from None
    steps = tables[storage.STEPS]  # native_time filled in for results stored before it
    tables[storage.STEPS] = steps.assign(native_time=metrics.native_times(steps))
    return Results(
        path,
        meta,
        tables[storage.JOBS],
        tables[storage.STEPS],
        tables[storage.TRAJECTORIES],
        tables[storage.RUNS],
    )


def pooled(steps: pd.DataFrame, label: str = "all") -> pd.DataFrame:
    """``steps`` with every scenario relabelled ``label`` and steps renumbered so each
    (scenario, step) stays its own problem: feeds ``bench.results.metrics`` an "overall" run."""
    if steps.empty:
        return steps.copy()
    out = steps.copy()
    codes = pd.MultiIndex.from_frame(out[["scenario", "step"]]).factorize()[0]
    out["step"] = codes.astype("int64")
    out["scenario"] = label
    return out
