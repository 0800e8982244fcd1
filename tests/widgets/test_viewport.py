"""The 3D view: layers on any plotter, check boxes, vertex picking, drawing (needs Xvfb + GL)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt, QTimer

from tests.widgets.conftest import grab_array, pixel

pv = pytest.importorskip("pyvista")


def sheet(n: int = 6, *, z: float = 0.0, shift: float = 0.0):
    """An n x n grid of unit squares in the plane z, as (vertices, quads)."""
    x, y = np.meshgrid(
        np.arange(n, dtype=float) + shift, np.arange(n, dtype=float) + shift, indexing="ij"
    )
    vertices = np.stack([x, y, np.full_like(x, z)], axis=-1).reshape(-1, 3)
    idx = np.arange(n * n).reshape(n, n)
    quads = np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()], 1
    )
    return vertices, quads


def test_importing_widgets_needs_no_display_or_pyvistaqt():
    code = (
        "import sys, widgets.viewport, widgets.heatmap, widgets.weights, widgets.tables, widgets.energy_plot;"
        "assert 'pyvistaqt' not in sys.modules, 'pyvistaqt imported';"
        "assert 'solver' not in sys.modules and 'app' not in sys.modules"
    )
    env = {"PATH": "/usr/bin:/bin", "QT_QPA_PLATFORM": "offscreen"}
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60
    )
    assert result.returncode == 0, result.stderr


def test_add_layer_works_on_an_off_screen_plotter():
    from widgets.plotting import (
        add_layer,
        layer_visible,
        polylines_polydata,
        remove_layer,
        set_layer_visible,
    )

    plotter = pv.Plotter(off_screen=True, window_size=(200, 150))
    try:
        vertices, quads = sheet(4)
        actor = add_layer(plotter, "mesh", (vertices, quads), color="tan", show_edges=True)
        mesh = actor.GetMapper().GetInput()
        assert mesh.GetNumberOfPoints() == 16 and mesh.GetNumberOfCells() == 9
        mixed = add_layer(plotter, "mixed", (vertices, [[0, 1, 5], [1, 2, 6, 5]]), visible=False)
        assert mixed.GetMapper().GetInput().GetNumberOfCells() == 2 and not layer_visible(
            plotter, "mixed"
        )
        lines = polylines_polydata(
            [vertices[:4], vertices[4:8], vertices[8:9]], values=[1.0, 2.0, 3.0]
        )
        assert lines.n_lines == 2 and lines.cell_data["value"].tolist() == [1.0, 2.0]
        add_layer(plotter, "lines", lines, line_width=3)
        set_layer_visible(plotter, "mesh", False)
        assert not layer_visible(plotter, "mesh")
        add_layer(plotter, "mesh", (vertices + 1.0, quads))  # replaces, does not duplicate
        assert list(plotter.actors).count("mesh") == 1
        assert remove_layer(plotter, "lines") and not remove_layer(plotter, "lines")
        image = plotter.screenshot(return_img=True)
        assert image.std() > 5
        with pytest.raises(ValueError, match="vertices"):
            add_layer(plotter, "bad", (np.zeros((3, 2)), None))
        with pytest.raises(TypeError):
            add_layer(plotter, "bad", "not a mesh")
    finally:
        plotter.close()


@pytest.fixture
def viewport(qtbot):
    from widgets.viewport import Viewport

    widget = Viewport()
    qtbot.addWidget(widget)
    widget.resize(640, 480)
    widget.show()
    qtbot.waitExposed(widget)
    yield widget
    widget.shutdown()


def _top_view(viewport, vertices):
    viewport.view_top()
    viewport.reset_camera()
    viewport.plotter.camera.parallel_projection = True
    viewport.render()


def test_layer_check_boxes_toggle_layers_and_report(viewport, qtbot):
    vertices, quads = sheet(5)
    viewport.add_layer("mesh", (vertices, quads), label="Quad mesh", color="#c8b88a")
    viewport.add_layer("points", (vertices, None), label="Vertices", point_size=8, visible=False)
    assert viewport.layer_names() == ["mesh", "points"]
    check = viewport.layer_check("mesh")
    assert check.text() == "Quad mesh" and check.isChecked()
    assert not viewport.layer_check("points").isChecked()
    with qtbot.waitSignal(viewport.layerToggled, timeout=1000) as blocker:
        qtbot.mouseClick(check, Qt.MouseButton.LeftButton, pos=QPoint(8, check.height() // 2))
    assert blocker.args == ["mesh", False] and not viewport.is_layer_visible("mesh")
    with qtbot.assertNotEmitted(viewport.layerToggled):
        viewport.set_layer_visible("mesh", True)
    assert check.isChecked() and viewport.is_layer_visible("mesh")
    # replacing a hidden layer keeps it hidden
    viewport.set_layer_visible("mesh", False)
    viewport.add_layer("mesh", (vertices + 0.5, quads))
    assert not viewport.is_layer_visible("mesh") and not check.isChecked()
    viewport.remove_layer("points")
    assert viewport.layer_names() == ["mesh"]


def test_clicking_a_vertex_picks_it(viewport, qtbot):
    vertices, quads = sheet(6)
    viewport.add_layer("mesh", (vertices, quads), color="#c8b88a", show_edges=True)
    _top_view(viewport, vertices)
    viewport.set_pickable_points(vertices, layer="mesh")
    viewport.set_picking_enabled(True)
    interactor = viewport.plotter.interactor
    for index in (0, 14, 35):
        point = viewport.point_to_widget(vertices[index])
        assert viewport.pick_vertex(point.x(), point.y()) == index
        with qtbot.waitSignal(viewport.vertexPicked, timeout=2000) as blocker:
            qtbot.mouseClick(interactor, Qt.MouseButton.LeftButton, pos=point.toPoint())
        assert blocker.args == [index]
    # between vertices, further than the tolerance from any: nothing
    a, b = viewport.point_to_widget(vertices[0]), viewport.point_to_widget(vertices[7])
    spacing = abs(a.x() - b.x())
    assert spacing > 2.5 * viewport.PICK_TOLERANCE
    middle = (a + b) / 2
    assert viewport.pick_vertex(middle.x(), middle.y()) == -1
    viewport.set_picking_enabled(False)
    with qtbot.assertNotEmitted(viewport.vertexPicked):
        qtbot.mouseClick(interactor, Qt.MouseButton.LeftButton, pos=a.toPoint())


def test_vertices_hidden_behind_the_surface_are_not_picked(viewport):
    front_v, front_q = sheet(6, z=1.0)
    back_v, _ = sheet(6, z=-1.0, shift=0.5)  # its vertices project between the front ones
    viewport.add_layer("front", (front_v, front_q), color="#c8b88a")
    viewport.add_layer("back", (back_v, None), point_size=6, color="black")
    viewport.view_top()
    viewport.reset_camera()
    viewport.render()
    viewport.set_pickable_points(back_v, layer="front")
    target = viewport.point_to_widget(back_v[14])
    assert viewport.pick_vertex(target.x(), target.y()) == -1
    viewport.set_layer_visible("front", False)
    viewport.render()
    assert viewport.pick_vertex(target.x(), target.y()) == 14


def test_the_view_shows_the_mesh_over_the_background(viewport):
    vertices, quads = sheet(6)
    viewport.add_layer("mesh", (vertices, quads), color="#c03020")
    _top_view(viewport, vertices)
    viewport.render()
    image = grab_array(viewport.plotter.interactor)
    centre = pixel(image, viewport.point_to_widget(vertices.mean(axis=0)))
    corner = pixel(image, (3, 3))
    assert centre[0] > centre[1] + 40 and centre[0] > centre[2] + 40  # red, lit
    assert abs(int(corner[0]) - int(corner[2])) < 40  # the grey-blue background
    camera = viewport.camera()
    viewport.set_camera(*camera)
    assert np.allclose(viewport.camera(), camera)


def test_dragging_a_handle_reports_its_position(viewport, qtbot):
    from tests.widgets.conftest import send_mouse_move

    vertices, quads = sheet(6)
    viewport.add_layer("mesh", (vertices, quads), color="#c8b88a")
    _top_view(viewport, vertices)
    viewport.set_handles({14: vertices[14]}, radius=0.3)
    viewport.render()
    live, released = [], []
    viewport.handleMoved.connect(lambda i, p: live.append((i, p)))
    viewport.handleReleased.connect(lambda i, p: released.append((i, p)))
    interactor = viewport.plotter.interactor
    start = viewport.point_to_widget(vertices[14])
    end = viewport.point_to_widget(vertices[14] + [1.0, 0.0, 0.0])
    qtbot.mousePress(interactor, Qt.MouseButton.LeftButton, pos=start.toPoint())
    for k in range(1, 5):
        send_mouse_move(
            interactor, start + (end - start) * (k / 4), buttons=Qt.MouseButton.LeftButton
        )
    qtbot.mouseRelease(interactor, Qt.MouseButton.LeftButton, pos=end.toPoint())
    assert live and released and all(i == 14 for i, _ in live + released)
    moved = released[-1][1]
    # moved about one unit along +x in the view plane (z = 0 under a top view)
    assert moved[0] - vertices[14][0] == pytest.approx(1.0, abs=0.1)
    assert moved[1] == pytest.approx(vertices[14][1], abs=0.1)
    assert np.allclose(viewport.handle_positions()[14], moved)
    viewport.set_handles(None)
    assert viewport.handle_positions() == {}


def test_dragging_the_singular_vertex_reports_its_position(viewport, qtbot):
    from tests.widgets.conftest import send_mouse_move

    vertices, quads = sheet(6)
    viewport.add_layer("mesh", (vertices, quads), color="#c8b88a")
    _top_view(viewport, vertices)
    viewport.set_singularity(vertices[14], radius=0.3)
    viewport.render()
    live, released = [], []
    viewport.singularityMoved.connect(lambda i, p: live.append((i, p)))
    viewport.singularityReleased.connect(lambda i, p: released.append((i, p)))
    interactor = viewport.plotter.interactor
    start = viewport.point_to_widget(vertices[14])
    end = viewport.point_to_widget(vertices[14] + [-1.0, 0.5, 0.0])
    qtbot.mousePress(interactor, Qt.MouseButton.LeftButton, pos=start.toPoint())
    for k in range(1, 5):
        send_mouse_move(
            interactor, start + (end - start) * (k / 4), buttons=Qt.MouseButton.LeftButton
        )
    qtbot.mouseRelease(interactor, Qt.MouseButton.LeftButton, pos=end.toPoint())
    qtbot.waitUntil(lambda: len(released) == 1)  # (emitted once VTK's handler has returned)
    assert live
    index, moved = released[0]
    assert index == 0
    assert moved[0] - vertices[14][0] == pytest.approx(-1.0, abs=0.1)
    assert moved[1] - vertices[14][1] == pytest.approx(0.5, abs=0.1)
    assert np.allclose(viewport.singularity_position(), moved)
    assert viewport.handle_positions() == {}  # it is no vertex handle
    viewport.set_singularity(None)
    assert viewport.singularity_position() is None


def test_a_software_opengl_switches_to_the_economy_profile(viewport, qtbot):
    vertices, quads = sheet(5)
    viewport.add_layer(
        "lines", (vertices, None), render_lines_as_tubes=True, line_width=4, point_size=3
    )
    viewport.render()
    assert viewport.renderer_name  # known after the first render
    if not viewport.software_gl():
        assert not viewport.economy()  # a hardware OpenGL keeps multisampling and the light kit
        return
    qtbot.waitUntil(viewport.economy, timeout=2000)
    plotter = viewport.plotter
    assert plotter.ren_win.GetMultiSamples() == 0 and not plotter.renderer.GetUseFXAA()
    assert not plotter.renderer.GetGradientBackground()  # a plain background
    assert plotter.renderer.GetLights().GetNumberOfItems() == 2  # headlight and fill
    assert not plotter.actors["lines"].GetProperty().GetRenderLinesAsTubes()
    assert plotter.actors["lines"].GetProperty().GetLineWidth() == 3.0  # 4 px, capped
    assert not plotter.renderer.GetUseOIT()
    later = viewport.add_layer("later", (vertices, quads), render_lines_as_tubes=True)
    assert not later.GetProperty().GetRenderLinesAsTubes()
    with viewport.smooth():  # a picture: smoothed, on the gradient
        assert plotter.renderer.GetUseFXAA() and plotter.renderer.GetGradientBackground()
    assert not plotter.renderer.GetUseFXAA() and not plotter.renderer.GetGradientBackground()
    viewport.set_economy(False)
    assert plotter.renderer.GetLights().GetNumberOfItems() > 2  # the light kit again
    assert plotter.renderer.GetUseOIT() and plotter.renderer.GetGradientBackground()


def test_round_lengths_and_their_labels():
    from widgets.scale_bar import length_text, nice_length

    assert [nice_length(x) for x in (1.0, 1.9, 2.0, 4.99, 5.0, 9.9, 0.031, 1234.0)] == [
        1.0,
        1.0,
        2.0,
        2.0,
        5.0,
        5.0,
        0.02,
        1000.0,
    ]
    assert (length_text(5.0), length_text(0.2), length_text(0.02)) == ("5 m", "0.2 m", "20 mm")


def test_the_scale_bar_measures_the_view_at_the_focal_point_and_the_triad_is_shown(viewport):
    vertices, quads = sheet(11)  # 10 m × 10 m in z = 0
    viewport.add_layer("mesh", (vertices, quads), color="#c8b88a")
    for view in (viewport.view_top, viewport.view_isometric):
        view()
        viewport.reset_camera()
        viewport.render()
        bar = viewport.scale_bar
        assert bar.actor.GetVisibility() and 0 < bar.length <= 10
        # a segment of the bar's length through the focal point, across the view
        _, focal, _ = viewport.camera()
        cam = viewport.plotter.renderer.GetActiveCamera()
        right = np.cross(cam.GetDirectionOfProjection(), cam.GetViewUp())
        right /= np.linalg.norm(right)
        a = viewport.point_to_widget(np.asarray(focal) - 0.5 * bar.length * right)
        b = viewport.point_to_widget(np.asarray(focal) + 0.5 * bar.length * right)
        drawn = bar._points.GetPoint(1)[0] - bar._points.GetPoint(0)[0]
        ratio = viewport.plotter.interactor.devicePixelRatioF() or 1.0
        assert abs(b.x() - a.x()) * ratio == pytest.approx(drawn, rel=0.02)
        assert bar.text.GetInput() == f"{bar.length:g} m"
    assert viewport.plotter.renderer.axes_enabled  # the triad


def test_the_vertex_a_click_would_pick_is_marked_under_the_pointer(viewport, qtbot):
    from widgets.viewport import HOVER_LAYER

    vertices, quads = sheet(6)
    viewport.add_layer("mesh", (vertices, quads), color="#c8b88a", show_edges=True)
    _top_view(viewport, vertices)
    viewport.set_pickable_points(vertices, layer="mesh")
    interactor = viewport.plotter.interactor
    target = viewport.point_to_widget(vertices[14]).toPoint()
    qtbot.mouseMove(interactor, pos=target)
    assert viewport.hovered_vertex() == -1  # picking off: no marker
    viewport.set_picking_enabled(True)
    with qtbot.waitSignal(viewport.vertexHovered, timeout=2000) as blocker:
        qtbot.mouseMove(interactor, pos=target + QPoint(3, -2))
    assert blocker.args == [14] and viewport.hovered_vertex() == 14
    marker = viewport.plotter.actors[HOVER_LAYER]
    assert np.allclose(marker.GetMapper().GetInput().GetPoints().GetPoint(0), vertices[14])
    assert HOVER_LAYER not in viewport.layer_names()  # no check box for it
    # the marker is drawn: its colour is on screen where the vertex is
    viewport.render()
    image = grab_array(interactor)
    r, g, b = pixel(image, target)[:3]  # orange, lit (the mesh is #c8b88a, the sky grey)
    assert r > 220 and b < 60 and g < 215
    # between vertices, nothing is marked; picking off clears it too
    a, b = viewport.point_to_widget(vertices[0]), viewport.point_to_widget(vertices[7])
    with qtbot.waitSignal(viewport.vertexHovered, timeout=2000) as blocker:
        qtbot.mouseMove(interactor, pos=((a + b) / 2).toPoint())
    assert blocker.args == [-1] and HOVER_LAYER not in viewport.plotter.actors
    qtbot.mouseMove(interactor, pos=target)
    # (the move is delivered on a turn of the event loop: a frame may be waiting for its paint)
    qtbot.waitUntil(lambda: viewport.hovered_vertex() == 14, timeout=2000)
    viewport.set_picking_enabled(False)
    assert viewport.hovered_vertex() == -1 and HOVER_LAYER not in viewport.plotter.actors


def test_a_frame_is_shown_after_the_timers_waiting_since_before_its_render(viewport, qtbot):
    from widgets.interactor import interactor_class

    plotter = viewport.plotter
    if not getattr(interactor_class(), "deferred_frames", False):
        return  # this pyvistaqt has no frame callback: frames are shown at once
    vertices, quads = sheet(8)
    viewport.add_layer("mesh", (vertices, quads), color="#c8b88a", show_edges=True)
    qtbot.wait(300)
    order: list[str] = []
    renders: list[int] = []
    tag = plotter.ren_win.AddObserver("StartEvent", lambda *_: renders.append(1))
    original = plotter.paintGL

    def paint():
        order.append("paint")
        original()

    plotter.paintGL = paint  # Qt calls the Python override through the instance
    try:
        QTimer.singleShot(0, lambda: order.append("timer"))  # due before the render ends
        viewport.render()
        assert plotter.frame_pending()  # not shown inside the render
        qtbot.waitUntil(lambda: "paint" in order, timeout=2000)
    finally:
        plotter.paintGL = original
        plotter.ren_win.RemoveObserver(tag)
    assert order.index("timer") < order.index("paint")
    assert len(renders) == 1  # the paint showed the rendered frame, it did not render again
    image = viewport.grab().toImage()
    assert image.width() > 0 and np.isfinite(image.width())
