"""The funicular and PP+90° modes of the main window under Xvfb (issues 5 and 6, GUI parts).

The runs go through the real process-isolated worker; the designs are small so each run
takes about a second.
"""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtWidgets import QApplication, QDoubleSpinBox, QMessageBox

from app.gui.funicular.panel import load_to_slider

TIMEOUT = 90_000


@pytest.fixture(autouse=True)
def no_dialogs(monkeypatch):
    monkeypatch.setattr(QMessageBox, "open", lambda box: None)
    monkeypatch.setattr(QMessageBox, "exec", lambda box: QMessageBox.StandardButton.Discard)


@pytest.fixture
def window(qtbot):
    return _new_window(qtbot)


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
    from app.gui.funicular.controller import FunicularController
    from app.gui.funicular.panel import FunicularPanel
    from app.gui.pp90.panel import PP90Panel

    box = window.mode_box
    keys = [box.itemData(i) for i in range(box.count())]
    assert keys == ["pq", "funicular", "pp90"]
    assert all(box.model().item(i).isEnabled() for i in range(box.count()))
    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, dock, view = host.controller, host.view, host.docks["funicularDock"], host.viewport
    assert isinstance(panel, FunicularPanel) and isinstance(ctl, FunicularController)
    assert window.views.currentWidget() is view and dock.isVisible()
    pq = window.mode("pq")
    assert not pq.docks["planesDock"].isVisible() and not pq.view.run_button.isVisible()
    # a vault is form-found by default: its supports are the whole boundary
    assert "fun_design" in view.layer_names() and ctl.supports.size > 0
    window.set_mode("pp90")
    assert isinstance(window.mode("pp90").view, PP90Panel)
    assert not dock.isVisible()
    # the toolbar's camera buttons act on the view shown; the 3D tools are those of PP+90°
    pp_view = window.mode("pp90").viewport
    assert window.current_view() is pp_view
    window.view_top_action.trigger()
    position, focal, _up = (np.asarray(x) for x in pp_view.camera())
    direction = (position - focal) / np.linalg.norm(position - focal)
    assert direction == pytest.approx([0.0, 0.0, 1.0], abs=1e-6)
    assert window.fix_action.isVisible() and not window.remesh_action.isVisible()
    assert window.run_action.isVisible()  # Run and Stop act on the mode shown
    window.set_mode("funicular")
    assert not window.fix_action.isVisible()  # its tool is the supports' pick
    assert window.supports_action.isVisible() and window.orbit_action.isVisible()
    window.set_mode("pp90")
    assert not window.supports_action.isVisible()
    window.show_status("Optimised (done, 3 iterations)")
    window.set_mode("pq")
    assert window.statusBar().currentMessage() == ""  # no stale message of the other mode
    assert window.views.currentWidget() is window.viewport
    assert pq.docks["planesDock"].isVisible() and pq.view.run_button.isVisible()
    assert window.fix_action.isVisible() and window.current_view() is window.viewport


def test_supports_buttons_and_clicks(qtbot, window):
    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, view = host.controller, host.view, host.viewport
    v, f = ctl.design
    boundary = ctl.supports.copy()
    panel.corners_button.click()
    # the corners of the rectangle's plan: four vertices at the extreme x and y
    corners = ctl.supports
    assert corners.size == 4
    xy = v[corners, :2]
    assert np.allclose(np.abs(xy), np.abs(v[:, :2]).max(axis=0))
    panel.boundary_button.click()
    assert np.array_equal(ctl.supports, boundary)
    panel.clear_supports_button.click()
    assert ctl.supports.size == 0
    # a click on a vertex in the 3D view makes it a support (picking on), again frees it;
    # the toolbar's Pick Supports and the panel's check box are one tool
    window.supports_action.trigger()
    assert panel.pick_check.isChecked() and view.picking_enabled()
    assert window.mode_label.text() == "Pick supports"
    view.view_top()
    view.reset_camera()
    target = int(np.argmax(v[:, 2]))  # the crown: visible from above
    _click_vertex(qtbot, view, v[target])
    assert ctl.supports.tolist() == [target]
    _click_vertex(qtbot, view, v[target])
    assert ctl.supports.size == 0
    panel.pick_check.click()  # unticked in the panel: the toolbar follows
    assert window.orbit_action.isChecked() and not view.picking_enabled()
    panel.pick_check.click()
    assert window.supports_action.isChecked() and view.picking_enabled()
    window.orbit_action.trigger()
    assert not panel.pick_check.isChecked() and not view.picking_enabled()


