"""Autosave and recovery: a recent copy of unsaved work, offered after a crash.

:class:`Autosaver` keeps a copy of the project in ``$PLANARLINES_CONFIG_DIR/recovery`` while
there are unsaved changes; :func:`find_recovery` lists the copies worth offering when the
window starts (their project was never saved, is gone, or was saved before the copy).

Every copy in the folder is read as a project is (:func:`~app.project.files.load_project`,
within the limits of :mod:`app.project.archive`), since the folder holds whatever a crash,
a full disk or another program left there.  One that cannot be read is set aside in the
``damaged`` sub-folder (or renamed ``*.autosave.damaged`` when that fails) with a message,
and never stops the window from starting; :func:`scan_recovery` returns the messages.  Times
are compared in UTC: an autosave's time with a zone is converted, one without (written by
hand or by another program) is taken as local time, as :meth:`datetime.astimezone` does.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from app.project.files import ProjectError, read_raw, save_project, state_from_raw
from app.project.migrations import SCHEMA_VERSION, schema_of
from app.project.state import ProjectState

__all__ = [
    "AUTOSAVE_SUFFIX",
    "Autosaver",
    "DAMAGED_FOLDER",
    "Recovery",
    "RecoveryScan",
    "config_dir",
    "find_recovery",
    "recovery_dir",
    "scan_recovery",
]

AUTOSAVE_SUFFIX = ".autosave"
DAMAGED_FOLDER = "damaged"  # inside the recovery folder: autosaves that could not be read

log = logging.getLogger(__name__)


def config_dir() -> Path:
    """planarlines' configuration folder: ``$PLANARLINES_CONFIG_DIR``, else the XDG default."""
    configured = os.environ.get("PLANARLINES_CONFIG_DIR")
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(base) / "planarlines"


def recovery_dir() -> Path:
    """Where autosaves live: ``<config_dir>/recovery``."""
    return config_dir() / "recovery"


@dataclass(frozen=True)
class Recovery:
    """An autosave left behind by a session that did not close cleanly.

    ``original`` is the project file it belongs to (None for a project never saved) and
    ``saved_at`` when the autosave was written, in UTC.  Open ``path`` with
    :func:`load_project`.
    """

    path: Path
    name: str
    original: Path | None
    saved_at: datetime


class Autosaver:
    """Keeps a recent copy of a project in the recovery folder.

    The window calls :meth:`save` from a timer while there are unsaved changes, and
    :meth:`discard` after a successful save or a clean close.  An autosave of a saved project
    is named after it (``roof-<hash>.autosave``), so one project has one autosave; an
    untitled project gets a name unique to this session.

    Parameters
    ----------
    project_path : path, optional
        The project file the work belongs to; change it with :meth:`set_project_path`.
    folder : path, optional
        Where to write; :func:`recovery_dir` by default.
    """

    def __init__(
        self,
        project_path: str | os.PathLike | None = None,
        *,
        folder: str | os.PathLike | None = None,
    ):
        self._folder = Path(folder) if folder is not None else None
        self._session = uuid.uuid4().hex[:8]
        self._project_path: Path | None = None
        self.set_project_path(project_path)

    @property
    def folder(self) -> Path:
        return self._folder if self._folder is not None else recovery_dir()

    @property
    def project_path(self) -> Path | None:
        return self._project_path

    @property
    def path(self) -> Path:
        """The autosave file this autosaver writes."""
        if self._project_path is None:
            return self.folder / f"untitled-{self._session}{AUTOSAVE_SUFFIX}"
        digest = hashlib.sha1(str(self._project_path).encode("utf-8")).hexdigest()[:8]
        return self.folder / f"{self._project_path.stem}-{digest}{AUTOSAVE_SUFFIX}"

    def set_project_path(self, project_path: str | os.PathLike | None) -> None:
        """Follow a Save As: later autosaves belong to ``project_path`` (the old one is removed)."""
        new = None if project_path is None else Path(os.path.abspath(project_path))
        if new != self._project_path:
            self.discard()
        self._project_path = new

    def save(self, state: ProjectState) -> Path:
        """Write the autosave now and return its path."""
        self.folder.mkdir(parents=True, exist_ok=True)
        extra = {
            "autosave": {
                "original": None if self._project_path is None else str(self._project_path),
                "saved_at": datetime.now(timezone.utc).isoformat(),
            }
        }
        return save_project(self.path, state, extra=extra)

    def discard(self) -> None:
        """Remove this autosave (after a successful save or a clean close)."""
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()


