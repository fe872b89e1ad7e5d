"""Evaluate readings: each reading's closed loop and its free twin's, with the exact
reference solver, judged by the paper's claims (``bench.results.claims``).

Readings are evaluated in a process pool (``workers`` processes; the order of the rows
never depends on it) and each worker keeps the free twins it has run, since many readings
share one (the free run depends only on the kinematic conventions, the start and the
dexterity floor). The scores are deterministic: the same space and seed give the same
readings, verdicts and counts (the timing columns aside).
"""

from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bench.results.claims import Claim, Verdict, evaluate_all, load_claims
from scenarios import from_text, simulate
from scenarios.config import merged_data

from .reading import ReadingSkipped, build_reading, scaled_rules
from .space import Space, draw, draw_near

#: the names a reading's scenarios take (the claims of ``case`` are judged on them)
READING_SUFFIX = "_reading"


@dataclass(frozen=True)
class Scored:
    """What one reading gave: verdicts (empty when skipped), the reason it was skipped,
    its least clearance (mm) and the seconds its evaluation took."""

    index: int
    values: dict[str, Any]
    verdicts: tuple[tuple[str, bool | None, str], ...]
    skipped: str
    min_clearance_mm: float
    wall_s: float
    text: str = ""

    @property
    def held(self) -> int:
        return sum(1 for _, m, _ in self.verdicts if m is True)

    @property
    def judged(self) -> int:
        return sum(1 for _, m, _ in self.verdicts if m is not None)


@dataclass(frozen=True)
class SearchResult:
    """A finished search: every reading scored or skipped, in draw order."""

    space: Space
    rows: list[Scored]
    wall_s: float
    workers: int
    client: Any = None  # the Dask client it ran on, if any

    @property
    def scored(self) -> list[Scored]:
        return [r for r in self.rows if not r.skipped]

    def best(self) -> Scored | None:
        """The reading with the most claims held; ties: the least index (deterministic)."""
        s = self.scored
        return max(s, key=lambda r: (r.held, -r.index)) if s else None


def lean_frame(traj: Any) -> pd.DataFrame:
    """The trajectory-frame columns the claims read (``Trajectory.frame`` names, SI), built
    from the records directly (the full frame costs more than the run)."""
    st = traj.steps
    n_links = len(st[0].clearance) if st else 0
    n = len(st[0].dq) if st else 0
    cols: dict[str, Any] = {
        "step": np.array([s.step for s in st]),
        "t": np.array([s.t for s in st]),
        "path_error": np.array([float(np.linalg.norm(s.ee - s.desired)) for s in st]),
        "redundant_joint": np.array([s.weighting.redundant_joint for s in st]),
    }
    dq = np.array([s.dq for s in st]).reshape(len(st), n)
    clear = np.array([s.clearance for s in st]).reshape(len(st), n_links)
    danger = np.array([s.danger for s in st]).reshape(len(st), n_links)
    for i in range(n):
        cols[f"dq_{i}"] = dq[:, i]
    for k in range(n_links):
        cols[f"clearance_{k}"] = clear[:, k]
        cols[f"danger_{k}"] = danger[:, k]
    return pd.DataFrame(cols)


_FREE_CACHE: dict[str, pd.DataFrame] = {}


def _reference() -> Any:
    import solvers

    return solvers.make("reference")


def _judge(
    text: str, free_text: str, case: str, claims: list[Claim], name: str
) -> tuple[list[Verdict], float]:
    sc = from_text(text, f"{name}.toml")
    frame = lean_frame(simulate(sc, _reference()))
    free = _FREE_CACHE.get(free_text)
    if free is None:
        free = lean_frame(simulate(from_text(free_text, f"{name}_free.toml"), _reference()))
        _FREE_CACHE[free_text] = free
    frames = {case: frame, f"{case}_free": free}
    clear = frame[[c for c in frame.columns if c.startswith("clearance_")]].to_numpy()
    mins = float(np.min(clear)) * 1e3 if clear.size and np.isfinite(clear).any() else math.inf
    return evaluate_all(claims, lambda s: frames.get(s)), mins


def _evaluate(job: tuple[int, dict[str, Any], dict[str, Any], Space, str, str]) -> Scored:
    index, values, case_data, space, rules_dir, claims_file = job
    t0 = time.perf_counter()
    case = str(case_data.get("name", Path(space.case).stem))  # the claims name the case
    claims = [c for c in load_claims(claims_file) if c.scenario in (case, f"{case}_free")]
    name = f"{case}{READING_SUFFIX}"
    try:
        r = build_reading(index, values, case_data, space.printed_start_mm, Path(rules_dir), name)
    except ReadingSkipped as exc:
        return Scored(index, values, (), str(exc) or "skipped", math.nan, 0.0)
    verdicts, mins = _judge(r.text, r.free_text, case, claims, name)
    return Scored(
        index,
        values,
        tuple((v.claim.id, v.match, v.measured) for v in verdicts),
        "",
        mins,
        time.perf_counter() - t0,
        r.text,
    )


