"""``python -m bench export DIR --format qpbenchmark --out FILE``: a run's QPs as a test set
that qpbenchmark (the qpsolvers project's benchmark, PyPI ``qpbenchmark``) runs unchanged.

qpbenchmark loads a test set from a Python file (``qpbenchmark FILE.py run``: the file's
name, title-cased without underscores, is the name of its ``TestSet`` class) and ships
``qpbenchmark.ParquetTestSet``, which reads problems from a Parquet file with one row per
problem and the columns of ``qpbenchmark.problem_list.ProblemList.KEYS``: ``P, q, G, h, A,
b, lb, ub`` (arrays flattened row-major; a matrix's rows are its size over ``len(q)``;
null when absent) and ``name``. The export writes exactly that Parquet file (``FILE``,
which must end in ``.parquet``) and, beside it, the test-set module ``<stem>.py`` whose
class subclasses ``ParquetTestSet`` on it, so that (``qpbenchmark_command``)::

    qpbenchmark <stem>.py --results-path <stem>_results.csv run --settings mid_accuracy \
        --author fuzzy-nn-qp-bench

runs it like any other test set, without a terminal: every available solver on every
problem, then qpbenchmark's report ``<stem>.md`` beside the results CSV. The module
declares only the settings group ``QPBENCHMARK_SETTINGS`` (qpbenchmark's own tolerances
and solver settings for it): qpbenchmark's report has a column for every group a test set
declares and fails (``KeyError``) on one the results lack, so a test set declaring all four
of qpbenchmark's groups could not be reported after a ``--settings mid_accuracy`` run.
Without ``--author`` the report asks for a GitHub user name on standard input.

Each per-step QP (``solvers.StepQP``: minimise ``sum G_i (u_i - uhat_i)^2`` s.t. ``A u = b``,
``lb <= u <= ub``, ``C u <= d``) is written in qpsolvers' form ``1/2 u'Pu + q'u`` with
``P = 2 diag(G)``, ``q = -2 G uhat`` (``StepQP.P``, ``StepQP.q``; the constant is dropped),
``G, h = C, d``. Problems are the results folder's stored QPs (``problems.parquet``) of
finished jobs: the replay sequences by default (every solver of the run solved exactly
these), the closed-loop ones on request (each solver's own); a problem is named
``<scenario>_<mode>[_<source>]_<step>`` (source: the solver whose closed loop made it).

``qpbenchmark_criterion_rates`` gives this project's success rates by qpbenchmark's
criterion on the same problems, for comparing the two benchmarks' verdicts.
"""

from __future__ import annotations

import keyword
import re
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from bench.results import folder as results_folder
from bench.results import storage
from bench.results.rows import qp_of_row
from solvers.kkt import residuals

from .arguments import OneLineParser
from .errors import BenchError

#: the formats ``export`` writes
FORMATS = ("qpbenchmark",)

#: the problem columns of qpbenchmark's Parquet test sets (``ProblemList.KEYS``), in order
QPBENCHMARK_KEYS = ("P", "q", "G", "h", "A", "b", "lb", "ub", "name")

#: the modes whose stored QPs can be exported
EXPORT_MODES = ("replay", "closed_loop")

#: the qpbenchmark settings group the exported test set declares and its command runs: the
#: one whose thresholds (1e-6) the project's mid profile mirrors (bench/results/qpb_criterion.toml)
QPBENCHMARK_SETTINGS = "mid_accuracy"

#: the author field of qpbenchmark's report (it asks on standard input without one)
QPBENCHMARK_AUTHOR = "fuzzy-nn-qp-bench"


class ExportError(BenchError, ValueError):
    """A request ``export`` cannot fulfil (bad folder, option or output name)."""


@dataclass(frozen=True)
class Export:
    """What ``export_qpbenchmark`` wrote.

    Attributes
    ----------
    parquet, module : Path
        The problems file and the test-set module beside it.
    class_name : str
        The ``TestSet`` class in ``module`` (the name qpbenchmark derives from the file).
    problems : pandas.DataFrame
        One row per exported problem: its ``problems.parquet`` row (``scenario, source,
        profile, mode, step``, the QP's arrays, ``u_ref``) with its exported ``name``.
    """

    parquet: Path
    module: Path
    class_name: str
    problems: pd.DataFrame