def test_load_slider_is_logarithmic(window):
    window.set_mode("funicular")
    panel = window.mode("funicular").view
    s = panel.load_slider
    s.setValue(s.minimum())
    assert panel.area_load == pytest.approx(0.1)
    s.setValue(s.maximum())
    assert panel.area_load == pytest.approx(10.0)
    s.setValue((s.minimum() + s.maximum()) // 2)
    assert panel.area_load == pytest.approx(1.0)
    assert "1.00" in panel.load_label.text()


def test_funicular_run_shows_forces_diagram_and_airy(qtbot, window):
    from app.jobs.funicular import FunicularOutcome

    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, view = host.controller, host.view, host.viewport
    assert (panel.nx_box.value(), panel.ny_box.value(), panel.iter_box.value()) == (12, 8, 100)
    assert panel.sliders.weights()["static"] > 0  # the static term of Eq. (11) is on
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT) as blocker:
        assert ctl.run()
    report = blocker.args[0]
    out = ctl.outcome
    assert isinstance(out, FunicularOutcome)
    # a vault on its boundary: all compression, in equilibrium (the 1e-3 target)
    assert report["equilibrium_max_over_mean_load"] < 1e-3
    # the legend says what the tubes mean, in kN: the largest axial force w · length
    e = np.asarray(out.edges)
    force = np.asarray(out.forces) * np.linalg.norm(
        out.vertices[e[:, 1]] - out.vertices[e[:, 0]], axis=1
    )
    legend = view.legend()
    assert "compression (blue)" in legend and "tension" not in legend
    assert f"to {force.max():.3g} kN" in legend
    assert report["tension_edges"] == 0 and report["compression_edges"] > 0
    assert "fun_compression" in view.layer_names()
    assert "fun_tension" not in view.layer_names()
    # the tubes: one per compression edge, their radius grows with the axial force
    from app.scene.structures import edge_force_style

    diag = float(np.linalg.norm(np.ptp(out.vertices, axis=0)))
    tubes = edge_force_style(out.vertices, out.edges, out.forces, diagonal=diag)
    seg, rad = tubes["compression"]
    assert seg.shape[0] == int(np.sum(out.forces > 0))
    force = np.abs(out.forces[out.forces > 0]) * np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    assert np.all(np.diff(rad[np.argsort(force)]) >= -1e-15)
    # the second view holds the force diagram and the Airy surface, one shown at a time; it
    # is on screen after the first run
    dv = panel.diagram_view
    assert dv is not None and {"reciprocal", "airy"} <= set(dv.layer_names())
    assert dv.isVisible() and dv.height() >= 150
    assert dv.is_layer_visible("reciprocal") and not dv.is_layer_visible("airy")
    # the force diagram has a scale bar in kN (its edges are the horizontal forces)
    from app.scene.layers import AIRY_TITLE

    dv.render()
    assert dv.scale_bar is not None and dv.scale_bar.actor.GetVisibility()
    assert dv.scale_bar.text.GetInput().endswith("N")
    assert not dv.plotter.scalar_bars[AIRY_TITLE].GetVisibility()
    panel.airy_radio.setChecked(True)
    assert dv.is_layer_visible("airy") and not dv.is_layer_visible("reciprocal")
    # the Airy surface: a colour bar of φ in kN·m instead (its drawn height is scaled)
    dv.render()
    bar = dv.plotter.scalar_bars[AIRY_TITLE]
    assert bar.GetVisibility() and "kN·m" in bar.GetTitle()
    lo, hi = bar.GetLookupTable().GetRange()
    assert (lo, hi) == pytest.approx((out.airy[:, 2].min(), out.airy[:, 2].max()))
    assert not dv.scale_bar.actor.GetVisibility()
    # in equilibrium: no vertex is marked out of balance
    assert "fun_unbalanced" not in view.layer_names() and "Out of balance" not in legend
    # Airy surface: same top view as the mesh (Section 3.2.1)
    assert np.allclose(out.airy[:, :2], out.vertices[:, :2])
    # the energies of the run are plotted, with the static term
    assert panel.energy_plot.iteration_count() > 0
    assert "static" in panel.energy_plot.history()
    assert "equilibrium" in panel.result_label.text()


def test_vertices_out_of_balance_are_marked_in_the_view_and_named_in_the_legend(qtbot, window):
    """A result whose forces miss the balance at some vertices marks those vertices (orange
    dots) and names how many and the worst in the legend; a balanced one marks none."""
    import dataclasses

    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, view = host.controller, host.view, host.viewport
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT):
        assert ctl.run()
    out = ctl.outcome
    tol = float(out.report.get("tolerance", 1e-3))  # the result panel's mark uses it too
    assert out.unbalanced(tol)[0].size == 0
    # one edge between two free vertices carries half again its force: its two ends are out
    free = np.ones(out.vertices.shape[0], bool)
    free[out.supports] = False
    edge = int(np.flatnonzero(free[out.edges[:, 0]] & free[out.edges[:, 1]])[0])
    forces = out.forces.copy()
    forces[edge] *= 1.5
    wrong = dataclasses.replace(out, forces=forces)
    bad, rel = wrong.unbalanced(tol)
    i, j = out.edges[edge]
    assert set(bad.tolist()) == {int(i), int(j)}
    mean_load = np.abs(out.loads[free]).mean()
    extra = 0.5 * out.forces[edge] * np.linalg.norm(out.vertices[i] - out.vertices[j])
    assert rel == pytest.approx(abs(extra) / mean_load, rel=1e-3)  # it was balanced to tol
    panel.show_outcome(wrong)
    assert "fun_unbalanced" in view.layer_names()
    marked = view.plotter.actors["fun_unbalanced"].GetMapper().GetInput().GetPoints()
    got = np.array([marked.GetPoint(k) for k in range(marked.GetNumberOfPoints())])
    assert np.allclose(np.sort(got, axis=0), np.sort(out.vertices[[i, j]], axis=0))
    assert (
        f"Out of balance (orange dots): 2 vertices over {tol:g} of the mean load" in view.legend()
    )
    panel.show_outcome(out)  # balanced again: the marks go
    assert "fun_unbalanced" not in view.layer_names()
    assert "Out of balance" not in view.legend()


def _grid_is_clean(out) -> None:
    """Every vertex has at least 2 neighbours, every face is a quad of the grid and the quads
    cover the design's plan (the default vault and shells are boundary-conforming grids)."""
    counts = np.bincount(out.edges.ravel(), minlength=out.vertices.shape[0])
    assert counts.min() >= 2
    rep = out.report
    info = rep["boundary_conforming"]
    assert rep["F"] == (info["U_lines"] - 1) * (info["V_lines"] - 1)
    assert rep["V"] == info["U_lines"] * info["V_lines"]


def test_a_surface_opened_in_funicular_mode_becomes_its_design(qtbot, window, tmp_path):
    """Open Surface while the funicular mode is shown: the design is the file's surface with
    its boundary as supports (not the default vault), shown and framed; an example keeps
    the form-found vault."""
    from app.io.surfaces import save_surface
    from resources.designs import L_PLAN, funicular_vault

    surface, _, _, _ = funicular_vault(L_PLAN, spacing=1.0, name="l_vault")
    path = tmp_path / "l_vault.obj"
    save_surface(path, surface)
    window.set_mode("funicular")
    ctl = window.mode("funicular").controller
    assert window.open_path(path)
    assert ctl.parameters["design_kind"] == "surface"
    assert ctl.design is not None and np.allclose(ctl.design[0], surface.vertices)
    assert set(ctl.supports.tolist()) == set(np.flatnonzero(surface.boundary_vertex_mask))
    assert window.mode("funicular").viewport.layer_names()  # the design is drawn
    assert window.session.open_example("dome")
    assert ctl.parameters["design_kind"] == "vault"


