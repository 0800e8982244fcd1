"""The structure and sun controls: show the beams of the result, cast their shadows.

A check box shows the supporting structure (a beam per planar polyline, paper Fig. 24) with
its height (0 is automatic: 2 % of the model's size); a second one casts the beams' shadows
on the ground for a sun at a latitude, a day of the year and a time of day, the slider's
(paper Fig. 22).  :attr:`StructurePanel.changed` fires when a setting changes; the owner
reads :meth:`StructurePanel.settings` and reports back with :meth:`StructurePanel.show_info`.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSlider,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

__all__ = ["StructurePanel"]

STEPS_PER_HOUR = 4  # the time slider moves in quarter hours


class StructurePanel(QWidget):
    """Beams and sun settings.

    Signals
    -------
    changed()
        A setting changed (the time slider reports while it is dragged).
    exportRequested()
        The designer asked for the fabrication set.
    """

    changed = Signal()
    exportRequested = Signal()

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.beams_check = QCheckBox("Show the beams")
        self.beams_check.setObjectName("structureCheck")
        self.beams_check.setToolTip(
            "A beam per planar polyline, lying exactly in its plane, on the side away from "
            "the panels (Fig. 24)"
        )
        self.height_box = QDoubleSpinBox()
        self.height_box.setObjectName("beamHeight")
        self.height_box.setRange(0.0, 1e6)
        self.height_box.setDecimals(3)
        self.height_box.setSpecialValueText("automatic")
        self.height_box.setToolTip("Height of the beams in the model's units; 0 = 2 % of its size")
        self.sun_check = QCheckBox("Cast shadows")
        self.sun_check.setObjectName("sunCheck")
        self.sun_check.setToolTip(
            "The beams' shadows on the ground for the sun at the time below (Fig. 22); x is "
            "east, y north"
        )
        self.latitude_box = QSpinBox()
        self.latitude_box.setObjectName("latitude")
        self.latitude_box.setRange(-90, 90)
        self.latitude_box.setValue(48)
        self.latitude_box.setSuffix("°")
        self.day_box = QSpinBox()
        self.day_box.setObjectName("dayOfYear")
        self.day_box.setRange(1, 366)
        self.day_box.setValue(172)
        self.day_box.setToolTip("Day of the year (172 = 21 June)")
        self.time_slider = QSlider(Qt.Orientation.Horizontal)
        self.time_slider.setObjectName("sunTime")
        self.time_slider.setRange(0, 24 * STEPS_PER_HOUR)
        self.time_slider.setValue(10 * STEPS_PER_HOUR)
        self.time_slider.setToolTip("Local solar time (12:00 = the sun in the south)")
        self.time_label = QLabel()
        self.info_label = QLabel()
        self.info_label.setObjectName("structureInfo")
        self.info_label.setWordWrap(True)
        self.export_button = QPushButton("Export the fabrication set…")
        self.export_button.setObjectName("exportFabrication")

        form = QFormLayout()
        form.addRow("Beam height", self.height_box)
        form.addRow("Latitude", self.latitude_box)
        form.addRow("Day", self.day_box)
        time_row = QHBoxLayout()
        time_row.addWidget(self.time_slider, 1)
        time_row.addWidget(self.time_label)
        form.addRow("Time", time_row)
        layout = QVBoxLayout(self)
        layout.addWidget(self.beams_check)
        layout.addLayout(form)
        layout.addWidget(self.sun_check)
        layout.addWidget(self.info_label)
        layout.addWidget(self.export_button)
        layout.addStretch(1)

        self._show_time()
        self.beams_check.toggled.connect(self._on_setting_changed)
        self.sun_check.toggled.connect(self._on_setting_changed)
        self.height_box.valueChanged.connect(self._on_setting_changed)
        self.latitude_box.valueChanged.connect(self._on_setting_changed)
        self.day_box.valueChanged.connect(self._on_setting_changed)
        self.time_slider.valueChanged.connect(self._on_time_changed)
        self.export_button.clicked.connect(self.exportRequested)

    def settings(self) -> dict:
        """``beams`` (bool), ``height`` (0 = automatic), ``sun`` (bool), ``latitude``,
        ``day`` and ``hour`` (local solar time)."""
        return {
            "beams": self.beams_check.isChecked(),
            "height": float(self.height_box.value()),
            "sun": self.sun_check.isChecked(),
            "latitude": float(self.latitude_box.value()),
            "day": int(self.day_box.value()),
            "hour": self.time_slider.value() / STEPS_PER_HOUR,
        }

    def set_hour(self, hour: float) -> None:
        self.time_slider.setValue(round(hour * STEPS_PER_HOUR))

    def show_info(self, text: str) -> None:
        self.info_label.setText(text)

    def _show_time(self) -> None:
        minutes = round(self.time_slider.value() * 60 / STEPS_PER_HOUR)
        self.time_label.setText(f"{minutes // 60:02d}:{minutes % 60:02d}")

    def _on_setting_changed(self, *_args) -> None:
        self.changed.emit()

    def _on_time_changed(self, _value: int) -> None:
        self._show_time()
        self.changed.emit()
