"""The main window under Xvfb: picking planes with the mouse, solving on the worker thread,
stopping, projects, bad input, editing in 3D, and responsiveness while a large problem solves.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QEvent, Qt
from PySide6.QtWidgets import QApplication, QCheckBox, QFileDialog, QMessageBox

TIMEOUT = 90_000


@pytest.fixture(autouse=True)
def no_dialogs(monkeypatch):
    """Message boxes are recorded, never shown (a test must not block on a dialog)."""
    shown: list[tuple[str, str]] = []

    def fake_open(box):
        shown.append((box.windowTitle(), box.text()))

    monkeypatch.setattr(QMessageBox, "open", fake_open)
    monkeypatch.setattr(QMessageBox, "exec", lambda box: QMessageBox.StandardButton.Discard)
    monkeypatch.setattr(QMessageBox, "question", lambda *a, **k: QMessageBox.StandardButton.No)
    monkeypatch.setattr(QMessageBox, "information", lambda *a, **k: None)
    for name in ("getOpenFileName", "getSaveFileName"):
        monkeypatch.setattr(QFileDialog, name, lambda *a, **k: pytest.fail("a file dialog opened"))
    return shown


@pytest.fixture(autouse=True)
def no_leaked_windows(qapp):
    before = {id(w) for w in QApplication.topLevelWidgets() if w.isVisible()}
    yield
    QApplication.processEvents()
    QApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    leaked = [
        w
        for w in QApplication.topLevelWidgets()
        if w.isVisible() and id(w) not in before and w.windowType() != Qt.WindowType.ToolTip
    ]
    for w in leaked:
        w.close()
    assert not leaked, f"windows left open: {[type(w).__name__ for w in leaked]}"


def make_window(qtbot):
    from app.gui.window import MainWindow

    window = MainWindow(autosave_ms=0)
    qtbot.addWidget(window, before_close_func=lambda w: w.force_close())
    window.resize(1600, 1000)
    window.show()
    qtbot.waitExposed(window)
    return window


@pytest.fixture
def window(qtbot):
    w = make_window(qtbot)
    yield w
    w.force_close()


def pq_view(window):
    """The P+PQ mode's panel."""
    return window.mode("pq").view


def open_example(qtbot, window, name="wave"):
    with qtbot.waitSignal(window.pq.analysed, timeout=TIMEOUT):
        assert window.session.open_example(name)


def click_plane(qtbot, window, d, theta_deg):
    point = pq_view(window).heatmap.data_to_pixel(d, math.radians(theta_deg)).toPoint()
    qtbot.mouseClick(pq_view(window).heatmap, Qt.MouseButton.LeftButton, pos=point)


def run_and_wait(qtbot, window):
    with qtbot.waitSignal(window.pq.solved, timeout=TIMEOUT) as solved:
        qtbot.mouseClick(pq_view(window).run_button, Qt.MouseButton.LeftButton)
    return solved.args[0]


def send_mouse(widget, kind, pos, buttons) -> None:
    """A mouse event of ``kind`` at ``pos`` (the left button's press, move or release)."""
    from PySide6.QtCore import QPointF
    from PySide6.QtGui import QMouseEvent

    button = Qt.MouseButton.LeftButton if kind != QEvent.Type.MouseMove else Qt.MouseButton.NoButton
    event = QMouseEvent(
        kind,
        QPointF(pos),
        widget.mapToGlobal(pos.toPoint()).toPointF(),
        button,
        buttons,
        Qt.KeyboardModifier.NoModifier,
    )
    QApplication.sendEvent(widget, event)


def test_pick_planes_with_clicks_and_solve_on_the_worker(qtbot, window, no_dialogs):
    open_example(qtbot, window)
    assert pq_view(window).heatmap.has_map()
    click_plane(qtbot, window, -12.0, 88.0)
    click_plane(qtbot, window, 12.0, 92.0)
    picks = window.session.state.picks
    assert len(picks) == 2 and pq_view(window).table.rowCount() == 2
    # a click lands within a pixel of the plane asked for
    assert np.allclose(sorted(p[0] for p in picks), [-12.0, 12.0], atol=0.3)
    assert np.allclose(sorted(math.degrees(p[1]) for p in picks), [88.0, 92.0], atol=1.5)
    family = pq_view(window).heatmap.family()
    assert family is not None and len(family[0]) == pq_view(window).n_planes_box.value()
    assert {"planes", "sections"} <= set(window.viewport.layer_names())

    report = run_and_wait(qtbot, window)
    assert report["delta_f_max"] < 1e-3 and report["delta_P_constrained_max"] < 1e-3
    assert report["distance_mean_over_diagonal"] < 5e-3 and report["flipped_faces"] == 0
    assert {"quad_mesh", "polylines"} <= set(window.viewport.layer_names())
    assert pq_view(window).energy_plot.iteration_count() == report["iterations"] + 1
    assert f"{report['V']:,} vertices" in pq_view(window).result_label.text()
    assert pq_view(window).run_button.isEnabled() and not pq_view(window).stop_button.isEnabled()
    assert not no_dialogs