def test_funicular_default_vault_is_a_clean_grid_along_the_sides(qtbot, window):
    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, view = host.controller, host.view, host.viewport
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT) as blocker:
        assert ctl.run()
    report = blocker.args[0]
    out = ctl.outcome
    _grid_is_clean(out)
    # the planes are parallel to the 8 m sides (normal along x), at the plan's axis
    assert report["plane_choice"]["along_plan_axis"]
    assert report["boundary_conforming"]["supported_boundary"]
    assert report["boundary_conforming"]["U_lines"] == panel.planes_box.value()
    for plane in report["planes"]:
        assert (
            abs(plane["normal"][1]) < 1e-3 and abs(plane["normal"][2]) < 1e-9
        )  # vertical, across x
    # the grid covers the 12 x 8 plan: its boundary lies on the rectangle
    assert np.allclose(np.ptp(out.vertices[:, :2], axis=0), [12.0, 8.0])
    # roughly square quads: the edge length of the plane spacing
    lengths = np.linalg.norm(np.diff(out.vertices[out.edges][:, :, :2], axis=1)[:, 0], axis=1)
    assert lengths.max() / lengths.min() < 2.0
    # the force diagram spans two dimensions (it does not collapse onto a line)
    rv = out.reciprocal_vertices[:, :2] - out.reciprocal_vertices[:, :2].mean(axis=0)
    sv = np.linalg.svd(rv, compute_uv=False)
    assert sv[1] > 0.2 * sv[0]
    assert report["equilibrium_max_over_mean_load"] < 1e-3 and report["delta_P_max"] < 1e-3
    assert report["distance_mean_over_diagonal"] < 0.01
    assert report["tension_edges"] == 0
    assert f"{report['iterations']} iterations" in panel.result_label.text()
    # the loads layer: one segment per free vertex, length ∝ p_i
    from app.scene.structures import load_arrows

    assert "fun_loads" in view.layer_names()
    diag = float(np.linalg.norm(np.ptp(out.vertices, axis=0)))
    arrows = load_arrows(out.vertices, out.supports, out.loads, diagonal=diag)
    free = np.setdiff1d(np.arange(out.vertices.shape[0]), out.supports)
    assert arrows.shape == (free.size, 2, 3)
    length = arrows[:, 0, 2] - arrows[:, 1, 2]
    assert np.allclose(length / length.max(), out.loads[free] / out.loads[free].max())
    view.set_layer_visible("fun_loads", False)
    assert not view.is_layer_visible("fun_loads")


@pytest.mark.parametrize("kind", ["corners", "cable"])
def test_funicular_free_edge_designs_balance_with_their_sign(qtbot, window, kind):
    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, view = host.controller, host.view, host.viewport
    panel.design_box.setCurrentIndex(panel.design_box.findData(kind))
    assert ctl.make_design()
    from solver.funicular.weights import FUNICULAR_FREE_EDGE_WEIGHTS

    assert panel.sliders.weights()["static"] == pytest.approx(FUNICULAR_FREE_EDGE_WEIGHTS.static)
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT) as blocker:
        assert ctl.run()
    report = blocker.args[0]
    out = ctl.outcome
    _grid_is_clean(out)
    assert report["boundary_conforming"] and not report["boundary_conforming"]["supported_boundary"]
    assert report["supports"] == 4
    assert report["equilibrium_max_over_mean_load"] < 1e-3 and report["delta_P_max"] < 1e-3
    assert report["distance_mean_over_diagonal"] < 0.01
    if kind == "cable":  # all tension, drawn red; the report counts it
        assert (out.forces < 0).all() and report["tension_edges"] == out.forces.size
        assert "fun_tension" in view.layer_names() and "fun_compression" not in view.layer_names()
        assert f"{out.forces.size} tension" in panel.result_label.text()
    else:
        assert (out.forces > 0).all() and report["compression_edges"] == out.forces.size


def test_funicular_cable_net_keeps_its_prestress_under_the_load_slider(qtbot, window):
    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, _view = host.controller, host.view, host.viewport
    panel.design_box.setCurrentIndex(panel.design_box.findData("cable"))
    assert ctl.make_design()
    v1 = ctl.design[0].copy()
    w1 = ctl.found[0].copy()
    assert (w1[w1 != 0] < 0).all()  # tension
    assert -v1[:, 2].min() == pytest.approx(panel.rise_box.value())  # sag = rise at 1 kN/m²
    panel.load_slider.setValue(load_to_slider(2.0))  # not dragged: a key or a click
    v2 = ctl.design[0]
    assert np.allclose(ctl.found[0], w1)  # the prestress is kept
    assert np.allclose(v2[:, 2], v1[:, 2] * panel.area_load / 1.0)  # the sag grows with the load


def test_funicular_cable_net_state_survives_a_round_trip(qtbot, window):
    from app.project.mode_states import check_mode_state
    from tests.app.gui.mode_samples import funicular_state

    check_mode_state("funicular", funicular_state(np.random.default_rng(1), design_kind="cable"))
    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, _view = host.controller, host.view, host.viewport
    panel.design_box.setCurrentIndex(panel.design_box.findData("cable"))
    panel.load_slider.setValue(load_to_slider(0.5))
    state = ctl.mode_state()
    check_mode_state("funicular", state)
    ctl.set_mode_state(None)
    assert panel.design_box.currentData() == "vault"
    ctl.set_mode_state(state)
    assert panel.design_box.currentData() == "cable"
    assert panel.area_load == pytest.approx(state["area_load"])
    assert np.array_equal(ctl.design[0], state["design"]["vertices"])
    assert np.array_equal(ctl.found[0], state["found"]["forces"])


