"""One writer per results folder: an exclusive OS-level lock.

``bench run`` (fresh or ``--resume``) holds ``flock(LOCK_EX)`` on ``<out>/.lock`` for the
whole run. The kernel releases it when the process dies, however it dies (kill -9
included), so a stale lock never blocks a later run. A second writer is refused at once
with a one-line error naming the holder's pid.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from types import TracebackType

from bench.errors import RunError

LOCK_NAME = ".lock"


class FolderLock:
    """Context manager: the exclusive lock of results folder ``out`` (created if need be).

    Raises
    ------
    RunError
        When another process holds it, or when ``out`` cannot hold a lock file (it names
        an existing file, or is not writable).
    """

    def __init__(self, out: Path | str) -> None:
        self.out = Path(out)
        self.path = self.out / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> None:
        if self.out.exists() and not self.out.is_dir():
            raise RunError(f"--out {self.out}: exists and is not a folder")
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise RunError(f"--out {self.out}: not writable ({exc.strerror or exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise RunError(
                f"--out {self.out}: another `bench run` (pid {holder}) is writing this folder; "
                "wait for it to finish, or choose another folder"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = None

    def __enter__(self) -> "FolderLock":
        self.acquire()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()
