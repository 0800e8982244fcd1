"""Atomic writes: every file the project writes (results, surfaces, projects) goes through here.

The data go to a temporary file in the target's folder, are flushed to disk, and the file is
then moved over the target with :func:`os.replace`, so a crash or a full disk leaves either
the old file or the new one, never half of one.  The new file keeps the permissions of the
file it replaces (an ordinary ``0666 & ~umask`` file otherwise, also where the target is a
symbolic link: the link is replaced, never followed), and the rename itself is made durable by
syncing the folder.  A temporary file is ``.NAME.XXXXXXXX.tmpSUFFIX`` (``XXXXXXXX`` as
:func:`tempfile.mkstemp` makes them); one that a killed process left behind is removed by
:func:`app.io.results.result_folder` when a command next writes into that folder.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_write", "current_umask", "replacing"]


def current_umask() -> int:
    """The process's umask.

    Read from ``/proc/self/status`` where the system reports it (Linux): the only other way,
    setting it and setting it back, changes it for a moment in every thread of the process, and
    a file another thread creates in that moment gets the wrong permissions.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    umask = os.umask(0o077)  # for that moment the strictest common value, not 0
    os.umask(umask)
    return umask


def _mode_for(path: Path) -> int:
    try:
        st = path.lstat()
    except FileNotFoundError:
        return 0o666 & ~current_umask()
    if stat.S_ISLNK(st.st_mode):  # the link is replaced: its target's mode is not ours to copy
        return 0o666 & ~current_umask()
    return stat.S_IMODE(st.st_mode)


@contextlib.contextmanager
def replacing(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path``, with the same suffix, to write to in the block.

    When the block ends without an exception the temporary file is synced and moved over
    ``path``; otherwise it is removed and ``path`` is left as it was.

    Raises
    ------
    FileNotFoundError
        When the folder of ``path`` does not exist.
    OSError
        When the file cannot be written or moved.
    """
    target = Path(os.path.abspath(path))
    folder = target.parent
    if not folder.is_dir():
        raise FileNotFoundError(f"the folder {folder} does not exist")
    mode = _mode_for(target)
    fd, name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=folder
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
    with contextlib.suppress(OSError, AttributeError):
        dir_fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)


def atomic_write(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write ``data`` (text is written as UTF-8) to ``path`` atomically; the absolute path."""
    payload = data.encode("utf-8") if isinstance(data, str) else data
    with replacing(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(payload)
    return Path(os.path.abspath(path))