def test_set_class_name(stem: str) -> str:
    """The class name qpbenchmark's loader looks for in ``<stem>.py``
    (``qpbenchmark.benchmark.load_test_set``: title case, underscores dropped)."""
    return stem.title().replace("_", "")


def _check_out(out: Path) -> str:
    if out.suffix != ".parquet":
        raise ExportError(f"export --out {out}: must end in .parquet (qpbenchmark's format)")
    stem = out.stem
    cls = test_set_class_name(stem)
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", stem) or keyword.iskeyword(stem):
        raise ExportError(
            f"export --out {out}: the file name {stem!r} must be a Python module name "
            "(letters, digits, underscores; not starting with a digit): qpbenchmark imports "
            f"{stem}.py"
        )
    if not cls.isidentifier():
        raise ExportError(f"export --out {out}: {stem!r} gives no valid class name ({cls!r})")
    return cls


def stored_problems(
    results_dir: Path, modes: Sequence[str] = ("replay",), profile: str | None = None
) -> pd.DataFrame:
    """The stored QPs (``problems.parquet`` rows) of the finished jobs of ``results_dir``
    in ``modes`` (and ``profile``: closed-loop problems are per profile; replay sources
    are stored once under the reference's profile), sorted by mode, scenario, source, step.

    Raises
    ------
    ExportError
        When the folder is no results folder, is damaged, or holds no such problem.
    """
    for mode in modes:
        if mode not in EXPORT_MODES:
            raise ExportError(f"export --mode {mode!r}: valid: {', '.join(EXPORT_MODES)}")
    ledger = results_folder.verified_ledger(results_dir, ExportError)
    probs = storage.read_table(results_dir, storage.PROBLEMS, keys=results_folder.done_keys(ledger))
    sel = probs[probs["mode"].isin(list(modes))]
    if profile is not None:
        sel = sel[(sel["mode"] == "replay") | (sel["profile"] == profile)]
    if sel.empty:
        raise ExportError(
            f"{results_dir}/problems.parquet: no stored problem of mode(s) {', '.join(modes)}"
        )
    return sel.sort_values(["mode", "scenario", "source", "step"]).reset_index(drop=True)


def problem_name(scenario: str, mode: str, source: str, step: int) -> str:
    """``<scenario>_<mode>[_<source>]_<step>``: unique within an export (the replay
    problems of a scenario are one sequence; closed-loop ones are each solver's own)."""
    tail = "" if mode == "replay" else f"_{source}"
    return f"{scenario}_{mode}{tail}_{step:05d}"


def qpbenchmark_frame(probs: pd.DataFrame) -> pd.DataFrame:
    """``probs`` (``stored_problems`` rows) in qpbenchmark's Parquet test-set columns
    (``QPBENCHMARK_KEYS``): P = 2 diag(G), q = -2 G uhat, G/h = C/d (null without rows),
    A/b (null without equality rows), lb/ub; matrices flattened row-major."""
    out: dict[str, list] = {k: [] for k in QPBENCHMARK_KEYS}
    row: Any
    for row in probs.itertuples(index=False):
        qp = qp_of_row(row)
        out["P"].append(np.asarray(qp.P, dtype=float).ravel())
        out["q"].append(np.asarray(qp.q, dtype=float))
        rows = qp.C is not None and qp.p > 0
        out["G"].append(np.asarray(qp.C, dtype=float).ravel() if rows else None)
        out["h"].append(np.asarray(qp.d, dtype=float) if rows else None)
        out["A"].append(np.asarray(qp.A, dtype=float).ravel() if qp.m else None)
        out["b"].append(np.asarray(qp.b, dtype=float) if qp.m else None)
        out["lb"].append(np.asarray(qp.lb, dtype=float))
        out["ub"].append(np.asarray(qp.ub, dtype=float))
        out["name"].append(
            problem_name(str(row.scenario), str(row.mode), str(row.source), int(row.step))
        )
    return pd.DataFrame(out)