@dataclass(frozen=True)
class RecoveryScan:
    """What the recovery folder holds at start.

    ``offers`` are the autosaves worth offering, newest first; ``set_aside`` has one message
    for each autosave that could not be read and was moved aside (they are logged too).
    """

    offers: tuple[Recovery, ...]
    set_aside: tuple[str, ...]

    @property
    def notice(self) -> str:
        """One line for the status bar about the autosaves set aside ("" when none was)."""
        if len(self.set_aside) <= 1:
            return "".join(self.set_aside)
        return f"{len(self.set_aside)} damaged autosaves were set aside. {self.set_aside[0]}"


def find_recovery(
    project_path: str | os.PathLike | None = None, *, folder: str | os.PathLike | None = None
) -> list[Recovery]:
    """Autosaves worth offering after a crash, newest first (:func:`scan_recovery`'s offers)."""
    return list(scan_recovery(project_path, folder=folder).offers)


def scan_recovery(
    project_path: str | os.PathLike | None = None, *, folder: str | os.PathLike | None = None
) -> RecoveryScan:
    """Read every autosave in the recovery folder; set aside the ones that cannot be read.

    An autosave is offered when its project was never saved, no longer exists, or was last
    saved before the autosave was written.  With ``project_path``, only that project's
    autosaves are offered.  An autosave of a newer schema is left alone (a newer planarlines
    may recover it); one that is damaged, or is not a readable project, is moved to the
    ``damaged`` sub-folder.  Nothing here raises for what the folder holds.
    """
    folder = Path(folder) if folder is not None else recovery_dir()
    wanted = None if project_path is None else Path(os.path.abspath(project_path))
    found = []
    set_aside = []
    for path in sorted(folder.glob(f"*{AUTOSAVE_SUFFIX}")):
        if path.name.startswith(".") and path.name.endswith(f".tmp{AUTOSAVE_SUFFIX}"):
            continue  # another session's autosave being written (app.io.atomic)
        try:
            recovery = _read_autosave(path)
        except ProjectError as exc:
            set_aside.append(_set_aside(path, folder, str(exc)))
            continue
        if recovery is None:
            continue
        if wanted is not None and recovery.original != wanted:
            continue
        if _saved_after(recovery.original, recovery.saved_at):
            continue
        found.append(recovery)
    found.sort(key=lambda r: r.saved_at, reverse=True)
    return RecoveryScan(offers=tuple(found), set_aside=tuple(set_aside))


def _read_autosave(path: Path) -> Recovery | None:
    """The autosave at ``path``, checked as a project is; None for one of a newer schema."""
    where = str(path)
    document, arrays = read_raw(path)
    try:
        if schema_of(document) > SCHEMA_VERSION:
            return None
        info = document["autosave"]
        if not isinstance(info, Mapping) or not isinstance(info.get("saved_at"), str):
            raise ValueError("its 'autosave' entry has no time")
        saved_at = datetime.fromisoformat(info["saved_at"]).astimezone(timezone.utc)
        original = info.get("original")
        if original is not None and not (isinstance(original, str) and "\0" not in original):
            raise ValueError("its 'autosave' entry names no project file")
    except KeyError:
        raise ProjectError(f"{where}: not an autosave (no 'autosave' entry)") from None
    except (ValueError, OverflowError, OSError) as exc:
        raise ProjectError(f"{where}: not a readable autosave ({exc})") from None
    state = state_from_raw(document, arrays, where=where)
    return Recovery(
        path=path,
        name=state.name if "name" in document else path.stem,
        original=None if original is None else Path(original),
        saved_at=saved_at,
    )


def _saved_after(original: Path | None, saved_at: datetime) -> bool:
    """True when the project ``original`` was saved after the autosave was written."""
    if original is None:
        return False
    try:
        return original.stat().st_mtime >= saved_at.timestamp()
    except (OSError, ValueError):  # gone (or a name the system cannot look up)
        return False


def _set_aside(path: Path, folder: Path, reason: str) -> str:
    """Move a damaged autosave out of the way of the next start; the message saying so."""
    try:
        damaged = folder / DAMAGED_FOLDER
        damaged.mkdir(exist_ok=True)
        target = _unused(damaged / path.name)
        os.rename(path, target)
    except OSError:  # no sub-folder possible (a read-only folder, a file named so ...)
        try:
            target = _unused(path.with_name(path.name + ".damaged"))
            os.rename(path, target)
        except OSError as exc:
            message = f"A damaged autosave could not be set aside ({exc.strerror}): {reason}"
            log.warning(message)
            return message
    message = f"A damaged autosave was set aside as {target}: {reason}"
    log.warning(message)
    return message


def _unused(path: Path) -> Path:
    """``path``, or the first of ``path.1``, ``path.2`` ... that does not exist."""
    candidate, n = path, 0
    while candidate.exists() or candidate.is_symlink():
        n += 1
        candidate = path.with_name(f"{path.name}.{n}")
    return candidate
