"""meta.json: what ran, where, with what, and how it was timed (docs/RESULTS.md)."""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Callable, Iterable

import solvers
from solvers.profiles import limit_settings, limits, settings_for

REPO = Path(__file__).resolve().parents[2]


def utc_now() -> str:
    """ISO 8601 UTC timestamp, seconds resolution."""
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def git_state() -> dict[str, Any]:
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"git_commit": commit, "git_dirty": None if status is None else bool(status)}


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def blas_info() -> list[dict[str, Any]]:
    from threadpoolctl import threadpool_info

    return [
        {
            k: v
            for k, v in d.items()
            if k
            in (
                "internal_api",
                "prefix",
                "version",
                "num_threads",
                "threading_layer",
                "architecture",
            )
        }
        for d in threadpool_info()
    ]


def package_versions(names: Iterable[str]) -> dict[str, str]:
    out = {}
    for name in sorted(set(names)):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


CONSTRAINTS = REPO / "constraints.txt"


def pinned_versions(path: Path = CONSTRAINTS) -> dict[str, str]:
    """``name==version`` lines of a pip constraints file, by lower-case name; {} when the
    file is absent (an installed wheel carries no constraints file)."""
    try:
        text = path.read_text()
    except OSError:
        return {}
    pins = {}
    for line in text.splitlines():
        name, sep, version = line.split("#", 1)[0].strip().partition("==")
        if sep:
            pins[name.strip().lower().replace("_", "-")] = version.strip()
    return pins


def constraints_record(path: Path = CONSTRAINTS) -> dict[str, Any]:
    """meta.json's ``constraints``: the tested versions' file, its sha256, and every
    installed distribution whose version differs from its pin (``{name: [pinned,
    installed]}``, "not installed" when absent), so a run on other releases says so."""
    pins = pinned_versions(path)
    installed = package_versions(pins)
    return {
        "file": path.name if pins else None,
        "sha256": sha256(path) if pins else None,
        "differs": {n: [v, installed[n]] for n, v in sorted(pins.items()) if installed[n] != v},
    }


def solver_descriptions(names: Iterable[str]) -> dict[str, Any]:
    out = {}
    for name in names:
        cls = solvers.solver_class(name)
        out[name] = {
            "how": cls.how,
            # the report groups solvers by it: read from here, not from the registry of
            # whichever machine writes the report
            "family": solvers.family_of(name),
            "packages": list(cls.packages),
            "settings": {p: settings_for(name, p) for p in solvers.profiles()},
            "limits": limit_settings(name) or {"none": limits().unbounded.get(name, "")},
        }
    return out


def content_sha256(path: str | Path | None) -> str | None:
    """``scenarios.content_sha256`` of a scenario file (its base chain and rules
    included); None when there is no file or it is not a scenario file."""
    if not path:
        return None
    from scenarios.catalog import content_sha256 as of_scenario
    from scenarios.errors import ScenarioError

    try:
        return of_scenario(path)
    except (ScenarioError, OSError):
        return None


