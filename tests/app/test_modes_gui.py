"""The funicular and PP+90° modes of the main window under Xvfb (issues 5 and 6, GUI parts).

The runs go through the real process-isolated worker; the designs are small so each run
takes about a second.
"""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtWidgets import QApplication, QMessageBox

TIMEOUT = 90_000


@pytest.fixture(autouse=True)
def no_dialogs(monkeypatch):
    monkeypatch.setattr(QMessageBox, "open", lambda box: None)
    monkeypatch.setattr(QMessageBox, "exec", lambda box: QMessageBox.StandardButton.Discard)


@pytest.fixture
def window(qtbot):
    from app.main_window import MainWindow

    w = MainWindow(autosave_ms=0, screenshot_mode=True)
    qtbot.addWidget(w, before_close_func=lambda x: x.force_close())
    w.resize(1400, 900)
    w.show()
    qtbot.waitExposed(w)
    return w


def _click_vertex(qtbot, view, point) -> None:
    from PySide6.QtCore import QPoint, Qt

    view.render()
    QApplication.processEvents()
    pos = view.point_to_widget(point)
    qtbot.mouseClick(
        view.plotter.interactor, Qt.MouseButton.LeftButton, pos=QPoint(int(pos.x()), int(pos.y()))
    )


# ----------------------------------------------------------------------------- funicular


def test_mode_box_switches_views_and_back(window):
    from app.funicular_mode import FunicularPanel
    from app.pp90_mode import PP90Panel

    box = window.mode_box
    keys = [box.itemData(i) for i in range(box.count())]
    assert keys == ["pq", "funicular", "pp90"]
    assert all(box.model().item(i).isEnabled() for i in range(box.count()))
    window.set_mode("funicular")
    panel, dock, view = window.mode_panels["funicular"]
    assert isinstance(panel, FunicularPanel)
    assert window.views.currentWidget() is view and dock.isVisible()
    assert not window.planes_dock.isVisible() and not window.run_button.isVisible()
    # a vault is form-found by default: its supports are the whole boundary
    assert "fun_design" in view.layer_names() and panel.supports.size > 0
    window.set_mode("pp90")
    assert isinstance(window.mode_panels["pp90"][0], PP90Panel)
    assert not dock.isVisible()
    # the toolbar's camera buttons act on the view shown, and the P+PQ tools are hidden
    pp_view = window.mode_panels["pp90"][2]
    assert window.current_view() is pp_view
    window.view_top_action.trigger()
    position, focal, _up = (np.asarray(x) for x in pp_view.camera())
    direction = (position - focal) / np.linalg.norm(position - focal)
    assert direction == pytest.approx([0.0, 0.0, 1.0], abs=1e-6)
    assert not window.fix_action.isVisible() and not window.run_action.isVisible()
    window.show_status("Optimised (done, 3 iterations)")
    window.set_mode("pq")
    assert window.statusBar().currentMessage() == ""  # no stale message of the other mode
    assert window.views.currentWidget() is window.viewport
    assert window.planes_dock.isVisible() and window.run_button.isVisible()
    assert window.fix_action.isVisible() and window.current_view() is window.viewport


def test_supports_buttons_and_clicks(qtbot, window):
    window.set_mode("funicular")
    panel, _dock, view = window.mode_panels["funicular"]
    v, f = panel.design
    boundary = panel.supports.copy()
    panel.corners_button.click()
    # the corners of the rectangle's plan: four vertices at the extreme x and y
    corners = panel.supports
    assert corners.size == 4
    xy = v[corners, :2]
    assert np.allclose(np.abs(xy), np.abs(v[:, :2]).max(axis=0))
    panel.boundary_button.click()
    assert np.array_equal(panel.supports, boundary)
    panel.clear_supports_button.click()
    assert panel.supports.size == 0
    # a click on a vertex in the 3D view makes it a support (picking on), again frees it
    panel.pick_check.setChecked(True)
    view.view_top()
    view.reset_camera()
    target = int(np.argmax(v[:, 2]))  # the crown: visible from above
    _click_vertex(qtbot, view, v[target])
    assert panel.supports.tolist() == [target]
    _click_vertex(qtbot, view, v[target])
    assert panel.supports.size == 0


