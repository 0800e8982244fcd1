"""The window's settings: geometry, dock layout, which docks each mode shows, recent files.

They live in an ini file under ``$PLANARLINES_CONFIG_DIR`` (never the registry, never the
project: a project file holds the design, the settings hold the desk it is made at).
"""

from __future__ import annotations

import os
from pathlib import Path

from PySide6.QtCore import QSettings

from app.gui.session import default_config_path
from app.project.state import MODE_INFO

__all__ = ["MAX_RECENT", "add_recent", "recent_files", "restore_window", "save_window", "settings"]

MAX_RECENT = 8


def settings() -> QSettings:
    """planarlines' settings: an ini file under ``$PLANARLINES_CONFIG_DIR``."""
    path = default_config_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    return QSettings(str(path), QSettings.Format.IniFormat)


def _names(value) -> list[str]:
    if value is None:
        return []
    return [value] if isinstance(value, str) else [str(v) for v in value]


def restore_window(window, dock_shown: dict[str, dict[str, bool]]) -> bool:
    """Put the window's geometry and docks back; fill ``dock_shown`` (mode -> dock -> shown).

    True when a saved dock layout was restored (the window then keeps its widths).
    """
    s = settings()
    geometry = s.value("window/geometry")
    if geometry is not None:
        window.restoreGeometry(geometry)
    restored = False
    state = s.value("window/state")
    if state is not None:
        restored = bool(window.restoreState(state))
        for host in window.hosts.values():
            for dock in host.docks.values():
                window.restoreDockWidget(dock)
    for info in MODE_INFO:
        shown = s.value(f"docks/{info.key}")
        if shown is not None:
            hidden = _names(s.value(f"docks/{info.key}_hidden"))
            dock_shown[info.key] = {n: True for n in _names(shown)} | {n: False for n in hidden}
    return restored


def save_window(window, dock_shown: dict[str, dict[str, bool]]) -> None:
    """Keep the window's geometry, its docks and which docks each mode shows."""
    s = settings()
    s.setValue("window/geometry", window.saveGeometry())
    s.setValue("window/state", window.saveState())
    for key, shown in dock_shown.items():
        s.setValue(f"docks/{key}", [n for n, on in shown.items() if on])
        s.setValue(f"docks/{key}_hidden", [n for n, on in shown.items() if not on])
    s.sync()


def last_folder() -> Path:
    """The folder of the last file opened, saved or exported (home at first, or when it is
    gone): the file dialogs start there."""
    value = settings().value("dialogs/folder", "")
    folder = Path(str(value)) if value else Path.home()
    return folder if folder.is_dir() else Path.home()


def set_last_folder(path) -> None:
    """Remember the folder of ``path`` (a file, or a folder itself) for the next dialog."""
    p = Path(path)
    folder = p if p.is_dir() else p.parent
    s = settings()
    s.setValue("dialogs/folder", str(folder.resolve()))
    s.sync()


def recent_files() -> list[str]:
    value = settings().value("recent/files", [])
    return [v for v in _names(value or []) if v]


def add_recent(path: str) -> None:
    """``path`` becomes the first of the recent files (at most :data:`MAX_RECENT`)."""
    path = os.path.abspath(path)
    files = [path] + [p for p in recent_files() if p != path]
    s = settings()
    s.setValue("recent/files", files[:MAX_RECENT])
    s.sync()