def sha256(path: str | Path | None) -> str | None:
    if not path:
        return None
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def scenario_descriptions(scenarios: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for name, sc in scenarios.items():
        src = getattr(sc, "source", None)
        out[name] = {
            "source": None if src is None else str(src),
            "sha256": sha256(src),
            "content_sha256": content_sha256(src),
            "steps": getattr(sc, "steps", None),
        }
        form = getattr(sc, "formulation", None)
        if form is not None:  # the formulation the scenario ran under: kind[+soft]
            out[name]["formulation"] = str(form.variant)
    return out


def collect(
    argv: list[str],
    plan: dict[str, Any],
    solver_names: list[str],
    scenarios: dict[str, Any],
    timing_notes: list[str],
) -> dict[str, Any]:
    """The meta.json written at the start of a run (``finished`` is filled in at the end)."""
    pkgs = {p for n in solver_names for p in solvers.solver_class(n).packages}
    pkgs |= {"numpy", "scipy", "pandas", "pyarrow"}
    return {
        "command": list(argv),
        "started": utc_now(),
        "finished": None,
        "seeds": {
            "global": plan["seed"],
            "note": "the suites draw nothing at random; random, numpy.random are seeded with this "
            "in each worker before each job",
        },
        **git_state(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu_model": cpu_model(),
        "cpu_count": _cpu_count(),
        "blas": blas_info(),
        "packages": package_versions(pkgs),
        "constraints": constraints_record(),
        "solvers": solver_descriptions(solver_names),
        "unavailable_solvers": solvers.unavailable(),
        "profiles": {n: p.tolerance for n, p in solvers.profiles().items()},
        "repeats": plan["repeats"],
        "warmup_steps": plan["warmup_steps"],
        "pass_budget": plan.get("pass_budget"),
        "scenarios": scenario_descriptions(scenarios),
        "timing_notes": timing_notes,
        "plan": plan,
        "resumed": [],
        "outcomes": {},
    }


def host_info() -> dict[str, Any]:
    """This machine as meta.json's ``cluster.hosts`` describes each host."""
    return {"cpu_model": cpu_model(), "cpu_count": _cpu_count(), "platform": platform.platform()}


def local_cluster(parallel: int) -> dict[str, Any]:
    """meta.json's ``cluster`` for the embedded runner: forked workers on this host."""
    import socket

    return {
        "engine": "local",
        "workers": parallel,
        "hosts": {socket.gethostname(): {**host_info(), "workers": parallel}},
    }


def cluster_hosts(m: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every host meta.json ``m`` describes (the run's cluster and each resume's), by name.

    A host seen again in a later resume keeps its later description. Results written
    before meta.json had ``cluster`` give their one machine under the name ``""``.
    """
    clusters = [m.get("cluster")] + [r.get("cluster") for r in m.get("resumed", [])]
    hosts: dict[str, dict[str, Any]] = {}
    for c in clusters:
        if isinstance(c, dict):
            hosts.update(c.get("hosts", {}))
    if not hosts:
        hosts[""] = {"cpu_model": m.get("cpu_model"), "cpu_count": m.get("cpu_count")}
    return hosts


#: timing orders of ``timing_protocol["order"]``: each job's passes by one solver alone,
#: or every solver of a (scenario, profile) solving step k before any solves step k+1
ORDERS = ("alone", "interleaved")


def _load_average() -> float | None:
    import os

    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return None


def timing_protocol(order: str, side_by_side: int, timing: bool, blas_threads: int | None) -> dict:
    """meta.json's ``timing_protocol`` at the start of a run (docs/RESULTS.md).

    ``order`` one of ``ORDERS``; ``side_by_side`` jobs running at once on one host
    (``--jobs N``, ``--cluster local:N``; 1 for a timing run); ``blas_threads`` the
    BLAS/OpenMP limit set in the workers (None: left alone). The environment the workers
    inherit is read here; ``thread_pools`` and ``numba_threading_layer`` as a worker saw
    them are filled in by the runner from the first job that reports them."""
    import os

    return {
        "order": order,
        "side_by_side": int(side_by_side),
        "timing": bool(timing),
        "blas_threads": blas_threads,
        "thread_pools": None,
        "numba_threading_layer": os.environ.get("NUMBA_THREADING_LAYER"),
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
        "kmp_blocktime": os.environ.get("KMP_BLOCKTIME"),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "load_at_start": _load_average(),
        "cpu_count": _cpu_count(),
    }


def protocol_of(m: dict[str, Any]) -> dict[str, Any]:
    """The timing protocol of meta.json ``m``: its ``timing_protocol``, or for a folder
    written before it was recorded what its plan and cluster imply (solvers timed alone;
    jobs side by side from ``plan.parallel`` or ``cluster.kind`` ``local:N``)."""
    tp = m.get("timing_protocol")
    if isinstance(tp, dict) and "order" in tp and "side_by_side" in tp:
        return tp
    cluster = m.get("cluster") or {}
    kind = str(cluster.get("kind", ""))
    n = (m.get("plan") or {}).get("parallel") or 1
    if cluster.get("engine") == "dask":
        n = int(kind.split(":", 1)[1]) if kind.startswith("local:") else cluster.get("workers", 1)
        n = 1 if cluster.get("timing", True) else n
    return {"order": "alone", "side_by_side": int(n)}


def protocol_line(tp: dict[str, Any]) -> str:
    """``solvers timed alone, 1 job at a time``: the two facts that make timings comparable."""
    n = int(tp.get("side_by_side", 1))
    return f"solvers timed {tp.get('order', 'alone')}, " + (
        f"{n} jobs side by side" if n > 1 else "1 job at a time"
    )


def _cpu_count() -> int | None:
    import os

    return os.cpu_count()


# ---------------------------------------------------------------- reading meta.json back

#: a checker of one value: None when it fits, else (the keys / list indices down to the
#: value that does not, what was expected there)
Check = Callable[[Any], "tuple[list[Any], str] | None"]


def _is(*types: type, what: str) -> Check:
    def check(v: Any) -> tuple[list[Any], str] | None:
        ok = isinstance(v, types) and not (isinstance(v, bool) and bool not in types)
        return None if ok else ([], what)

    return check


_STR = _is(str, what="a string")
_INT = _is(int, what="an integer")
_NUM = _is(int, float, what="a number")
_BOOL = _is(bool, what="true or false")
_SCALAR = _is(str, int, float, bool, type(None), what="a string, number, boolean or null")


def _opt(check: Check) -> Check:
    return lambda v: None if v is None else check(v)


def _list_of(item: Check) -> Check:
    def check(v: Any) -> tuple[list[Any], str] | None:
        if not isinstance(v, list):
            return [], "a list"
        for i, x in enumerate(v):
            if (why := item(x)) is not None:
                return [i, *why[0]], why[1]
        return None

    return check


def _job_id(v: Any) -> tuple[list[Any], str] | None:
    parts = v.split("/") if isinstance(v, str) else []
    return None if len(parts) == 4 and all(parts) else ([], "a job id scenario/solver/profile/mode")


def _object(fields: dict[str, Check], values: Check | None = None) -> Check:
    """A JSON object whose keys of ``fields`` (when present) pass their check, and every
    value passes ``values`` (when given); other keys are not looked at."""

    def check(v: Any) -> tuple[list[Any], str] | None:
        if not isinstance(v, dict):
            return [], "a JSON object"
        for k, c in fields.items():
            if k in v and (why := c(v[k])) is not None:
                return [k, *why[0]], why[1]
        for k, x in v.items() if values is not None else ():
            if values is not None and (why := values(x)) is not None:
                return [k, *why[0]], why[1]
        return None

    return check


_HOST = _object({"cpu_model": _SCALAR, "cpu_count": _opt(_INT)})
_CLUSTER = _opt(_object({"hosts": _object({}, _HOST)}))
_SCENARIO = _object(
    {
        "source": _opt(_STR),
        "sha256": _opt(_STR),
        "content_sha256": _opt(_STR),
        "steps": _opt(_INT),
        "formulation": _opt(_STR),
        "family": _opt(_STR),
    }
)
_SOLVER = _object(
    {
        "how": _STR,
        "family": _opt(_STR),
        "packages": _list_of(_STR),
        "settings": _object({}, _object({}, _SCALAR)),
        "limits": _object({}),
    }
)
_PLAN = _object(
    {
        "suite": _STR,
        "jobs": _list_of(_job_id),
        "seed": _opt(_INT),
        "timeout": _opt(_NUM),
        "parallel": _opt(_INT),
        "formulations": _object({}, _list_of(_STR)),
    }
)
#: every key of meta.json a reader uses, with the type it must have (docs/RESULTS.md)
SCHEMA = _object(
    {
        "command": _list_of(_STR),
        "started": _opt(_STR),
        "finished": _opt(_STR),
        "interrupted": _opt(_BOOL),
        "git_commit": _opt(_STR),
        "git_dirty": _opt(_BOOL),
        "python": _SCALAR,
        "platform": _SCALAR,
        "cpu_model": _SCALAR,
        "cpu_count": _opt(_INT),
        "blas": _opt(_is(list, str, what="a list or a string")),
        "packages": _object({}, _SCALAR),
        "solvers": _object({}, _SOLVER),
        "unavailable_solvers": _object({}, _SCALAR),
        "profiles": _object({}, _NUM),
        "repeats": _opt(_INT),
        "warmup_steps": _opt(_INT),
        "pass_budget": _opt(_NUM),
        "scenarios": _object({}, _SCENARIO),
        "timing_notes": _list_of(_STR),
        "timing_protocol": _opt(
            _object(
                {
                    "order": _is(str, what="alone or interleaved"),
                    "side_by_side": _INT,
                    "timing": _opt(_BOOL),
                    "cpu_count": _opt(_INT),
                }
            )
        ),
        "plan": _PLAN,
        "resumed": _list_of(_object({"cluster": _CLUSTER})),
        "outcomes": _object({}, _INT),
        "cluster": _CLUSTER,
    }
)


def validate(obj: Any, path: Path | str, error: type[Exception]) -> dict[str, Any]:
    """``obj`` (meta.json as parsed) once every key a reader uses has its type (``SCHEMA``).

    Raises
    ------
    error
        One line naming the file, the key (``plan.jobs[0]`` style) and the value found,
        when ``obj`` is no JSON object or a key has another type.
    """
    if not isinstance(obj, dict):
        raise error(
            f"{path}: not a meta.json of `bench run` (a JSON {type(obj).__name__}, not an "
            "object, at top level)"
        )
    why = SCHEMA(obj)
    if why is not None:
        keys, expected = why
        value: Any = obj
        for k in keys:
            value = value[k]
        name = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in keys).lstrip(".")
        text = json.dumps(value, default=str)
        text = text if len(text) <= 80 else text[:77] + "..."
        raise error(f"{path}: {name} must be {expected}, not {text}")
    return obj


def read(path: Path | str, error: type[Exception]) -> dict[str, Any]:
    """meta.json of the results folder ``path``, validated (``validate``); ``error`` is
    raised, naming the file, when it is unreadable or not of its schema."""
    path = Path(path) / "meta.json"
    try:
        obj = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise error(f"{path}: unreadable ({exc})") from None
    return validate(obj, path, error)