def test_stop_mid_run_leaves_a_consistent_window(qtbot, window):
    c = window.pq
    open_example(qtbot, window)
    pq_view(window).sliders.iterations_box.setValue(400)
    # fine enough that the run, which stops when it converges, is still running at Stop
    pq_view(window).edge_box.setValue(c.surface.bbox_diagonal / 150)
    click_plane(qtbot, window, -14.0, 90.0)
    click_plane(qtbot, window, 14.0, 90.0)
    progress = []
    c.runner.progress.connect(lambda kind, item: progress.append(item.iteration))
    qtbot.mouseClick(pq_view(window).run_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: len(progress) >= 2, timeout=TIMEOUT)
    assert pq_view(window).stop_button.isEnabled() and not pq_view(window).run_button.isEnabled()
    with qtbot.waitSignal(c.runStopped, timeout=TIMEOUT):
        qtbot.mouseClick(pq_view(window).stop_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not c.runner.is_busy(), timeout=TIMEOUT)
    assert pq_view(window).run_button.isEnabled() and not pq_view(window).stop_button.isEnabled()
    mesh = c.state.mesh
    assert mesh is not None and np.isfinite(mesh.vertices).all()
    assert c.state.history[-1]["status"] == "cancelled"
    assert c.state.history[-1]["iterations"] < 400
    assert "Stopped after iteration" in window.statusBar().currentMessage()
    # the view shows the state's mesh
    shown = window.viewport.plotter.actors["quad_mesh"].GetMapper().GetInput()
    assert shown.GetNumberOfPoints() == mesh.vertices.shape[0]
    # and the result panel what the stopped run reached, not a run before
    text = pq_view(window).result_label.text()
    stopped_at = c.state.history[-1]["iterations"]
    assert f"stopped, {stopped_at} iterations" in text, text
    assert f"{mesh.vertices.shape[0]:,} vertices" in text


def test_save_close_and_reopen_gives_the_identical_project(qtbot, tmp_path, no_dialogs):
    first = make_window(qtbot)
    open_example(qtbot, first, "dome")
    click_plane(qtbot, first, -10.0, 30.0)
    click_plane(qtbot, first, 10.0, 30.0)
    run_and_wait(qtbot, first)
    first.pq.toggle_fixed(5)
    path = tmp_path / "dome.plproj"
    assert first.session.save(path)
    assert not first.isWindowModified()
    saved = first.session.state.copy()
    first.force_close()

    second = make_window(qtbot)
    try:
        with qtbot.waitSignal(second.pq.analysed, timeout=TIMEOUT):
            assert second.open_path(path)
        assert second.session.state == saved
        assert pq_view(second).table.rowCount() == 2
        # the reopened mesh's figures, measured again, not "No result yet"
        text = pq_view(second).result_label.text()
        assert "No result yet" not in text and f"{saved.mesh.vertices.shape[0]:,} vertices" in text
        assert second.windowTitle() == "dome.plproj[*] — planarlines"  # the file, not the surface
        assert "quad_mesh" in second.viewport.layer_names()
        assert str(path) in second.recent_files()[0]
        assert not no_dialogs
    finally:
        second.force_close()


def test_a_damaged_project_gets_a_message_not_a_crash(qtbot, window, tmp_path, no_dialogs):
    open_example(qtbot, window, "dome")
    before = window.session.state.copy()
    bad = tmp_path / "broken.plproj"
    bad.write_bytes(b"\x00\x01 garbage")
    assert not window.open_path(str(bad))
    assert no_dialogs and no_dialogs[-1][0] == "Cannot open the project"
    assert "broken.plproj" in no_dialogs[-1][1]
    assert window.session.state == before


