"""Command line: ``python -m bench {list,run,report,compare,overhead,work-precision}``.

Bad input (unknown names, an unwritable --out, malformed options) gives one line
``error: ...`` naming what is wrong and what is valid, exit code 2, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, NoReturn, Sequence

from .errors import ReportError, RunError, SelectionError, UsageError

PROG = "python -m bench"
#: subcommands whose whole argument list belongs to another module's ``main(argv)``
DELEGATED_MAIN = {
    "overhead": "bench.experiments.overhead",
    "work-precision": "bench.experiments.work_precision",
    "dask-scaling": "bench.experiments.dask_scaling",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line instead of usage + message
        raise UsageError(f"{self.prog}: {message} (see --help)")


def _number(kind: type, valid: Callable[[Any], bool], expected: str) -> Callable[[str], Any]:
    """An argparse type: ``kind(text)`` that satisfies ``valid``, else 'expected ...'."""

    def parse(text: str) -> Any:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not valid(v):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text}")
        return v

    return parse


_positive_int = _number(int, lambda v: v >= 1, "a positive integer")
_warmup = _number(int, lambda v: v >= -1, "an integer >= -1 (-1: the whole sequence)")
_budget = _number(float, lambda v: 0 <= v < float("inf"), "seconds >= 0 (0: no budget)")


_positive_float = _number(float, lambda v: 0 < v < float("inf"), "a positive number of seconds")


def _add_cluster_options(r: argparse.ArgumentParser) -> None:
    """``run``'s Dask options (bench.distributed; docs/DISTRIBUTED.md)."""
    from .distributed import parse_cluster

    def cluster(text: str) -> int:
        try:
            return parse_cluster(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    g = r.add_mutually_exclusive_group()
    g.add_argument(
        "--cluster",
        type=cluster,
        default=None,
        metavar="local:N",
        help="run the jobs on a Dask LocalCluster of N single-threaded workers (N > 1: "
        "accuracy only, rows timing=false)",
    )
    g.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the jobs on the Dask cluster of this scheduler (e.g. tcp://host:8786)",
    )
    r.add_argument(
        "--connect-timeout",
        type=_positive_float,
        default=10.0,
        metavar="S",
        help="with --scheduler: give up after S s without a scheduler or a usable worker "
        "(default 10)",
    )
    r.add_argument(
        "--accuracy-only",
        action="store_true",
        help="with --cluster/--scheduler: jobs side by side on any worker, rows timing=false "
        "(default: timing jobs, one at a time per worker holding the resource timing=1)",
    )


def build_parser() -> argparse.ArgumentParser:
    from .suites import MODES, SUITES

    p = _Parser(
        prog=PROG,
        description="Benchmark of per-step QP solvers for fuzzy-weighted redundant-arm control.",
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    sub.add_parser(
        "list", help="shipped scenarios, solvers (available and not, with why), profiles, suites"
    )

    r = sub.add_parser("run", help="run a suite (or a selection) into a results folder")
    r.add_argument(
        "--suite",
        choices=list(SUITES),
        default=None,
        help="default lists of scenarios/solvers/profiles/modes (default: paper)",
    )
    r.add_argument(
        "--scenario",
        action="append",
        metavar="NAME[,NAME]",
        help="shipped name or scenario file; repeatable",
    )
    r.add_argument(
        "--solver", action="append", metavar="NAME[,NAME]", help="solver name, or all; repeatable"
    )
    r.add_argument(
        "--profile",
        action="append",
        metavar="NAME[,NAME]",
        help="tolerance profile, or all; repeatable",
    )
    r.add_argument(
        "--mode",
        action="append",
        choices=list(MODES),
        help="replay or closed_loop; repeatable (default both)",
    )
    r.add_argument(
        "--repeats",
        type=_positive_int,
        default=None,
        help="timed passes per replay job (default: the suite's)",
    )
    r.add_argument(
        "--warmup",
        type=_warmup,
        default=None,
        help="QPs in the untimed warm-up pass before timing (-1: the whole sequence; default 10)",
    )
    r.add_argument(
        "--pass-budget",
        type=_budget,
        default=None,
        metavar="S",
        help="no new timed replay pass starts after S s of timed passes (at least one; 0: always "
        "--repeats; default 1)",
    )
    r.add_argument(
        "--out", type=Path, default=None, help="results folder (default results/<suite>-<UTC time>)"
    )
    r.add_argument(
        "--resume", action="store_true", help="finish the jobs of --out that have no ledger row"
    )
    r.add_argument(
        "--timeout",
        type=_positive_float,
        default=120.0,
        help="seconds per job before its worker is killed (default 120)",
    )
    r.add_argument(
        "--jobs",
        type=_positive_int,
        default=1,
        help="workers side by side; > 1 is for accuracy only (rows marked timing=false)",
    )
    r.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed for random and numpy.random in each worker (default 0)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar: one log line per job")
    _add_cluster_options(r)

    rep = sub.add_parser("report", help="write the Markdown report of a results folder")
    rep.add_argument("results_dir", type=Path)
    rep.add_argument(
        "--out",
        type=Path,
        default=None,
        help="report .md file or folder (default: inside RESULTS_DIR)",
    )
    rep.add_argument(
        "--work-precision",
        type=Path,
        default=None,
        metavar="CSV",
        help="summary.csv of `python -m bench work-precision` to include (default: one in "
        "RESULTS_DIR)",
    )

    cmp_ = sub.add_parser(
        "compare", help="compare two results folders; nonzero exit on a regression"
    )
    cmp_.add_argument("dir_a", type=Path)
    cmp_.add_argument("dir_b", type=Path)
    cmp_.add_argument(
        "--out", type=Path, default=None, help="write the comparison here (default: stdout)"
    )

    for name in DELEGATED_MAIN:
        sub.add_parser(name, help=f"see `{PROG} {name} --help`", add_help=False)
    return p


# ---------------------------------------------------------------- list


def cmd_list() -> int:
    import scenarios
    import solvers

    from .suites import SUITES

    print("scenarios:")
    for name in scenarios.names():
        print(f"  {name}")
    print("solvers available:")
    for name in solvers.available():
        print(f"  {name:28s} {solvers.solver_class(name).how}")
    unavail = solvers.unavailable()
    print("solvers unavailable:" + ("" if unavail else " none"))
    for name, why in unavail.items():
        print(f"  {name:28s} {why}")
    print("profiles:")
    for name, prof in solvers.profiles().items():
        print(f"  {name:8s} tolerance {prof.tolerance:.0e}  {prof.description}")
    print("suites:")
    for s in SUITES.values():
        print(f"  {s.name:8s} {s.description}")
    return 0


# ---------------------------------------------------------------- run


def _load_scenarios(names: list[str], api: Any) -> tuple[list[str], dict[str, Any]]:
    """Resolve --scenario values (shipped names or files) to loaded scenarios."""
    shipped = list(api.names())
    loaded: dict[str, Any] = {}
    keys: list[str] = []
    for value in names:
        if value in shipped:
            sc = api.load(value)
        elif Path(value).is_file():
            try:
                sc = api.load(value)
            except ValueError as exc:
                raise UsageError(f"--scenario {value}: {exc}") from None
        else:
            raise UsageError(
                f"unknown scenario {value!r}; valid: {', '.join(shipped)} (or a scenario file)"
            )
        key = getattr(sc, "name", value)
        if (
            key in loaded
            and loaded[key] is not sc
            and getattr(loaded[key], "source", None) != getattr(sc, "source", None)
        ):
            raise UsageError(f"two scenarios are named {key!r} ({value}); rename one")
        loaded[key] = sc
        keys.append(key)
    return keys, loaded


def cmd_run(
    args: argparse.Namespace,
    argv: list[str],
    api: Any = None,
    log: Callable[[str], None] | None = None,
) -> int:
    from . import runner
    from .suites import Job, get_suite, resolve, split_values

    if api is None:
        import scenarios as api  # noqa: N813 - the scenarios package is the default API

    selection_given = any(
        v is not None for v in (args.suite, args.scenario, args.solver, args.profile, args.mode)
    )
    if args.resume and args.out is None:
        raise UsageError("--resume needs --out DIR (the results folder to finish)")
    stored: dict[str, Any] | None = None
    if args.resume:
        try:
            stored = runner.read_meta(args.out).get("plan")
        except RunError as exc:
            raise UsageError(str(exc)) from None
        if not stored:
            raise UsageError(f"--resume: {args.out}/meta.json holds no plan")

    if stored is not None and not selection_given:
        suite = stored["suite"]
        jobs = [Job.from_id(j) for j in stored["jobs"]]
        scen_names = list(dict.fromkeys(j.scenario for j in jobs))
    else:
        suite = args.suite or "paper"
        try:
            s = get_suite(suite)
        except SelectionError as exc:
            raise UsageError(str(exc)) from None
        scen_names = split_values(args.scenario) or list(s.scenarios)
    keys, loaded = _load_scenarios(scen_names, api)
    if not (args.resume and not selection_given):
        try:
            jobs = resolve(suite, keys, args.solver, args.profile, args.mode, valid_scenarios=keys)
        except SelectionError as exc:
            raise UsageError(str(exc)) from None
    else:
        import solvers

        missing = sorted({j.solver for j in jobs} - set(solvers.available()))
        if missing:
            raise UsageError(
                f"--resume: solver(s) {', '.join(missing)} of the stored plan are not available "
                "here"
            )

    def pick(name: str, default: Any) -> Any:
        given = getattr(args, name)
        if given is not None:
            return given
        if stored is not None:
            return stored.get({"warmup": "warmup_steps"}.get(name, name), default)
        return default

    opts = runner.RunOptions(
        repeats=pick("repeats", get_suite(suite).repeats),
        warmup_steps=pick("warmup", 10),
        pass_budget=pick("pass_budget", 1.0),
        timeout=args.timeout,
        parallel=args.jobs,
        seed=pick("seed", 0),
        quiet=args.quiet,
    )
    out = args.out or Path("results") / f"{suite}-{datetime.now(timezone.utc):%Y%m%dT%H%M%SZ}"
    run_args = (out, suite, jobs, loaded, opts, api)
    run_kwargs: dict[str, Any] = {"argv": [PROG, *argv], "resume": args.resume, "log": log}
    r: runner.Runner
    if args.cluster is not None or args.scheduler is not None:
        from .distributed import ClusterOptions, DaskRunner

        if args.jobs != 1:
            raise UsageError(
                "--jobs is the local runner's; with --cluster local:N the workers are N, with "
                "--scheduler the cluster's (--accuracy-only runs them side by side)"
            )
        c = ClusterOptions(
            local_workers=args.cluster,
            scheduler=args.scheduler,
            connect_timeout=args.connect_timeout,
            accuracy_only=args.accuracy_only,
        )
        r = DaskRunner(*run_args, cluster=c, **run_kwargs)
    elif args.accuracy_only:
        raise UsageError("--accuracy-only is for --cluster/--scheduler; locally use --jobs N")
    else:
        r = runner.Runner(*run_args, **run_kwargs)
    try:
        result = r.run()
    except RunError as exc:
        raise UsageError(str(exc)) from None
    print(_summary_line(result), file=sys.stderr)
    for job_id, outcome, msg in result.failed:
        print(f"  {outcome:9s} {job_id}: {msg}", file=sys.stderr)
    print(str(result.out_dir))
    return 130 if result.interrupted else 0


def _summary_line(result: Any) -> str:
    counts = ", ".join(f"{v} {k}" for k, v in sorted(result.outcomes.items())) or "nothing to run"
    skipped = f" ({result.skipped} already done)" if result.skipped else ""
    return (
        f"{result.planned} jobs{skipped}: {counts} in {result.wall_time:.1f} s -> {result.out_dir}"
    )


# ---------------------------------------------------------------- report / compare


def cmd_report(args: argparse.Namespace) -> int:
    from . import report

    _check_results_dir(args.results_dir)
    if args.work_precision is not None and not args.work_precision.is_file():
        raise UsageError(f"--work-precision: no such file {args.work_precision}")
    try:
        written = report.write_report(
            args.results_dir, args.out, work_precision=args.work_precision
        )
    except ReportError as exc:
        raise UsageError(str(exc)) from None
    print(str(written or args.out or args.results_dir))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    _check_results_dir(args.dir_a)
    _check_results_dir(args.dir_b)
    from .compare import compare

    return int(compare(args.dir_a, args.dir_b, args.out))


def _check_results_dir(path: Path) -> None:
    if not (path / "jobs.parquet").is_file():
        raise UsageError(
            f"{path}: not a results folder (no jobs.parquet); run `{PROG} run --out {path}` first"
        )


# ---------------------------------------------------------------- entry point


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] in DELEGATED_MAIN:
            rc = importlib.import_module(DELEGATED_MAIN[argv[0]]).main(argv[1:])
            return int(rc or 0)
        args = build_parser().parse_args(argv)
        if args.command == "list":
            return cmd_list()
        if args.command == "run":
            return cmd_run(args, argv)
        if args.command == "report":
            return cmd_report(args)
        if args.command == "compare":
            return cmd_compare(args)
        raise UsageError(f"unknown command {args.command!r}")  # argparse already rejects these
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help exits 0 through argparse
        return int(exc.code or 0) if isinstance(exc.code, int) else 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