def evaluate_readings(
    space: Space,
    readings: list[dict[str, Any]],
    rules_dir: Path,
    workers: int = 1,
    claims_file: Path | str | None = None,
    first_index: int = 0,
    client: Any = None,
) -> list[Scored]:
    """Score ``readings`` of ``space``'s case, in order (index = ``first_index`` + position).

    ``rules_dir``: where the scaled rule files and the readings' source names live (a
    folder every worker can read: with a remote Dask cluster, a shared one).
    ``workers`` > 1 runs them in that many processes; ``client`` (a
    ``distributed.Client``) runs them as Dask tasks instead. The result is the same.
    """
    from bench.results.claims import CLAIMS_FILE

    case_data = merged_data(space.case)
    cfile = str(claims_file or CLAIMS_FILE)
    rules_dir.mkdir(parents=True, exist_ok=True)
    jobs = [
        (first_index + i, v, case_data, space, str(rules_dir), cfile)
        for i, v in enumerate(readings)
    ]
    if client is not None:
        # scaled rule files are written here, before the tasks read them
        for v in readings:
            if "mf_scale" in v and float(v["mf_scale"]) != 1.0:
                scaled_rules(case_data["weighting"]["rules"], float(v["mf_scale"]), rules_dir)
        return list(client.gather(client.map(_evaluate, jobs, pure=False)))
    if workers <= 1 or len(jobs) <= 1:
        return [_evaluate(j) for j in jobs]
    chunk = max(1, len(jobs) // (workers * 8))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_evaluate, jobs, chunksize=chunk))


def run_search(
    space: Space,
    out: Path,
    workers: int | None = None,
    readings: int | None = None,
    seed: int | None = None,
    claims_file: Path | str | None = None,
    client: Any = None,
) -> SearchResult:
    """Draw the space's readings, score them all (then refine around the best ones for the
    space's ``[refine]`` rounds), and write ``out``: readings.csv (one row
    per reading: its values, scored or skipped with the reason, claims held and failed),
    verdicts.csv (reading, claim, match, measured), best.toml (the best reading's scenario)
    and search.json (space, seed, counts, wall time, readings per second)."""
    workers = workers or os.cpu_count() or 1
    seed = space.seed if seed is None else seed
    values = draw(space, readings, seed)
    t0 = time.perf_counter()
    rows = evaluate_readings(space, values, out / "rules", workers, claims_file, 0, client)
    ref = space.refine
    for rnd in range(int(ref["rounds"])):
        # the best readings so far (most claims, then least index), refined around
        top = sorted((r for r in rows if not r.skipped), key=lambda r: (-r.held, r.index))
        parents = [r.values for r in top[: int(ref["keep"])]]
        if not parents:
            break
        near = draw_near(
            space, parents, int(ref["readings"]), float(ref["shrink"]) / 2**rnd, [seed, rnd + 1]
        )
        rows += evaluate_readings(
            space, near, out / "rules", workers, claims_file, len(rows), client
        )
    wall = time.perf_counter() - t0
    res = SearchResult(space, rows, wall, workers, client)
    write_rows(rows, out, "readings")
    best = res.best()
    if best is not None:
        (out / "best.toml").write_text(
            f"# the best reading ({best.held} of {best.judged} claims) of bench fit, space "
            f"{space.path} (sha256 {space.sha256[:12]}), seed {seed}, "
            f"reading {best.index}\n{best.text}"
        )
    meta = {
        "case": space.case,
        "space": space.path,
        "space_sha256": space.sha256,
        "seed": seed,
        "refine": space.refine,
        "readings": len(rows),
        "scored": len(res.scored),
        "skipped": len(rows) - len(res.scored),
        "workers": workers,
        "engine": "local" if client is None else f"dask {client.scheduler.address}",
        "wall_s": round(wall, 3),
        "readings_per_s": round(len(rows) / wall, 3) if wall > 0 else None,
        "best": None
        if best is None
        else {"index": best.index, "held": best.held, "judged": best.judged, "values": best.values},
    }
    (out / "search.json").write_text(json.dumps(meta, indent=2) + "\n")
    return res


def write_rows(rows: list[Scored], out: Path, stem: str) -> None:
    """``<stem>.csv`` (a row per reading) and ``<stem>_verdicts.csv`` (a row per claim)."""
    out.mkdir(parents=True, exist_ok=True)
    table = []
    for r in rows:
        table.append(
            {
                "reading": r.index,
                **r.values,
                "status": "skipped" if r.skipped else "scored",
                "reason": r.skipped,
                "held": r.held if not r.skipped else None,
                "judged": r.judged if not r.skipped else None,
                "claims_held": " ".join(c for c, m, _ in r.verdicts if m is True),
                "claims_failed": " ".join(c for c, m, _ in r.verdicts if m is False),
                "min_clearance_mm": r.min_clearance_mm,
                "wall_s": round(r.wall_s, 4),
            }
        )
    pd.DataFrame(table).to_csv(out / f"{stem}.csv", index=False)
    verdicts = [
        {"reading": r.index, "claim": c, "match": m, "measured": text}
        for r in rows
        for c, m, text in r.verdicts
    ]
    pd.DataFrame(verdicts, columns=["reading", "claim", "match", "measured"]).to_csv(
        out / f"{stem}_verdicts.csv", index=False
    )