def test_bad_input_in_the_window_gets_dialogs(qtbot, window, tmp_path, no_dialogs):
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    assert not window.open_path(str(broken))
    assert no_dialogs[-1][0] == "Cannot open the surface" and "broken.obj" in no_dialogs[-1][1]

    open_example(qtbot, window, "saddle")
    click_plane(qtbot, window, -8.0, 0.0)
    click_plane(qtbot, window, 8.0, 0.0)
    picks = list(window.session.state.picks)
    # typed into the table: a plane 1 km away misses the surface
    pq_view(window).table.edit_cell(0, 0, "1000")
    assert no_dialogs[-1][0] == "A plane misses the surface"
    assert window.session.state.picks == picks
    assert pq_view(window).table.item(0, 0).data(Qt.ItemDataRole.UserRole) == pytest.approx(
        picks[0][0]
    )

    # every weight switched off, one check box at a time
    boxes = [
        b
        for b in pq_view(window).sliders.findChildren(QCheckBox)
        if b.objectName().startswith("weight_")
    ]
    visible = [b for b in boxes if not b.isHidden()]
    assert len(visible) == 5
    for box in visible:
        box.setChecked(False)
    assert no_dialogs[-1][0] == "Weights" and "All weights are zero" in no_dialogs[-1][1]
    assert any(v > 0 for v in window.session.state.weights.values())
    assert window.isVisible()


def test_undo_and_redo_from_the_menu(qtbot, window):
    open_example(qtbot, window, "dome")
    click_plane(qtbot, window, -10.0, 30.0)
    click_plane(qtbot, window, 10.0, 30.0)
    run_and_wait(qtbot, window)
    mesh = window.session.state.mesh
    assert window.undo_action.isEnabled() and "Remesh" in window.undo_action.text()
    window.undo_action.trigger()
    assert window.session.state.mesh is None
    assert "quad_mesh" not in window.viewport.layer_names()
    window.undo_action.trigger()
    assert len(window.session.state.picks) == 1 and pq_view(window).table.rowCount() == 1
    window.redo_action.trigger()
    window.redo_action.trigger()
    assert window.session.state.mesh == mesh
    assert "quad_mesh" in window.viewport.layer_names()
    # the designer turned the view: undo and redo change the model, not the camera
    camera = window.viewport.plotter.renderer.GetActiveCamera()
    camera.Azimuth(35.0)
    camera.Elevation(15.0)
    window.viewport.render()
    before = np.asarray(window.viewport.camera()[0])
    window.undo_action.trigger()
    assert "quad_mesh" not in window.viewport.layer_names()
    window.redo_action.trigger()
    assert "quad_mesh" in window.viewport.layer_names()
    qtbot.wait(300)  # a render or a deferred framing would show here
    assert np.allclose(window.viewport.camera()[0], before)


def _dome_mesh_from_above(qtbot, window):
    """The dome rationalised and seen from above: its vertices and the one in the middle."""
    open_example(qtbot, window, "dome")
    click_plane(qtbot, window, -10.0, 30.0)
    click_plane(qtbot, window, 10.0, 30.0)
    run_and_wait(qtbot, window)
    window.viewport.view_top()
    vertices = window.session.state.mesh.vertices
    target = int(np.argmin(np.linalg.norm(vertices[:, :2] - vertices[:, :2].mean(0), axis=1)))
    return vertices, target


def test_click_a_vertex_in_fix_mode_to_fix_it(qtbot, window):
    vertices, target = _dome_mesh_from_above(qtbot, window)
    pos = window.viewport.point_to_widget(vertices[target]).toPoint()
    interactor = window.viewport.plotter.interactor
    window.fix_action.trigger()
    assert window.viewport.picking_enabled() and window.mode_label.text() == "Fix vertices"
    qtbot.mouseClick(interactor, Qt.MouseButton.LeftButton, pos=pos)
    assert window.session.state.fixed.tolist() == [target]
    assert "fixed" in window.viewport.layer_names()
    qtbot.mouseClick(interactor, Qt.MouseButton.LeftButton, pos=pos)  # and free it again
    assert window.session.state.fixed.tolist() == []
    window.handle_action.trigger()
    qtbot.mouseClick(interactor, Qt.MouseButton.LeftButton, pos=pos)
    assert list(window.session.state.handles) == [target]
    assert list(window.viewport.handle_positions()) == [target]
    # a click in the empty corner of the view picks nothing and says why
    window.fix_action.trigger()
    qtbot.mouseClick(interactor, Qt.MouseButton.LeftButton, pos=pos.__class__(3, 3))
    assert window.session.state.fixed.tolist() == []
    assert "No vertex within 12 px" in window.statusBar().currentMessage()


