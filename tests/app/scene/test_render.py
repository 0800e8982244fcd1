"""Pictures: the fixed 3D scene against its stored image, every dock of the window showing
content, and ``planarlines gui --screenshot`` (needs Xvfb; pytest-xvfb provides it).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QEvent, QPoint, Qt
from PySide6.QtWidgets import QApplication, QMessageBox

from tests.app.scene.make_reference import REFERENCE, render_scene

pv = pytest.importorskip("pyvista")
ROOT = Path(__file__).resolve().parents[3]
EXE = Path(sys.executable).with_name("planarlines")
# pyvista.compare_images error (vtkImageDifference, thresholded): 0 for the same render here;
# a changed colour map range gives about 600, a changed polyline palette about 1400.
TOLERANCE = 300.0


def reference_image() -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(REFERENCE).convert("RGB"))


def test_the_fixed_scene_matches_the_stored_image():
    image = render_scene()
    reference = reference_image()
    assert image.shape == reference.shape
    error = pv.compare_images(image, reference)
    assert error < TOLERANCE, f"the scene differs from {REFERENCE.name}: error {error:.0f}"


def test_a_changed_scene_does_not_match(monkeypatch):
    from app.scene import layers as scene_gui

    monkeypatch.setattr(scene_gui, "DELTA_F_RANGE", (-7.0, -1.0))
    error = pv.compare_images(render_scene(), reference_image())
    assert error > TOLERANCE


def ink_fraction(image: np.ndarray) -> float:
    """Share of pixels that differ clearly from the most common colour (the background)."""
    flat = image.reshape(-1, 3).astype(np.int32)
    keys = flat[:, 0] * 65536 + flat[:, 1] * 256 + flat[:, 2]
    values, counts = np.unique(keys, return_counts=True)
    background = values[np.argmax(counts)]
    bg = np.array([background // 65536, (background // 256) % 256, background % 256])
    return float(np.mean(np.abs(flat - bg).max(axis=1) > 40))


def colourful_fraction(image: np.ndarray) -> float:
    """Share of clearly coloured (not grey) pixels."""
    return float(np.mean((image.max(axis=2).astype(int) - image.min(axis=2)) > 60))


def content_fraction(image: np.ndarray) -> float:
    """Share of pixels that differ from the view's background, a vertical gradient whose
    colour in each row is that of the row's first pixel (the mesh does not reach the edge)."""
    img = image.astype(int)
    return float(np.mean(np.abs(img - img[:, :1, :]).max(axis=2) > 40))


@pytest.fixture
def quiet_dialogs(monkeypatch):
    shown = []
    monkeypatch.setattr(QMessageBox, "open", lambda box: shown.append(box.text()))
    monkeypatch.setattr(QMessageBox, "question", lambda *a, **k: QMessageBox.StandardButton.No)
    return shown


def test_every_dock_and_the_3d_view_show_content(qtbot, quiet_dialogs):
    from app.gui.window import MainWindow
    from tests.widgets.conftest import image_array

    window = MainWindow(autosave_ms=0)
    qtbot.addWidget(window, before_close_func=lambda w: w.force_close())
    try:
        window.resize(1600, 1000)
        window.show()
        qtbot.waitExposed(window)
        with qtbot.waitSignal(window.pq.analysed, timeout=90_000):
            window.session.open_example("wave")
        with qtbot.waitSignal(window.pq.solved, timeout=90_000):
            window.pq.run()  # no picks: the planes are chosen automatically
        window.viewport.render()
        QApplication.processEvents()
        shot = image_array(window.grab().toImage())
        ratio = shot.shape[1] / window.width()
        docks = window.mode("pq").docks
        parts = {
            "planes": docks["planesDock"],
            "warnings": docks["warningsDock"],
            "solver": docks["solverDock"],
            "energies": docks["energyDock"],
            "3d view": window.viewport.plotter.interactor,
        }
        for name, widget in parts.items():
            assert widget.isVisible(), name
            top_left = widget.mapTo(window, QPoint(0, 0))
            x0, y0 = int(top_left.x() * ratio), int(top_left.y() * ratio)
            x1, y1 = x0 + int(widget.width() * ratio), y0 + int(widget.height() * ratio)
            crop = shot[y0:y1, x0:x1]
            assert crop.size > 0, name
            assert ink_fraction(crop) > 0.01, f"the {name} looks blank"
        # the 3D view shows the mesh, not only the background gradient: a converged mesh is
        # pale (δ_f below 1e-5 everywhere), its polylines and colour bars are coloured
        view = window.viewport.plotter.interactor
        top_left = view.mapTo(window, QPoint(0, 0))
        x0, y0 = int(top_left.x() * ratio), int(top_left.y() * ratio)
        crop = shot[y0 : y0 + int(view.height() * ratio), x0 : x0 + int(view.width() * ratio)]
        assert content_fraction(crop) > 0.1
        assert colourful_fraction(crop) > 0.02
        assert not quiet_dialogs
    finally:
        window.force_close()
    QApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    assert not [
        w
        for w in QApplication.topLevelWidgets()
        if w.isVisible() and w.windowType() != Qt.WindowType.ToolTip
    ]


