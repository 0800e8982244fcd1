"""A live log-scale plot of the energy of every term per iteration (paper Sec. 5.2).

The optimiser reports the value of each term of Eq. (16) once per iteration; the constrained
terms should fall below 1e-3 at unit mean edge length within about ten iterations, which a
dashed target line makes visible.  Drawn with QPainter: no plotting library on the GUI path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSize, Qt
from PySide6.QtGui import QColor, QFont, QFontMetricsF, QPainter, QPainterPath, QPen
from PySide6.QtWidgets import QSizePolicy, QWidget

from widgets.heatmap import format_number

__all__ = ["PALETTE", "EnergyPlot", "format_energy"]

# Okabe–Ito, distinguishable for colour-blind readers, then a few more.
PALETTE = (
    "#0072b2",
    "#e69f00",
    "#009e73",
    "#d55e00",
    "#cc79a7",
    "#56b4e9",
    "#7f7f7f",
    "#f0e442",
    "#000000",
)

MAX_DECADES = 12  # the y axis spans at most this many powers of ten
PHASE_COLOR = "#7c3aed"  # the constraint phase: its shade and dashed line
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _mapper(rect: QRectF, ranges):
    """(iteration, value) -> widget point for the plot rectangle and the axis ranges."""
    x_lo, x_hi, lo, hi = ranges
    left, bottom, width, height = rect.left(), rect.bottom(), rect.width(), rect.height()
    sx, sy = width / (x_hi - x_lo), height / (hi - lo)

    def to_pixel(iteration: float, value: float) -> QPointF:
        exponent = max(math.log10(value), lo) if value > 0 else lo
        return QPointF(left + (iteration - x_lo) * sx, bottom - (exponent - lo) * sy)

    return to_pixel


def format_energy(value: float) -> str:
    """An energy for the legend: 3.2e-04 style, or 0 / — for zero and missing values."""
    if not math.isfinite(value):
        return "—"
    if value == 0:
        return "0"
    return f"{value:.2e}".replace("-", "\u2212")


def _decade(exponent: int) -> str:
    return "1" if exponent == 0 else "10" + str(exponent).translate(_SUPERSCRIPT)


class EnergyPlot(QWidget):
    """Energies per term against iterations, on a log scale, with a legend of last values.

    Parameters
    ----------
    labels : mapping of str to str, optional
        Display names of the terms (``{"pp": "E_PP"}``); unknown terms show their key.
    colors : mapping of str to str, optional
        Fixed colours per term so they stay the same from run to run.
    dashed : iterable of str, optional
        Terms drawn dashed, over the others: a term that can equal another (E_prox,tan is
        E_prox once the vertices sit off the surface along its normal) stays visible.
    """

    def __init__(
        self,
        parent: QWidget | None = None,
        *,
        labels: Mapping[str, str] | None = None,
        colors: Mapping[str, str] | None = None,
        dashed=(),
    ):
        super().__init__(parent)
        self._labels = dict(labels or {})
        self._dashed = frozenset(dashed)
        self._colors = {k: QColor(v) for k, v in (colors or {}).items()}
        self._iterations: list[float] = []
        self._empty_text: str | None = None  # said while there is no iteration (None: the default)
        self._series: dict[str, list[float]] = {}
        self._target: float | None = 1e-3
        self._phase_start: float | None = None
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setToolTip("Energy of each term of Eq. (16) per iteration (log scale)")

    # ----------------------------------------------------------------------- API

    def add_iteration(
        self, energies: Mapping[str, float], *, iteration: float | None = None
    ) -> None:
        """Append one iteration's energies ``{term: value}`` (terms may come and go)."""
        x = float(len(self._iterations) if iteration is None else iteration)
        n_before = len(self._iterations)
        self._iterations.append(x)
        for key, value in energies.items():
            series = self._series.setdefault(str(key), [math.nan] * n_before)
            series.append(float(value))
        for series in self._series.values():
            if len(series) < len(self._iterations):
                series.append(math.nan)
        self.update()

    def clear(self) -> None:
        """Forget all iterations, the phase mark and the empty plot's text (a new run)."""
        self._iterations.clear()
        self._series.clear()
        self._phase_start = None
        self._empty_text = None
        self.update()

    def set_empty_text(self, text: str | None) -> None:
        """What the plot says while it has no iteration (a result solved without any);
        None for the default."""
        self._empty_text = text
        self.update()

    def empty_text(self) -> str:
        return self._empty_text or "Energies appear here while the solver runs"

    def mark_phase(self, iteration: float | None) -> None:
        """Mark where the constraint phase starts (after ``iteration``); None removes it.

        The iterations after it are shaded and a dashed line with the label "constraints"
        separates them from the weighted ones.
        """
        self._phase_start = None if iteration is None else float(iteration)
        self.update()

    def phase_start(self) -> float | None:
        return self._phase_start

    def history(self) -> dict[str, np.ndarray]:
        """``{term: energies (n,)}`` with NaN where a term was not reported, plus ``"iteration"``."""
        out = {key: np.array(v, dtype=np.float64) for key, v in self._series.items()}
        out["iteration"] = np.array(self._iterations, dtype=np.float64)
        return out

    def iteration_count(self) -> int:
        return len(self._iterations)

    def set_labels(self, labels: Mapping[str, str]) -> None:
        self._labels.update(labels)
        self.update()

    def set_target(self, value: float | None) -> None:
        """Draw a dashed target line at ``value`` (1e-3 by default, Sec. 5.2); None hides it."""
        self._target = None if value is None else float(value)
        self.update()

    def color_of(self, key: str) -> QColor:
        if key not in self._colors:
            used = {c.name() for c in self._colors.values()}
            free = [c for c in PALETTE if c not in used] or list(PALETTE)
            self._colors[key] = QColor(free[0])
        return self._colors[key]

    # ------------------------------------------------------------------- layout

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt override
        return QSize(460, 240)

    def minimumSizeHint(self) -> QSize:  # noqa: N802 - Qt override
        return QSize(260, 150)

    def _small_font(self) -> QFont:
        font = QFont(self.font())
        if font.pointSizeF() > 0:
            font.setPointSizeF(max(font.pointSizeF() - 1.0, 7.5))
        return font

    def plot_rect(self) -> QRectF:
        fm = QFontMetricsF(self._small_font())
        legend = max([fm.horizontalAdvance(self._labels.get(k, k)) for k in self._series] or [0.0])
        legend = legend + fm.horizontalAdvance("−0.00e−00") + 44.0 if self._series else 0.0
        left = fm.horizontalAdvance("10⁻¹⁰") + fm.height() + 14.0
        bottom = 2.0 * fm.height() + 12.0
        top = 0.5 * fm.height() + 6.0
        return QRectF(
            left,
            top,
            max(self.width() - left - legend - 12.0, 10.0),
            max(self.height() - top - bottom, 10.0),
        )

    def _ranges(self) -> tuple[float, float, int, int] | None:
        values = np.array([v for s in self._series.values() for v in s], dtype=np.float64)
        positive = values[np.isfinite(values) & (values > 0)]
        if positive.size == 0:
            return None
        lo = math.floor(math.log10(positive.min()))
        hi = math.ceil(math.log10(positive.max()))
        if self._target is not None and self._target > 0:
            lo = min(lo, math.floor(math.log10(self._target)))
            hi = max(hi, math.ceil(math.log10(self._target)))
        if hi <= lo:
            hi = lo + 1
        # a term that starts at round-off (1e-30) would squeeze the rest into a few pixels:
        # show at most MAX_DECADES below the top and draw smaller values on the bottom axis
        lo = max(lo, hi - MAX_DECADES)
        x_lo, x_hi = min(self._iterations), max(self._iterations)
        if x_hi <= x_lo:
            x_hi = x_lo + 1
        return x_lo, x_hi, lo, hi

    def data_to_pixel(self, iteration: float, value: float) -> QPointF:
        """Widget coordinates of an energy ``value`` (> 0) at ``iteration``."""
        ranges = self._ranges()
        if ranges is None:
            raise ValueError("the plot has no positive energies yet")
        return _mapper(self.plot_rect(), ranges)(iteration, value)

    # -------------------------------------------------------------------- paint

    def paintEvent(self, event):  # noqa: N802 - Qt override
        painter = QPainter(self)
        try:
            self._paint(painter)
        finally:
            painter.end()

    def _paint(self, painter: QPainter) -> None:
        palette = self.palette()
        text = palette.color(palette.ColorRole.WindowText)
        base = palette.color(palette.ColorRole.Base)
        grid_color = palette.color(palette.ColorRole.Mid)
        grid_color.setAlpha(90)
        painter.fillRect(self.rect(), palette.color(palette.ColorRole.Window))
        rect = self.plot_rect()
        painter.fillRect(rect, base)
        font = self._small_font()
        painter.setFont(font)
        fm = QFontMetricsF(font)
        ranges = self._ranges()
        if ranges is None:
            painter.setPen(QPen(text, 1))
            painter.drawRect(rect)
            message = self.empty_text() if not self._iterations else "All energies are zero"
            painter.drawText(rect, Qt.AlignmentFlag.AlignCenter, message)
            return
        x_lo, x_hi, lo, hi = ranges
        to_pixel = _mapper(rect, ranges)  # (the rectangle and ranges once per paint)

        # decades: grid and labels (every other decade when crowded)
        every = max(1, math.ceil((hi - lo) / max(rect.height() / (1.6 * fm.height()), 1)))
        for exponent in range(lo, hi + 1):
            y = to_pixel(x_lo, 10.0**exponent).y()
            painter.setPen(QPen(grid_color, 1))
            painter.drawLine(QPointF(rect.left(), y), QPointF(rect.right(), y))
            if (exponent - lo) % every == 0:
                painter.setPen(QPen(text, 1))
                label = _decade(exponent)
                painter.drawText(
                    QPointF(rect.left() - 6 - fm.horizontalAdvance(label), y + fm.ascent() / 2 - 1),
                    label,
                )
        raw = (x_hi - x_lo) / max(2, int(rect.width() // 60))
        step = next(m * 10**k for k in range(0, 12) for m in (1, 2, 5) if m * 10**k >= raw)
        ticks = np.arange(math.ceil(x_lo / step), math.floor(x_hi / step) + 1) * step
        painter.setPen(QPen(text, 1))
        for x in ticks:
            px = to_pixel(x, 10.0**lo).x()
            painter.drawLine(QPointF(px, rect.bottom()), QPointF(px, rect.bottom() + 4))
            label = format_number(x, step)
            painter.drawText(
                QPointF(px - fm.horizontalAdvance(label) / 2, rect.bottom() + 5 + fm.ascent()),
                label,
            )
        painter.drawText(
            QPointF(
                rect.center().x() - fm.horizontalAdvance("iteration") / 2,
                rect.bottom() + 8 + fm.height() + fm.ascent(),
            ),
            "iteration",
        )
        painter.save()
        painter.translate(rect.left() - 10 - fm.horizontalAdvance("10⁻¹⁰"), rect.center().y())
        painter.rotate(-90)
        painter.drawText(QPointF(-fm.horizontalAdvance("energy") / 2, 0), "energy")
        painter.restore()

        painter.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        painter.save()
        painter.setClipRect(rect.adjusted(-4, -4, 4, 4))
        if self._target is not None and self._target > 0:
            y = to_pixel(x_lo, self._target).y()
            target_color = QColor(text)
            target_color.setAlpha(150)
            painter.setPen(QPen(target_color, 1.0, Qt.PenStyle.DashLine))
            painter.drawLine(QPointF(rect.left(), y), QPointF(rect.right(), y))
        if self._phase_start is not None and x_lo <= self._phase_start <= x_hi:
            px = to_pixel(self._phase_start, 10.0**lo).x()
            shade = QColor(PHASE_COLOR)
            shade.setAlpha(40)
            painter.fillRect(QRectF(px, rect.top(), rect.right() - px, rect.height()), shade)
            painter.setPen(QPen(QColor(PHASE_COLOR), 1.0, Qt.PenStyle.DashLine))
            painter.drawLine(QPointF(px, rect.top()), QPointF(px, rect.bottom()))
            label = "constraints"
            width = fm.horizontalAdvance(label)
            lx = px + 4 if px + 4 + width <= rect.right() else px - 4 - width
            painter.drawText(QPointF(lx, rect.top() + fm.ascent() + 2), label)
        xs = self._iterations
        # the dashed terms last, so that they are drawn over a term they coincide with
        drawn = sorted(self._series.items(), key=lambda item: item[0] in self._dashed)
        for key, series in drawn:
            color = self.color_of(key)
            path = QPainterPath()
            pen_down = False
            dots = []
            for x, value in zip(xs, series, strict=True):
                if math.isfinite(value) and value > 0:
                    p = to_pixel(x, value)
                    dots.append(p)
                    if pen_down:
                        path.lineTo(p)
                    else:
                        path.moveTo(p)
                        pen_down = True
                else:
                    pen_down = False
            painter.setPen(
                QPen(
                    color,
                    2.0,
                    Qt.PenStyle.DashLine if key in self._dashed else Qt.PenStyle.SolidLine,
                    Qt.PenCapStyle.RoundCap,
                    Qt.PenJoinStyle.RoundJoin,
                )
            )
            painter.setBrush(Qt.BrushStyle.NoBrush)
            painter.drawPath(path)
            if len(dots) <= 60:
                painter.setBrush(color)
                painter.setPen(QPen(base, 1.0))
                for p in dots:
                    painter.drawEllipse(p, 2.8, 2.8)
        if self._target is not None and self._target > 0:
            self._paint_target_label(painter, fm, text)
        painter.restore()
        painter.setRenderHint(QPainter.RenderHint.Antialiasing, False)
        painter.setPen(QPen(text, 1))
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.drawRect(rect)
        self._paint_legend(painter, rect, fm, text)

    def target_label_rect(self) -> QRectF | None:
        """Where the target line's label is drawn (None without a target or energies)."""
        ranges = self._ranges()
        if ranges is None or self._target is None or self._target <= 0:
            return None
        fm = QFontMetricsF(self._small_font())
        rect = self.plot_rect()
        y = _mapper(rect, ranges)(ranges[0], self._target).y()
        width = fm.horizontalAdvance(self._target_text()) + 6.0
        # above the line, or below it when the line runs along the top of the plot
        top = y - fm.height() - 3.0 if y - fm.height() - 3.0 >= rect.top() else y + 2.0
        return QRectF(rect.left() + 4.0, top, width, fm.height())

    def _target_text(self) -> str:
        exponent = math.log10(self._target or 1.0)
        if exponent.is_integer():
            return f"target {_decade(round(exponent))}"
        return f"target {self._target:g}"

    def _paint_target_label(self, painter: QPainter, fm: QFontMetricsF, text: QColor) -> None:
        """The target's label drawn over the curves on a patch of the plot's background, at
        the left end of its line (where the run starts, not where it ends), so that no curve
        hides it."""
        box = self.target_label_rect()
        if box is None:
            return
        patch = QColor(self.palette().color(self.palette().ColorRole.Base))
        patch.setAlpha(225)
        painter.fillRect(box, patch)
        painter.setPen(QPen(text, 1))
        painter.drawText(QPointF(box.left() + 3.0, box.top() + fm.ascent()), self._target_text())

    def _paint_legend(
        self, painter: QPainter, rect: QRectF, fm: QFontMetricsF, text: QColor
    ) -> None:
        x = rect.right() + 14.0
        y = rect.top() + fm.ascent()
        line = fm.height() + 5.0
        names = {key: self._labels.get(key, key) for key in self._series}
        value_right = x + 20.0 + max(fm.horizontalAdvance(n) for n in names.values()) + 10.0
        value_right += fm.horizontalAdvance("−0.00e−00")
        painter.setPen(QPen(text, 1))
        for key, series in self._series.items():
            last = next((v for v in reversed(series) if not math.isnan(v)), math.nan)
            painter.fillRect(QRectF(x, y - fm.ascent() / 2 - 2.5, 14.0, 5.0), self.color_of(key))
            painter.drawText(QPointF(x + 20.0, y), names[key])
            value = format_energy(last)
            painter.drawText(QPointF(value_right - fm.horizontalAdvance(value), y), value)
            y += line