def test_pp90_preview_follows_sliders_and_table(window):
    window.set_mode("pp90")
    host = window.mode("pp90")
    ctl, panel, view = host.controller, host.view, host.viewport
    assert {"pp_mesh", "pp_u_beams", "pp_v_beams"} <= set(view.layer_names())
    mesh = ctl.mesh
    assert mesh.n_vertices == panel.m_box.value() * panel.n_box.value()
    # the base curve (row a = 0) lies in z = 0 through the table's end points
    grid = ctl.wunderlich.grid
    assert np.allclose(grid[0, :, 2], 0.0)
    pts = panel.curve_points()
    assert np.allclose(grid[0, 0, :2], pts[0]) and np.allclose(grid[0, -1, :2], pts[-1])
    # a1 is the slope of z = a0 u² + a1 u: a larger a1 gives a higher surface
    before = float(mesh.vertices[:, 2].max())
    panel.a1_slider.setValue(panel.a1_slider.value() + 20)
    assert ctl.mesh is not mesh
    assert float(ctl.mesh.vertices[:, 2].max()) != pytest.approx(before)
    # its value box shows the number, and a number typed there moves the slider and the mesh
    box = panel.findChild(QDoubleSpinBox, "pp_a1_value")
    assert box.value() == pytest.approx(ctl.parameters["a1"])
    moved = ctl.mesh
    box.setValue(0.5)
    assert ctl.parameters["a1"] == pytest.approx(0.5, abs=0.01) and ctl.mesh is not moved
    assert panel.findChild(QDoubleSpinBox, "pp_origin_x_value").suffix() == " m"
    # moving a point in the table moves the base curve
    panel.curve_table.item(0, 0).setText("-12")
    assert ctl.wunderlich.grid[0, 0, 0] == pytest.approx(-12.0)
    # a bad cell is reported, the last good mesh stays
    good = ctl.mesh
    panel.curve_table.item(1, 1).setText("abc")
    assert ctl.mesh is good and "row 2" in panel.parameter_label.text()


def test_pp90_edit_keeps_planarity_and_right_angles(qtbot, window):
    window.set_mode("pp90")
    host = window.mode("pp90")
    ctl, panel = host.controller, host.view
    ctl.fix_bottom()
    assert ctl.fixed.size == panel.n_box.value()
    v = ctl.mesh.vertices
    top = int(np.argmax(v[:, 2]))
    ctl.toggle_handle(top)
    assert top in ctl.handles
    target = v[top] + np.array([0.0, 0.0, 0.8])
    with qtbot.waitSignal(ctl.edited, timeout=TIMEOUT) as blocker:
        ctl.drag_handle(top, target, live=False)
    report = blocker.args[0]
    assert max(report["delta_P_max"].values()) < 1e-3
    assert report["midline_deviation_mean"] < 1.0
    # the handle went up (towards its target), the fixed boundary stayed
    assert ctl.mesh.vertices[top, 2] > v[top, 2] + 0.4
    assert np.allclose(ctl.mesh.vertices[ctl.fixed], v[ctl.fixed])
    text = panel.result_label.text()
    assert "midline-angle" in text and "Fig. 18(f)" in text
    assert panel.energy_plot.iteration_count() > 0 and "orth" in panel.energy_plot.history()


def test_pp90_clicks_fix_and_handle(qtbot, window):
    """The PP+90° mode's 3D tools are the toolbar's, as in P+PQ (the same place in every
    mode), each mode keeping its own tool."""
    window.set_mode("pp90")
    host = window.mode("pp90")
    ctl, panel, view = host.controller, host.view, host.viewport
    v = ctl.mesh.vertices
    view.view_top()
    view.reset_camera()
    target = int(np.argmax(v[:, 2]))
    assert window.fix_action.isVisible() and window.orbit_action.isChecked()
    window.fix_action.trigger()
    assert panel.tool == "fix" and view.picking_enabled()
    assert window.mode_label.text() == "Fix vertices"
    _click_vertex(qtbot, view, v[target])
    assert ctl.fixed.tolist() == [target]
    window.handle_action.trigger()
    _click_vertex(qtbot, view, v[target])
    assert ctl.fixed.size == 0 and list(ctl.handles) == [target]
    assert list(view.handle_positions()) == [target]
    # another mode has its own tool: P+PQ is still orbiting, and back here Handles is on
    window.set_mode("pq")
    assert window.orbit_action.isChecked() and window.mode("pq").view.tool == "orbit"
    window.set_mode("pp90")
    assert window.handle_action.isChecked() and window.mode_label.text() == "Handles"
    window.orbit_action.trigger()
    assert panel.tool == "orbit" and not view.picking_enabled()
    window.orbit_action.trigger()  # the checked tool clicked again stays checked
    assert window.orbit_action.isChecked() and panel.tool == "orbit"


def test_funicular_pq_checkbox_runs_p_pq_f(qtbot, window):
    window.set_mode("funicular")
    ctl = window.mode("funicular").controller
    panel = window.mode("funicular").view
    panel.pq_check.setChecked(True)
    assert panel.run_button.text() == "Run P+PQ+F"
    assert panel.sliders.weights()["pq"] > 0  # the P+PQ+F weights are shown
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT) as blocker:
        assert ctl.run()
    report = blocker.args[0]
    assert report["pq"] is True
    assert "δ_f max" in panel.result_label.text()
    assert report["equilibrium_max_over_mean_load"] < 1e-2


def test_funicular_loaded_surface_that_is_not_funicular_reports_where(qtbot, window, tmp_path):
    """A surface out of equilibrium under its supports gets a message, not a crash."""
    window.set_mode("funicular")
    ctl = window.mode("funicular").controller
    panel = window.mode("funicular").view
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
    from app.io.surfaces import save_surface
    from solver.core.surface import TriangleSurface

    path = tmp_path / "tilted.obj"
    save_surface(path, TriangleSurface(v, faces))
    assert window.open_path(str(path))  # a new project on it, still in the funicular mode
    assert window.current_mode() == "funicular"
    panel.design_box.setCurrentIndex(panel.design_box.findData("surface"))
    assert ctl.make_design()
    with qtbot.waitSignal(window.errorShown, timeout=TIMEOUT) as blocker:
        assert ctl.run()
    title, message = blocker.args
    assert title == "The P+F run failed"  # a dialog (not in screenshot mode) and the status bar
    assert "equilibrium" in message and "vertex" in message
    assert ctl.outcome is None


def test_pp90_live_drag_previews_without_committing(qtbot, window):
    window.set_mode("pp90")
    host = window.mode("pp90")
    ctl, view = host.controller, host.viewport
    ctl.fix_bottom()
    v = ctl.mesh.vertices.copy()
    top = int(np.argmax(v[:, 2]))
    ctl.toggle_handle(top)
    mesh = ctl.mesh
    with qtbot.waitSignal(ctl.runner.done, timeout=TIMEOUT) as blocker:
        ctl.drag_handle(top, v[top] + np.array([0.0, 0.0, 0.8]), live=True)
    assert blocker.args[0] == "live"
    assert ctl.mesh is mesh and ctl.report is None  # a preview is never committed
    import pyvista as pv

    actor = view.plotter.renderer.actors["pp_mesh"]
    shown = np.asarray(pv.wrap(actor.GetMapper().GetInput()).points)
    assert shown[top, 2] > v[top, 2] + 0.2  # but the 3D view follows the handle


