"""Command line: ``python -m bench {list,run,scenario,report,compare,overhead,work-precision,
                 dask-scaling,batch,step-profile}``.

Bad input (unknown names, an unwritable --out, malformed options) gives one line
``error: ...`` naming what is wrong and what is valid, exit code 2, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

from bench.arguments import PROG, OneLineParser, number, parse_cluster
from bench.errors import ReportError, RunError, SelectionError, UsageError
from bench.plan.scenario_api import ScenarioAPI
from solvers.errors import ArmBenchError

if TYPE_CHECKING:  # the run stack is imported when a command needs it, not to parse one
    from bench.plan.suites import Job
    from bench.run.executors import Executor
    from bench.run.runner import RunOptions

#: subcommands whose whole argument list belongs to another module's ``main(argv)``
DELEGATED_MAIN = {
    "overhead": "bench.experiments.overhead",
    "work-precision": "bench.experiments.work_precision",
    "dask-scaling": "bench.experiments.dask_scaling",
    "export": "bench.export",
    "fit": "bench.fit.cli",  # search the paper's open readings (bench/fit/)
    "batch": "bench.experiments.batch",
    "step-profile": "bench.experiments.step_profile",
}


_positive_int = number(int, lambda v: v >= 1, "a positive integer")
_warmup = number(int, lambda v: v >= -1, "an integer >= -1 (-1: the whole sequence)")
_budget = number(float, lambda v: 0 <= v < float("inf"), "seconds >= 0 (0: no budget)")


_positive_float = number(float, lambda v: 0 < v < float("inf"), "a positive number of seconds")

#: most seeds one --seeds may name: each is a generated scenario and its jobs (the
#: shipped suites use 50)
MAX_SEEDS = 1000
#: seconds per job before its worker is killed, for a suite that sets no timeout
DEFAULT_TIMEOUT = 120.0


def _scheduler_address(text: str) -> str:
    """An argparse type: a Dask address ``[PROTOCOL://]HOST:PORT`` with PORT in 1..65535
    (Dask's own parser raised ValueError tracebacks on a missing or bad port)."""
    _, sep, rest = text.rpartition("://")
    host, colon, port = (rest if sep else text).rpartition(":")
    if not (host and colon and port.isdigit() and 1 <= int(port) <= 65535):
        raise argparse.ArgumentTypeError(
            f"expected [PROTOCOL://]HOST:PORT with PORT in 1..65535 (e.g. tcp://host:8786), "
            f"got {text!r}"
        )
    return text


def _joint_count(text: str) -> int:
    """An argparse type: a number of joints in 2..MAX_LINKS (the scenario files' maximum)."""
    from scenarios.config import MAX_LINKS

    return int(
        number(int, lambda v: 2 <= v <= MAX_LINKS, f"a number of joints in 2..{MAX_LINKS}")(text)
    )


def _add_cluster_options(r: argparse.ArgumentParser) -> None:
    """``run``'s Dask options (bench.run.executors.dask; docs/DISTRIBUTED.md)."""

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
        type=_scheduler_address,
        default=None,
        metavar="ADDRESS",
        help="run the jobs on the Dask cluster of this scheduler (e.g. tcp://host:8786)",
    )
    r.add_argument(
        "--connect-timeout",
        type=_positive_float,
        default=10.0,
        metavar="S",
        help="with --scheduler: give up after S s without a scheduler that answers as Dask, "
        "or without a usable worker (default 10)",
    )
    r.add_argument(
        "--accuracy-only",
        action="store_true",
        help="with --cluster/--scheduler: jobs side by side on any worker, rows timing=false "
        "(default: timing jobs, one at a time per worker holding the resource timing=1)",
    )


def build_parser() -> argparse.ArgumentParser:
    from bench.plan.suites import MODES, SUITES
    from scenarios.config import MAX_LINKS

    p = OneLineParser(
        prog=PROG,
        description="Benchmark of per-step QP solvers for fuzzy-weighted redundant-arm control.",
    )
    sub = p.add_subparsers(
        dest="command", required=True, parser_class=OneLineParser, metavar="COMMAND"
    )

    sub.add_parser(
        "list",
        help="shipped scenarios, families, solvers (available and not, with why), profiles, suites",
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
        metavar="MODE[,MODE]",
        help=f"{' or '.join(MODES)}; repeatable (default both)",
    )
    r.add_argument(
        "--formulation",
        action="append",
        metavar="KIND[,KIND]",
        help="run each scenario under each formulation kind (fuzzy_weighting, velocity_damper, "
        "both; +soft or +yield for soft or yielding tracking; variants named SCENARIO@KIND); "
        "repeatable (default: the suite's, else each scenario's own)",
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
        default=None,
        help="seconds per job before its worker is killed, the job then recorded timed_out "
        f"(default: the suite's timeout, else {DEFAULT_TIMEOUT:g})",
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
    r.add_argument(
        "--interleave",
        action="store_const",
        const=True,
        default=None,
        help="time the replay jobs of each scenario and profile interleaved: every solver "
        "solves step k before any solves step k+1 (default: each job's passes alone)",
    )
    _add_cluster_options(r)
    r.add_argument(
        "--family",
        default=None,
        metavar="F",
        help="run scenarios generated from family F (scenarios/data/families/F.toml or a path); "
        "without --suite, the scale suite's solvers, profiles and modes",
    )
    r.add_argument(
        "--seeds",
        default=None,
        metavar="0-49",
        help=f"seeds of --family (ranges, commas; at most {MAX_SEEDS} seeds; default 0)",
    )
    r.add_argument(
        "--n",
        default=None,
        metavar="3,7,20",
        help=f"joint counts of --family, each 2..{MAX_LINKS} (default: drawn)",
    )

    g = sub.add_parser(
        "scenario", help="write the scenario file of a family and seed (loads back to it)"
    )
    g.add_argument("--family", required=True, metavar="F", help="family name or file")
    g.add_argument("--seed", type=int, required=True, help="seed (>= 0)")
    g.add_argument(
        "--n",
        type=_joint_count,
        default=None,
        help=f"number of joints, 2..{MAX_LINKS} (default: drawn)",
    )
    g.add_argument("--out", type=Path, required=True, help="scenario file to write (.toml)")

    rep = sub.add_parser("report", help="write the Markdown report of a results folder")
    rep.add_argument("results_dir", type=Path)
    rep.add_argument(
        "--out",
        type=Path,
        default=None,
        help="report .md file or folder (default: inside RESULTS_DIR)",
    )
    rep.add_argument(
        "--no-animation",
        action="store_true",
        help="no animated GIF (each is sampled to at most 160 frames otherwise)",
    )
    rep.add_argument(
        "--work-precision",
        type=Path,
        default=None,
        metavar="CSV",
        help="summary.csv of `python -m bench work-precision` to include (default: one in "
        "RESULTS_DIR)",
    )
    for flag, what in (
        ("--solver", "a solver or a solver group (active-set, network, ...)"),
        ("--scenario", "a scenario"),
        ("--family", "a scenario family (a generated family, or a case: case_i)"),
    ):
        rep.add_argument(
            flag,
            action="append",
            default=[],
            metavar="NAME",
            help=f"focus on {what}; repeat or comma-separate for several (default: all)",
        )
    rep.add_argument(
        "--summary-only",
        action="store_true",
        help="only the findings and the headline tables (no figures, no per-scenario detail)",
    )

    cmp_ = sub.add_parser(
        "compare", help="compare two results folders; nonzero exit on a regression"
    )
    cmp_.add_argument("dir_a", type=Path)
    cmp_.add_argument("dir_b", type=Path)
    cmp_.add_argument(
        "--out", type=Path, default=None, help="write the comparison here (default: stdout)"
    )
    cmp_.add_argument(
        "--allow-protocol-mismatch",
        action="store_true",
        help="compare the timings of runs timed under different protocols (alone vs "
        "interleaved, jobs side by side); default: only their accuracy is compared",
    )

    for name in DELEGATED_MAIN:
        sub.add_parser(name, help=f"see `{PROG} {name} --help`", add_help=False)
    return p


# ---------------------------------------------------------------- list


def _list_spatial_families() -> None:
    """The spatial families (scenarios/data/families/spatial/), under the planar ones."""
    from scenarios.spatial.families import load_spatial_family, spatial_families

    for name in spatial_families():
        print(f"  {name:8s} {load_spatial_family(name).description} (spatial)")


def cmd_list() -> int:
    import scenarios
    import solvers
    from bench.cli import solver_list
    from bench.plan.suites import SUITES

    print("scenarios:")
    for name in scenarios.names():
        print(f"  {name}")
    print("families (python -m bench scenario / run --family):")
    for name in scenarios.families():
        print(f"  {name:8s} {scenarios.load_family(name).description}")
    _list_spatial_families()
    listed = solver_list.listing()  # kept on disk: no solver library imported to list
    print("solvers available:")
    for name, how in sorted(listed.available.items()):
        print(f"  {name:28s} {how}")
    unavail = dict(sorted(listed.unavailable.items()))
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


def _load_scenarios(
    names: list[str], api: ScenarioAPI, results_dir: Path | None = None
) -> tuple[list[str], dict[str, Any]]:
    """Resolve --scenario values (shipped names or files) to loaded scenarios; on resume a
    name may also be a scenario file the results folder kept (``storage.scenario_file``)."""
    from bench.results.storage import scenario_file

    shipped = list(api.names())
    loaded: dict[str, Any] = {}
    keys: list[str] = []
    for value in names:
        kept = scenario_file(results_dir, value) if results_dir is not None else None
        if value in shipped:
            sc = api.load(value)
        elif kept is not None and kept.is_file():
            sc = api.load(kept)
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


def _rebuild_variants(
    variants: dict[str, list[str]], api: ScenarioAPI, results_dir: Path
) -> dict[str, Any]:
    """The formulation variants a resumed run recorded (``plan.formulations``): rebuilt from
    their scenario when it loads by the name given, else from the file the folder kept."""
    from bench.plan import formulations

    out: dict[str, Any] = {}
    for name, (value, kind) in variants.items():
        try:
            out.update(formulations.rebuild({name: [value, kind]}, api))
        except SelectionError as exc:
            raise UsageError(str(exc)) from None
        except (OSError, ValueError):  # a generated scenario: no file of its own to load
            out.update(_load_scenarios([name], api, results_dir)[1])
    return out


@dataclass
class RunPlan:
    """What ``bench run`` is to do, from its arguments (and, on ``--resume``, the stored
    plan): the jobs in planned order, the scenarios they name and the run's options."""

    out: Path
    suite: str
    jobs: list[Job]
    scenarios: dict[str, Any]
    opts: RunOptions
    resume: bool


def cmd_run(
    args: argparse.Namespace,
    argv: list[str],
    api: ScenarioAPI | None = None,
    log: Callable[[str], None] | None = None,
) -> int:
    """``bench run``: build the plan, choose the executor, run the plan (module docs)."""
    if api is None:
        import scenarios  # the scenarios package is the default API

        api = scenarios
    plan = plan_from_args(args, api)
    executor = executor_from_args(args)
    return run_plan(plan, api, executor, [PROG, *argv], log)


def plan_from_args(args: argparse.Namespace, api: ScenarioAPI) -> RunPlan:
    """The run's plan from ``run``'s arguments: the suite or the selection given, or the
    plan stored in ``--out``'s meta.json on a bare ``--resume``. UsageError (one line)
    naming the option and value when they select nothing runnable."""
    from bench.plan.suites import get_suite, split_values
    from bench.run import runner

    for option in ("scenario", "solver", "profile", "mode", "formulation"):
        given = getattr(args, option)
        if given is not None and split_values(given) is None:
            # an empty value once silently ran the whole default suite
            raise UsageError(f"--{option}: empty value {given[-1]!r}; name at least one")
    selection_given = any(
        v is not None
        for v in (
            args.suite,
            args.scenario,
            args.solver,
            args.profile,
            args.mode,
            args.family,
            args.seeds,
            args.n,
            args.formulation,
        )
    )
    if args.resume and args.out is None:
        raise UsageError("--resume needs --out DIR (the results folder to finish)")
    stored: dict[str, Any] | None = None
    stored_scenarios: dict[str, Any] = {}
    if args.resume:
        try:
            stored_meta = runner.read_meta(args.out)
            stored = stored_meta.get("plan")
            stored_scenarios = stored_meta.get("scenarios") or {}
        except RunError as exc:
            raise UsageError(str(exc)) from None
        if not stored:
            raise UsageError(f"--resume: {args.out}/meta.json holds no plan")

    if stored is not None and not selection_given:
        suite, jobs, loaded, variants = _stored_selection(args, api, stored, stored_scenarios)
    else:
        suite, jobs, loaded, variants = _given_selection(args, api)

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
        timeout=pick("timeout", get_suite(suite).timeout or DEFAULT_TIMEOUT),
        parallel=args.jobs,
        seed=pick("seed", 0),
        quiet=args.quiet,
        interleave=bool(pick("interleave", False)),
        formulations=variants,
    )
    out = args.out or Path("results") / f"{suite}-{datetime.now(timezone.utc):%Y%m%dT%H%M%SZ}"
    return RunPlan(out, suite, jobs, loaded, opts, bool(args.resume))


#: what a selection gives a plan: the suite, the jobs in planned order, the scenarios by
#: name, and the formulation variants (name -> [scenario as given, kind])
Selection = tuple[str, "list[Job]", dict[str, Any], dict[str, list[str]]]


def _stored_selection(
    args: argparse.Namespace,
    api: ScenarioAPI,
    stored: dict[str, Any],
    stored_scenarios: dict[str, Any],
) -> Selection:
    """A bare ``--resume``: the stored plan's jobs, their scenarios loaded again (a file
    by the path meta.json recorded; a generated one from the file the folder kept)."""
    import solvers
    from bench.plan.suites import Job

    suite = stored["suite"]
    jobs = [Job.from_id(j) for j in stored["jobs"]]
    variants = dict(stored.get("formulations") or {})
    shipped = set(api.names())
    names = []
    for n in dict.fromkeys(j.scenario for j in jobs):
        if n in variants:
            continue
        source = str((stored_scenarios.get(n) or {}).get("source") or "")
        names.append(n if n in shipped or not Path(source).is_file() else source)
    _, loaded = _load_scenarios(names, api, args.out)
    loaded.update(_rebuild_variants(variants, api, args.out))
    missing = sorted({j.solver for j in jobs} - set(solvers.available()))
    if missing:
        raise UsageError(
            f"--resume: solver(s) {', '.join(missing)} of the stored plan are not available here"
        )
    return suite, jobs, loaded, variants


def _given_selection(args: argparse.Namespace, api: ScenarioAPI) -> Selection:
    """The suite (or the family) and the selection the options give: its scenarios loaded
    or generated, under every ``--formulation`` kind, and the jobs they resolve to."""
    from bench.plan import formulations
    from bench.plan.suites import get_suite, resolve, split_values

    variants: dict[str, list[str]] = {}
    # a family without a suite takes the scale suite's lists (every solver, mid, both)
    suite = args.suite or ("scale" if args.family else "paper")
    try:
        s = get_suite(suite)
    except SelectionError as exc:
        raise UsageError(str(exc)) from None
    family = args.family or (None if args.scenario else s.family)
    also_keys: list[str] = []  # scenarios only the suite's [[also]] job sets run
    if family is not None:
        keys, loaded = _generate_scenarios(api, family, s, args.seeds, args.n)
        given = list(keys)
    elif s.families and not args.scenario:  # several families, each its seeds and n
        keys, loaded = [], {}
        for fam in s.families:
            more_keys, more = _generate_scenarios(api, fam.family, s, args.seeds, args.n)
            keys += [k for k in more_keys if k not in loaded]
            loaded.update(more)
        given = list(keys)
    else:
        given = split_values(args.scenario) or list(s.scenarios)
        keys, loaded = _load_scenarios(given, api, args.out if args.resume else None)
        if not args.scenario and s.also_scenarios():
            also_keys, more = _load_scenarios(
                s.also_scenarios(), api, args.out if args.resume else None
            )
            loaded.update(more)
    kinds = split_values(args.formulation) or list(s.formulations)
    if kinds:  # the formulation axis: every scenario under every kind
        try:
            keys, loaded, variants = formulations.expand(keys, given, loaded, kinds, api)
        except (SelectionError, ValueError) as exc:
            raise UsageError(str(exc)) from None
    try:
        jobs = resolve(
            suite, keys, args.solver, args.profile, args.mode, valid_scenarios=keys + also_keys
        )
    except SelectionError as exc:
        raise UsageError(str(exc)) from None
    return suite, jobs, loaded, variants


def executor_from_args(args: argparse.Namespace) -> Executor | None:
    """The executor of ``--cluster`` / ``--scheduler`` (a Dask cluster), or None for the
    local one (forked workers, ``--jobs`` of them)."""
    if args.cluster is not None or args.scheduler is not None:
        from bench.run.executors.dask import ClusterOptions, DaskExecutor

        if args.jobs != 1:
            raise UsageError(
                "--jobs is the local runner's; with --cluster local:N the workers are N, with "
                "--scheduler the cluster's (--accuracy-only runs them side by side)"
            )
        return DaskExecutor(
            ClusterOptions(
                local_workers=args.cluster,
                scheduler=args.scheduler,
                connect_timeout=args.connect_timeout,
                accuracy_only=args.accuracy_only,
            )
        )
    if args.accuracy_only:
        raise UsageError("--accuracy-only is for --cluster/--scheduler; locally use --jobs N")
    return None


def run_plan(
    plan: RunPlan,
    api: ScenarioAPI,
    executor: Executor | None,
    argv: list[str],
    log: Callable[[str], None] | None = None,
) -> int:
    """Run ``plan`` into its folder with ``executor`` (None: the local one); print the
    summary and failed jobs to stderr, the folder to stdout. 130 when interrupted."""
    from bench.run import runner

    out = plan.out
    try:
        result = runner.Runner(
            out,
            plan.suite,
            plan.jobs,
            plan.scenarios,
            plan.opts,
            api,
            argv=argv,
            resume=plan.resume,
            log=log,
            executor=executor,
        ).run()
    except RunError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:  # disk full, ulimit -f (Python ignores SIGXFSZ: EFBIG), EIO
        raise UsageError(
            f"--out {out}: writing failed ({exc.strerror or exc}); every finished job is kept: "
            f"free space, then `{PROG} run --resume --out {out}`"
        ) from None
    print(_summary_line(result), file=sys.stderr)
    for job_id, outcome, msg in result.failed:
        print(f"  {outcome:9s} {job_id}: {msg}", file=sys.stderr)
    print(str(result.out_dir))
    return 130 if result.interrupted else 0


def _generate_scenarios(
    api: Any, family: str, suite: Any, seeds: str | None, ns: str | None
) -> tuple[list[str], dict[str, Any]]:
    """The scenarios of ``family`` for --seeds and --n (else the suite's, if it is one of
    the suite's families; else seed 0 and the family's own n). In a suite of several
    families --n replaces only the n of a family that lists n (the others draw their own:
    a spatial family's n is its robot's)."""
    from bench.plan.suites import parse_ints
    from scenarios.config import MAX_LINKS

    own = next((f for f in suite.families if f.family == family), None)
    several = len(suite.families) > 1
    try:
        seed_list = parse_ints(seeds, limit=MAX_SEEDS) if seeds else (own.seeds if own else (0,))
        n_list = (
            parse_ints(ns, "--n", limit=MAX_LINKS)
            if ns and not (several and own is not None and not own.n)
            else (own.n if own else ())
        )
    except SelectionError as exc:
        raise UsageError(str(exc)) from None
    if any(n < 2 for n in n_list):
        raise UsageError(f"--n {ns}: every number of joints must be >= 2")
    if any(n > MAX_LINKS for n in n_list):  # a family's rule would reject every candidate
        raise UsageError(f"--n {ns}: at most {MAX_LINKS} joints (the scenario files' maximum)")
    loaded: dict[str, Any] = {}
    for n in n_list or (None,):
        for seed in seed_list:
            try:
                sc = api.generate(family, seed, **({} if n is None else {"n": n}))
            except ValueError as exc:
                raise UsageError(f"--family {family}: {exc}") from None
            loaded[sc.name] = sc
    return list(loaded), loaded


def cmd_scenario(args: argparse.Namespace, api: ScenarioAPI | None = None) -> int:
    """Write the scenario file of ``--family`` and ``--seed`` (and ``--n``) to ``--out``."""
    if api is None:
        import scenarios  # the scenarios package is the default API

        api = scenarios
    try:
        g = api.generation(args.family, args.seed, **({} if args.n is None else {"n": args.n}))
    except ValueError as exc:
        raise UsageError(f"--family {args.family}: {exc}") from None
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(g.scenario.text)
    except OSError as exc:
        raise UsageError(f"--out {args.out}: not writable ({exc.strerror or exc})") from None
    rejected = ", ".join(f"{k} {v}" for k, v in sorted(g.rejected.items())) or "none"
    print(
        f"{g.scenario.name}: n = {g.scenario.arm.n}, {g.scenario.path.kind} path, "
        f"{len(g.scenario.obstacles)} obstacles, {g.scenario.steps} steps; candidate "
        f"{g.candidate} (rejected: {rejected})",
        file=sys.stderr,
    )
    print(str(args.out))
    return 0


def _summary_line(result: Any) -> str:
    counts = ", ".join(f"{v} {k}" for k, v in sorted(result.outcomes.items())) or "nothing to run"
    skipped = f" ({result.skipped} already done)" if result.skipped else ""
    return (
        f"{result.planned} jobs{skipped}: {counts} in {result.wall_time:.1f} s -> {result.out_dir}"
    )


# ---------------------------------------------------------------- report / compare


def cmd_report(args: argparse.Namespace) -> int:
    from bench import report

    _check_results_dir(args.results_dir)
    if args.work_precision is not None:
        _check_work_precision(args.work_precision)
    try:
        written = report.write_report(
            args.results_dir,
            args.out,
            work_precision=args.work_precision,
            solvers=_names(args.solver),
            scenarios=_names(args.scenario),
            families=_names(args.family),
            summary_only=args.summary_only,
            animate=not args.no_animation,
        )
    except ReportError as exc:
        raise UsageError(str(exc)) from None
    print(str(written or args.out or args.results_dir))
    return 0


def _check_work_precision(path: Path) -> None:
    """--work-precision must name a readable work-precision summary.csv: read it here once,
    so a file that is not CSV is one line naming the option (pandas' ParserError was a
    traceback)."""
    import pandas as pd

    from bench.report.build import read_work_precision

    if not path.is_file():
        raise UsageError(f"--work-precision: no such file {path}")
    try:
        read_work_precision(path)
    except ReportError as exc:
        raise UsageError(f"--work-precision: {exc}") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        why = " ".join(str(exc).split())[:200]
        raise UsageError(
            f"--work-precision {path}: not a CSV file ({type(exc).__name__}: {why}); expected "
            f"the summary.csv of `{PROG} work-precision`"
        ) from None


def _names(values: list[str]) -> list[str]:
    """Repeated and comma-separated option values as one list, blanks dropped."""
    return [v.strip() for x in values for v in x.split(",") if v.strip()]


def cmd_compare(args: argparse.Namespace) -> int:
    _check_results_dir(args.dir_a)
    _check_results_dir(args.dir_b)
    from bench.compare import compare

    return int(
        compare(
            args.dir_a, args.dir_b, args.out, allow_protocol_mismatch=args.allow_protocol_mismatch
        )
    )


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
        if args.command == "scenario":
            return cmd_scenario(args)
        if args.command == "report":
            return cmd_report(args)
        if args.command == "compare":
            return cmd_compare(args)
        raise UsageError(f"unknown command {args.command!r}")  # argparse already rejects these
    except (UsageError, ArmBenchError) as exc:  # every error raised on purpose
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help exits 0 through argparse
        return int(exc.code or 0) if isinstance(exc.code, int) else 2
    except (RecursionError, OverflowError, MemoryError) as exc:
        print(f"error: {type(exc).__name__}: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2


#: longest error line printed: room for the list of every valid solver name (about 600
#: characters with 32 solvers), while a runaway message (a library's dump) is still cut
MAX_ERROR_CHARS = 2000


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= MAX_ERROR_CHARS else text[: MAX_ERROR_CHARS - 20] + " ..."


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