def test_load_slider_is_logarithmic(window):
    window.set_mode("funicular")
    panel = window.mode_panels["funicular"][0]
    s = panel.load_slider
    s.setValue(s.minimum())
    assert panel.area_load == pytest.approx(0.1)
    s.setValue(s.maximum())
    assert panel.area_load == pytest.approx(10.0)
    s.setValue((s.minimum() + s.maximum()) // 2)
    assert panel.area_load == pytest.approx(1.0)
    assert "1.00" in panel.load_label.text()


def test_funicular_run_shows_forces_diagram_and_airy(qtbot, window):
    from app.funicular_mode import FunicularOutcome

    window.set_mode("funicular")
    panel, _dock, view = window.mode_panels["funicular"]
    assert (panel.nx_box.value(), panel.ny_box.value(), panel.iter_box.value()) == (12, 8, 10)
    assert panel.sliders.weights()["static"] > 0  # the static term of Eq. (11) is on
    with qtbot.waitSignal(panel.solved, timeout=TIMEOUT) as blocker:
        assert panel.run()
    report = blocker.args[0]
    out = panel.outcome
    assert isinstance(out, FunicularOutcome)
    # a vault on its boundary: all compression, in equilibrium (issue 5 target)
    assert report["equilibrium_max_over_mean_load"] < 1e-3
    assert report["tension_edges"] == 0 and report["compression_edges"] > 0
    assert "fun_compression" in view.layer_names()
    assert "fun_tension" not in view.layer_names()
    # the tubes: one per compression edge, their radius grows with the axial force
    from app.funicular_mode import edge_force_style

    diag = float(np.linalg.norm(np.ptp(out.vertices, axis=0)))
    tubes = edge_force_style(out.vertices, out.edges, out.forces, diagonal=diag)
    seg, rad = tubes["compression"]
    assert seg.shape[0] == int(np.sum(out.forces > 0))
    force = np.abs(out.forces[out.forces > 0]) * np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    assert np.all(np.diff(rad[np.argsort(force)]) >= -1e-15)
    # the second view holds the force diagram and the Airy surface, one shown at a time
    dv = panel.diagram_view
    assert dv is not None and {"reciprocal", "airy"} <= set(dv.layer_names())
    assert dv.is_layer_visible("reciprocal") and not dv.is_layer_visible("airy")
    panel.airy_radio.setChecked(True)
    assert dv.is_layer_visible("airy") and not dv.is_layer_visible("reciprocal")
    # Airy surface: same top view as the mesh (Section 3.2.1)
    assert np.allclose(out.airy[:, :2], out.vertices[:, :2])
    # the energies of the run are plotted, with the static term
    assert panel.energy_plot.iteration_count() > 0
    assert "static" in panel.energy_plot.history()
    assert "equilibrium" in panel.result_label.text()


def test_edge_force_style_separates_signs():
    from app.funicular_mode import edge_force_style

    v = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, 0, 1.0]])
    e = np.array([[0, 1], [1, 2], [0, 3]])
    w = np.array([2.0, -1.0, 0.0])
    out = edge_force_style(v, e, w, diagonal=100.0)
    assert out["compression"][0].shape == (1, 2, 3) and out["tension"][0].shape == (1, 2, 3)
    # axial forces |w| * length: 2 * 1 and 1 * 2 are equal, so the radii are equal
    assert out["compression"][1][0] == pytest.approx(out["tension"][1][0])
    assert out["compression"][1][0] == pytest.approx(100.0 * 0.008)


# ------------------------------------------------------------------------------- PP+90°


def test_pp90_preview_follows_sliders_and_table(window):
    window.set_mode("pp90")
    panel, _dock, view = window.mode_panels["pp90"]
    assert {"pp_mesh", "pp_u_beams", "pp_v_beams"} <= set(view.layer_names())
    mesh = panel.mesh
    assert mesh.n_vertices == panel.m_box.value() * panel.n_box.value()
    # the base curve (row a = 0) lies in z = 0 through the table's end points
    grid = panel.wunderlich.grid
    assert np.allclose(grid[0, :, 2], 0.0)
    pts = panel.curve_points()
    assert np.allclose(grid[0, 0, :2], pts[0]) and np.allclose(grid[0, -1, :2], pts[-1])
    # a1 is the slope of z = a0 u² + a1 u: a larger a1 gives a higher surface
    before = float(mesh.vertices[:, 2].max())
    panel.a1_slider.setValue(panel.a1_slider.value() + 20)
    assert panel.mesh is not mesh
    assert float(panel.mesh.vertices[:, 2].max()) != pytest.approx(before)
    # moving a point in the table moves the base curve
    panel.curve_table.item(0, 0).setText("-12")
    assert panel.wunderlich.grid[0, 0, 0] == pytest.approx(-12.0)
    # a bad cell is reported, the last good mesh stays
    good = panel.mesh
    panel.curve_table.item(1, 1).setText("abc")
    assert panel.mesh is good and "row 2" in panel.parameter_label.text()


