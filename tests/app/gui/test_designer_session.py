"""One designer's session, scripted, under Xvfb: open, pick, run, change
an input, run and stop, edit, switch modes, save, reopen, and a killed session recovered.

Every step saves a screenshot of the window (in the test's folder) and checks what the user
expects to see in it and in the state: nothing stale, nothing lost.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtWidgets import QFileDialog, QMessageBox

from tests.app.gui.test_window import TIMEOUT, click_plane, make_window, open_example, pq_view
from tests.app.scene.test_render import colourful_fraction, content_fraction
from tests.widgets.conftest import image_array

CHILD = r"""
import os, signal, sys
from PySide6.QtWidgets import QApplication
from app.gui.window import MainWindow
app = QApplication(sys.argv[:1])
window = MainWindow(autosave_ms=0)
window.resize(1400, 900)
window.show()
assert window.open_path(sys.argv[1])
window.pq.set_picks(list(window.pq.state.picks) + [(3.0, 1.5707963267948966)])
window.session.flush_steps()
assert window.session.autosave() is not None
print("autosaved", flush=True)
os.kill(os.getpid(), signal.SIGKILL)  # no clean exit: the autosave stays behind
"""


@pytest.fixture(autouse=True)
def answers(monkeypatch):
    """Dialogs answered as the designer would, never shown; what they said is recorded."""
    said: list[tuple[str, str]] = []
    monkeypatch.setattr(
        QMessageBox, "open", lambda box: said.append((box.windowTitle(), box.text()))
    )
    monkeypatch.setattr(QMessageBox, "exec", lambda box: QMessageBox.StandardButton.Discard)
    monkeypatch.setattr(
        QMessageBox,
        "question",
        lambda parent, title, text, *a, **k: (
            said.append((title, text)) or QMessageBox.StandardButton.Yes
        ),  # recover the unsaved work
    )
    return said


def _shot(window, folder, name: str) -> np.ndarray:
    for host in window.hosts.values():
        host.viewport.render()
    assert window.save_screenshot(folder / f"{name}.png")
    return image_array(window.grab().toImage())


def _view_crop(window, shot: np.ndarray) -> np.ndarray:
    view = window.current_view().plotter.interactor
    ratio = shot.shape[1] / window.width()
    top_left = view.mapTo(window, QPoint(0, 0))
    x0, y0 = int(top_left.x() * ratio), int(top_left.y() * ratio)
    return shot[y0 : y0 + int(view.height() * ratio), x0 : x0 + int(view.width() * ratio)]


def _banner_shown(window, shot: np.ndarray, banner) -> bool:
    """The out-of-date banner is visible and its warm background is on screen."""
    if not banner.isVisible():
        return False
    ratio = shot.shape[1] / window.width()
    centre = banner.mapTo(window, QPoint(banner.width() // 6, banner.height() // 2))
    r, g, b = shot[int(centre.y() * ratio), int(centre.x() * ratio)][:3]
    return (int(r), int(g), int(b)) == (0xFF, 0xF4, 0xE5)


def test_a_designers_session_from_open_to_recovery(qtbot, tmp_path, answers):
    shots = tmp_path / "shots"
    shots.mkdir()
    w = make_window(qtbot)
    c, panel = w.pq, pq_view(w)
    try:
        # 1. open a surface: the quality map and the surface are shown, the status says ready
        open_example(qtbot, w, "wave")
        assert panel.heatmap.has_map() and "ready" in w.statusBar().currentMessage()
        shot = _shot(w, shots, "1-open")
        assert content_fraction(_view_crop(w, shot)) > 0.1

        # 2. pick two planes on the map
        click_plane(qtbot, w, -14.0, 90.0)
        click_plane(qtbot, w, 14.0, 90.0)
        _shot(w, shots, "2-picked")
        assert panel.table.rowCount() == 2 and len(w.session.state.picks) == 2

        # 3. run: the result and its figures, nothing marked out of date
        with qtbot.waitSignal(c.solved, timeout=TIMEOUT) as solved:
            qtbot.mouseClick(panel.run_button, Qt.MouseButton.LeftButton)
        report = solved.args[0]
        shot = _shot(w, shots, "3-run")
        assert f"{report['V']:,} vertices" in panel.result_label.text()
        assert not _banner_shown(w, shot, panel.outdated_label)
        assert colourful_fraction(_view_crop(w, shot)) > 0.02
        camera = w.viewport.camera()

        # 4. another plane count: the mesh no longer follows the inputs, and it says so
        panel.n_planes_box.setValue(panel.n_planes_box.value() + 6)
        qtbot.waitUntil(panel.outdated_label.isVisible, timeout=5000)
        shot = _shot(w, shots, "4-outdated")
        assert _banner_shown(w, shot, panel.outdated_label)
        assert not panel.result_label.isEnabled()

        # 5. run again with a finer mesh and stop it: the panel shows what the run reached
        panel.sliders.iterations_box.setValue(400)
        panel.edge_box.setValue(c.surface.bbox_diagonal / 150)
        progress: list[int] = []
        c.runner.progress.connect(lambda kind, item: progress.append(item.iteration))
        qtbot.mouseClick(panel.run_button, Qt.MouseButton.LeftButton)
        qtbot.waitUntil(lambda: len(progress) >= 2, timeout=TIMEOUT)
        with qtbot.waitSignal(c.runStopped, timeout=TIMEOUT):
            qtbot.mouseClick(panel.stop_button, Qt.MouseButton.LeftButton)
        qtbot.waitUntil(lambda: not c.runner.is_busy(), timeout=TIMEOUT)
        shot = _shot(w, shots, "5-stopped")
        stopped_at = c.state.history[-1]["iterations"]
        assert f"stopped, {stopped_at} iterations" in panel.result_label.text()
        assert not _banner_shown(w, shot, panel.outdated_label)  # the stopped mesh is current
        mesh = c.state.mesh
        assert mesh is not None and np.isfinite(mesh.vertices).all()

        # 6. an edit: a vertex fixed, one undoable step; the camera stays
        steps = w.session.undo_stack.count()
        c.toggle_fixed(7)
        _shot(w, shots, "6-fixed")
        assert 7 in c.state.fixed and w.session.undo_stack.count() == steps + 1
        assert np.allclose(w.viewport.camera()[0], camera[0])

        # 7. another mode and back: the P+PQ work is as it was
        w.set_mode("funicular")
        shot = _shot(w, shots, "7-funicular")
        assert "fun_design" in w.current_view().layer_names()
        assert content_fraction(_view_crop(w, shot)) > 0.02  # a pale vault on a pale sky
        w.set_mode("pq")
        _shot(w, shots, "7-back")
        assert c.state.mesh is mesh and 7 in c.state.fixed
        assert "quad_mesh" in w.viewport.layer_names()

        # 8. save as a project file (File › Save As)
        path = tmp_path / "wave.plproj"
        qtbot.wait(50)
        monkey = pytest.MonkeyPatch()
        monkey.setattr(QFileDialog, "getSaveFileName", lambda *a, **k: (str(path), ""))
        try:
            w._on_save_as_triggered()
        finally:
            monkey.undo()
        assert path.is_file() and not w.isWindowModified()
        assert w.windowTitle() == "wave.plproj[*] — planarlines"
        saved = w.session.state.copy()
    finally:
        w.force_close()

    # 9. reopen in a new window: the same project, its figures measured, the view framed
    second = make_window(qtbot)
    try:
        with qtbot.waitSignal(second.pq.analysed, timeout=TIMEOUT):
            assert second.open_path(str(path))
        assert "Tracing" not in second.statusBar().currentMessage()
        shot = _shot(second, shots, "9-reopened")
        assert second.session.state == saved
        text = pq_view(second).result_label.text()
        assert "No result yet" not in text and f"{saved.mesh.vertices.shape[0]:,} vertices" in text
        assert content_fraction(_view_crop(second, shot)) > 0.1
        assert not _banner_shown(second, shot, pq_view(second).outdated_label)
    finally:
        second.force_close()

    # 10. a session killed with unsaved work (kill -9): the next start recovers it
    child = subprocess.run(
        [sys.executable, "-c", CHILD, str(path)],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ),
        check=False,
    )
    assert child.returncode == -signal.SIGKILL and "autosaved" in child.stdout, child.stderr
    third = make_window(qtbot)
    try:
        with qtbot.waitSignal(third.pq.analysed, timeout=TIMEOUT):
            assert third.offer_recovery() is True
        shot = _shot(third, shots, "10-recovered")
        assert any("Recover" in title or "recover" in text for title, text in answers)
        picks = third.session.state.picks
        assert len(picks) == 3 and np.isclose(picks[-1][0], 3.0)
        assert third.session.state.mesh == saved.mesh  # the rest of the work is there too
        # the mesh was made before the third plane was picked: it says so after recovery
        banner = pq_view(third).outdated_label
        assert _banner_shown(third, shot, banner) and "planes" in banner.text()
        assert third.isWindowModified()  # recovered work is unsaved until saved
    finally:
        third.force_close()
    assert sorted(p.name for p in shots.iterdir())[0] == "1-open.png"