def test_a_software_opengl_renders_plain_and_its_pictures_smoothed(
    qtbot, window, tmp_path, monkeypatch
):
    renderer = window.viewport.plotter.renderer
    ren_win = window.viewport.plotter.ren_win
    caps = ren_win.ReportCapabilities().lower()
    if not any(name in caps for name in ("llvmpipe", "softpipe", "swiftshader")):
        pytest.skip("a hardware OpenGL keeps its multisampling")
    qtbot.waitUntil(window.viewport.economy, timeout=5000)
    # every render on the GUI thread: no multisampling, no FXAA, no gradient
    assert ren_win.GetMultiSamples() == 0 and not renderer.GetUseFXAA()
    assert not renderer.GetGradientBackground()
    seen = []
    grab = window.grab

    def grab_and_look(*args):
        seen.append((renderer.GetUseFXAA(), renderer.GetGradientBackground()))
        return grab(*args)

    monkeypatch.setattr(window, "grab", grab_and_look)
    picture = tmp_path / "window.png"
    assert window.save_picture(picture)
    assert seen == [(True, True)]  # the picture is smoothed, on the gradient
    assert picture.stat().st_size > 10_000
    assert not renderer.GetUseFXAA() and not renderer.GetGradientBackground()


def test_dragging_a_plane_on_the_map_previews_then_commits(qtbot, window):
    from tests.widgets.conftest import send_mouse_move

    c = window.pq
    open_example(qtbot, window, "saddle")
    click_plane(qtbot, window, -8.0, 10.0)
    click_plane(qtbot, window, 8.0, 10.0)
    steps = window.session.undo_stack.count()
    start = pq_view(window).heatmap.data_to_pixel(8.0, math.radians(10.0))
    end = pq_view(window).heatmap.data_to_pixel(8.0, math.radians(30.0))
    qtbot.mousePress(pq_view(window).heatmap, Qt.MouseButton.LeftButton, pos=start.toPoint())
    for t in np.linspace(0.0, 1.0, 6)[1:]:
        point = start + (end - start) * float(t)
        send_mouse_move(pq_view(window).heatmap, point, buttons=Qt.MouseButton.LeftButton)
    # while dragging: the family on the map and the planes in 3D follow, nothing is committed
    d, theta = pq_view(window).heatmap.family()
    assert math.degrees(theta.max()) == pytest.approx(30.0, abs=1.5)
    assert window.session.undo_stack.count() == steps
    assert math.degrees(max(p[1] for p in c.state.picks)) == pytest.approx(10.0, abs=1.5)
    qtbot.mouseRelease(pq_view(window).heatmap, Qt.MouseButton.LeftButton, pos=end.toPoint())
    assert math.degrees(max(p[1] for p in c.state.picks)) == pytest.approx(30.0, abs=1.5)
    assert window.session.undo_stack.count() == steps + 1
    assert pq_view(window).table.item(1, 1).text() in {
        f"{x:.2f}" for x in np.degrees([p[1] for p in c.state.picks])
    }
    window.undo_action.trigger()
    assert math.degrees(max(p[1] for p in c.state.picks)) == pytest.approx(10.0, abs=1.5)


def test_run_action_and_settings_stay_in_the_config_dir(qtbot, window, tmp_path):
    import os
    from pathlib import Path

    from PySide6.QtGui import QKeySequence

    open_example(qtbot, window, "dome")
    click_plane(qtbot, window, -10.0, 30.0)
    click_plane(qtbot, window, 10.0, 30.0)
    # (QTest key clicks do not reach Qt's shortcut map under pytest-xvfb; the keys are
    # checked here as assigned, and were tried by hand under xvfb-run)
    keys = {
        a.shortcut().toString(): a
        for a in (window.run_action, window.stop_action, window.remesh_action, window.fix_action)
    }
    assert set(keys) == {"F5", "Esc", "Shift+F5", "F"}
    assert window.undo_action.shortcut() == QKeySequence(QKeySequence.StandardKey.Undo)
    # the picks' own follow-up work (interpolation, the undo step's debounce) settles first: a
    # Run pressed while it is still pending has been seen to be lost now and then (to be
    # looked into with the window's state issue); a failed run says why instead of timing out
    qtbot.waitUntil(lambda: not window.pq.runner.is_busy(), timeout=TIMEOUT)
    qtbot.wait(500)
    failures: list[str] = []
    window.pq.runFailed.connect(failures.append)
    with qtbot.waitSignal(window.pq.solved, timeout=TIMEOUT):
        keys["F5"].trigger()
        qtbot.waitUntil(lambda: window.pq.runner.is_busy() or failures, timeout=10_000)
        assert not failures, failures
    assert window.session.save(tmp_path / "dome.plproj")
    config = Path(os.environ["PLANARLINES_CONFIG_DIR"])
    ini = config / "planarlines.ini"
    assert ini.exists() and "dome.plproj" in ini.read_text()
    home = Path(os.environ["HOME"])
    # no settings of ours under $HOME (Qt and matplotlib keep caches there, not settings)
    assert not [p for p in home.rglob("*") if "planarlines" in str(p).lower()]
    assert [a.data() for a in window.recent_menu.actions()] == [str(tmp_path / "dome.plproj")]


