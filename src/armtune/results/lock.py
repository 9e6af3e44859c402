"""One run per results folder: an exclusive lock file that a live run holds and a dead one does not.

A run holds ``<folder>/.armtune.lock`` with :func:`fcntl.flock` on an open descriptor for as long as it
writes into the folder; the file records who holds it (pid, host, start time, command), so a second run
into the same folder is refused with one line naming the first. The kernel drops the lock when its
process ends, however it ends (``kill -9`` included): a lock file left by a run that is gone does not
block, and the run that takes it over says so. The lock is advisory: it keeps armtune runs apart, not
other programs.
"""

from __future__ import annotations

import fcntl
import json
import os
import shlex
import socket
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from armtune.errors import ResultsError

#: The lock file's name inside a results folder (left out of a manifest's file list).
LOCK_NAME = ".armtune.lock"


@dataclass(frozen=True)
class Holder:
    """Who holds (or last held) a folder's lock.

    Attributes
    ----------
    pid : int or None
    host : str
    started : str
        ISO 8601 UTC time the lock was taken.
    command : str
    """

    pid: int | None
    host: str
    started: str
    command: str = ""

    @classmethod
    def me(cls) -> Holder:
        return cls(
            os.getpid(),
            socket.gethostname(),
            datetime.now(timezone.utc).isoformat(timespec="seconds"),
            " ".join(shlex.quote(a) for a in sys.argv),
        )

    @classmethod
    def parse(cls, text: str) -> Holder | None:
        """The holder a lock file records, or None for an empty or unreadable one."""
        try:
            data = json.loads(text)
            pid = data.get("pid")
            return cls(
                int(pid) if pid is not None else None,
                str(data.get("host", "")),
                str(data.get("started", "")),
                str(data.get("command", "")),
            )
        except (ValueError, TypeError, AttributeError):
            return None

    def describe(self) -> str:
        """``pid 123 on host, started 2026-01-01T00:00:00+00:00``."""
        host, started = self.host or "an unknown host", self.started or "at an unknown time"
        return f"pid {self.pid} on {host}, started {started}"

    def to_dict(self) -> dict[str, Any]:
        return {"pid": self.pid, "host": self.host, "started": self.started, "command": self.command}


def _read(fd: int) -> Holder | None:
    os.lseek(fd, 0, os.SEEK_SET)
    chunks = []
    while chunk := os.read(fd, 65536):
        chunks.append(chunk)
    return Holder.parse(b"".join(chunks).decode("utf-8", "replace")) if chunks else None


class FolderLock:
    """The exclusive hold of one results folder by this process (a context manager).

    Parameters
    ----------
    folder : str or Path
        Created if missing.

    Attributes
    ----------
    stale : Holder or None
        After :meth:`acquire`: the run whose lock file was left behind (it is gone), else None.
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.stale: Holder | None = None
        self._fd: int | None = None

    def acquire(self) -> FolderLock:
        """Take the lock.

        Raises
        ------
        ResultsError
            If a live run holds it: one line naming that run and the folder.
        """
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResultsError(
                f"cannot create the results folder {self.folder}: {exc.strerror or exc}"
            ) from None
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read(fd)
                os.close(fd)
                who = holder.describe() if holder else "a run that has not recorded itself yet"
                raise ResultsError(
                    f"{self.folder} is in use by another armtune run ({who}); wait for it to end or choose "
                    "another --out"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)  # the holder released and removed the file in between: lock the new one
        self.stale = _read(fd)
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, (json.dumps(Holder.me().to_dict()) + "\n").encode("utf-8"))
        os.fsync(fd)
        self._fd = fd
        return self

    def stale_note(self) -> str:
        """One line saying that a dead run's lock was taken over ('' if there was none)."""
        if self.stale is None:
            return ""
        return f"took over the lock of an earlier run that is gone ({self.stale.describe()})"

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        self.path.unlink(missing_ok=True)
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: Any) -> None:
        self.release()


__all__ = ["LOCK_NAME", "FolderLock", "Holder"]
