"""The docs' code does what it shows: README.md's and docs/*.md's code blocks, collected.

- Every fenced ```python block runs, in a subprocess of its own in an empty temporary
  folder (a block that registers a solver or writes files touches nothing else).
- Every command line that invokes the benchmark (``python -m bench ...``,
  ``python -m bench.<module> ...``, ``qpbench-arm ...``), in a shell block, an indented
  block or an inline code span, is parsed by the command line's own parser, and the names
  it gives (suites, scenarios, families, solvers, profiles, modes, formulations, fit
  spaces, batch settings) are checked against what the code has: a ``run`` is planned by
  ``bench.cli.main.plan_from_args`` itself (its scenarios loaded, generated families drawn
  once per family and size). ``--help``, ``list`` and ``scenario`` are run for real.
- The solver count and tables match ``docs/tools/solver_tables.py``'s output.

A block is left out only under a tag on the line before it,
``<!-- docs-test: skip: REASON -->`` (docs/ARCHITECTURE.md, "The docs' code blocks").
Placeholders in commands (``DIR``, ``NAME``: words in capitals) stand for the user's own
values and are not checked as names; ``local:N`` is read as ``local:2``.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import importlib
import importlib.util
import io
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SKIP_TAG = re.compile(r"<!--\s*docs-test:\s*skip:\s*(.+?)\s*-->")
FENCE = re.compile(r"^(`{3,}|~{3,})\s*([\w+-]*)")
SHELL_LANGS = {"", "sh", "bash", "shell", "console", "indented"}
#: a command line (or a span) that starts by invoking the benchmark, after VAR=value words
INVOKES = re.compile(r"^\s*([A-Za-z_]\w*=\S*\s+)*(python3? -m bench|qpbench-arm)\b")
PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*$")
#: placeholder values that must parse: what the test reads them as
STANDS_FOR = {"local:N": "local:2"}
#: commands that are cheap enough to run for real (besides --help)
RUN_FOR_REAL = {"list", "scenario"}


@dataclass(frozen=True)
class Block:
    """One code block (or inline code span) of a Markdown file."""

    path: Path
    line: int  # 1-based line of its first line of code
    lang: str  # the fence's language, "indented" or "inline"
    text: str
    skip: str | None  # the reason of a docs-test skip tag, if any

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def _tag(lines: list[str], i: int) -> str | None:
    """The skip reason tagged on the last non-blank line before line ``i``."""
    k = i - 1
    while k >= 0 and not lines[k].strip():
        k -= 1
    m = SKIP_TAG.search(lines[k]) if k >= 0 else None
    return m.group(1) if m else None


def _opens_indented(lines: list[str], i: int) -> bool:
    """Whether an indented line ``i`` opens an indented code block (CommonMark: after a
    blank line or a heading, and not as the continuation of a list item)."""
    if not lines[i].startswith("    ") or not lines[i].strip():
        return False
    if i == 0 or lines[i - 1].startswith("#"):
        return True
    if lines[i - 1].strip():
        return False
    k = i - 1
    while k >= 0 and not lines[k].strip():
        k -= 1
    return k < 0 or not (re.match(r"\s*([-*+]|\d+\.)\s", lines[k]) or lines[k].startswith("  "))


def blocks(path: Path) -> list[Block]:
    """The fenced and indented code blocks of ``path``, and its inline code spans that
    invoke the benchmark."""
    lines = path.read_text().splitlines()
    out: list[Block] = []
    prose: list[tuple[int, str]] = []  # the current paragraph's lines (line, text)
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m:
            j = i + 1
            while j < len(lines) and not lines[j].startswith(m.group(1)):
                j += 1
            text = "\n".join(lines[i + 1 : j])
            out.append(Block(path, i + 2, m.group(2), text, _tag(lines, i)))
            out += _spans(path, prose)
            prose = []
            i = j + 1
            continue
        if _opens_indented(lines, i):
            out += _spans(path, prose)
            prose = []
            j = i
            while j < len(lines) and (lines[j].startswith("    ") or not lines[j].strip()):
                j += 1
            text = "\n".join(x[4:] for x in lines[i:j]).rstrip()
            out.append(Block(path, i + 1, "indented", text, _tag(lines, i)))
            i = j
            continue
        if lines[i].strip():
            prose.append((i + 1, lines[i]))
        else:
            out += _spans(path, prose)
            prose = []
        i += 1
    return out + _spans(path, prose)


def _spans(path: Path, paragraph: list[tuple[int, str]]) -> list[Block]:
    """The inline code spans of a paragraph (lines joined: a span may wrap) that invoke
    the benchmark, each at the line where it starts."""
    text, starts = "", []
    for line, chunk in paragraph:
        starts.append((len(text), line))
        text += chunk.strip() + " "
    out = []
    for m in re.finditer(r"`([^`]+)`", text):
        if INVOKES.match(m.group(1)):
            line = max(ln for at, ln in starts if at <= m.start())
            out.append(Block(path, line, "inline", m.group(1), None))
    return out


def all_blocks() -> list[Block]:
    return [b for p in DOCS for b in blocks(p)]


def _bench_argv(words: list[str]) -> list[str] | None:
    """The benchmark's own arguments if ``words`` invoke it (the subcommand first), else
    None."""
    from bench.cli.main import DELEGATED_MAIN

    while words and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[0]):
        words = words[1:]  # PYTHONPATH=. python -m ...
    if words[:1] == ["qpbench-arm"]:
        return words[1:]
    if len(words) >= 3 and words[0] in ("python", "python3") and words[1] == "-m":
        module, rest = words[2], words[3:]
        if module == "bench":
            return rest
        for name, mod in DELEGATED_MAIN.items():
            if module == mod:
                return [name, *rest]
        if module.startswith("bench."):
            return [f"<module {module}>", *rest]  # a module run as a script
    return None


def commands(block: Block) -> list[list[str]]:
    """Each invocation of the benchmark in a shell block (comments dropped, ``&&`` /
    ``;`` / ``|`` chains split), as the benchmark's argument list."""
    out = []
    for line in block.text.splitlines():
        if not re.search(r"\b(python3? -m bench|qpbench-arm)\b", line):
            continue
        words = shlex.split(line, comments=True)
        part: list[str] = []
        for w in [*words, "&&"]:
            if w in ("&&", ";", "|", "||"):
                argv = _bench_argv(part) if part else None
                if argv is not None:
                    out.append([STANDS_FOR.get(a, a) for a in argv])
                part = []
            else:
                part.append(w)
    return out