_MODULE = '''"""{title}: test set exported by fuzzy-nn-qp-bench (python -m bench export).

{count} per-step QPs of {source}. Run with qpbenchmark:

    {command}

or ``python {stem}.py run --author {author}`` (results in {stem}_results.csv beside this
file, qpbenchmark's report in {stem}.md beside them).
"""

from pathlib import Path

from qpbenchmark import ParquetTestSet

#: the settings groups declared (qpbenchmark's: default, low_accuracy, mid_accuracy,
#: high_accuracy). qpbenchmark's report needs results for every group declared: add one
#: here to run it (without --settings, or once per group) and report it.
SETTINGS = {settings!r}


class {cls}(ParquetTestSet):
    """The exported problems ({parquet}), with qpbenchmark's own tolerances and solver
    settings for the groups of SETTINGS."""

    @property
    def description(self) -> str:
        return "{description}"

    @property
    def title(self) -> str:
        return "{title}"

    @property
    def sparse_only(self) -> bool:
        return False

    def define_solver_settings(self) -> None:
        # qpbenchmark defines every group's settings from its tolerances (all of them,
        # "default" included), so both are cut down to SETTINGS only once both are defined
        super().define_solver_settings()
        self.solver_settings = {{k: self.solver_settings[k] for k in SETTINGS}}
        self.tolerances = {{k: self.tolerances[k] for k in SETTINGS}}

    def __init__(self):
        super().__init__(Path(__file__).resolve().with_name("{parquet}"))


if __name__ == "__main__":
    from qpbenchmark.benchmark import main

    here = Path(__file__).resolve()
    main(test_set_path=here, results_path=here.with_name("{stem}_results.csv"))
'''


def qpbenchmark_command(module: Path) -> list[str]:
    """The command line that runs the exported test set ``module`` (``<stem>.py``) with
    qpbenchmark and writes its report, without a terminal: results in
    ``<stem>_results.csv`` and the report ``<stem>.md`` beside ``module``."""
    results = module.with_name(f"{module.stem}_results.csv")
    run = ["run", "--settings", QPBENCHMARK_SETTINGS, "--author", QPBENCHMARK_AUTHOR]
    return ["qpbenchmark", str(module), "--results-path", str(results), *run]


def export_qpbenchmark(
    results_dir: Path,
    out: Path,
    modes: Sequence[str] = ("replay",),
    profile: str | None = None,
    max_problems: int | None = None,
) -> Export:
    """Write the stored QPs of ``results_dir`` as a qpbenchmark test set (module doc).

    Parameters
    ----------
    results_dir : Path
        A results folder of ``python -m bench run``.
    out : Path
        The Parquet file to write (``.parquet``, a Python module name as its stem); the
        test-set module ``<stem>.py`` is written beside it.
    modes : sequence of str
        Which stored problems: ``replay`` (default) and/or ``closed_loop``.
    profile : str, optional
        Closed-loop problems of this profile only (default: every profile).
    max_problems : int, optional
        The first this many problems (in the sorted order of ``stored_problems``).

    Returns
    -------
    Export
        The files written and the keys of every exported problem.
    """
    cls = _check_out(out)
    if max_problems is not None and max_problems < 1:
        raise ExportError(f"export --max-problems {max_problems}: must be at least 1")
    probs = stored_problems(results_dir, modes, profile)
    if max_problems is not None:
        probs = probs.iloc[:max_problems].reset_index(drop=True)
    frame = qpbenchmark_frame(probs)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    frame.to_parquet(tmp, engine="pyarrow", index=False)
    tmp.replace(out)
    module = out.with_suffix(".py")
    scen = ", ".join(sorted(set(probs["scenario"])))
    title = f"Fuzzy-weighted redundant-arm per-step QPs ({out.stem})"
    text = _MODULE.format(
        title=title,
        count=len(frame),
        source=f"{results_dir.name} ({', '.join(modes)}; scenarios {scen})",
        stem=out.stem,
        command=shlex.join(qpbenchmark_command(Path(module.name))),
        author=QPBENCHMARK_AUTHOR,
        settings=(QPBENCHMARK_SETTINGS,),
        cls=cls,
        parquet=out.name,
        description=(
            f"{len(frame)} per-step QPs of collision-free redundant-arm control "
            f"(fuzzy weighting, Hyun, Suh, Kim), from the {', '.join(modes)} runs of "
            f"{scen}."
        ).replace('"', "'"),
    )
    storage.write_text_atomic(text, module)
    return Export(out, module, cls, probs.assign(name=frame["name"]))