def test_pp90_draw_base_curve_by_clicking_the_ground(qtbot, window):
    from app.gui.pp90.controller import GROUND_STEPS

    window.set_mode("pp90")
    host = window.mode("pp90")
    ctl, panel, view = host.controller, host.view, host.viewport
    panel.new_curve_button.click()
    assert panel.curve_table.rowCount() == 0 and panel.draw_check.isChecked()
    assert view.picking_enabled() and "pp_ground" in view.layer_names()
    # drawing is a tool of its own: no toolbar tool is checked, the status bar names it
    assert not any(a.isChecked() for a in window.tool_group.actions())
    assert window.mode_label.text() == "Draw the base curve"
    view.view_top()
    view.reset_camera()
    grid = ctl.ground_grid()
    step = float(np.ptp(grid[:, 0])) / GROUND_STEPS
    clicks = np.array([[-9.0, 0.5, 0.0], [0.0, 5.0, 0.0], [9.0, 0.5, 0.0]])
    for p in clicks:
        _click_vertex(qtbot, view, p)
    pts = panel.curve_points()
    assert pts.shape == (3, 2)
    # each point snapped to the ground grid within a step of where the click was
    assert np.all(np.abs(pts - clicks[:, :2]) <= step)
    # three points make a spline: the preview follows the drawn curve
    assert np.allclose(ctl.wunderlich.grid[0, 0, :2], pts[0])
    assert np.allclose(ctl.wunderlich.grid[0, -1, :2], pts[-1])
    window.fix_action.trigger()  # a toolbar tool ends drawing
    assert not panel.draw_check.isChecked() and panel.tool == "fix"
    assert "pp_ground" not in view.layer_names() and view.picking_enabled()
    panel.draw_check.click()
    assert panel.tool == "draw" and not window.fix_action.isChecked()
    panel.draw_check.click()  # unticked: orbit
    assert panel.tool == "orbit" and window.orbit_action.isChecked()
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
        assert np.sum((g - r > 40) & (g - b > 30)) > 300  # the green load arrows (#2e7d32)
    else:  # the pink fixed vertices (#ff4fa3) along the bottom boundary
        assert np.sum((r - g > 100) & (b > 100)) > 300


def _new_window(qtbot):
    from app.gui.window import MainWindow

    w = MainWindow(autosave_ms=0, screenshot_mode=True)
    qtbot.addWidget(w, before_close_func=lambda x: x.force_close())
    w.resize(1400, 900)
    w.show()
    qtbot.waitExposed(w)
    return w


def _small_vault(qtbot, panel) -> None:
    """A 5 × 4 vault (a P+F run of it takes a second or two)."""
    panel.nx_box.setValue(5)
    panel.ny_box.setValue(4)
    panel.lx_box.setValue(6.0)
    panel.ly_box.setValue(4.0)
    panel.rise_box.setValue(2.0)
    panel.planes_box.setValue(4)
    panel.iter_box.setValue(4)
    panel.make_button.click()


def test_funicular_steps_undo_and_the_design_survives_save_and_reopen(qtbot, tmp_path):
    from app.project.state import same_mode_states

    first = _new_window(qtbot)
    c = first.session
    first.set_mode("funicular")
    assert c.state.options["mode"] == "funicular" and c.dirty
    host = first.mode("funicular")
    ctl, panel, view = host.controller, host.view, host.viewport
    _small_vault(qtbot, panel)
    assert ctl.design[0].shape == (30, 3)
    assert c.undo_stack.undoText() == "Make the design"
    assert same_mode_states(c.state.modes["funicular"], ctl.mode_state())
    boundary = ctl.supports.copy()
    # a step per support toggled; undo gives the panel its previous supports back
    interior = int(np.setdiff1d(np.arange(30), boundary)[0])
    ctl.toggle_support(interior)
    assert c.undo_stack.undoText() == f"Support vertex {interior}"
    assert interior in ctl.supports
    c.undo()
    assert np.array_equal(ctl.supports, boundary)
    assert "2 supports" not in panel.supports_label.text()
    c.redo()
    assert interior in ctl.supports
    ctl.toggle_support(interior)  # free it again: the vault's form-found forces apply
    # the load slider: a burst of key presses is one step, after the burst
    steps = c.undo_stack.count()
    with qtbot.waitSignal(ctl.stepRecorded, timeout=5_000) as blocker:
        for _ in range(3):
            panel.load_slider.setValue(panel.load_slider.value() + 1)
    assert blocker.args == ["Set the area load"] and c.undo_stack.count() == steps + 1
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT):
        assert ctl.run()
    assert c.undo_stack.undoText() == "Run P+F"
    saved = ctl.mode_state()
    assert saved["outcome"] is not None and saved["outcome"]["forces"].size > 0
    path = tmp_path / "vault.plproj"
    assert c.save(path) and not c.dirty
    first.force_close()

    second = _new_window(qtbot)
    try:
        assert second.open_path(str(path))
        # the project reopens in the funicular mode, its panel exactly as it was saved
        assert second.current_mode() == "funicular"
        assert not second.session.dirty
        host = second.mode("funicular")
        ctl, again, view = host.controller, host.view, host.viewport
        state = ctl.mode_state()
        assert same_mode_states(state, saved)
        assert np.array_equal(state["supports"], saved["supports"])
        assert state["area_load"] == saved["area_load"]
        out, out0 = state["outcome"], saved["outcome"]
        assert out["vertices"].tobytes() == out0["vertices"].tobytes()
        assert out["forces"].tobytes() == out0["forces"].tobytes()
        assert "fun_compression" in view.layer_names()
        assert "equilibrium" in again.result_label.text()
        # undo after opening has nothing to take back; a new toggle is a step again
        assert second.session.undo_stack.count() == 0
        ctl.toggle_support(interior)
        assert second.session.dirty
        second.session.undo()
        assert same_mode_states(ctl.mode_state(), saved)
    finally:
        second.force_close()