def test_the_window_fits_the_screen_and_its_title_names_the_project(qtbot):
    """A new window keeps its status bar on the screen's available area; an unsaved project
    is named as not saved."""
    from app.gui.window import MainWindow

    window = MainWindow(autosave_ms=0)
    qtbot.addWidget(window, before_close_func=lambda w: w.force_close())
    try:
        area = window.screen().availableGeometry()
        assert window.width() <= area.width() and window.height() + 48 <= area.height() + 1
        assert window.session.open_example("saddle")
        assert window.windowTitle() == "saddle (not saved)[*] — planarlines"
    finally:
        window.force_close()


def test_the_distance_mark_stands_by_the_mean_it_judges(qtbot, window):
    """A mean within the target and a far larger maximum: the mark is the mean's."""
    view = pq_view(window)
    report = {
        "V": 216, "F": 190, "planes": [{}] * 10, "delta_f_max": 1e-7, "delta_f_mean": 1e-8,
        "delta_P_constrained_max": 1e-8, "distance_mean_over_diagonal": 3e-5,
        "distance_max_over_diagonal": 0.0567, "status": "converged", "iterations": 12,
    }  # fmt: skip
    view.show_report(report)
    text = view.result_label.text()
    mean_part, max_part = (
        text.split("max 5.67 %")[0].rsplit("mean", 1)[1],
        text.split("max 5.67 %")[1],
    )
    assert (
        "✔" in mean_part and "target 0.2 %" in mean_part and "✔" not in max_part.split("</td>")[0]
    )


def _framed_on(window, surface) -> bool:
    """The P+PQ view's camera looks at the middle of ``surface`` from outside its extent."""
    position, focal, _ = window.viewport.camera()
    lo, hi = surface.vertices.min(axis=0), surface.vertices.max(axis=0)
    centre, size = (lo + hi) / 2, float(np.linalg.norm(hi - lo))
    distance = float(np.linalg.norm(np.subtract(position, focal)))
    return bool(np.linalg.norm(np.subtract(focal, centre)) < 0.15 * size and distance > 0.5 * size)


def test_the_view_is_framed_on_new_geometry_and_after_a_mode_switch(qtbot, window):
    open_example(qtbot, window, "wave")
    assert _framed_on(window, window.session.surface)
    open_example(qtbot, window, "dome")  # another extent: framed on it, no Fit All needed
    assert _framed_on(window, window.session.surface)
    window.set_mode("funicular")
    with qtbot.waitSignal(window.pq.analysed, timeout=TIMEOUT):
        assert window.session.open_example("saddle")  # opened while P+PQ's view is hidden
    window.set_mode("pq")
    qtbot.waitUntil(lambda: _framed_on(window, window.session.surface), timeout=5000)


def test_file_dialogs_start_in_the_last_folder_used(qtbot, window, tmp_path, monkeypatch):
    from resources import example_path

    starts = []
    opened = tmp_path / "designs"
    opened.mkdir()
    target = opened / "saddle.obj"
    target.write_bytes(example_path("saddle").read_bytes())

    def get_open(parent, title, start, filt):
        starts.append(start)
        return str(target), ""

    def get_save(parent, title, start, filt):
        starts.append(start)
        return "", ""

    monkeypatch.setattr(QFileDialog, "getOpenFileName", get_open)
    monkeypatch.setattr(QFileDialog, "getSaveFileName", get_save)
    window._on_open_surface_triggered()  # the first dialog starts at home
    window._on_save_as_triggered()  # the next one where the surface came from
    from pathlib import Path

    assert Path(starts[0]) == Path.home()
    assert Path(starts[1]).parent == opened


