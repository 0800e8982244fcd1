"""λ sliders: logarithmic mapping, slider/box sync, signals, on/off, options, drawing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtWidgets import QSlider, QStyle, QStyleOptionSlider

from tests.widgets.conftest import grab_array, send_mouse_move
from widgets.weights import DEFAULT_TERMS, LogSpinBox, WeightSliders


@pytest.fixture
def sliders(qtbot):
    widget = WeightSliders()
    qtbot.addWidget(widget)
    widget.set_weights(
        {
            "pp": 1.0,
            "pq": 5.0,
            "orth": 0.0,
            "static": 0.0,
            "fair": 0.1,
            "prox": 0.1,
            "prox_tan": 0.0,
        }
    )
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def row(widget, key):
    return widget._rows[key]


def test_log_mapping_puts_each_decade_at_equal_steps(sliders):
    # 1e-4 ... 1e3 is 7 decades of 100 positions each
    assert sliders.slider_steps == 700
    for k in range(-4, 4):
        assert sliders.value_to_slider(10.0**k) == (k + 4) * 100
        assert sliders.slider_to_value((k + 4) * 100) == pytest.approx(10.0**k, rel=1e-12)
    # halfway between decades is the geometric mean
    assert sliders.slider_to_value(450) == pytest.approx(math.sqrt(10.0), rel=1e-3)
    # round trip within the slider's resolution (one step is a factor 10^(1/100))
    for value in np.geomspace(1e-4, 1e3, 37):
        back = sliders.slider_to_value(sliders.value_to_slider(value))
        assert abs(math.log10(back) - math.log10(value)) <= 0.5 / 100 + 1e-3


def test_slider_moves_update_the_box_and_emit_once(sliders, qtbot):
    r = row(sliders, "fair")
    with qtbot.waitSignal(sliders.weightsChanged, timeout=1000) as blocker:
        r.slider.setValue(200)  # keyboard/page-step path: settled at once
    assert r.box.value() == pytest.approx(0.01, rel=1e-12)
    assert blocker.args[0]["fair"] == pytest.approx(0.01)
    r.slider.setValue(350)
    assert r.box.value() == pytest.approx(10**-0.5, rel=2e-3)
    assert sliders.weights()["fair"] == r.box.value()


def _handle_center(slider: QSlider) -> QPoint:
    option = QStyleOptionSlider()
    slider.initStyleOption(option)
    rect = slider.style().subControlRect(
        QStyle.ComplexControl.CC_Slider, option, QStyle.SubControl.SC_SliderHandle, slider
    )
    return rect.center()


def test_dragging_reports_live_and_settles_on_release(sliders, qtbot):
    r = row(sliders, "pp")
    live, settled = [], []
    sliders.weightsEditing.connect(live.append)
    sliders.weightsChanged.connect(settled.append)
    start = _handle_center(r.slider)
    qtbot.mousePress(r.slider, Qt.MouseButton.LeftButton, pos=start)
    for dx in (10, 20, 30):
        send_mouse_move(
            r.slider, QPointF(start.x() + dx, start.y()), buttons=Qt.MouseButton.LeftButton
        )
    qtbot.mouseRelease(r.slider, Qt.MouseButton.LeftButton, pos=QPoint(start.x() + 30, start.y()))
    assert len(live) >= 2 and settled != []
    assert len(settled) == 1
    final = settled[0]["pp"]
    assert final > 1.0  # dragged to the right
    assert final == live[-1]["pp"] == r.box.value()
    assert r.slider.value() == sliders.value_to_slider(final)


def _drag(slider, qtbot, dx: int, modifiers=Qt.KeyboardModifier.NoModifier) -> int:
    """Press the handle, move it ``dx`` pixels in steps, release; the slider's travel."""
    start_value = slider.value()
    start = _handle_center(slider)
    qtbot.mousePress(slider, Qt.MouseButton.LeftButton, pos=start)
    for k in range(1, 5):
        send_mouse_move(
            slider,
            QPointF(start.x() + dx * k / 4, start.y()),
            buttons=Qt.MouseButton.LeftButton,
            modifiers=modifiers,
        )
    qtbot.mouseRelease(slider, Qt.MouseButton.LeftButton, pos=QPoint(start.x() + dx, start.y()))
    return slider.value() - start_value


def test_a_drag_with_shift_held_moves_the_weight_a_tenth_as_fast(sliders, qtbot):
    """Seven decades in a narrow slider: 40 px of drag are over two decades, with Shift a
    tenth of that, and the fine drag reports live and settles once like a plain one."""
    r = row(sliders, "fair")
    r.slider.resize(150, r.slider.height())
    coarse = _drag(r.slider, qtbot, 40)
    assert coarse > 150  # 1.5 decades and more: the complaint
    sliders.set_weights({**sliders.weights(), "fair": 0.1})
    live, settled = [], []
    sliders.weightsEditing.connect(live.append)
    sliders.weightsChanged.connect(settled.append)
    fine = _drag(r.slider, qtbot, 40, Qt.KeyboardModifier.ShiftModifier)
    assert fine == pytest.approx(coarse / 10, abs=3)
    assert len(live) >= 2 and len(settled) == 1
    assert settled[0]["fair"] == sliders.slider_to_value(r.slider.value())
    assert settled[0]["fair"] == pytest.approx(0.1 * 10 ** (fine / 100), rel=3e-3)
    assert r.box.value() == settled[0]["fair"]


