"""Output that C libraries print straight to the process's stdout (file descriptor 1).

Used at set-up only, never inside a timed solve: qpOASES prints its copyright banner
whenever CasADi creates a solver memory, whatever ``printLevel`` says, and HiGHS prints
its banner on the first ``highspy.Highs()`` of a process, before any option can be set.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator

_highs_banner_done = False


@contextlib.contextmanager
def c_stdout_silenced() -> Iterator[None]:
    """Point fd 1 at /dev/null for the duration, flushing C's buffered stdout on both
    sides so that nothing printed inside comes out after the descriptor is restored."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    libc.fflush(None)
    saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        libc.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def silence_highs_banner() -> None:
    """Create this process's first ``highspy.Highs()`` with stdout silenced (idempotent)."""
    global _highs_banner_done
    if _highs_banner_done:
        return
    import highspy

    with c_stdout_silenced():
        highspy.Highs()
    _highs_banner_done = True