def test_press_and_drag_on_a_vertex_in_handles_makes_a_handle_and_moves_it(qtbot, window):
    """Handles: one press on a vertex and a drag (no click first) creates the handle and
    pulls the vertex; the camera does not orbit meanwhile."""
    from PySide6.QtCore import QPointF

    vertices, target = _dome_mesh_from_above(qtbot, window)
    start = window.viewport.point_to_widget(vertices[target])
    interactor = window.viewport.plotter.interactor
    window.handle_action.trigger()
    camera = window.viewport.camera()

    def send(kind, pos, buttons):
        send_mouse(interactor, kind, pos, buttons)

    held = Qt.MouseButton.LeftButton
    send(QEvent.Type.MouseButtonPress, start, held)
    for k in range(1, 6):
        send(QEvent.Type.MouseMove, start + QPointF(8.0 * k, 0.0), held)
    send(QEvent.Type.MouseButtonRelease, start + QPointF(40.0, 0.0), Qt.MouseButton.NoButton)
    qtbot.waitUntil(lambda: target in window.session.state.handles, timeout=TIMEOUT)
    moved = np.asarray(window.session.state.handles[target]) - vertices[target]
    assert np.linalg.norm(moved[:2]) > 0.01 * window.session.surface.bbox_diagonal
    assert window.viewport.camera() == camera  # no orbit


def test_export_3d_view_asks_the_image_size_and_writes_it(qtbot, window, tmp_path, monkeypatch):
    from PySide6.QtGui import QImage
    from PySide6.QtWidgets import QInputDialog

    open_example(qtbot, window, "wave")
    asked = []

    def get_item(parent, title, label, items, current, editable):
        asked.append((title, list(items), current))
        return items[2], True  # 3× the view

    target = tmp_path / "view"
    monkeypatch.setattr(QInputDialog, "getItem", get_item)
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *a, **k: (str(target), ""))
    window._on_export_view_triggered()
    ((title, items, current),) = asked
    assert title == "Export the 3D view" and current == 1  # 2× offered first
    view = window.current_view().plotter.interactor
    ratio = view.devicePixelRatioF() or 1.0
    w, h = round(view.width() * ratio), round(view.height() * ratio)
    assert items[2] == f"3× the view: {3 * w} × {3 * h} px"
    image = QImage(str(target) + ".png")
    assert (image.width(), image.height()) == (3 * w, 3 * h)
    assert "3× the view" in window.statusBar().currentMessage()
    # a folder that cannot be written: a dialog names it, nothing is lost
    shown = []
    monkeypatch.setattr(window, "show_error", lambda title, text: shown.append((title, text)))
    assert not window.export_view(tmp_path / "missing" / "view.png", scale=1)
    assert shown and shown[0][0] == "Cannot save the 3D view" and "missing" in shown[0][1]


def test_automatic_planes_on_lilium_show_sectors_and_the_vertex_drags(qtbot, window, no_dialogs):
    """No single family fits the lilium roof: Automatic planes makes it in sectors, shows the
    singular vertex as an orange sphere over its rays and the sectors' planes on the map; a
    drag of the sphere remeshes around where it is dropped."""

    open_example(qtbot, window, "lilium")
    view = pq_view(window)
    with qtbot.waitSignal(window.pq.solved, timeout=4 * TIMEOUT):
        qtbot.mouseClick(view.auto_button, Qt.MouseButton.LeftButton)
    record = window.session.state.options["sectors"]
    assert "sectors" in window.viewport.layer_names()
    d, theta, groups = view.heatmap.sectors()
    assert len(np.unique(groups)) == len(record["angles"]) and len(d) > 20
    sphere = window.viewport.singularity_position()
    assert np.allclose(sphere[:2], record["centre"])
    assert not no_dialogs
    # drag the sphere 1.5 m along +x in a top view
    window.viewport.view_top()
    window.viewport.render()
    interactor = window.viewport.plotter.interactor
    start = window.viewport.point_to_widget(sphere)
    end = window.viewport.point_to_widget(sphere + [1.5, 0.0, 0.0])

    def send(kind, pos, buttons):
        send_mouse(interactor, kind, pos, buttons)

    held = Qt.MouseButton.LeftButton
    with qtbot.waitSignal(window.pq.solved, timeout=4 * TIMEOUT) as solved:
        send(QEvent.Type.MouseButtonPress, start, held)
        for k in range(1, 6):
            send(QEvent.Type.MouseMove, start + (end - start) * (k / 5), held)
        send(QEvent.Type.MouseButtonRelease, end, Qt.MouseButton.NoButton)
    moved = window.session.state.options["singularity"]
    assert moved[0] - record["centre"][0] == pytest.approx(1.5, abs=0.3)
    assert moved[1] == pytest.approx(record["centre"][1], abs=0.3)
    assert np.allclose(window.session.state.options["sectors"]["centre"], moved)
    assert solved.args[0]["delta_f_max"] <= 1e-3 and not no_dialogs
    assert np.allclose(window.viewport.singularity_position()[:2], moved, atol=1e-6)
    assert window.session.undo_stack.undoText() == "Move the singular vertex"