def test_beam_strips_lie_in_the_polyline_planes():
    from app.pp90_mode import beam_strips, vertex_normals
    from solver.wunderlich import wunderlich_mesh

    w = wunderlich_mesh(
        np.array([[-10.0, 0], [-5, 4], [0, 5], [5, 3.5], [10, 0]]), (0.0, -6.0), -0.3, 1.0, 8, 15
    )
    m = w.mesh
    normals = vertex_normals(m.vertices, m.faces)
    for fam in m.families:
        for pl in fam.polylines:
            pts, quads = beam_strips(m.vertices, [pl.vertices], normals, depth=0.5)
            centred = pts - pts.mean(axis=0)
            s = np.linalg.svd(centred, compute_uv=False)
            assert s[-1] < 1e-6 * s[0]  # the beam is planar (the polyline is)
            k = len(pl.vertices)
            assert np.allclose(np.linalg.norm(pts[k:] - pts[:k], axis=1), 0.5)
            assert quads.shape == (k - 1, 4)


def test_pp90_edit_keeps_planarity_and_right_angles(qtbot, window):
    window.set_mode("pp90")
    panel, _dock, view = window.mode_panels["pp90"]
    panel.fix_bottom()
    assert panel.fixed.size == panel.n_box.value()
    v = panel.mesh.vertices
    top = int(np.argmax(v[:, 2]))
    panel.toggle_handle(top)
    assert top in panel.handles
    target = v[top] + np.array([0.0, 0.0, 0.8])
    with qtbot.waitSignal(panel.edited, timeout=TIMEOUT) as blocker:
        panel.drag_handle(top, target, live=False)
    report = blocker.args[0]
    assert max(report["delta_P_max"].values()) < 1e-3
    assert report["midline_deviation_mean"] < 1.0
    # the handle went up (towards its target), the fixed boundary stayed
    assert panel.mesh.vertices[top, 2] > v[top, 2] + 0.4
    assert np.allclose(panel.mesh.vertices[panel.fixed], v[panel.fixed])
    text = panel.result_label.text()
    assert "midline-angle" in text and "Fig. 18(f)" in text
    assert panel.energy_plot.iteration_count() > 0 and "orth" in panel.energy_plot.history()


def test_pp90_clicks_fix_and_handle(qtbot, window):
    window.set_mode("pp90")
    panel, _dock, view = window.mode_panels["pp90"]
    v = panel.mesh.vertices
    view.view_top()
    view.reset_camera()
    target = int(np.argmax(v[:, 2]))
    panel.fix_radio.setChecked(True)
    assert view.picking_enabled()
    _click_vertex(qtbot, view, v[target])
    assert panel.fixed.tolist() == [target]
    panel.handle_radio.setChecked(True)
    _click_vertex(qtbot, view, v[target])
    assert panel.fixed.size == 0 and list(panel.handles) == [target]
    assert list(view.handle_positions()) == [target]
    panel.orbit_radio.setChecked(True)
    assert not view.picking_enabled()


def test_funicular_pq_checkbox_runs_p_pq_f(qtbot, window):
    window.set_mode("funicular")
    panel = window.mode_panels["funicular"][0]
    panel.pq_check.setChecked(True)
    assert panel.run_button.text() == "Run P+PQ+F"
    assert panel.sliders.weights()["pq"] > 0  # the P+PQ+F weights are shown
    with qtbot.waitSignal(panel.solved, timeout=TIMEOUT) as blocker:
        assert panel.run()
    report = blocker.args[0]
    assert report["pq"] is True
    assert "δ_f max" in panel.result_label.text()
    assert report["equilibrium_max_over_mean_load"] < 1e-2


def test_funicular_loaded_surface_that_is_not_funicular_reports_where(qtbot, window):
    """A surface out of equilibrium under its supports gets a message, not a crash."""
    window.set_mode("funicular")
    panel = window.mode_panels["funicular"][0]
    x, y = np.meshgrid(np.linspace(-2, 2, 7), np.linspace(-2, 2, 7), indexing="ij")
    z = 0.3 * x  # a tilted plane: no vertical load is balanced by forces in its plane
    v = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = np.arange(49).reshape(7, 7)
    a, b, c, d = (
        idx[:-1, :-1].ravel(),
        idx[1:, :-1].ravel(),
        idx[1:, 1:].ravel(),
        idx[:-1, 1:].ravel(),
    )
    faces = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    panel.set_surface(v, faces)
    panel.design_box.setCurrentIndex(panel.design_box.findData("surface"))
    assert panel.make_design()
    with qtbot.waitSignal(panel.failed, timeout=TIMEOUT) as blocker:
        assert panel.run()
    assert "equilibrium" in blocker.args[0] and "vertex" in blocker.args[0]
    assert panel.outcome is None


