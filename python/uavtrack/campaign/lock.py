"""An exclusive lock on a campaign's output directory: one writer at a time.

The lock is the file ``DIR/campaign.lock``, created with ``O_CREAT | O_EXCL`` and holding the
holder's PID, host, process start time and the time it took the lock (JSON). A second process
finds the file and stops with one line naming the holder. A lock whose holder is gone (same
host, and the PID is dead or now belongs to a process that started later) is stale: it is taken
over, with a message. A lock held on another host is never taken over; remove it by hand
once that campaign is known to be dead.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
import uuid
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

from uavtrack._io import OutputPathError

LOCK_NAME = "campaign.lock"
"""The lock file in the output directory."""

EMPTY_LOCK_GRACE_S = 5.0
"""A lock file still empty this long after it was created lost its holder between creating and
writing it: it is stale."""


class DirectoryLockedError(OutputPathError):
    """The output directory is locked by another live campaign; the message names the holder."""


def _process_start(pid: int) -> int | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux), or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read().decode(errors="replace")
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[-1].split()
    try:
        return int(fields[19])  # field 22 of proc(5); the first two precede the ")"
    except (IndexError, ValueError):
        return None


def _alive(pid: int, start: int | None) -> bool:
    """Whether process ``pid`` (started at ``start``, if known) still runs on this host."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    if start is not None:
        now = _process_start(pid)
        if now is not None and now != start:
            return False  # the PID was reused by a later process
    return True


def _describe(holder: dict[str, Any]) -> str:
    return f"PID {holder.get('pid')} on {holder.get('host')}, since {holder.get('started')}"


class DirectoryLock:
    """The lock of one directory, held by this process (see :func:`acquire`)."""

    def __init__(self, path: Path, info: dict[str, Any]) -> None:
        self.path = path
        self.info = info

    def held(self) -> bool:
        """Whether the lock file still names this process (nobody took it over)."""
        return _read(self.path) == self.info

    def release(self) -> None:
        """Remove the lock file if it is still ours."""
        if self.held():
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()

    def __enter__(self) -> DirectoryLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _read(path: Path) -> dict[str, Any] | None:
    """The holder recorded in a lock file; None if it is empty or not a lock record."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise
    except OSError:
        return None
    try:
        holder = json.loads(text)
    except ValueError:
        return None
    return holder if isinstance(holder, dict) else None


def _create(path: Path, info: dict[str, Any]) -> bool:
    """Create the lock file with ``O_EXCL``; False if it exists."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(json.dumps(info))
        f.flush()
        os.fsync(f.fileno())
    return True


def _stale_reason(path: Path, holder: dict[str, Any] | None, host: str) -> str | None:
    """Why the lock in ``path`` is stale, or None if its holder may be alive."""
    if holder is None:
        try:
            age = time.time() - path.stat().st_mtime
        except FileNotFoundError:
            return "it vanished"
        return (
            f"the lock file is empty or unreadable and {age:.0f} s old" if age > EMPTY_LOCK_GRACE_S else None
        )
    if holder.get("host") != host:
        return None
    pid, start = holder.get("pid"), holder.get("pid_start")
    if not isinstance(pid, int) or not _alive(pid, start if isinstance(start, int) else None):
        return f"its holder ({_describe(holder)}) is no longer running"
    return None


def _take_over(path: Path, holder: dict[str, Any] | None) -> bool:
    """Move the stale lock aside if it is still the one judged stale; False if it changed."""
    grave = path.with_name(f".{path.name}.stale.{uuid.uuid4().hex}")
    try:
        os.rename(path, grave)
    except FileNotFoundError:
        return True  # gone already: try to create it again
    moved = _read(grave)
    if moved != holder:  # another process took it over meanwhile: put its lock back
        with contextlib.suppress(FileExistsError):
            os.link(grave, path)
        grave.unlink()
        return False
    grave.unlink()
    return True


def acquire(
    directory: str | Path, log: Callable[[str], None] | None = None, attempts: int = 20
) -> DirectoryLock:
    """Take the exclusive lock of ``directory`` (which must exist).

    Raises :class:`DirectoryLockedError` naming the holder when another live process holds it;
    a stale lock is taken over and ``log`` told why. Other I/O errors raise
    :class:`~uavtrack._io.OutputPathError` naming the lock file.
    """
    path = Path(directory) / LOCK_NAME
    host = socket.gethostname()
    info = {
        "pid": os.getpid(),
        "pid_start": _process_start(os.getpid()),
        "host": host,
        "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "token": uuid.uuid4().hex,
    }
    for _ in range(attempts):
        try:
            if _create(path, info):
                return DirectoryLock(path, info)
            try:
                holder = _read(path)
            except FileNotFoundError:
                continue  # released meanwhile
            reason = _stale_reason(path, holder, host)
            if reason is None and holder is None:
                time.sleep(0.05)  # being written by its creator
                continue
            if reason is None:
                raise DirectoryLockedError(
                    f"{Path(directory)} is in use by another campaign ({_describe(holder or {})}); "
                    f"wait for it, or remove {path} if that process is gone"
                )
            if _take_over(path, holder) and log is not None:
                log(f"{path}: taking over a stale lock: {reason}")
        except DirectoryLockedError:
            raise
        except OSError as exc:
            raise OutputPathError(f"{path}: cannot create the lock file: {exc.strerror or exc}") from None
    raise DirectoryLockedError(
        f"{path}: another process is taking this lock (the file stays empty or keeps changing); try again"
    )