def test_pp90_edits_undo_and_survive_save_and_reopen(qtbot, tmp_path):
    from app.project.state import same_mode_states

    first = _new_window(qtbot)
    c = first.session
    first.set_mode("pp90")
    ctl = first.mode("pp90").controller
    panel = first.mode("pp90").view
    initial = ctl.mode_state()
    ctl.fix_bottom()
    assert c.undo_stack.undoText() == "Fix the bottom boundary"
    fixed = ctl.fixed.copy()
    ctl.toggle_fixed(fixed[0])
    assert c.undo_stack.undoText() == f"Free vertex {fixed[0]}"
    c.undo()
    assert np.array_equal(ctl.fixed, fixed)
    v = ctl.mesh.vertices.copy()
    top = int(np.argmax(v[:, 2]))
    ctl.toggle_handle(top)
    before_move = ctl.mode_state()
    with qtbot.waitSignal(ctl.edited, timeout=TIMEOUT):
        ctl.drag_handle(top, v[top] + np.array([0.0, 0.0, 0.8]), live=False)
    # the drag with its edit is one step
    assert c.undo_stack.undoText() == f"Move handle {top}"
    moved = ctl.mode_state()
    assert moved["mesh"]["vertices"][top, 2] > v[top, 2] + 0.4
    c.undo()
    assert same_mode_states(ctl.mode_state(), before_move)
    assert np.array_equal(ctl.mesh.vertices, v) and ctl.report is None
    c.redo()
    assert same_mode_states(ctl.mode_state(), moved)
    assert "midline-angle" in panel.result_label.text()
    path = tmp_path / "pp90.plproj"
    assert c.save(path)
    first.force_close()

    second = _new_window(qtbot)
    try:
        assert second.open_path(str(path))
        assert second.current_mode() == "pp90"
        host = second.mode("pp90")
        ctl, view = host.controller, host.viewport
        assert same_mode_states(ctl.mode_state(), moved)
        assert list(ctl.handles) == [top]
        # the families traced again from the saved mesh are the edited mesh's
        mesh = ctl.mesh
        assert [[pl.vertices.tolist() for pl in fam.polylines] for fam in mesh.families] == [
            [pl.vertices.tolist() for pl in fam.polylines] for fam in ctl.mesh.families
        ]
        assert "pp_fixed" in view.layer_names()
        # a new project puts the panel back as it started (the mode chosen stays)
        second.session.new_project()
        assert same_mode_states(ctl.mode_state(), initial)
        assert second.current_mode() == "pp90"
    finally:
        second.force_close()


def test_a_state_for_a_panel_not_made_yet_waits_for_it(qtbot, tmp_path):
    from app.project.files import save_project
    from app.project.state import ProjectState, same_mode_states

    maker = _new_window(qtbot)
    maker.set_mode("pp90")
    ctl = maker.mode("pp90").controller
    panel = maker.mode("pp90").view
    panel.a1_slider.setValue(panel.a1_slider.value() + 10)
    ctl.flush_step()
    ctl.toggle_fixed(3)
    state = ctl.mode_state()
    maker.force_close()
    path = save_project(tmp_path / "p.plproj", ProjectState(modes={"pp90": state}))

    w = _new_window(qtbot)
    try:
        assert w.open_path(str(path))
        assert w.current_mode() == "pq" and "pp90" not in w.hosts
        w.set_mode("pp90")
        assert same_mode_states(w.mode("pp90").controller.mode_state(), state)
    finally:
        w.force_close()


def test_mode_switches_are_one_step_that_undo_takes_back(window):
    c = window.session
    assert not c.dirty
    window.set_mode("funicular")
    assert c.undo_stack.undoText() == "Switch to the funicular mode" and c.dirty
    window.set_mode("pp90")
    assert c.undo_stack.count() == 1 and c.state.options["mode"] == "pp90"
    window.set_mode("pq")  # back where it started: no step, nothing unsaved
    assert c.undo_stack.count() == 0 and not c.dirty
    window.set_mode("pp90")
    c.undo()
    assert window.current_mode() == "pq" and c.state.options["mode"] == "pq"
    assert window.views.currentWidget() is window.viewport
    c.redo()
    assert window.current_mode() == "pp90"


def test_a_slider_drag_is_one_step_at_its_release(qtbot, window):
    c = window.session
    window.set_mode("pp90")
    ctl = window.mode("pp90").controller
    panel = window.mode("pp90").view
    steps = c.undo_stack.count()
    slider = panel.a1_slider
    slider.setSliderDown(True)  # the mouse holds the handle
    for _ in range(5):
        slider.setValue(slider.value() + 2)
    assert c.undo_stack.count() == steps  # the preview followed, no step yet
    assert ctl.wunderlich is not None
    qtbot.wait(600)  # longer than the debounce: still nothing while the slider is held
    assert c.undo_stack.count() == steps
    slider.setSliderDown(False)  # released
    assert c.undo_stack.count() == steps + 1
    assert c.undo_stack.undoText() == "Change the Wunderlich surface"
    assert c.state.modes["pp90"]["a1"] == panel.parameters()["a1"]
    # a burst of spin-box edits is one step once it pauses
    with qtbot.waitSignal(ctl.stepRecorded, timeout=5_000):
        for value in (11, 12, 13):
            panel.m_box.setValue(value)
    assert c.undo_stack.count() == steps + 2 and c.state.modes["pp90"]["m"] == 13
    c.undo()
    assert panel.m_box.value() == 10 and ctl.mesh.n_vertices == 10 * panel.n_box.value()


def test_save_records_an_edit_still_waiting_for_its_burst_to_end(window, tmp_path):
    from app.project.files import load_project

    c = window.session
    path = tmp_path / "burst.plproj"
    assert c.save(path)
    window.set_mode("funicular")
    ctl = window.mode("funicular").controller
    panel = window.mode("funicular").view
    panel.iter_box.setValue(7)  # the debounce has not run out yet
    assert ctl.step_pending()
    assert window._on_save_triggered()  # File › Save
    assert not ctl.step_pending() and not c.dirty
    assert load_project(path).modes["funicular"]["iterations"] == 7


