"""The rest of Table 3 in the window, driven as a designer does: P+90° in the
P+PQ mode (the Faces box, its sliders, Automatic planes, its colours, Undo) and PP+F in the
funicular mode (its check box beside P+PQ+F, a run, the result panel)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from PySide6.QtCore import Qt

from app.scene.layers import MIDLINE_NAME
from tests.app.gui.test_window import TIMEOUT, make_window, open_example, pq_view
from tests.widgets.conftest import image_array


@pytest.fixture
def window(qtbot):
    w = make_window(qtbot)
    yield w


def _choose_faces(qtbot, view, label: str) -> None:
    """Pick an item of the Faces box with the keyboard, as a user would."""
    box = view.faces_box
    box.setFocus()
    target = box.findText(label)
    assert target >= 0
    while box.currentIndex() != target:
        key = Qt.Key.Key_Down if box.currentIndex() < target else Qt.Key.Key_Up
        qtbot.keyClick(box, key)


def test_orthogonal_faces_run_and_undo(qtbot, window, tmp_path):
    open_example(qtbot, window, "saddle")
    view = pq_view(window)
    pq = window.pq
    assert pq.state.weights.get("orth", 0.0) == 0.0
    assert view.sliders.is_term_visible("pq") and not view.sliders.is_term_visible("orth")

    _choose_faces(qtbot, view, "orthogonal (P+90°)")
    assert pq.state.options["faces"] == "orthogonal"
    # the route's λ3 is suggested, said, and the sliders are those of P+90°
    assert pq.state.weights["orth"] == pytest.approx(1.0)
    assert "λ3" in window.statusBar().currentMessage()
    assert view.sliders.is_term_visible("orth") and not view.sliders.is_term_visible("pq")

    with qtbot.waitSignal(pq.solved, timeout=TIMEOUT) as solved:
        qtbot.mouseClick(view.auto_button, Qt.MouseButton.LeftButton)
    report = solved.args[0]
    assert report["faces"] == "orthogonal"
    mid = report["midline_deviation_deg"]
    assert mid["max"] < 2.0 and mid["mean"] < 0.5
    assert report["delta_P_constrained_max"] < 1e-3
    assert report["quads"] > 100
    # twisted faces: a P+PQ measure would call them failures, the panel shows the midlines
    assert report["delta_f_max"] > 1e-3
    assert "Midline angles" in view.result_label.text()
    assert "Face planarity" not in view.result_label.text()
    assert "midlines within" in window.statusBar().currentMessage()
    qtbot.waitUntil(view.run_button.isEnabled, timeout=TIMEOUT)

    mesh = view.scene.viewport.plotter.actors["quad_mesh"].GetMapper().GetInput()
    assert mesh.GetCellData().GetArray(MIDLINE_NAME) is not None
    window.current_view().render()
    shot = tmp_path / "p90.png"
    assert window.save_screenshot(shot)
    if os.environ.get("PLANARLINES_SHOTS"):
        window.save_screenshot(os.path.join(os.environ["PLANARLINES_SHOTS"], "p90_window.png"))
    image = image_array(window.grab().toImage())
    assert image.std() > 10  # a drawn window, not a blank one

    # undo the run, then the choice: planar faces, λ3 back at 0, the P+PQ sliders
    window.session.undo()
    window.session.undo()
    assert pq.state.options.get("faces", "planar") == "planar"
    assert pq.state.weights.get("orth", 0.0) == 0.0
    assert view.sliders.is_term_visible("pq") and not view.sliders.is_term_visible("orth")
    assert view.faces_box.currentData() == "planar"
    assert np.isfinite(pq.state.mesh.vertices).all() if pq.state.mesh is not None else True


def test_funicular_pp_f_checkbox_runs_pp_f(qtbot, window):
    window.set_mode("funicular")
    ctl = window.mode("funicular").controller
    panel = window.mode("funicular").view
    # (the check boxes may be scrolled out of the dock: click() is a click on them)
    panel.pq_check.click()
    assert panel.pq_check.isChecked() and panel.run_button.text() == "Run P+PQ+F"
    panel.pp_check.click()
    # one or the other: PP+F unticks P+PQ+F
    assert panel.pp_check.isChecked() and not panel.pq_check.isChecked()
    assert panel.run_button.text() == "Run PP+F"
    with qtbot.waitSignal(ctl.solved, timeout=TIMEOUT) as blocker:
        qtbot.mouseClick(panel.run_button, Qt.MouseButton.LeftButton)
    report = blocker.args[0]
    pp = report["pp"]
    assert max(pp["delta_P_max"].values()) < 1e-3
    assert report["equilibrium_max_over_mean_load"] < 1e-3
    assert pp["compression_only"] is True
    text = panel.result_label.text()
    assert "PP+F: V beams" in text and "the shape moved" in text
    # the vault on its walls is solved directly, and the panel says so
    assert pp["route"] == "straight arches" and "solved directly as straight arches" in text
    assert panel.energy_plot.empty_text() == "Solved directly as straight arches: no iterations"
    assert ctl.outdated_reason() is None
    # unticking PP+F marks the result out of date, naming it
    qtbot.waitUntil(panel.run_button.isEnabled, timeout=TIMEOUT)
    panel.pp_check.click()
    assert "PP+F" in (ctl.outdated_reason() or "")
    window.current_view().render()
    if os.environ.get("PLANARLINES_SHOTS"):
        window.save_screenshot(os.path.join(os.environ["PLANARLINES_SHOTS"], "ppf_window.png"))