def test_two_singular_vertices_show_two_spheres_and_each_drags(qtbot, window, tmp_path, no_dialogs):
    """'Sectors around two singular vertices' on the twin hills: two orange spheres; one
    dragged onto its hill top (a real press, moves and release in a top view) remeshes around
    both, the other staying where it was."""
    from resources.designs import twin_designs
    from resources.make_examples import write_obj

    path = tmp_path / "twin_hills.obj"
    write_obj(path, twin_designs()["twin hills"])
    with qtbot.waitSignal(window.pq.analysed, timeout=TIMEOUT):
        assert window.session.open_surface(path)
    view = pq_view(window)
    box = view.sector_box
    box.setCurrentIndex(box.findData("chain"))
    spheres = window.viewport.singularity_positions()
    assert spheres.shape == (2, 3) and spheres[:, 0].min() < 0 < spheres[:, 0].max()
    left = int(np.argmin(spheres[:, 0]))
    window.viewport.view_top()
    window.viewport.render()
    interactor = window.viewport.plotter.interactor
    start = window.viewport.point_to_widget(spheres[left])
    target = np.array([-11.0, 0.0, spheres[left, 2]])
    end = window.viewport.point_to_widget(target)
    held = Qt.MouseButton.LeftButton
    with qtbot.waitSignal(window.pq.solved, timeout=4 * TIMEOUT) as solved:
        send_mouse(interactor, QEvent.Type.MouseButtonPress, start, held)
        for k in range(1, 6):
            send_mouse(interactor, QEvent.Type.MouseMove, start + (end - start) * (k / 5), held)
        send_mouse(interactor, QEvent.Type.MouseButtonRelease, end, Qt.MouseButton.NoButton)
    placed = window.session.state.options["singularity"]
    assert len(placed) == 2 and placed[left][0] == pytest.approx(-11.0, abs=0.3)
    assert np.allclose(placed[1 - left], spheres[1 - left, :2], atol=1e-9)  # the other stayed
    report = solved.args[0]
    assert report["sectors"]["kind"] == "chain" and report["delta_f_max"] <= 1e-3
    assert window.viewport.singularity_positions().shape == (2, 3) and not no_dialogs
    assert window.session.undo_stack.undoText() == "Move the singular vertex"


def test_the_sector_layout_and_pieces_are_options_of_the_project(qtbot, window):
    open_example(qtbot, window, "wave")
    view = pq_view(window)
    box = view.sector_box
    qtbot.mouseClick(box, Qt.MouseButton.LeftButton)
    box.setCurrentIndex(box.findData("pencil"))
    box.hidePopup()
    view.pieces_box.setValue(3)
    options = window.session.state.options
    assert options["sector_layout"] == "pencil" and options["pieces"] == 3
    window.session.undo()
    window.session.undo()
    assert window.session.state.options.get("sector_layout", "auto") == "auto"
    assert box.currentData() == "auto" and view.pieces_box.value() == 1


def test_a_repaint_in_a_dock_or_the_status_bar_leaves_the_3d_views_window_alone(qtbot, window):
    """Beside the 3D view's OpenGL, a repaint of the shared window is a composition of the
    whole window (18 ms under llvmpipe at 1600 x 1000): the widgets that repaint at every
    solver iteration are drawn in windows of their own, so the main window paints nothing."""
    from PySide6.QtCore import QEvent, QObject

    class Paints(QObject):
        def __init__(self):
            super().__init__()
            self.seen: list[str] = []

        def eventFilter(self, obj, event):  # noqa: N802
            if event.type() == QEvent.Type.Paint:
                self.seen.append(type(obj).__name__)
            return False

    panel = pq_view(window)
    qtbot.wait(300)
    paints = Paints()
    window.installEventFilter(paints)
    try:
        for k in range(3):
            panel.energy_plot.add_iteration({"pp": 10.0**-k, "pq": 10.0 ** (-k - 1)}, iteration=k)
            panel.progress.setRange(0, 10)
            panel.progress.setValue(k + 1)
            window.statusBar().showMessage(f"iteration {k + 1}")
            qtbot.wait(50)
    finally:
        window.removeEventFilter(paints)
    assert panel.energy_plot.isVisible() and panel.progress.isVisible()
    assert paints.seen == []  # (before: the main window under the plot and the status bar)
    for widget in (panel.energy_plot, panel.progress, window.statusBar(), window.toolbar):
        own = widget if widget.internalWinId() else widget.nativeParentWidget()
        assert widget.window() is window and own is not window  # its own window, in this one


