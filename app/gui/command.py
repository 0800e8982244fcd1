"""``planarlines gui [PROJECT | SURFACE] [--example NAME] [--mode MODE] [--screenshot PNG]``.

With none of PROJECT, SURFACE or ``--example`` the window opens on the default example (so
``planarlines`` alone does the same).  With ``--screenshot`` the window runs the steps the
project or example implies — the quality map, the planes (chosen automatically when none are
stored), the remesh and the optimisation — saves a grab of the whole window and exits 0; an
error exits non-zero with one line naming it (2 for bad input, 1 for a solver failure).
No dialog opens in that mode.  ``--mode funicular`` or ``--mode pp90`` opens the window in
that design mode (without ``--mode``, a project opens in the mode it was saved in); with
``--screenshot`` it runs P+F on the panel's design (a form-found vault by default), or the
project's PP+90° edit (by default: the Wunderlich surface with its bottom boundary fixed and
the top vertex pulled up), then grabs.

The GUI needs a display: without one (no ``DISPLAY`` / ``WAYLAND_DISPLAY``, or Qt's
``offscreen`` platform, which cannot host the OpenGL 3D view) the command exits 2 with a
one-line message instead of letting Qt abort the process.  Qt is imported only when the
command runs, so ``planarlines --help`` and the headless commands never load it.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from app.project.files import PROJECT_SUFFIX
from app.project.state import MODES
from solver.core.errors import InputError, SolverError

__all__ = ["add_parser", "check_display", "run"]

SCREENSHOT_TIMEOUT_S = 600.0


def add_parser(sub) -> None:
    from resources import EXAMPLES

    p = sub.add_parser("gui", help="open the desktop application (the default command)")
    p.add_argument(
        "target",
        nargs="?",
        metavar="PROJECT | SURFACE",
        help="a project (.plproj) or a surface (.obj, .ply, .stl, .off, .vtk, .vtp, .3dm)",
    )
    p.add_argument("--example", choices=sorted(EXAMPLES), help="open a built-in example")
    p.add_argument(
        "--screenshot",
        metavar="PNG",
        help="run the pipeline, save a picture of the window to PNG and exit",
    )
    p.add_argument(
        "--mode",
        choices=MODES,
        default=None,
        help="the design mode to open in (default: the project's, else pq; with --screenshot: "
        "funicular runs P+F on the panel's design, a form-found vault by default, pp90 runs "
        "the project's edit or edits the default Wunderlich surface)",
    )
    p.add_argument(
        "--size",
        default="1600x1000",
        metavar="WxH",
        help="window size for --screenshot (default 1600x1000)",
    )


def check_display() -> None:
    """Raise :class:`InputError` (one line) when no display can host the window."""
    platform = os.environ.get("QT_QPA_PLATFORM", "").split(":")[0].strip().lower()
    if platform in ("offscreen", "minimal", "vnc"):
        raise InputError(
            f"the GUI needs a display, and Qt's {platform!r} platform cannot host the 3D view "
            "(unset QT_QPA_PLATFORM, or run under xvfb-run for screenshots)"
        )
    if sys.platform.startswith("linux") or "bsd" in sys.platform:
        display = os.environ.get("DISPLAY", "")
        if not display and not os.environ.get("WAYLAND_DISPLAY"):
            raise InputError(
                "no display: DISPLAY is not set; the GUI needs an X11 or Wayland display "
                "(for a screenshot without one: xvfb-run -a planarlines gui --screenshot out.png)"
            )
        local = re.fullmatch(r"(?:unix)?:(\d+)(?:\.\d+)?", display)
        if local and not os.environ.get("WAYLAND_DISPLAY"):
            socket = Path(f"/tmp/.X11-unix/X{local.group(1)}")
            if not socket.exists():
                raise InputError(
                    f"no X server at DISPLAY={display} ({socket} does not exist); start one or "
                    "run under xvfb-run -a"
                )


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text or "")
    if not m or not (320 <= int(m.group(1)) <= 8000 and 240 <= int(m.group(2)) <= 8000):
        raise InputError(f"--size must be WIDTHxHEIGHT in pixels (e.g. 1600x1000), got {text!r}")
    return int(m.group(1)), int(m.group(2))


def run(args) -> int:
    if args.target and args.example:
        raise InputError("give either a PROJECT/SURFACE or --example, not both")
    size = _size(args.size)
    screenshot = Path(args.screenshot) if args.screenshot else None
    if screenshot is not None:
        if screenshot.suffix.lower() != ".png":
            raise InputError(f"--screenshot must name a .png file, got {screenshot.name!r}")
        if not screenshot.parent.exists():
            raise InputError(f"--screenshot: the folder {screenshot.parent} does not exist")
    if args.target and not Path(args.target).exists():
        raise InputError(f"{Path(args.target).name}: no such file ({args.target})")
    check_display()

    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication([sys.argv[0], *_qt_args()])
    app.setApplicationName("planarlines")
    app.setOrganizationName("planarlines")
    from app.gui.window import MainWindow

    window = MainWindow(screenshot_mode=screenshot is not None)
    if screenshot is not None:
        return _screenshot(app, window, args, screenshot, size)
    window.show()
    # a project named on the command line opens as named (its own newer autosave is offered,
    # the others are kept for File > Recover Unsaved Work); otherwise the newest is offered
    named = bool(args.target or args.example)
    project = args.target if args.target and args.target.lower().endswith(PROJECT_SUFFIX) else None
    if project or not named:
        recovered = window.offer_recovery(project)
    else:  # a surface or an example: it opens; the autosaves are kept and named
        recovered = False
        window.note_kept_autosaves()
    if not recovered:
        _open_target(window, args)
    if getattr(args, "mode", None):
        window.set_mode(args.mode)
    return int(app.exec())


def _qt_args() -> list[str]:
    return []


def _open_target(window, args) -> bool:
    from resources import DEFAULT_EXAMPLE

    if args.target:
        return window.open_path(args.target)
    return window.session.open_example(args.example or DEFAULT_EXAMPLE)


class _ScreenshotRun:
    """Drives the window through the pipeline and saves the grab (``--screenshot``)."""

    def __init__(self, app, window, path: Path):
        from PySide6.QtCore import QTimer

        self.app, self.window, self.path = app, window, path
        self.error: Exception | None = None
        self.solved = False
        c = window.pq
        c.solved.connect(self.on_solved)
        c.analysed.connect(self.on_analysed)
        window.errorShown.connect(self.on_error)
        self.timer = QTimer()
        self.timer.setSingleShot(True)
        self.timer.timeout.connect(self.on_timeout)
        self.timer.start(int(SCREENSHOT_TIMEOUT_S * 1000))

    def on_error(self, title: str, message: str) -> None:
        if self.error is None:
            kind = SolverError if title in ("Internal error", "The solver failed") else InputError
            self.error = kind(f"{title.lower()}: {message}")
        self.app.exit(2 if isinstance(self.error, InputError) else 1)

    def on_failed(self, message: str) -> None:
        self.on_error("The solver failed", message)

    def grab_soon(self, *_args) -> None:
        from PySide6.QtCore import QTimer

        QTimer.singleShot(250, self.grab)  # let the docks repaint first

    def on_timeout(self) -> None:
        self.error = SolverError(f"the pipeline did not finish within {SCREENSHOT_TIMEOUT_S:.0f} s")
        self.app.exit(1)

    def on_solved(self, report: dict) -> None:
        self.solved = True
        self.maybe_grab()

    def on_analysed(self) -> None:
        self.maybe_grab()

    def maybe_grab(self) -> None:
        from PySide6.QtCore import QTimer

        if self.solved and self.window.pq.analysis is not None and self.error is None:
            QTimer.singleShot(250, self.grab)  # let the docks repaint first

    def grab(self) -> None:
        if self.error is not None:
            return
        if not self.window.save_picture(self.path):
            self.error = InputError(f"{self.path}: the image could not be written")
            self.app.exit(2)
            return
        self.app.exit(0)


def _screenshot(app, window, args, path: Path, size: tuple[int, int]) -> int:
    from PySide6.QtCore import QTimer

    window.resize(*size)
    window.show()
    driver = _ScreenshotRun(app, window, path)
    if not _open_target(window, args):
        window.force_close()
        raise driver.error or InputError("cannot open the input")

    mode = getattr(args, "mode", None) or window.session.design_mode

    def start() -> None:
        if driver.error is None:
            if mode == "pq":
                window.pq.run()
            else:
                _start_mode(window, driver, mode)

    QTimer.singleShot(0, start)
    code = int(app.exec())
    driver.timer.stop()
    window.force_close()
    if driver.error is not None:
        raise driver.error
    if code != 0:
        raise SolverError(f"the window exited with code {code}")
    print(f"gui: saved {path} ({window.width()}x{window.height()})")
    return 0


def _start_mode(window, driver: _ScreenshotRun, mode: str) -> None:
    """--screenshot --mode funicular | pp90: run that mode's solver, grab when it is done."""
    import numpy as np

    window.set_mode(mode)
    controller = window.mode(mode).controller
    controller.failed.connect(driver.on_failed)
    if mode == "funicular":
        controller.solved.connect(driver.grab_soon)
        controller.run()
    elif len(controller.fixed) or controller.handles:  # a project's edit: run it as it was saved
        controller.edited.connect(driver.grab_soon)
        controller.run()
    else:
        controller.edited.connect(driver.grab_soon)
        controller.fix_bottom()
        v = controller.mesh.vertices
        top = int(np.argmax(v[:, 2]))
        controller.toggle_handle(top)
        up = 0.15 * float(np.ptp(v[:, 2]))
        controller.drag_handle(top, v[top] + np.array([0.0, 0.0, up]), live=False)
