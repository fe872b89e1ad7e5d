"""The solver listing of ``python -m bench list``, kept on disk so that listing loads no
solver library.

Which solvers can run here is not knowable from metadata: a CasADi build's conic plug-in
is registered only after a probe solve (``casadi-hpipm`` fails its set-up, ``casadi-superscs``
returns wrong answers), and a front end's backends (cvxpy's, qpsolvers') are asked of the
front end itself. So the first listing imports the registry's modules (every solver
library: seconds), says so on stderr, and writes what it found to a JSON file whose name
is a digest of everything the answer depends on: the source of ``solvers/`` (the adapters,
their probes), the installed distributions and their versions, and the Python
interpreter, and each solver plug-in's module file (its modification time). Any change
to one of them names another file, so a listing is never read
from a stale answer; the later listings read the file (milliseconds).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import sys
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

#: the cache file's format; bump to ignore files an older version wrote
FORMAT = 1


@dataclass(frozen=True)
class Listing:
    """Registered solvers with their one-line description (``Solver.how``), and the
    unavailable ones with the reason, as ``solvers.available()`` / ``unavailable()``
    give them."""

    available: dict[str, str]
    unavailable: dict[str, str]


def _environment_digest() -> str:
    """sha256 (hex, first 16) over the installed distributions (name and version, sorted)
    and the interpreter's path and version."""
    h = hashlib.sha256(f"{sys.executable}\0{sys.version}\0{FORMAT}".encode())
    dists = sorted(
        f"{d.metadata['Name']}=={d.version}" for d in metadata.distributions() if d.metadata
    )
    h.update("\n".join(dists).encode())
    h.update(_plugin_stamps().encode())
    return h.hexdigest()[:16]


def _plugin_stamps() -> str:
    """Each solver plug-in entry point with its module file's modification time, so that
    editing a plug-in installed in editable mode (same version) gives a fresh listing;
    found by ``importlib.util.find_spec`` on the top-level module, which imports nothing."""
    from solvers.registry import ENTRY_POINT_GROUP

    out = []
    for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        top = ep.value.split(":", 1)[0].split(".", 1)[0].strip()
        try:
            spec = importlib.util.find_spec(top)
            origin = spec.origin if spec is not None else None
            stamp = os.stat(origin).st_mtime_ns if origin else 0
        except (ImportError, ValueError, OSError):
            stamp = -1
        out.append(f"{ep.name}={ep.value}@{stamp}")
    return "\n".join(out)


def cache_file() -> Path:
    """Where the listing for this code and environment is kept:
    ``<cache home>/fuzzy-nn-qp-bench/solver-list-<code>-<environment>.json`` (cache home:
    ``$XDG_CACHE_HOME``, else ``~/.cache``, as for the numba kernels)."""
    from solvers.kernel_cache import source_digest

    home = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    name = f"solver-list-{source_digest()}-{_environment_digest()}.json"
    return Path(home) / "fuzzy-nn-qp-bench" / name


def from_registry() -> Listing:
    """The listing asked of the registry (imports every solver library). The libraries'
    banners (qpOASES prints one per CasADi probe) are kept off stdout: the listing is
    the output."""
    import solvers
    from solvers.adapters.cstdout import c_stdout_silenced

    with c_stdout_silenced():
        solvers.load_plugins()
    return Listing(
        {n: str(solvers.solver_class(n).how) for n in solvers.available()},
        dict(solvers.unavailable()),
    )


def _read(path: Path) -> Listing | None:
    """The listing kept in ``path``; None when absent or unreadable (then it is rebuilt)."""
    try:
        data: Any = json.loads(path.read_text())
        return Listing(dict(data["available"]), dict(data["unavailable"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _write(path: Path, listing: Listing) -> None:
    """Keep ``listing`` in ``path`` (written beside and renamed: a reader never sees half
    a file); a cache that cannot be written is skipped, the listing still printed."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(vars(listing), indent=1, sort_keys=True))
        os.replace(tmp, path)
    except OSError:
        pass


def listing(path: Path | None = None) -> Listing:
    """The solver listing, from ``path`` (default ``cache_file()``) when it holds one, else
    from the registry (one line on stderr saying so and how long it took), then kept."""
    path = cache_file() if path is None else path
    kept = _read(path)
    if kept is not None:
        return kept
    print(
        "bench list: asking every solver library which solvers run here (once per code "
        "and environment)...",
        file=sys.stderr,
        flush=True,
    )
    t0 = time.perf_counter()
    found = from_registry()
    print(f"bench list: done in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    _write(path, found)
    return found