def test_file_export_in_the_funicular_and_pp90_modes_writes_their_results(qtbot, window, tmp_path):
    import json

    from app.io.results import read_quad_mesh
    from solver.core.equilibrium import equilibrium_residual

    window.set_mode("funicular")
    ctl = window.mode("funicular").controller
    assert window.export_forces_action.isVisible()
    assert not window.current_controller().export(
        "forces", tmp_path / "none.json"
    )  # nothing run yet
    assert window.last_message[0] == "Nothing to export"
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT):
        assert ctl.run()
    assert window.current_controller().export("mesh", tmp_path / "mesh.obj")
    assert window.current_controller().export("forces", tmp_path / "forces.json")
    assert window.current_controller().export("polylines", tmp_path / "polylines.json")
    mesh = read_quad_mesh(tmp_path / "mesh.obj")
    assert np.array_equal(mesh.vertices, ctl.outcome.vertices)
    doc = json.loads((tmp_path / "forces.json").read_text())
    edges = np.array([e[:2] for e in doc["edges"]], dtype=np.int64)
    w = np.array([e[2] for e in doc["edges"]])
    loads = np.zeros(mesh.n_vertices)
    for i, p in doc["loads"]:
        loads[i] = p
    residual = equilibrium_residual(mesh.vertices, edges, w, np.array(doc["supports"]), loads)
    assert np.linalg.norm(residual, axis=1).max() < 1e-3 * np.abs(loads[loads > 0]).mean()
    polylines = json.loads((tmp_path / "polylines.json").read_text())
    planar = min(  # the family in vertical planes (P+F)
        polylines["families"], key=lambda fam: max(p["delta_P"] for p in fam["polylines"])
    )
    assert max(p["delta_P"] for p in planar["polylines"]) < 1e-3
    assert all(abs(p["plane"]["normal"][2]) < 1e-3 for p in planar["polylines"])

    window.set_mode("pp90")
    assert not window.export_forces_action.isVisible()
    ctl = window.mode("pp90").controller
    assert window.current_controller().export("mesh", tmp_path / "pp90.obj")
    assert window.current_controller().export("polylines", tmp_path / "pp90.json")
    assert np.allclose(read_quad_mesh(tmp_path / "pp90.obj").vertices, ctl.mesh.vertices)
    families = json.loads((tmp_path / "pp90.json").read_text())["families"]
    assert {f["name"] for f in families} == {"U", "V"}
    for fam in families:  # a Wunderlich surface: both families planar (Eqs. 5-6)
        assert max(p["delta_P"] for p in fam["polylines"]) < 1e-9


def test_pp90_edit_shows_progress_and_stop_ends_it(qtbot, window):
    """The edit runs as a generator: its progress bar moves, Stop ends it between iterations."""
    window.set_mode("pp90")
    host = window.mode("pp90")
    ctl, panel = host.controller, host.view
    # a mesh big enough that the edit, which stops when it converges, is still running
    # when Stop is pressed (4,800 vertices: a third of a second per iteration, about 60
    # iterations to converge)
    assert ctl.set_parameters({"m": 60, "n": 80})
    ctl.fix_bottom()
    v = ctl.mesh.vertices.copy()
    top = int(np.argmax(v[:, 2]))
    ctl.toggle_handle(top)
    ctl.handles[top] = v[top] + np.array([0.0, 0.0, 1.0])
    panel.iter_box.setValue(100)
    seen = []
    ctl.runner.progress.connect(lambda kind, item: seen.append(item.iteration))
    panel.run_button.click()
    qtbot.waitUntil(lambda: len(seen) >= 1, timeout=TIMEOUT)
    assert panel.stop_button.isEnabled() and not panel.run_button.isEnabled()
    assert panel.progress.maximum() == 100 and panel.progress.value() >= 1
    assert window.stop_action.isEnabled()
    with qtbot.waitSignal(ctl.runner.stopped, timeout=TIMEOUT):
        panel.stop_button.click()
    qtbot.waitUntil(lambda: not ctl.runner.is_busy(), timeout=TIMEOUT)
    assert panel.run_button.isEnabled() and not panel.stop_button.isEnabled()
    assert max(seen) < 100 and ctl.report is None
    assert "Stopped after iteration" in window.statusBar().currentMessage()
    assert window.session.undo_stack.undoText() == "Run the edit"


def _vault_on_walls(qtbot, tmp_path):
    """A new window in funicular mode on a designer's vault on an elliptical plan (saved as an
    OBJ and opened), supported along its walls: (window, mode host)."""
    from app.io.surfaces import save_surface
    from resources.designs import ellipse, funicular_vault

    design, _, _, _ = funicular_vault(ellipse(), name="ellipse vault")
    surface = tmp_path / "vault.obj"
    save_surface(surface, design)
    window = _new_window(qtbot)
    window.set_mode("funicular")
    assert window.open_path(str(surface))
    host = window.mode("funicular")
    panel = host.view
    panel.design_box.setCurrentIndex(panel.design_box.findData("surface"))
    assert host.controller.make_design()
    host.controller.set_supports("boundary")
    return window, host


def test_funicular_vault_on_its_walls_is_cut_to_them_in_the_window(qtbot, tmp_path):
    """A designer's vault on an elliptical plan, supported along its walls: the window's P+F
    mesh reaches the walls (polygons along them, every vertex on them a support), exports
    them and keeps them through save and reopen."""
    from app.io.results import read_quad_mesh

    first, host = _vault_on_walls(qtbot, tmp_path)
    ctl, panel = host.controller, host.view
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT) as blocker:
        assert ctl.run()
    report = blocker.args[0]
    out = ctl.outcome
    assert report["boundary"]["trimmed"] and abs(report["boundary"]["area_ratio"] - 1) < 0.02
    assert report["equilibrium_max_over_mean_load"] < 1e-3
    mesh = out.quad_mesh()
    assert mesh.n_polygons > 0 and len(out.face_lists()) == mesh.n_faces + mesh.n_polygons
    assert np.isin(np.flatnonzero(mesh.boundary_vertex_mask), out.supports).all()
    assert out.reciprocal_vertices.shape[0] == mesh.n_faces + mesh.n_polygons
    assert {"fun_compression", "fun_loads"} <= set(host.viewport.layer_names())
    assert panel.diagram_view is not None and "airy" in panel.diagram_view.layer_names()
    assert ctl.export("mesh", tmp_path / "pf.obj")
    back = read_quad_mesh(tmp_path / "pf.obj", polygons=True)
    assert back.n_polygons == mesh.n_polygons and np.allclose(back.vertices, mesh.vertices)
    data = ctl.result_data()
    assert len(data.faces) == mesh.n_faces + mesh.n_polygons
    path = tmp_path / "walls.plproj"
    assert first.session.save(path)
    first.force_close()
    second = _new_window(qtbot)
    assert second.open_path(str(path)) and second.current_mode() == "funicular"
    again = second.mode("funicular").controller.outcome
    assert again is not None
    assert again.trim is not None and again.trim == out.trim  # polygons and polylines


