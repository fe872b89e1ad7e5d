"""Where numba keeps this package's compiled kernels: one folder per version of the code.

Numba's on-disk cache (``cache=True``) is invalidated by changes to a function's own file
only. A kernel that calls a compiled function of another module (the networks' kernels
call the claim check of ``solvers/claims.py``) keeps the old callee's machine code after
that module changes, so a stale cache could apply an old claim rule without a word. Here
the cache folder is named by a digest of every source file of ``solvers/``: any change to
the code gives a new folder, and a kernel is never loaded compiled from other sources.

``configure()`` runs when this module is imported, first thing in ``solvers/__init__.py``,
before numba is imported. It
sets ``NUMBA_CACHE_DIR`` to ``<cache home>/fuzzy-nn-qp-bench/numba-<digest>`` (cache
home: ``$XDG_CACHE_HOME``, else ``~/.cache``) unless the user set ``NUMBA_CACHE_DIR``
already (then theirs is used, as numba documents). Numba reads the variable when it is
first imported: a process that imported numba before ``solvers`` keeps numba's default.

``compile_notice(what)`` wraps a first call of a kernel set: when numba compiles anything
inside it (numba's own ``numba:compile`` event, which fires on a cache miss only, never on
a load from the on-disk cache) one line goes to stderr as compilation starts, and one with
the seconds it took when the call returns, so a first run in a fresh environment does not
stand silent for tens of seconds.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

PACKAGE = Path(__file__).resolve().parent


def source_digest(root: Path = PACKAGE) -> str:
    """sha256 (hex, first 16 characters) over the relative paths and bytes of every
    ``.py`` file under ``root``, in sorted order."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir(root: Path = PACKAGE) -> Path:
    """The numba cache folder for the code under ``root`` (module docstring)."""
    home = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(home) / "fuzzy-nn-qp-bench" / f"numba-{source_digest(root)}"


def configure() -> None:
    """Point numba's cache at ``cache_dir()`` unless ``NUMBA_CACHE_DIR`` is set."""
    if not os.environ.get("NUMBA_CACHE_DIR"):
        os.environ["NUMBA_CACHE_DIR"] = str(cache_dir())


def _where(cacheable: bool) -> str:
    """How long a compilation lasts and where it is kept, for the notice's lines."""
    if not cacheable:
        return "once per process; numba cannot cache a kernel that calls a C pointer"
    import numba

    # set by numba from NUMBA_CACHE_DIR when it is imported (configure() sets that first)
    folder = getattr(numba.config, "CACHE_DIR", "") or "__pycache__ beside the sources"
    return f"once per environment; cached in {folder}"


class _FirstCompile:
    """A numba event listener that prints the start line at the first compilation."""

    def __init__(self, what: str, cacheable: bool) -> None:
        self.what, self.cacheable = what, cacheable
        self.started: float | None = None

    def on_start(self, event: Any) -> None:
        if self.started is None:
            self.started = time.perf_counter()
            print(f"solvers: compiling {self.what} ({_where(self.cacheable)}) ...",
                  file=sys.stderr, flush=True)  # fmt: skip

    def on_end(self, event: Any) -> None:
        pass

    def notify(self, event: Any) -> None:
        # what numba calls, as its Listener base class does (a virtual subclass of it, see
        # compile_notice: numba must not be imported before configure() ran)
        (self.on_start if event.is_start else self.on_end)(event)


@contextmanager
def compile_notice(what: str, cacheable: bool = True) -> Iterator[None]:
    """Around a kernel set's first call: if numba compiles within it (not a load from its
    cache), say so on stderr as it starts and, at the end, how long it took (seconds).
    ``what`` names the kernel set ("the projection-network's kernels"); ``cacheable``
    False says the compilation is repeated in every process."""
    from numba.core import event

    event.Listener.register(_FirstCompile)  # numba accepts only its Listener's instances
    listener = _FirstCompile(what, cacheable)
    with event.install_listener("numba:compile", listener):
        yield
    if listener.started is not None:
        took = time.perf_counter() - listener.started
        print(f"solvers: compiled {what} in {took:.1f} s ({_where(cacheable)})",
              file=sys.stderr, flush=True)  # fmt: skip


configure()
