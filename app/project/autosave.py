"""Autosave and recovery: a recent copy of unsaved work, offered after a crash.

:class:`Autosaver` keeps a copy of the project in ``$PLANARLINES_CONFIG_DIR/recovery`` while
there are unsaved changes; :func:`find_recovery` lists the copies worth offering when the
window starts (their project was never saved, is gone, or was saved before the copy).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from app.project.files import ProjectError, read_raw, save_project
from app.project.state import ProjectState

__all__ = [
    "AUTOSAVE_SUFFIX",
    "Autosaver",
    "Recovery",
    "config_dir",
    "find_recovery",
    "recovery_dir",
]

AUTOSAVE_SUFFIX = ".autosave"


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
    ``saved_at`` when the autosave was written.  Open ``path`` with :func:`load_project`.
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


def find_recovery(
    project_path: str | os.PathLike | None = None, *, folder: str | os.PathLike | None = None
) -> list[Recovery]:
    """Autosaves worth offering after a crash, newest first.

    An autosave is offered when its project was never saved, no longer exists, or was last
    saved before the autosave was written.  With ``project_path``, only that project's
    autosaves are returned.  Unreadable autosaves are skipped.
    """
    folder = Path(folder) if folder is not None else recovery_dir()
    wanted = None if project_path is None else Path(os.path.abspath(project_path))
    found = []
    for path in sorted(folder.glob(f"*{AUTOSAVE_SUFFIX}")):
        try:
            document, _ = read_raw(path)
            info = document["autosave"]
            saved_at = datetime.fromisoformat(info["saved_at"])
            original = None if info.get("original") is None else Path(info["original"])
            name = str(document.get("name", path.stem))
        except (ProjectError, KeyError, TypeError, ValueError):
            continue
        if wanted is not None and original != wanted:
            continue
        if original is not None and original.exists():
            if original.stat().st_mtime >= saved_at.timestamp():
                continue  # the project was saved after this autosave
        found.append(Recovery(path=path, name=name, original=original, saved_at=saved_at))
    found.sort(key=lambda r: r.saved_at, reverse=True)
    return found