def qpbenchmark_criterion_rates(
    steps: pd.DataFrame, problems: pd.DataFrame, tolerance: float
) -> pd.Series:
    """This project's success rate per solver by qpbenchmark's criterion, on ``problems``
    (``Export.problems``: the exported problems' stored rows; its replay ones are
    compared), from the stored steps (``steps.parquet`` rows).

    The one place the comparison with qpbenchmark reads its rates from. Where the steps
    carry the ``qpb_success`` column (primal residual, dual residual and duality
    gap from the returned duals, each within the tolerance) it is used as stored. Until
    then the rate is recomputed from the stored answer ``u``: found (a vector returned),
    primal residual (equality, bound, row violation) within ``tolerance``, and the dual
    residual bounded by ``solvers.kkt``'s stationarity residual with bound multipliers
    estimated at the answer (active within ``tolerance``); the duality gap is not
    checkable without duals and counts as met. A step counts once (its first repeat).

    Returns
    -------
    pandas.Series
        Solver -> fraction of the problems that pass (0 to 1).
    """
    rp = problems[problems["mode"] == "replay"]
    keys = set(zip(rp["scenario"], rp["step"]))
    st = steps[(steps["mode"] == "replay") & (steps["repeat"] == steps["repeat"].min())]
    st = st[[k in keys for k in zip(st["scenario"], st["step"])]]
    if "qpb_success" in st:
        ok = st["qpb_success"].astype(bool)
    else:
        probs: dict[tuple[str, int], Any] = {}
        r: Any
        for r in rp.itertuples(index=False):
            probs[(str(r.scenario), int(r.step))] = r
        ok = pd.Series(
            [
                _proxy_pass(probs, str(sc), int(k), u, tolerance)
                for sc, k, u in zip(st["scenario"], st["step"], st["u"])
            ],
            index=st.index,
            dtype=bool,
        )
    return ok.groupby(st["solver"]).mean()


def _proxy_pass(probs: dict, scenario: str, step: int, u: Any, tolerance: float) -> bool:
    vec = np.asarray(u, dtype=float)
    if vec.size == 0:
        return False
    row = probs.get((scenario, step))
    if row is None:
        return False
    res = residuals(qp_of_row(row), vec, active_tol=tolerance)
    primal = max(res.equality, res.bound, res.inequality)
    return bool(primal <= tolerance and res.stationarity <= tolerance)


# ---------------------------------------------------------------- command line


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m bench export DIR --format qpbenchmark --out FILE``."""

    ap = OneLineParser(
        prog="python -m bench export",
        description="write a results folder's per-step QPs as a test set another benchmark runs",
    )
    ap.add_argument("results_dir", type=Path, metavar="DIR", help="a results folder")
    ap.add_argument("--format", choices=FORMATS, required=True, help="the test-set format")
    ap.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="FILE",
        help="the .parquet file to write (its test-set module <stem>.py is written beside it)",
    )
    ap.add_argument(
        "--mode",
        default="replay",
        help="replay (default), closed_loop, or both comma-separated: which stored QPs",
    )
    ap.add_argument(
        "--profile", default=None, help="closed-loop problems of this profile only (default all)"
    )
    ap.add_argument(
        "--max-problems", type=int, default=None, help="only the first N problems (a smoke test)"
    )
    args = ap.parse_args(list(argv) if argv is not None else None)
    modes = [m.strip() for m in args.mode.split(",") if m.strip()]
    exp = export_qpbenchmark(args.results_dir, args.out, modes, args.profile, args.max_problems)
    print(
        f"{len(exp.problems)} problems -> {exp.parquet} (test set {exp.module}, {exp.class_name})"
    )
    print(f"run it: {shlex.join(qpbenchmark_command(exp.module))}")
    return 0