def run_cli(*args, env=None, timeout=240):
    return subprocess.run(
        [str(EXE), *args], capture_output=True, text=True, env=env, timeout=timeout, cwd=ROOT
    )


def test_gui_screenshot_runs_the_pipeline_and_saves_the_window(tmp_path):
    from PIL import Image

    out = tmp_path / "dome.png"
    result = run_cli("gui", "--example", "dome", "--screenshot", str(out), "--size", "1280x800")
    assert result.returncode == 0, result.stderr
    image = np.asarray(Image.open(out).convert("RGB"))
    assert image.shape[:2] == (800, 1280)
    # the heatmap and the coloured mesh: an empty window is grey but for a few icons
    assert colourful_fraction(image) > 0.05


def test_gui_screenshot_of_a_saved_project(tmp_path):
    from app.io.surfaces import load_surface
    from app.project.files import load_project, save_project
    from app.project.state import MeshArrays, ProjectState
    from resources import example_path

    surface = load_surface(example_path("saddle"))
    project = tmp_path / "saddle.plproj"
    state = ProjectState(
        name="saddle",
        surface=MeshArrays(surface.vertices, surface.faces),
        picks=[(-8.0, 0.0), (8.0, 0.0)],
    )
    save_project(project, state)
    out = tmp_path / "saddle.png"
    result = run_cli("gui", str(project), "--screenshot", str(out), "--size", "1024x700")
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 10_000
    assert load_project(project) == state  # a screenshot run does not write the project


def test_gui_screenshot_of_a_project_runs_in_its_saved_mode(tmp_path):
    from PIL import Image

    from app.project.files import save_project
    from app.project.state import ProjectState

    project = tmp_path / "pp90.plproj"
    save_project(project, ProjectState(name="pp90", options={"mode": "pp90"}))
    out = tmp_path / "pp90.png"
    result = run_cli("gui", str(project), "--screenshot", str(out), "--size", "1600x1000")
    assert result.returncode == 0, result.stderr
    rgb = np.asarray(Image.open(out).convert("RGB")).astype(int)
    view = rgb[100:900, 530:930]  # the 3D view between the docks
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    assert np.sum((r - g > 100) & (b > 100)) > 300  # the pink fixed vertices of a PP+90° edit


def test_gui_errors_exit_non_zero_with_one_line(tmp_path):
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nf 1 2 3\n")
    result = run_cli("gui", str(broken), "--screenshot", str(tmp_path / "x.png"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "broken.obj" in lines[0] and "Traceback" not in result.stderr
    assert not (tmp_path / "x.png").exists()
    bad = run_cli("gui", "--example", "dome", "--screenshot", str(tmp_path / "x.jpg"))
    assert bad.returncode == 2 and ".png" in bad.stderr


@pytest.mark.parametrize("command", [["gui", "--example", "dome"], []])
def test_without_a_display_the_gui_says_so_in_one_line(command):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = run_cli(*command, env=env, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "display" in lines[0].lower(), result.stderr
    offscreen = run_cli(*command, env={**os.environ, "QT_QPA_PLATFORM": "offscreen"}, timeout=60)
    assert offscreen.returncode == 2 and "offscreen" in offscreen.stderr
