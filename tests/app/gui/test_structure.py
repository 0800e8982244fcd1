"""The Structure and sun dock: beams and shadows of the mode shown, and the fabrication set."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PySide6.QtWidgets import QFileDialog, QMessageBox

pytestmark = pytest.mark.gui


@pytest.fixture(autouse=True)
def no_dialogs(monkeypatch):
    monkeypatch.setattr(QMessageBox, "open", lambda box: None)
    monkeypatch.setattr(QMessageBox, "exec", lambda box: QMessageBox.StandardButton.Discard)


@pytest.fixture
def window(qtbot):
    from app.gui.window import MainWindow

    w = MainWindow(autosave_ms=0, screenshot_mode=True)
    qtbot.addWidget(w, before_close_func=lambda x: x.force_close())
    w.resize(1400, 900)
    w.show()
    qtbot.waitExposed(w)
    return w


def test_beams_and_shadows_follow_the_mode_and_the_sun(window, qtbot):
    panel = window.structure.panel
    window.set_mode("pp90")  # a Wunderlich preview is there at once
    view = window.mode("pp90").viewport
    assert not {"structure_U", "structure_V"} & set(view.layer_names())
    panel.beams_check.click()
    assert {"structure_U", "structure_V"} <= set(view.layer_names())
    assert "beams" in panel.info_label.text()
    # the beams lie in the planes of the mesh's polylines: each strip is planar
    data = window.mode("pp90").controller.result_data()
    beams = window.structure._current_beams(window.mode("pp90"), 0.0)
    assert len(beams) == len(data.polylines)
    for b in beams:
        assert np.abs(b.strip_points @ b.normal - b.offset).max() < 1e-9
    # the sun: shadows on the ground and the share of light, changing with the time
    panel.sun_check.click()
    assert {"ground", "shadows"} <= set(view.layer_names())
    morning = panel.info_label.text()
    assert "lit" in morning
    panel.set_hour(12.0)
    noon = panel.info_label.text()
    assert "12:00" in noon and noon != morning
    panel.set_hour(2.0)  # in the night the sun is below the horizon
    assert "below the horizon" in panel.info_label.text()
    assert "shadows" not in view.layer_names()
    # P+PQ has no result yet: its view gets no layers, and the PP+90° view keeps none
    window.set_mode("pq")
    assert "No result" in panel.info_label.text()
    assert not {"structure_U", "structure_V", "shadows"} & set(view.layer_names())
    window.set_mode("pp90")
    panel.set_hour(10.0)
    assert {"structure_U", "shadows"} <= set(view.layer_names())
    # switching both off clears the view
    panel.beams_check.click()
    panel.sun_check.click()
    assert not {"structure_U", "structure_V", "ground", "shadows"} & set(view.layer_names())


def test_the_layer_follows_a_new_result(window):
    panel = window.structure.panel
    window.set_mode("pp90")
    host = window.mode("pp90")
    panel.beams_check.click()
    first = window.structure._current_beams(host, 0.0)
    host.view.a1_slider.setValue(host.view.a1_slider.value() + 20)  # a new Wunderlich surface
    second = window.structure._current_beams(host, 0.0)
    assert second is not first
    top = max(float(b.edge[:, 2].max()) for b in second)
    assert top == pytest.approx(float(host.controller.mesh.vertices[:, 2].max()), rel=1e-9)


def test_export_the_fabrication_set_from_the_menu(window, monkeypatch, tmp_path):
    import ezdxf

    folder = tmp_path / "set"
    folder.mkdir()
    monkeypatch.setattr(QFileDialog, "getExistingDirectory", lambda *a, **k: str(folder))
    window.set_mode("pq")
    window.export_fabrication_action.trigger()  # nothing to export yet
    assert window.last_message[0] == "Cannot export the fabrication set"
    assert not any(folder.iterdir())
    window.set_mode("pp90")
    window.export_fabrication_action.trigger()
    report = json.loads((folder / "report.json").read_text())
    assert report["counts"]["beams"] > 0 and report["counts"]["nodes"] > 0
    assert "Exported" in window.statusBar().currentMessage()
    doc = ezdxf.readfile(folder / "beams.dxf")
    assert len(list(doc.modelspace().query("LWPOLYLINE"))) == report["counts"]["beams"]
    for name in ("beams.obj", "panels.csv", "nodes.csv", "model.3dm"):
        assert (folder / name).stat().st_size > 0