def test_funicular_pq_vault_on_its_walls_is_cut_to_them_in_the_window(qtbot, tmp_path):
    """P+PQ+F in the window on the same vault: cut to the walls, the panels along them
    triangles, planar and balanced within the targets, shown and exported with them."""
    from app.io.results import read_quad_mesh
    from solver.core.metrics import face_planarity

    window, host = _vault_on_walls(qtbot, tmp_path)
    ctl = host.controller
    ctl.set_pq(True)
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT) as blocker:
        assert ctl.run()
    report = blocker.args[0]
    b = report["boundary"]
    assert b["trimmed"] and abs(b["area_ratio"] - 1) < 0.02 and b["wall_struts"] > 0
    assert report["equilibrium_max_over_mean_load"] < 1e-3
    mesh = ctl.outcome.quad_mesh()
    assert mesh.n_polygons > 0 and all(len(p) == 3 for p in mesh.polygons)
    assert face_planarity(mesh.vertices, mesh.faces).max() < 1e-3
    assert np.isin(np.flatnonzero(mesh.boundary_vertex_mask), ctl.outcome.supports).all()
    qtbot.wait(200)
    window.grab().save(str(tmp_path / "window_pq_walls.png"))
    assert ctl.export("mesh", tmp_path / "pqf.obj")
    back = read_quad_mesh(tmp_path / "pqf.obj", polygons=True)
    assert back.n_polygons == mesh.n_polygons and np.allclose(back.vertices, mesh.vertices)
    window.force_close()


def test_a_funicular_result_is_marked_out_of_date_when_the_load_changes(qtbot, window, tmp_path):
    from PySide6.QtCore import Qt

    from app.gui.panels import OUTDATED_OPACITY

    window.set_mode("funicular")
    host = window.mode("funicular")
    ctl, panel, view = host.controller, host.view, host.viewport
    _small_vault(qtbot, panel)
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT):
        panel.run_button.click()
    banner = panel.outdated_label
    assert not banner.isVisible() and panel.result_label.isEnabled()
    # the designer nudges the load with the keyboard, as on the slider
    panel.load_slider.setFocus()
    for _ in range(3):
        qtbot.keyClick(panel.load_slider, Qt.Key.Key_PageUp)
    qtbot.waitUntil(banner.isVisible, timeout=5000)
    assert "the load changed" in banner.text() and "press Run" in banner.text()
    assert not panel.result_label.isEnabled() and not panel.energy_plot.isEnabled()
    assert panel.run_button.font().bold() and panel.run_button.isDefault()
    opacity = view.plotter.actors["fun_compression"].GetProperty().GetOpacity()
    assert opacity == pytest.approx(OUTDATED_OPACITY)
    shot = panel.side_widget.grab().toImage()
    shot.save(str(tmp_path / "outdated.png"))
    # the banner's warm background is on screen, where the banner is
    top = banner.geometry().center()
    colour = shot.pixelColor(top.x() - banner.width() // 3, top.y())
    assert (colour.red(), colour.green(), colour.blue()) == (0xFF, 0xF4, 0xE5)
    # Run again (once the button is back: the worker reports idle after the result): the
    # result follows the inputs, the marker goes
    qtbot.waitUntil(panel.run_button.isEnabled, timeout=5000)
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT):
        panel.run_button.click()
    assert not banner.isVisible() and panel.result_label.isEnabled()
    assert not panel.run_button.font().bold()
    opacity = view.plotter.actors["fun_compression"].GetProperty().GetOpacity()
    assert opacity == pytest.approx(1.0)


def test_every_mode_lists_its_layers_in_the_one_layers_menu(window):
    for key in ("funicular", "pp90", "pq"):
        window.set_mode(key)
        view = window.current_view()
        assert not view._panel.isVisible()  # no layer panel beside the view in any mode
        window._on_layers_menu_aboutToShow()
        listed = [a.data() for a in window.layers_menu.actions() if a.data()]
        assert listed == [n for n in listed if n in view.layer_names()]
        assert sorted(listed) == sorted(view.layer_names())
        if key == "funicular":
            assert "fun_design" in listed
            action = next(a for a in window.layers_menu.actions() if a.data() == "fun_design")
            action.trigger()  # unticked from the menu: the layer hides
            assert not view.is_layer_visible("fun_design")
            action.trigger()
            assert view.is_layer_visible("fun_design")


@pytest.mark.parametrize("mode", ["funicular", "pp90"])
def test_isometric_and_top_frame_the_model_in_the_view(window, mode):
    """View › Isometric and Top fill the view with the model (once shrank to a speck in the
    PP+90° mode): the projected box of what is shown spans most of the view and stays in it."""
    from itertools import product

    window.set_mode(mode)
    QApplication.processEvents()
    view = window.mode(mode).viewport
    for action in (window.view_iso_action, window.view_top_action, window.view_iso_action):
        action.trigger()
        QApplication.processEvents()
        view.render()
        b = view.plotter.renderer.bounds
        corners = [
            view.point_to_widget(c) for c in product((b[0], b[1]), (b[2], b[3]), (b[4], b[5]))
        ]
        xs = np.array([p.x() for p in corners])
        ys = np.array([p.y() for p in corners])
        w, h = view.plotter.interactor.width(), view.plotter.interactor.height()
        assert xs.min() >= -2 and xs.max() <= w + 2 and ys.min() >= -2 and ys.max() <= h + 2
        assert max(np.ptp(xs) / w, np.ptp(ys) / h) > 0.5
