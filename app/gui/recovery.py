"""Unsaved work that earlier sessions left: offered at the start, on File › Recover Unsaved
Work, and named in the status bar when the user opened something else.

An offer can recover the work, discard the autosave for good, or keep it for later; a project
named on the command line is offered only its own newer autosave, with "open the file" as the
default answer.  Damaged autosaves are set aside by :func:`app.project.autosave.scan_recovery`
and named in the status bar.
"""

from __future__ import annotations

from PySide6.QtWidgets import QMessageBox

from app.project.autosave import scan_recovery

__all__ = ["ask", "kept_autosaves", "note_kept", "offer"]


def offer(window, project=None) -> bool:
    """Offer unsaved work that earlier sessions left; True when one was recovered.

    With ``project`` (a project named on the command line) only that project's autosave
    is offered, newer than its file, with "open the file" as the default answer; the
    autosaves of other projects are kept and named in the status bar (File > Recover
    Unsaved Work offers them).  Without, the newest autosave is offered.  Each offer can
    recover the work, discard the autosave for good, or keep it for later.  Damaged
    autosaves are set aside by the scan and named in the status bar.
    """
    scan = scan_recovery(project)
    notices = [scan.notice] if scan.notice else []
    if project is not None:
        notices += kept_autosaves(exclude=scan.offers)
    if notices:
        window.show_status("; ".join(notices))
    if not scan.offers:
        return False
    rec = scan.offers[0]
    where = f" (of {rec.original})" if rec.original else ""
    when = f"{rec.saved_at.astimezone():%Y-%m-%d %H:%M}"
    if project is None:
        text = (
            f"planarlines did not close cleanly. An autosave of “{rec.name}”{where} from "
            f"{when} was found. Recover it?"
        )
    else:
        text = (
            f"An autosave of “{rec.name}” from {when}, newer than the file you opened, was "
            "found (planarlines did not close cleanly). Open the autosave instead of the "
            "saved file?"
        )
    answer = ask(window, "Recover unsaved work?", text, default_recover=project is None)
    if answer == "discard":
        rec.path.unlink(missing_ok=True)
        window.show_status(f"The autosave of “{rec.name}” from {when} was discarded")
        return False
    if answer != "recover":
        return False
    return window.session.recover(rec)


def note_kept(window) -> None:
    """Name in the status bar the unsaved work that earlier sessions left (none offered:
    the user named what to open)."""
    scan = scan_recovery()
    notices = ([scan.notice] if scan.notice else []) + kept_autosaves()
    if notices:
        window.show_status("; ".join(notices))


def kept_autosaves(exclude=()) -> list[str]:
    """The status-bar notice of the autosaves offered by nobody now (none when there are
    none), ``exclude`` the ones being offered."""
    others = [r for r in scan_recovery().offers if r not in exclude]
    if not others:
        return []
    many = "s" if len(others) > 1 else ""
    return [
        f"Unsaved work of {len(others)} earlier session{many} is kept: File › Recover Unsaved Work"
    ]


def ask(window, title: str, message: str, *, default_recover: bool) -> str:
    """Recover (Yes), discard the autosave (Discard) or keep it for later (No)."""
    if window.screenshot_mode:
        return "later"
    buttons = (
        QMessageBox.StandardButton.Yes
        | QMessageBox.StandardButton.No
        | QMessageBox.StandardButton.Discard
    )
    default = QMessageBox.StandardButton.Yes if default_recover else QMessageBox.StandardButton.No
    answer = QMessageBox.question(window, title, message, buttons, default)
    if answer == QMessageBox.StandardButton.Yes:
        return "recover"
    if answer == QMessageBox.StandardButton.Discard:
        return "discard"
    return "later"