def test_typing_in_the_box_moves_the_slider(sliders, qtbot):
    r = row(sliders, "prox")
    r.box.setFocus()
    r.box.selectAll()
    with qtbot.waitSignal(sliders.weightsChanged, timeout=1000) as blocker:
        qtbot.keyClicks(r.box, "0.15")
        qtbot.keyClick(r.box, Qt.Key.Key_Return)
    assert blocker.args[0]["prox"] == 0.15  # exactly what was typed
    assert r.slider.value() == sliders.value_to_slider(0.15) == round((math.log10(0.15) + 4) * 100)


def test_bad_text_in_the_box_is_refused(sliders, qtbot):
    r = row(sliders, "pq")
    r.box.setFocus()
    r.box.selectAll()
    with qtbot.assertNotEmitted(sliders.weightsChanged):
        qtbot.keyClicks(r.box, "abc")
        qtbot.keyClick(r.box, Qt.Key.Key_Return)
    assert sliders.weights()["pq"] == 5.0
    assert "abc" not in r.box.lineEdit().text()


def test_the_check_box_switches_a_term_off_and_back(sliders, qtbot):
    r = row(sliders, "pq")
    with qtbot.waitSignal(sliders.weightsChanged, timeout=1000) as blocker:
        r.check.click()
    assert blocker.args[0]["pq"] == 0.0 and not r.slider.isEnabled() and not r.box.isEnabled()
    with qtbot.waitSignal(sliders.weightsChanged, timeout=1000) as blocker:
        r.check.click()
    assert blocker.args[0]["pq"] == 5.0  # the value before it was switched off


def test_set_weights_blocks_signals_and_validates(sliders, qtbot):
    with (
        qtbot.assertNotEmitted(sliders.weightsChanged),
        qtbot.assertNotEmitted(sliders.weightsEditing),
    ):
        sliders.set_weights({"pp": 0.02, "orth": 1.0, "fair": 0.0, "prox_tan": 5e3})
    weights = sliders.weights()
    assert weights["pp"] == 0.02 and weights["orth"] == 1.0 and weights["fair"] == 0.0
    assert weights["prox_tan"] == 1e3  # clamped to the range
    assert row(sliders, "pp").slider.value() == sliders.value_to_slider(0.02)
    assert not row(sliders, "fair").check.isChecked()
    with pytest.raises(ValueError, match="unknown weight term 'nope'"):
        sliders.set_weights({"nope": 1.0})
    with pytest.raises(ValueError, match="'pp'"):
        sliders.set_weights({"pp": -1.0})
    with pytest.raises(ValueError, match="'pp'"):
        sliders.set_weights({"pp": math.inf})
    # a settled value equal to the set one is not re-emitted
    with qtbot.assertNotEmitted(sliders.weightsChanged):
        row(sliders, "pp").slider.setValue(sliders.value_to_slider(0.02))


def test_options_emit_and_set_options_blocks(sliders, qtbot):
    assert sliders.options() == {"iterations": 100, "damping": 1e-6, "plane_mode": "vertical"}
    with qtbot.waitSignal(sliders.optionsChanged, timeout=1000) as blocker:
        sliders._mode_buttons["free"].click()
    assert blocker.args[0]["plane_mode"] == "free"
    sliders.iterations_box.setFocus()
    sliders.iterations_box.selectAll()
    with qtbot.waitSignal(sliders.optionsChanged, timeout=1000) as blocker:
        qtbot.keyClicks(sliders.iterations_box, "25")
        qtbot.keyClick(sliders.iterations_box, Qt.Key.Key_Return)
    assert blocker.args[0]["iterations"] == 25
    with qtbot.assertNotEmitted(sliders.optionsChanged):
        sliders.set_options({"iterations": 30, "damping": 1e-8, "plane_mode": "horizontal"})
    assert sliders.options() == {"iterations": 30, "damping": 1e-8, "plane_mode": "horizontal"}
    with pytest.raises(ValueError, match="plane mode"):
        sliders.set_options({"plane_mode": "diagonal"})


def test_log_spin_box_steps_by_tenths_of_a_decade(qtbot):
    box = LogSpinBox(minimum=1e-12, maximum=1e3)
    qtbot.addWidget(box)
    box.setValue(1.0)
    box.stepBy(1)
    assert box.value() == pytest.approx(10**0.1, rel=1e-3)
    box.stepBy(9)
    assert box.value() == 10.0
    box.setValue(1e-6)
    box.stepBy(-10)
    assert box.value() == pytest.approx(1e-7)
    assert box.textFromValue(2.5e-5) == "2.5e-05" and box.valueFromText("\u22123") == -3.0


def test_every_row_has_its_tooltip_and_the_widget_is_drawn(sliders):
    for term in DEFAULT_TERMS:
        assert row(sliders, term.key).check.toolTip() == term.tooltip != ""
        assert row(sliders, term.key).slider.toolTip().startswith(term.tooltip)
        assert "Shift" in row(sliders, term.key).slider.toolTip()
    image = grab_array(sliders)
    assert image.shape[0] > 200 and image.shape[1] > 300
    # text and controls: many distinct grey levels, not a flat fill
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50
    # the handle of an enabled slider is drawn in the highlight colour somewhere
    assert image.std() > 20