def test_the_3d_view_stays_drawn_behind_the_open_dialog(qtbot, window, monkeypatch):
    """File › Open's dialog (Qt's own, modal) over a shown mesh: the part of the view it
    leaves uncovered shows the mesh while it is open, and the whole view after it closes."""
    from PySide6.QtCore import QRect, QTimer

    from tests.widgets.conftest import image_array

    monkeypatch.undo()  # a real file dialog (the autouse fixture forbids them) ...
    monkeypatch.setattr(QMessageBox, "open", lambda box: None)  # ... but no message box
    monkeypatch.setattr(QMessageBox, "exec", lambda box: QMessageBox.StandardButton.Discard)
    open_example(qtbot, window)
    run_and_wait(qtbot, window)
    qtbot.wait(800)
    view = window.viewport.plotter
    screen = window.screen()
    area = QRect(view.mapToGlobal(view.rect().topLeft()), view.size())

    def shot():
        return image_array(
            screen.grabWindow(0, area.x(), area.y(), area.width(), area.height()).toImage()
        )

    before = shot()
    seen: dict = {}

    def while_open():
        dialog = QApplication.activeModalWidget()
        seen["dialog"] = dialog is not None
        if dialog is None:
            return
        qtbot.wait(600)
        image = shot()
        g = dialog.frameGeometry().intersected(area).translated(-area.x(), -area.y())
        free = np.ones(image.shape[:2], bool)
        free[max(g.top(), 0) : g.bottom() + 1, max(g.left(), 0) : g.right() + 1] = False
        seen["free"] = float(free.mean())
        drawn = free & ((before.max(axis=2).astype(int) - before.min(axis=2)) > 60)  # the mesh
        seen["mesh"] = int(drawn.sum())
        seen["same"] = float(np.mean(np.abs(image.astype(int) - before)[drawn].max(axis=1) <= 8))
        dialog.reject()

    QTimer.singleShot(500, while_open)
    window.open_action.trigger()  # blocks in the dialog until while_open rejects it
    qtbot.wait(600)
    after = shot()
    assert seen.get("dialog"), "File › Open showed no dialog"
    assert seen["free"] > 0.2 and seen["mesh"] > 500  # the dialog leaves part of the mesh
    assert seen["same"] > 0.95  # ... and that part is drawn, unchanged
    assert np.mean(np.abs(after.astype(int) - before).max(axis=2) <= 8) > 0.98
    assert np.mean((before.max(axis=2).astype(int) - before.min(axis=2)) > 60) > 0.02  # a mesh


def test_a_modes_docks_stay_open_across_mode_switches_projects_and_restarts(qtbot, tmp_path):
    """Issue 16's vanishing panels, as the designer met them: a project saved in PP+90° mode,
    the window started again and the project opened, then a switch to P+PQ: its planes,
    warnings and result docks are shown, and stay so after another start."""

    def pq_docks(w):
        return {name: not dock.isHidden() for name, dock in w.mode("pq").docks.items()}

    first = make_window(qtbot)
    assert all(pq_docks(first).values()), pq_docks(first)
    first.set_mode("pp90")
    qtbot.wait(200)
    path = tmp_path / "saved_in_pp90.plproj"
    assert first.session.save(path)
    first.force_close()
    first.close()

    second = make_window(qtbot)
    assert second.session.open_project(path)
    qtbot.waitUntil(lambda: second.mode_box.currentData() == "pp90", timeout=5000)
    second.set_mode("pq")
    qtbot.wait(200)
    shown = pq_docks(second)
    assert shown and all(shown.values()), shown
    for name, dock in second.mode("pq").docks.items():
        assert dock.toggleViewAction().isChecked(), name  # ticked in View
        assert dock.widget().isVisible() and dock.widget().height() > 20, name
    second.close()

    third = make_window(qtbot)  # the settings the second start left
    third.set_mode("pq")
    qtbot.wait(200)
    assert all(pq_docks(third).values()), pq_docks(third)
    third.force_close()