def test_pp90_live_drag_previews_without_committing(qtbot, window):
    window.set_mode("pp90")
    panel, _dock, view = window.mode_panels["pp90"]
    panel.fix_bottom()
    v = panel.mesh.vertices.copy()
    top = int(np.argmax(v[:, 2]))
    panel.toggle_handle(top)
    mesh = panel.mesh
    with qtbot.waitSignal(panel.runner.done, timeout=TIMEOUT) as blocker:
        panel.drag_handle(top, v[top] + np.array([0.0, 0.0, 0.8]), live=True)
    assert blocker.args[0] == "live"
    assert panel.mesh is mesh and panel.report is None  # a preview is never committed
    import pyvista as pv

    actor = view.plotter.renderer.actors["pp_mesh"]
    shown = np.asarray(pv.wrap(actor.GetMapper().GetInput()).points)
    assert shown[top, 2] > v[top, 2] + 0.2  # but the 3D view follows the handle


def test_pp90_draw_base_curve_by_clicking_the_ground(qtbot, window):
    from app.pp90_mode import GROUND_STEPS

    window.set_mode("pp90")
    panel, _dock, view = window.mode_panels["pp90"]
    panel.new_curve_button.click()
    assert panel.curve_table.rowCount() == 0 and panel.draw_radio.isChecked()
    assert view.picking_enabled() and "pp_ground" in view.layer_names()
    view.view_top()
    view.reset_camera()
    grid = panel.ground_grid()
    step = float(np.ptp(grid[:, 0])) / GROUND_STEPS
    clicks = np.array([[-9.0, 0.5, 0.0], [0.0, 5.0, 0.0], [9.0, 0.5, 0.0]])
    for p in clicks:
        _click_vertex(qtbot, view, p)
    pts = panel.curve_points()
    assert pts.shape == (3, 2)
    # each point snapped to the ground grid within a step of where the click was
    assert np.all(np.abs(pts - clicks[:, :2]) <= step)
    # three points make a spline: the preview follows the drawn curve
    assert np.allclose(panel.wunderlich.grid[0, 0, :2], pts[0])
    assert np.allclose(panel.wunderlich.grid[0, -1, :2], pts[-1])
    panel.orbit_radio.setChecked(True)
    assert "pp_ground" not in view.layer_names() and not view.picking_enabled()


@pytest.mark.parametrize("mode", ["funicular", "pp90"])
def test_gui_screenshot_of_a_mode(tmp_path, mode):
    """`planarlines gui --mode MODE --screenshot PNG` runs that mode's solver and grabs."""
    import subprocess
    import sys
    from pathlib import Path

    from PIL import Image

    exe = Path(sys.executable).with_name("planarlines")
    out = tmp_path / f"{mode}.png"
    result = subprocess.run(
        [str(exe), "gui", "--mode", mode, "--screenshot", str(out), "--size", "1600x1000"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert result.returncode == 0, result.stderr
    rgb = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert rgb.shape[:2] == (1000, 1600)
    view = rgb[100:900, 530:930]  # inside the 3D view, between the docks
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    if mode == "funicular":  # the blue compression tubes (#2166ac, shaded)
        assert np.sum((b - r > 60) & (b > 90)) > 2000
    else:  # the pink fixed vertices (#ff4fa3) along the bottom boundary
        assert np.sum((r - g > 100) & (b > 100)) > 300


def test_airy_display_scales_phi_uniformly():
    from app.funicular_mode import airy_display

    rng = np.random.default_rng(3)
    p = np.column_stack([rng.uniform(0, 10, 30), rng.uniform(0, 5, 30), rng.uniform(-4e3, 2e3, 30)])
    d = airy_display(p)
    assert np.array_equal(d[:, :2], p[:, :2])
    assert np.ptp(d[:, 2]) == pytest.approx(0.4 * np.ptp(p[:, 0]))
    # one vertical factor: the order and the ratios of height differences are kept
    ratio = (d[:, 2] - d[0, 2])[1:] / (p[:, 2] - p[0, 2])[1:]
    assert np.allclose(ratio, ratio[0])