# ------------------------------------------------------------------ the names the code has


class _Parsed(BaseException):
    """Raised by the patched ``parse_args`` with what it parsed (a BaseException, so no
    ``except Exception`` of the command on the way swallows it)."""

    def __init__(self, ns: argparse.Namespace) -> None:
        self.ns = ns


def parse(argv: list[str], main: Any = None) -> argparse.Namespace:
    """``argv`` parsed by the very parser its command builds (``main``, by default
    ``bench.cli.main.main``, with ``OneLineParser.parse_args`` stopped right after parsing).
    AssertionError with the command's one-line error when it does not parse."""
    from bench.arguments import OneLineParser
    from bench.cli import main as cli

    main = main or cli.main
    real = OneLineParser.parse_args

    def stop(self: Any, args: Any = None, namespace: Any = None) -> Any:
        raise _Parsed(real(self, args, namespace))

    err = io.StringIO()
    OneLineParser.parse_args = stop  # type: ignore[method-assign]
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = main(argv)
    except _Parsed as parsed:
        return parsed.ns
    finally:
        OneLineParser.parse_args = real  # type: ignore[method-assign]
    raise AssertionError(f"does not parse (exit {rc}): {err.getvalue().strip()}")


def _split(values: Any) -> list[str]:
    if values is None:
        return []
    if isinstance(values, str):
        values = [values]
    return [v.strip() for x in values for v in str(x).split(",") if v.strip()]


def _solver_names() -> set[str]:
    import solvers

    return set(solvers.names())


def _check_names(what: str, values: list[str], valid: set[str]) -> None:
    bad = [v for v in values if v not in valid and not PLACEHOLDER.match(v)]
    assert not bad, f"{what} {bad[0]!r}: no such name; valid: {', '.join(sorted(valid))}"


def _families() -> set[str]:
    import scenarios

    return set(scenarios.families()) | set(scenarios.spatial_families())


def _is_file(value: str) -> bool:
    return value.endswith((".toml", ".py")) or "/" in value


