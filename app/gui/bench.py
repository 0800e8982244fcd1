"""The GUI case of ``planarlines bench``: event-loop latency while the window solves.

The main window opens the wave example at the size of the latency target (about 6,000 quad
vertices: edge length diagonal / 170, 68 planes), picks two vertical planes, and runs remesh
and solve on its background worker, several times.  A 10 ms ``QTimer`` measures how late the
GUI thread serves it from the press of Run until the renders of the result are done; the
figure reported is the lateness beyond the 10 ms, worst and 99th percentile, per run and as
medians over the runs.  It needs a display (an X server; under CI ``xvfb-run -a``).
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time

import numpy as np

RUNS = 3


def _probe_class():
    from PySide6.QtCore import QObject, QTimer, Slot

    class LatencyProbe(QObject):
        """While active (a ``with`` block), how late the GUI thread serves a 10 ms timer."""

        def __init__(self, interval_ms: int = 10):
            super().__init__()
            self.interval = interval_ms / 1000.0
            self.gaps: list[float] = []
            self._timer = QTimer(self)
            self._timer.setInterval(interval_ms)
            self._timer.timeout.connect(self._on_timer_timeout)

        def __enter__(self):
            self.gaps = []
            self._last = time.perf_counter()
            self._timer.start()
            return self

        def __exit__(self, *exc):
            self._timer.stop()
            return False

        @Slot()
        def _on_timer_timeout(self) -> None:
            now = time.perf_counter()
            self.gaps.append(now - self._last)
            self._last = now

        def late_ms(self) -> np.ndarray:
            """How late each tick came (beyond the interval), in ms."""
            return 1e3 * (np.asarray(self.gaps, dtype=np.float64) - self.interval)

    return LatencyProbe


def latency_probe(interval_ms: int = 10):
    """A :class:`LatencyProbe` (a QObject; Qt is imported only when one is made)."""
    return _probe_class()(interval_ms)


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run_gui_case(runs: int = RUNS, *, divisor: float = 170.0, n_planes: int = 68) -> dict:
    """Measure; returns the bench row (``error`` when there is no display)."""
    if not has_display() and platform.system() == "Linux":
        return {"name": "gui6k", "error": "needs a display: run under xvfb-run -a"}
    from PySide6.QtCore import QEventLoop, QTimer
    from PySide6.QtWidgets import QApplication

    from app.gui.window import MainWindow

    app = QApplication.instance() or QApplication(sys.argv[:1])
    window = MainWindow(autosave_ms=0, screenshot_mode=True)
    window.resize(1600, 1000)
    window.show()
    c = window.pq
    panel = window.mode("pq").view

    def wait_for(signal, timeout_s: float = 300.0):
        loop = QEventLoop()
        got: list = []

        def done(*args):
            got.append(args)
            loop.quit()

        signal.connect(done)
        QTimer.singleShot(int(timeout_s * 1000), loop.quit)
        loop.exec()
        signal.disconnect(done)
        if not got:
            raise RuntimeError(f"timed out after {timeout_s:.0f} s")
        return got[0]

    def pause(ms: int) -> None:
        loop = QEventLoop()
        QTimer.singleShot(ms, loop.quit)
        loop.exec()

    try:
        window.session.open_example("wave")
        wait_for(c.analysed)
        panel.sliders.iterations_box.setValue(3)
        c.set_options({"edge_length": c.surface.bbox_diagonal / divisor, "n_planes": n_planes})
        c.set_picks([(-15.0, math.radians(90.0)), (15.0, math.radians(90.0))])
        pause(300)
        rows = []
        for k in range(runs):
            if k:  # a new family: the run remeshes again, as the first did
                c.set_options({"n_planes": n_planes + (k % 2)})
                pause(300)
            with latency_probe() as probe:
                t0 = time.perf_counter()
                panel.run_button.click()
                (report,) = wait_for(c.solved)
                seconds = time.perf_counter() - t0
                pause(400)  # the renders of the result count too
            late = probe.late_ms()
            rows.append(
                {
                    "V": int(report["V"]),
                    "seconds": seconds,
                    "worst_ms": float(late.max()),
                    "p99_ms": float(np.percentile(late, 99)),
                    "ticks": int(late.size),
                }
            )
        view = window.viewport
        return {
            "name": "gui6k",
            "description": "event-loop latency while the window remeshes and solves ~6,000 V",
            "V": rows[0]["V"],
            "runs": rows,
            "worst_ms": float(np.median([r["worst_ms"] for r in rows])),
            "p99_ms": float(np.median([r["p99_ms"] for r in rows])),
            "renderer": view.renderer_name,
            "economy": view.economy(),
        }
    finally:
        window.force_close()
        app.processEvents()


if __name__ == "__main__":  # `python -m app.gui.bench`: one JSON row, as planarlines bench reads it
    import json

    print(json.dumps(run_gui_case()))
