"""Safe file output shared by every writer in the package, and the CLI's exit codes.

Every file uavtrack writes (NPZ, CSV, figures, campaign chunks, tables, reports) goes through
:func:`atomic_path` or :func:`atomic_open`: the data is written to a uniquely named temporary
file in the destination's directory and renamed into place only when writing succeeded, so a
failed or interrupted write never destroys the file it was replacing and never leaves a
half-written file under the final name.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

EXIT_OK = 0
"""The command did what was asked and every run ended ``ok``."""
EXIT_RUN_NOT_OK = 1
"""The command ran, but a simulated run did not end ``ok`` (or a strict check failed)."""
EXIT_USAGE = 2
"""Bad command line or invalid input (argparse's own code); nothing was run."""
EXIT_IO = 3
"""An output path cannot be written, or an input file cannot be read; nothing was run."""
EXIT_MISSING_EXTRA = 4
"""An optional dependency (an extra such as ``uavtrack[campaign]``) is not installed."""
EXIT_INTERRUPTED = 130
"""Interrupted by Ctrl-C (128 + SIGINT); finished work is kept on disk."""


class OutputPathError(OSError):
    """An output path that cannot be written; the message names the path and the reason."""


def _umask() -> int:
    """The process umask, read without changing it where the system tells it (Linux), so that
    threads writing files at the same time never see a cleared umask."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0)  # elsewhere: the classic read, briefly set to 0
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    For writers that take a file name (``numpy.savez``, ``Figure.savefig``, ``to_parquet``).
    The temporary name keeps the destination's suffix (some writers choose the format from
    it) and is unique per call, so concurrent writers never share it. On any exception the
    temporary file is removed and ``path`` is left as it was. A symbolic link is followed (the
    file it points to is replaced); an existing device or pipe is yielded as it is and written
    in place, since renaming onto it would replace the device node.
    """
    final = Path(path)
    try:
        mode = os.stat(final).st_mode  # follows symbolic links
    except (FileNotFoundError, NotADirectoryError):
        mode = None
    if mode is not None and not stat.S_ISREG(mode) and not stat.S_ISDIR(mode):
        # A device or a pipe (/dev/null, /dev/stdout): written in place. A rename would
        # replace the device node itself (as root, /dev/full would become a regular file).
        yield final
        return
    if final.is_symlink():  # replace the file the link points to, not the link
        final = Path(os.path.realpath(final))
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=f".tmp{final.suffix}", dir=final.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp creates 0600; give the file the mode a plain open() would (0666 minus umask).
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """``open()`` for writing, but atomic: see :func:`atomic_path`. Text mode defaults to UTF-8."""
    if "r" in mode or "a" in mode or "+" in mode:
        raise ValueError(f"atomic_open is for writing a whole file, got mode {mode!r}")
    if "b" not in mode:
        kwargs.setdefault("encoding", "utf-8")
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as f:
        yield f
        f.flush()
        fsync_regular(f)


def fsync_regular(f: IO[Any]) -> None:
    """``os.fsync`` an open file, unless it is a device or a pipe (where fsync fails with
    EINVAL and there is nothing to make durable)."""
    if stat.S_ISREG(os.fstat(f.fileno()).st_mode):
        os.fsync(f.fileno())