def _check_scenarios(values: list[str], cwd: Path) -> None:
    import scenarios

    names = [v for v in values if not _is_file(v)]
    _check_names("--scenario", names, set(scenarios.names()))
    for v in values:
        if _is_file(v) and not (ROOT / v).exists() and not (cwd / v).exists():
            # the user's own file: stands for one, a shipped scenario in its place
            (cwd / v).parent.mkdir(parents=True, exist_ok=True)
            (cwd / v).write_text((ROOT / "scenarios" / "data" / "case_i.toml").read_text())


class _DrawnOnce:
    """The scenarios API, each generated family and size drawn once: later seeds reuse
    that scenario under their own name, so a printed run of hundreds of generated
    scenarios is planned (its names and values checked) in seconds."""

    def __init__(self) -> None:
        import scenarios

        self._api = scenarios
        self._drawn: dict[tuple[str, tuple], Any] = {}

    def __getattr__(self, name: str) -> Any:
        return getattr(self._api, name)

    def generate(self, family: Any, seed: int, **overrides: Any) -> Any:
        key = (str(family), tuple(sorted(overrides.items())))
        if key not in self._drawn:
            self._drawn[key] = self._api.generate(family, seed, **overrides)
        sc = copy.copy(self._drawn[key])
        object.__setattr__(sc, "name", f"{self._drawn[key].name}-seed{seed}")
        return sc


_API: _DrawnOnce | None = None


def _check_run(ns: argparse.Namespace, cwd: Path) -> None:
    from bench.cli import main as cli

    global _API
    _check_scenarios(_split(ns.scenario), cwd)
    ns.resume = False  # planned as a fresh run: no results folder to finish here
    _API = _API or _DrawnOnce()
    plan = cli.plan_from_args(ns, _API)
    assert plan.jobs, "the run selects no job"


def _check_report(ns: argparse.Namespace) -> None:
    import scenarios
    from bench.report.groups import load_groups

    groups = load_groups()
    solver_names = _solver_names()
    valid = solver_names | {groups.group_of(s) for s in solver_names}
    _check_names("--solver", _split(ns.solver), valid)
    _check_names("--scenario", _split(ns.scenario), set(scenarios.names()))
    _check_names("--family", _split(ns.family), _families() | set(scenarios.names()))


def _check_common(ns: argparse.Namespace) -> None:
    """The names every other command may take, by option."""
    import scenarios
    from bench.plan.suites import MODES
    from solvers.profiles import get as get_profile

    names = _solver_names()
    for opt in ("network", "baselines", "compare"):
        _check_names(f"--{opt}", _split(getattr(ns, opt, None)), names)
    for prefix in _split(getattr(ns, "solvers", None)):  # overhead: names or prefixes
        assert any(n.startswith(prefix) for n in names), f"--solvers {prefix!r}: no solver"
    for p in _split(getattr(ns, "profile", None)):
        if not PLACEHOLDER.match(p):
            get_profile(p)
    _check_names("--mode", _split(getattr(ns, "mode", None)), set(MODES))
    scenario = getattr(ns, "scenario", None)
    if isinstance(scenario, str) and not _is_file(scenario):
        _check_names("--scenario", [scenario], set(scenarios.names()))
    family = getattr(ns, "family", None)
    if isinstance(family, str) and not _is_file(family):
        _check_names("--family", [family], _families())


def _check_fit(ns: argparse.Namespace) -> None:
    from bench.fit.space import load_space

    space = load_space(ROOT / ns.space)
    assert space.case == ns.case, f"--case {ns.case}: the space {ns.space} is {space.case!r}'s"


def _check_batch(ns: argparse.Namespace) -> None:
    from bench.experiments import batch

    over = {k: getattr(ns, k) for k in batch.BatchSettings.__dataclass_fields__}
    if ns.quick:
        over = {**batch.QUICK, **{k: v for k, v in over.items() if v is not None}}
    batch.load_settings(ROOT / ns.settings if not ns.settings.is_absolute() else ns.settings,
                        **over)  # fmt: skip


