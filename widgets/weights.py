"""Sliders for the λ weights of Eq. (16), and the solver's iteration, damping and plane options.

Each weight spans several decades (Table 2 uses 0.02 … 5, the damping is 1e-6), so the
sliders are logarithmic and each has a numeric box for an exact value and a check box that
switches the term off (λ = 0).  Seven decades are a short slider: dragged with Shift held
(:class:`FineSlider`) its handle moves a tenth as fast, and the arrow keys step by a tenth of a
decade.  While a slider is dragged :attr:`WeightSliders.weightsEditing`
reports the values live (for a live solve); :attr:`WeightSliders.weightsChanged` fires once the
value is settled (slider released, box edited, term switched), and only when it changed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QFont, QPalette, QValidator
from PySide6.QtWidgets import (
    QButtonGroup,
    QCheckBox,
    QDoubleSpinBox,
    QFormLayout,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QRadioButton,
    QSizePolicy,
    QSlider,
    QSpinBox,
    QStyle,
    QVBoxLayout,
    QWidget,
)

__all__ = [
    "DEFAULT_TERMS",
    "PLANE_MODES",
    "FineSlider",
    "LogSpinBox",
    "WeightSliders",
    "WeightTerm",
]


@dataclass(frozen=True)
class WeightTerm:
    """One energy term of Eq. (16): its key, the label shown and a tooltip."""

    key: str
    label: str
    tooltip: str = ""


DEFAULT_TERMS: tuple[WeightTerm, ...] = (
    WeightTerm(
        "pp", "Polyline planarity", "λ₁ · E_PP, Eq. (8): the chosen polylines lie in their planes"
    ),
    WeightTerm("pq", "Face planarity", "λ₂ · E_PQ, Eq. (9): every quad is planar (glass panels)"),
    WeightTerm(
        "orth",
        "Right node angles",
        "λ₃ · E_orth, Eq. (10): equal diagonals, so the polylines cross at 90° (PP+90°)",
    ),
    WeightTerm(
        "static", "Equilibrium", "λ₄ · E_static, Eq. (11): force balance under the vertical loads"
    ),
    WeightTerm(
        "fair",
        "Fairness",
        "λ₅ · E_fairness, Eqs. (12–13): smooth polylines.\n"
        "A soft term: keep it about ten times below the constraints (Sec. 5.2)",
    ),
    WeightTerm(
        "prox",
        "Closeness (points)",
        "λ₆ · E_prox, Eq. (14): distance to the closest point of the reference",
    ),
    WeightTerm(
        "prox_tan",
        "Closeness (tangent)",
        "λ₇ · E_prox_tan, Eq. (15): distance to the reference's tangent plane",
    ),
)

PLANE_MODES: tuple[tuple[str, str, str], ...] = (
    ("vertical", "Vertical", "The planes stay vertical (n_z = 0): vertical planar beams"),
    ("free", "Free", "The planes may tilt while the solver runs"),
    ("horizontal", "Horizontal", "The planes stay horizontal (Fig. 19(b))"),
)


def _significant(value: float, digits: int = 3) -> float:
    if value <= 0 or not math.isfinite(value):
        return value
    return float(f"{value:.{digits}g}")


def format_value(value: float) -> str:
    """A weight as people write it: 1, 0.15, 0.0003, 2.5e-05."""
    return f"{value:.4g}"


class LogSpinBox(QDoubleSpinBox):
    """A spin box for positive values spanning decades: arrows step by 10^(1/10), text in %g.

    ``value()`` keeps what was typed (to the spin box's 15 decimals); the text shows 4
    significant digits.
    """

    STEPS_PER_DECADE = 10

    def __init__(
        self, parent: QWidget | None = None, *, minimum: float = 1e-4, maximum: float = 1e3
    ):
        super().__init__(parent)
        self.setDecimals(15)
        self.setRange(minimum, maximum)
        self.setKeyboardTracking(False)
        self.setAccelerated(True)
        self.setCorrectionMode(QDoubleSpinBox.CorrectionMode.CorrectToNearestValue)
        self.setAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)

    def textFromValue(self, value: float) -> str:  # noqa: N802 - Qt override
        return format_value(value)

    def valueFromText(self, text: str) -> float:  # noqa: N802 - Qt override
        try:
            return float(text.strip().replace("\u2212", "-"))
        except ValueError:
            return self.value()

    def validate(self, text: str, pos: int):
        stripped = text.strip().replace("\u2212", "-")
        if stripped in ("", ".", "-", "+") or stripped.lower().endswith(("e", "e-", "e+")):
            return QValidator.State.Intermediate, text, pos
        try:
            value = float(stripped)
        except ValueError:
            return QValidator.State.Invalid, text, pos
        if not math.isfinite(value):
            return QValidator.State.Invalid, text, pos
        if self.minimum() <= value <= self.maximum():
            return QValidator.State.Acceptable, text, pos
        return QValidator.State.Intermediate, text, pos

    def fixup(self, text: str) -> str:
        try:
            value = float(text.strip().replace("\u2212", "-"))
        except ValueError:
            return self.textFromValue(self.value())
        return self.textFromValue(min(max(value, self.minimum()), self.maximum()))

    def stepBy(self, steps: int) -> None:  # noqa: N802 - Qt override
        exponent = math.log10(max(self.value(), self.minimum()))
        snapped = round(exponent * self.STEPS_PER_DECADE) + steps
        self.setValue(_significant(10.0 ** (snapped / self.STEPS_PER_DECADE)))

    def sizeHint(self):  # noqa: N802 - Qt override
        hint = super().sizeHint()
        hint.setWidth(max(hint.width(), self.fontMetrics().horizontalAdvance("0.00015") + 40))
        return hint


class FineSlider(QSlider):
    """A slider whose handle follows a drag with Shift held a tenth as fast (fine control of
    a weight spanning seven decades in a narrow dock); without Shift it is a plain slider."""

    FINE = 0.1

    def __init__(self, orientation=Qt.Orientation.Horizontal, parent: QWidget | None = None):
        super().__init__(orientation, parent)
        self._anchor: tuple[float, int] | None = None  # (pointer x, position) of a fine drag

    def _groove_pixels(self) -> float:
        length = self.style().pixelMetric(QStyle.PixelMetric.PM_SliderLength, None, self)
        return max(float(self.width() - length), 1.0)

    def mousePressEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().mousePressEvent(event)
        # a fine drag counts from the press (or from where Shift was pressed during a drag)
        self._anchor = (float(event.position().x()), self.sliderPosition())

    def mouseMoveEvent(self, event) -> None:  # noqa: N802 - Qt override
        fine = bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
        x = float(event.position().x())
        if not (self.isSliderDown() and fine):
            super().mouseMoveEvent(event)
            self._anchor = (x, self.sliderPosition())
            return
        if self._anchor is None:
            self._anchor = (x, self.sliderPosition())
        x0, p0 = self._anchor
        per_pixel = (self.maximum() - self.minimum()) / self._groove_pixels()
        step = round((x - x0) * per_pixel * self.FINE)
        self.setSliderPosition(min(max(p0 + step, self.minimum()), self.maximum()))
        event.accept()

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802 - Qt override
        self._anchor = None
        super().mouseReleaseEvent(event)


class _WeightRow:
    """The widgets of one term: a check box (on/off), a log slider and a numeric box."""

    def __init__(self, term: WeightTerm, owner: WeightSliders):
        self.term = term
        self.check = QCheckBox(term.label)
        self.check.setChecked(True)
        self.slider = FineSlider(Qt.Orientation.Horizontal)
        self.slider.setRange(0, owner.slider_steps)
        self.slider.setSingleStep(owner.STEPS_PER_DECADE // 10)
        self.slider.setPageStep(owner.STEPS_PER_DECADE)
        self.slider.setTickInterval(owner.STEPS_PER_DECADE)
        self.slider.setTickPosition(QSlider.TickPosition.TicksBelow)
        self.slider.setMinimumWidth(120)
        self.box = LogSpinBox(minimum=owner.minimum, maximum=owner.maximum)
        for widget in (self.check, self.slider, self.box):
            widget.setToolTip(term.tooltip)
        fine = "Drag with Shift held for fine control; arrow keys step by a tenth of a decade"
        self.slider.setToolTip(f"{term.tooltip}\n{fine}" if term.tooltip else fine)
        self.check.setObjectName(f"weight_{term.key}_on")
        self.slider.setObjectName(f"weight_{term.key}_slider")
        self.box.setObjectName(f"weight_{term.key}_box")
        self.value = 1.0  # the last nonzero value, kept while the term is off

    def set_enabled(self, on: bool) -> None:
        self.slider.setEnabled(on)
        self.box.setEnabled(on)


class WeightSliders(QWidget):
    """λ sliders (logarithmic, with numeric boxes and on/off) plus solver options.

    Parameters
    ----------
    terms : iterable of WeightTerm or (key, label, tooltip) tuples
        The rows, in order; :data:`DEFAULT_TERMS` (the terms of Eq. 16) by default.
    minimum, maximum : float
        The slider's range for a nonzero weight (1e-4 … 1e3).

    Signals
    -------
    weightsChanged(dict)
        ``{key: lambda}`` once a value settles (slider released, box edited, term toggled);
        0.0 for a term that is off.  Not emitted by :meth:`set_weights`.
    weightsEditing(dict)
        ``{key: lambda}`` live while a slider is dragged.
    optionsChanged(dict)
        ``{"iterations": int, "damping": float, "plane_mode": str}`` after any option edit.
    """

    weightsChanged = Signal(dict)
    weightsEditing = Signal(dict)
    optionsChanged = Signal(dict)

    STEPS_PER_DECADE = 100

    def __init__(
        self,
        terms: Iterable[WeightTerm | tuple[str, str, str]] = DEFAULT_TERMS,
        parent: QWidget | None = None,
        *,
        minimum: float = 1e-4,
        maximum: float = 1e3,
    ):
        super().__init__(parent)
        if not (0 < minimum < maximum) or not math.isfinite(maximum):
            raise ValueError(
                f"weight range must satisfy 0 < minimum < maximum, got {minimum}, {maximum}"
            )
        self.minimum, self.maximum = float(minimum), float(maximum)
        self._log_min, self._log_max = math.log10(minimum), math.log10(maximum)
        self.slider_steps = round((self._log_max - self._log_min) * self.STEPS_PER_DECADE)
        self._rows: dict[str, _WeightRow] = {}
        self._committed: dict[str, float] = {}
        self._committed_options: dict = {}

        weights_box = QGroupBox("Weights λ  (Eq. 16)")
        grid = QGridLayout(weights_box)
        grid.setHorizontalSpacing(10)
        grid.setVerticalSpacing(4)
        grid.setColumnStretch(1, 1)
        small = QFont(self.font())
        if small.pointSizeF() > 0:
            small.setPointSizeF(max(small.pointSizeF() - 1.5, 7.0))
        scale = QWidget()
        scale_layout = QHBoxLayout(scale)
        scale_layout.setContentsMargins(0, 0, 0, 0)
        for text, align in (
            (_power_text(minimum), Qt.AlignmentFlag.AlignLeft),
            (_power_text(maximum), Qt.AlignmentFlag.AlignRight),
        ):
            label = QLabel(text)
            label.setFont(small)
            label.setForegroundRole(QPalette.ColorRole.PlaceholderText)
            label.setAlignment(align)
            scale_layout.addWidget(label)
        grid.addWidget(scale, 0, 1)

        for row_index, term in enumerate(terms, start=1):
            term = term if isinstance(term, WeightTerm) else WeightTerm(*term)
            if term.key in self._rows:
                raise ValueError(f"weight term {term.key!r} is listed twice")
            row = _WeightRow(term, self)
            self._rows[term.key] = row
            grid.addWidget(row.check, row_index, 0)
            grid.addWidget(row.slider, row_index, 1)
            grid.addWidget(row.box, row_index, 2)
            row.check.toggled.connect(lambda on, key=term.key: self._on_check_toggled(key, on))
            row.slider.valueChanged.connect(
                lambda pos, key=term.key: self._on_slider_valueChanged(key, pos)
            )
            row.slider.sliderReleased.connect(self._on_slider_released)
            row.box.valueChanged.connect(
                lambda value, key=term.key: self._on_box_valueChanged(key, value)
            )
            self._show(term.key)

        solver_box = QGroupBox("Solver")
        form = QFormLayout(solver_box)
        form.setFieldGrowthPolicy(QFormLayout.FieldGrowthPolicy.FieldsStayAtSizeHint)
        self.iterations_box = QSpinBox()
        self.iterations_box.setObjectName("iterations")
        self.iterations_box.setRange(1, 1000)
        self.iterations_box.setValue(100)
        self.iterations_box.setKeyboardTracking(False)
        self.iterations_box.setAlignment(
            Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter
        )
        self.iterations_box.setToolTip(
            "Cap on the weighted Levenberg–Marquardt iterations: a run stops when its objective "
            "has stopped falling and the constraint phase has met the tolerance"
        )
        self.damping_box = LogSpinBox(minimum=1e-12, maximum=1e3)
        self.damping_box.setObjectName("damping")
        self.damping_box.setValue(1e-6)
        self.damping_box.setToolTip(
            "μ in (JᵀJ + μI) δ = −Jᵀr; the paper uses a fixed 1e-6 (Sec. 5.2)"
        )
        form.addRow("Iterations", self.iterations_box)
        form.addRow("Damping μ", self.damping_box)
        self.iterations_box.valueChanged.connect(self._on_iterations_valueChanged)
        self.damping_box.valueChanged.connect(self._on_damping_valueChanged)

        planes_box = QGroupBox("Planes of the planar family")
        planes_layout = QHBoxLayout(planes_box)
        self._mode_group = QButtonGroup(self)
        self._mode_buttons: dict[str, QRadioButton] = {}
        for key, label, tip in PLANE_MODES:
            button = QRadioButton(label)
            button.setObjectName(f"plane_mode_{key}")
            button.setToolTip(tip)
            self._mode_group.addButton(button)
            self._mode_buttons[key] = button
            planes_layout.addWidget(button)
            button.toggled.connect(lambda on, key=key: self._on_mode_toggled(key, on))
        planes_layout.addStretch(1)
        with _blocked(*self._mode_buttons.values()):
            self._mode_buttons["vertical"].setChecked(True)

        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 6, 6, 6)
        layout.setSpacing(8)
        layout.addWidget(weights_box)
        layout.addWidget(solver_box)
        layout.addWidget(planes_box)
        layout.addStretch(1)
        self.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Maximum)

        self._committed = self.weights()
        self._committed_options = self.options()

    # ------------------------------------------------------------------ mapping

    def value_to_slider(self, value: float) -> int:
        """The slider position of a weight (logarithmic)."""
        value = min(max(value, self.minimum), self.maximum)
        fraction = (math.log10(value) - self._log_min) / (self._log_max - self._log_min)
        return round(fraction * self.slider_steps)

    def slider_to_value(self, position: int) -> float:
        """The weight at a slider position, to 3 significant digits."""
        exponent = self._log_min + position / self.slider_steps * (self._log_max - self._log_min)
        return min(max(_significant(10.0**exponent), self.minimum), self.maximum)

    # ----------------------------------------------------------------------- API

    def terms(self) -> list[str]:
        return list(self._rows)

    def weights(self) -> dict[str, float]:
        """``{key: lambda}``, 0.0 for terms that are off."""
        return {
            key: (row.value if row.check.isChecked() else 0.0) for key, row in self._rows.items()
        }

    def set_weights(self, weights: Mapping[str, float]) -> None:
        """Show these weights (a subset of the terms is fine); emits nothing.

        Zero switches a term off; nonzero values are clamped to ``[minimum, maximum]``.

        Raises
        ------
        ValueError
            For an unknown term or a negative or non-finite weight.
        """
        for key, value in weights.items():
            if key not in self._rows:
                raise ValueError(f"unknown weight term {key!r} (known: {', '.join(self._rows)})")
            value = float(value)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"weight {key!r} must be a finite number >= 0, got {value}")
        for key, value in weights.items():
            row = self._rows[key]
            value = float(value)
            with _blocked(row.check, row.slider, row.box):
                row.check.setChecked(value > 0)
                if value > 0:
                    row.value = min(max(value, self.minimum), self.maximum)
                row.set_enabled(value > 0)
                self._show(key)
        self._committed = self.weights()

    def set_term_visible(self, key: str, visible: bool) -> None:
        """Show or hide a term's row (a mode that has no use for it); its value is kept."""
        row = self._rows[key]
        for widget in (row.check, row.slider, row.box):
            widget.setVisible(visible)

    def is_term_visible(self, key: str) -> bool:
        """Whether a term's row is shown (see :meth:`set_term_visible`)."""
        return not self._rows[key].slider.isHidden()

    def options(self) -> dict:
        """``{"iterations": int, "damping": float, "plane_mode": str}``."""
        mode = next((key for key, b in self._mode_buttons.items() if b.isChecked()), "vertical")
        return {
            "iterations": self.iterations_box.value(),
            "damping": self.damping_box.value(),
            "plane_mode": mode,
        }

    def set_options(self, options: Mapping) -> None:
        """Show these options (any of iterations, damping, plane_mode; others are ignored)."""
        if "plane_mode" in options and options["plane_mode"] not in self._mode_buttons:
            raise ValueError(
                f"unknown plane mode {options['plane_mode']!r} (known: {', '.join(self._mode_buttons)})"
            )
        with _blocked(self.iterations_box, self.damping_box, *self._mode_buttons.values()):
            if "iterations" in options:
                self.iterations_box.setValue(int(options["iterations"]))
            if "damping" in options:
                self.damping_box.setValue(float(options["damping"]))
            if "plane_mode" in options:
                self._mode_buttons[options["plane_mode"]].setChecked(True)
        self._committed_options = self.options()

    # --------------------------------------------------------------------- slots

    def _show(self, key: str) -> None:
        row = self._rows[key]
        with _blocked(row.slider, row.box):
            row.slider.setValue(self.value_to_slider(row.value))
            row.box.setValue(row.value)
        row.set_enabled(row.check.isChecked())

    def _commit(self) -> None:
        weights = self.weights()
        if weights != self._committed:
            self._committed = weights
            self.weightsChanged.emit(dict(weights))

    def _on_check_toggled(self, key: str, on: bool) -> None:
        self._rows[key].set_enabled(on)
        self._commit()

    def _on_slider_valueChanged(self, key: str, position: int) -> None:  # noqa: N802
        row = self._rows[key]
        row.value = self.slider_to_value(position)
        with _blocked(row.box):
            row.box.setValue(row.value)
        if row.slider.isSliderDown():
            self.weightsEditing.emit(self.weights())
        else:  # keyboard, page step, wheel: settled at once
            self._commit()

    def _on_slider_released(self) -> None:
        self._commit()

    def _on_box_valueChanged(self, key: str, value: float) -> None:  # noqa: N802
        row = self._rows[key]
        row.value = float(value)
        with _blocked(row.slider):
            row.slider.setValue(self.value_to_slider(row.value))
        self._commit()

    def _commit_options(self) -> None:
        options = self.options()
        if options != self._committed_options:
            self._committed_options = options
            self.optionsChanged.emit(dict(options))

    def _on_iterations_valueChanged(self, value: int) -> None:  # noqa: N802
        self._commit_options()

    def _on_damping_valueChanged(self, value: float) -> None:  # noqa: N802
        self._commit_options()

    def _on_mode_toggled(self, key: str, on: bool) -> None:
        if on:
            self._commit_options()


def _power_text(value: float) -> str:
    exponent = math.log10(value)
    if abs(exponent - round(exponent)) < 1e-9:
        superscripts = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
        return "1" if round(exponent) == 0 else "10" + str(round(exponent)).translate(superscripts)
    return format_value(value)


class _blocked:
    """Block the signals of some widgets for the duration of a ``with`` block."""

    def __init__(self, *widgets):
        self._widgets = widgets
        self._previous: list[bool] = []

    def __enter__(self):
        self._previous = [w.blockSignals(True) for w in self._widgets]
        return self

    def __exit__(self, *exc):
        for widget, previous in zip(self._widgets, self._previous, strict=True):
            widget.blockSignals(previous)
        return False