def check_command(argv: list[str], cwd: Path) -> None:
    """Fail (AssertionError or the project's own error) unless ``argv`` is a command the
    benchmark takes, with names it knows."""
    from bench.cli import main as cli

    if argv and argv[0].startswith("<module "):  # python -m bench.X, X not a command
        module = argv[0].removeprefix("<module ").rstrip(">")
        assert importlib.util.find_spec(module) is not None, f"no module {module}"
        if len(argv) > 1:
            parse(argv[1:], importlib.import_module(module).main)
        return
    assert argv, "python -m bench with no command"
    if len(argv) == 1 and argv[0] not in RUN_FOR_REAL:  # named in prose: `bench fit`
        commands = {"list", "run", "scenario", "report", "compare", *cli.DELEGATED_MAIN}
        assert argv[0] in commands, f"no command {argv[0]!r}; commands: {sorted(commands)}"
        return
    if "--help" in argv or "-h" in argv or argv[0] in RUN_FOR_REAL:
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            rc = cli.main(argv)
        assert rc == 0, f"exit {rc}: {err.getvalue().strip()}"
        return
    ns = parse(argv)
    if argv[0] == "run":
        _check_run(ns, cwd)
    elif argv[0] == "report":
        _check_report(ns)
    else:
        _check_common(ns)
        if argv[0] == "fit":
            _check_fit(ns)
        elif argv[0] == "batch":
            _check_batch(ns)
        elif argv[0] == "dask-scaling" and ns.run_args:
            check_command(["run", *[a for a in ns.run_args if a != "--"]], cwd)


# ------------------------------------------------------------------ the tests

BLOCKS = all_blocks()
PYTHON = [b for b in BLOCKS if b.lang == "python"]
SHELL = [(b, argv) for b in BLOCKS if b.lang in SHELL_LANGS | {"inline"} for argv in commands(b)]


def _id(b: Block) -> str:
    return b.where


@pytest.mark.parametrize("block", PYTHON, ids=_id)
def test_each_python_block_runs(block: Block, tmp_path: Path) -> None:
    if block.skip:
        pytest.skip(block.skip)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    out = subprocess.run(
        [sys.executable, "-c", block.text],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, f"{block.where}: the block fails:\n{out.stderr[-3000:]}"


@pytest.mark.parametrize(
    ("block", "argv"), SHELL, ids=[f"{b.where}:{' '.join(a[:3])}" for b, a in SHELL]
)
def test_each_printed_command_is_one_the_benchmark_takes(
    block: Block, argv: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if block.skip:
        pytest.skip(block.skip)
    monkeypatch.chdir(tmp_path)
    try:
        check_command(argv, tmp_path)
    except Exception as exc:  # the project's errors name the option and value
        raise AssertionError(f"{block.where}: `{shlex.join(argv)}`: {exc}") from exc


def test_the_docs_hold_code_blocks_and_commands() -> None:
    # the collection itself: were it to find nothing, every test above would pass
    assert any(b.path.name == "README.md" for b in PYTHON)
    assert len(SHELL) >= 20
    assert {a[0] for _, a in SHELL} >= {"run", "report", "list", "compare", "fit"}


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--suite", "paper", "--solver", "no-such-solver", "--out", "DIR"],
        ["run", "--suite", "paper", "--no-such-option", "--out", "DIR"],
        ["run", "--scenario", "no_such_scenario", "--out", "DIR"],
        ["run", "--suite", "no-such-suite", "--out", "DIR"],
        ["report", "DIR", "--solver", "no-such-group"],
        ["fit", "--case", "case_ii", "--space", "bench/fit/spaces/case_i.toml", "--out", "D"],
        ["export", "DIR", "--format", "qpbenchmark", "--out", "q.parquet", "--mode", "nope"],
        ["<module bench.experiments.nothing>"],
        ["<module bench.experiments.overhead>", "--no-such-option"],
    ],
)
def test_a_wrong_command_fails_the_check(argv: list[str], tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(Exception):
        check_command(argv, tmp_path)


def test_the_solver_tables_are_the_registry_s() -> None:
    sys.path.insert(0, str(ROOT / "docs" / "tools"))
    try:
        import solver_tables
    finally:
        sys.path.remove(str(ROOT / "docs" / "tools"))
    stale = ", ".join(str(p.relative_to(ROOT)) for p in solver_tables.stale())
    assert not stale, (
        f"{stale}: not what docs/tools/solver_tables.py writes from the registry; "
        "run `PYTHONPATH=. python docs/tools/solver_tables.py`"
    )
