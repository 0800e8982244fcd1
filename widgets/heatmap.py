"""The (d, θ) quality heatmap and plane picker (paper Sec. 2.2.1, Fig. 7(c)).

Every vertical plane is a point (d, θ): ``d`` its signed distance [m] from the surface's
barycentre, ``θ`` the direction of its trace against the x axis.  The map shows
f(U) = min α over the faces the plane cuts (α the angle between the plane's trace and its
conjugate direction): bright where a plane through there would give well-shaped planar quads,
dark near the asymptotic directions.  Planes that miss the surface are hatched grey.

The designer picks planes by clicking on the map; the family interpolated through the picks
is drawn over it.  Angles are radians in the API and degrees on screen; a pick ``(d, θ)`` and
``(-d, θ + π)`` are the same plane, and picks and family are drawn folded into the θ range
shown: half a turn, [0°, 180°) until a family near its edge re-centres it (``centre_on``).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSize, Qt, Signal
from PySide6.QtGui import (
    QBrush,
    QColor,
    QFont,
    QFontMetricsF,
    QImage,
    QPainter,
    QPainterPath,
    QPen,
)
from PySide6.QtWidgets import QLabel, QSizePolicy, QVBoxLayout, QWidget

__all__ = ["QualityHeatmap", "colormap_table", "format_number", "nice_ticks"]

MINUS = "\u2212"
PICK_COLOR = QColor("#ff5a1f")
FAMILY_COLOR = QColor("#ffffff")
# the planes of a mesh in sectors, one colour per sector (Okabe-Ito, colour-blind safe)
SECTOR_COLORS = ("#e69f00", "#56b4e9", "#009e73", "#f0e442", "#d55e00", "#cc79a7", "#ffffff")
MISS_COLOR = QColor("#d4d4d4")
MISS_HATCH = QColor("#8c8c8c")
HINT = "Click to add a plane · drag to move it · right-click or Delete to remove it"


@lru_cache(maxsize=8)
def colormap_table(name: str = "viridis") -> np.ndarray:
    """A perceptual colormap as a ``(256, 4) uint8`` RGBA table (from matplotlib)."""
    from matplotlib import colormaps

    rgba = colormaps[name](np.linspace(0.0, 1.0, 256))
    table = np.round(rgba * 255.0).astype(np.uint8)
    table.setflags(write=False)
    return table


def nice_ticks(lo: float, hi: float, target: int = 5) -> tuple[np.ndarray, float]:
    """Round tick positions within ``[lo, hi]`` (steps 1, 2, 2.5 or 5 × 10^k) and the step."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return np.array([lo]), 1.0
    raw = (hi - lo) / max(target, 1)
    magnitude = 10.0 ** math.floor(math.log10(raw))
    step = next(
        m * magnitude for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * magnitude >= raw * (1 - 1e-9)
    )
    first = math.ceil(lo / step - 1e-9)
    last = math.floor(hi / step + 1e-9)
    ticks = np.arange(first, last + 1) * step
    return ticks, step


def format_number(value: float, step: float) -> str:
    """``value`` with as many decimals as the tick ``step`` needs, and a true minus sign."""
    decimals = max(0, -math.floor(math.log10(step) + 1e-9)) if step > 0 else 0
    if step > 0 and abs(round(step * 10**decimals) - step * 10**decimals) > 1e-6:
        decimals += 1  # 2.5, 0.25 ...
    text = f"{value:.{decimals}f}"
    if text.lstrip("-").strip("0.") == "":
        text = text.lstrip("-")  # no "-0"
    return text.replace("-", MINUS)


def _fold(d, theta, lo: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The same planes with θ in [lo, lo + π): (d, θ + kπ) is (±d, θ), the sign flipping
    with k."""
    d, theta = np.asarray(d, dtype=np.float64), np.asarray(theta, dtype=np.float64)
    k = np.floor((theta - lo) / math.pi)
    return np.where(k % 2 == 0, d, -d), theta - k * math.pi


BORDER_MARGIN = math.radians(8.0)  # a pick nearer the map's top or bottom edge re-centres it


class QualityHeatmap(QWidget):
    """The quality map f(U) over (d, θ) with a colour bar, hover readout and plane picker.

    Signals
    -------
    picksChanged(list)
        The picks ``[(d, theta), ...]`` (theta in radians) after a click, a finished drag, a
        removal or a nudge with the arrow keys.
    picksEditing(list)
        The picks while a drag is in progress (for a live preview; no solve).
    hovered(float, float, float)
        ``(d, theta_deg, value_deg)`` under the mouse; ``value_deg`` is NaN where the plane
        misses the surface.
    selectionChanged(int)
        The index of the selected pick, -1 for none.
    """

    picksChanged = Signal(list)
    picksEditing = Signal(list)
    hovered = Signal(float, float, float)
    selectionChanged = Signal(int)

    PICK_RADIUS = 6.0
    HIT_RADIUS = 10.0

    def __init__(self, parent: QWidget | None = None, *, colormap: str = "viridis"):
        super().__init__(parent)
        self._table = colormap_table(colormap)
        self._d: np.ndarray | None = None
        self._theta: np.ndarray | None = None
        self._values: np.ndarray | None = None
        self._image: QImage | None = None
        self._colorbar = self._colorbar_image()
        self._extent = (-1.0, 1.0, 0.0, math.pi)  # d_lo, d_hi, theta_lo, theta_hi
        self._shift = 0  # map rows the θ axis is rolled by (see centre_on)
        self._picks: list[tuple[float, float]] = []
        self._family: tuple[np.ndarray, np.ndarray] | None = None
        self._sectors: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._selected = -1
        self._drag: int | None = None
        self._drag_moved = False

        self.setMouseTracking(True)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setAttribute(Qt.WidgetAttribute.WA_OpaquePaintEvent, False)

        self._readout = QLabel(HINT, self)
        self._readout.setObjectName("heatmapReadout")
        self._readout.setToolTip("f(U) = min α over the faces the plane cuts (paper Sec. 2.2.1)")
        self._readout.setAlignment(Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter)
        self._readout.setContentsMargins(4, 2, 4, 2)
        self._readout.setTextInteractionFlags(Qt.TextInteractionFlag.NoTextInteraction)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 4)
        layout.addStretch(1)
        layout.addWidget(self._readout)

    # ------------------------------------------------------------------------------- API

    def set_map(self, d, theta, values) -> None:
        """Show a quality map.

        Parameters
        ----------
        d : (n_d,) array_like of float
            Plane offsets [m], increasing and evenly spaced.
        theta : (n_theta,) array_like of float
            Plane directions [rad], increasing and evenly spaced.
        values : (n_theta, n_d) array_like of float
            f(U) [rad]; NaN where the plane misses the surface.
        """
        d = np.asarray(d, dtype=np.float64)
        theta = np.asarray(theta, dtype=np.float64)
        values = np.asarray(values, dtype=np.float64)
        for name, axis in (("d", d), ("theta", theta)):
            if axis.ndim != 1 or axis.size < 2:
                raise ValueError(
                    f"{name} must be a 1-D array of at least 2 samples, got shape {axis.shape}"
                )
            steps = np.diff(axis)
            if not np.isfinite(axis).all() or (steps <= 0).any():
                raise ValueError(f"{name} must be finite and strictly increasing")
            if np.ptp(steps) > 1e-6 * steps.mean():
                raise ValueError(f"{name} must be evenly spaced")
        if values.shape != (theta.size, d.size):
            raise ValueError(
                f"values must have shape (n_theta, n_d) = {(theta.size, d.size)}, got {values.shape}"
            )
        self._d, self._theta, self._values = d.copy(), theta.copy(), values.copy()
        self._shift = 0
        self._show_rows()

    def _periodic(self) -> bool:
        """True when the map's θ rows cover half a turn and its d axis is symmetric: then
        its θ axis can start anywhere (the row θ + π is the row θ with d reversed)."""
        if self._theta is None or self._d is None:
            return False
        step = self._theta[1] - self._theta[0]
        span = self._d[-1] - self._d[0]
        return (
            abs(self._theta.size * step - math.pi) <= 1e-6
            and abs(self._d[0] + self._d[-1]) <= 1e-9 * span
        )

    def _show_rows(self) -> None:
        """The image and extent of the map with its θ axis rolled by ``_shift`` rows."""
        d, theta, values = self._d, self._theta, self._values
        n, step = theta.size, theta[1] - theta[0]
        rows = self._shift + np.arange(n)
        src, turns = rows % n, rows // n
        shown = values[src].copy()
        flip = turns % 2 == 1
        shown[flip] = shown[flip][:, ::-1]  # the row θ + π is the row θ seen from the back
        half_d, half_t = 0.5 * (d[1] - d[0]), 0.5 * step
        t0, t1 = theta[0] + step * rows[0], theta[0] + step * rows[-1]
        self._extent = (d[0] - half_d, d[-1] + half_d, t0 - half_t, t1 + half_t)
        self._image = self._map_image(shown)
        self._fold_drawn()
        self.update()

    def _fold_drawn(self) -> None:
        """Picks, family and sectors folded into the θ range shown."""
        lo = self._extent[2]
        if self._picks:
            dd, tt = _fold([p[0] for p in self._picks], [p[1] for p in self._picks], lo)
            self._picks = [(float(a), float(b)) for a, b in zip(dd, tt, strict=True)]
        if self._family is not None:
            self._family = _fold(*self._family, lo)
        if self._sectors is not None:
            self._sectors = (*_fold(self._sectors[0], self._sectors[1], lo), self._sectors[2])

    def theta_range(self) -> tuple[float, float]:
        """The θ range shown [rad], bottom to top (half a turn)."""
        return self._extent[2], self._extent[3]

    def centre_on(self, theta) -> bool:
        """Roll the θ axis so that directions ``theta`` [rad] sit in the middle of the map,
        when any of them lies within :data:`BORDER_MARGIN` of its top or bottom edge (a
        family at θ = 2° was drawn on the bottom edge, half of it wrapped to the top).
        Returns whether the axis moved.  A map whose rows do not cover half a turn, or whose
        d axis is not symmetric, keeps its axis."""
        theta = np.asarray(theta, dtype=np.float64).reshape(-1)
        theta = theta[np.isfinite(theta)]
        if theta.size == 0 or not self._periodic() or self._drag is not None:
            return False
        lo, hi = self.theta_range()
        folded = _fold(np.zeros_like(theta), theta, lo)[1]
        if ((folded - lo > BORDER_MARGIN) & (hi - folded > BORDER_MARGIN)).all():
            return False
        z = np.exp(2j * theta).sum()
        if abs(z) <= 1e-9 * theta.size:
            return False  # spread over every direction: no middle
        middle = 0.5 * float(np.angle(z))
        step = self._theta[1] - self._theta[0]
        shift = int(round((middle - 0.5 * math.pi - self._theta[0]) / step))
        if shift == self._shift:
            return False
        self._shift = shift
        self._show_rows()
        return True

    def clear_map(self) -> None:
        """Forget the map (the picks stay)."""
        self._d = self._theta = self._values = None
        self._image = None
        self._shift = 0
        self.update()

    def has_map(self) -> bool:
        return self._values is not None

    def value_at(self, d: float, theta: float) -> float:
        """f(U) [rad] of the map sample nearest to ``(d, theta)`` (theta in radians); NaN if none."""
        if self._values is None:
            return math.nan
        if self._periodic():  # the row θ + π is the row θ with d reversed
            step = self._theta[1] - self._theta[0]
            dd, tt = _fold([d], [theta], float(self._theta[0]) - 0.5 * step)
            d, theta = float(dd[0]), float(tt[0])
        i = int(
            np.clip(
                round((theta - self._theta[0]) / (self._theta[1] - self._theta[0])),
                0,
                self._theta.size - 1,
            )
        )
        j = int(np.clip(round((d - self._d[0]) / (self._d[1] - self._d[0])), 0, self._d.size - 1))
        return float(self._values[i, j])

    def set_picks(self, picks) -> None:
        """Show these picks ``[(d, theta), ...]`` (theta in radians); emits nothing."""
        new = [(float(d), float(t)) for d, t in picks]
        if not all(math.isfinite(d) and math.isfinite(t) for d, t in new):
            raise ValueError("picks must be finite (d, theta) pairs")
        self._picks = new
        self._drag = None
        if self._values is not None:
            self._fold_drawn()
        if self._selected >= len(self._picks):
            self._set_selected(-1, emit=False)
        self.update()

    def picks(self) -> list[tuple[float, float]]:
        """The picks ``[(d, theta), ...]``, theta in radians."""
        return list(self._picks)

    def selected(self) -> int:
        """Index of the selected pick, -1 for none."""
        return self._selected

    def set_selected(self, index: int) -> None:
        """Select pick ``index`` (-1 for none); emits nothing."""
        self._set_selected(index if 0 <= index < len(self._picks) else -1, emit=False)

    def set_family(self, d=None, theta=None) -> None:
        """Draw the interpolated plane family ``(d_k, theta_k)`` in order; ``None`` clears it."""
        if d is None or theta is None:
            self._family = None
        else:
            d = np.asarray(d, dtype=np.float64).reshape(-1)
            theta = np.asarray(theta, dtype=np.float64).reshape(-1)
            if d.shape != theta.shape:
                raise ValueError(f"family d and theta differ in length ({d.size} and {theta.size})")
            self._family = _fold(d, theta, self._extent[2]) if d.size else None
        self.update()

    def set_sectors(self, d=None, theta=None, groups=None) -> None:
        """Draw the planes of a mesh in sectors: plane ``k`` at ``(d_k, theta_k)`` belongs to
        sector ``groups[k]`` (each sector a column of points in its own colour, numbered);
        ``None`` clears them."""
        if d is None or theta is None or groups is None:
            self._sectors = None
        else:
            d = np.asarray(d, dtype=np.float64).reshape(-1)
            theta = np.asarray(theta, dtype=np.float64).reshape(-1)
            groups = np.asarray(groups, dtype=np.int64).reshape(-1)
            if not d.shape == theta.shape == groups.shape:
                raise ValueError(
                    f"sector planes: d, theta and groups differ in length "
                    f"({d.size}, {theta.size}, {groups.size})"
                )
            self._sectors = (*_fold(d, theta, self._extent[2]), groups) if d.size else None
        self.update()

    def sectors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The sector planes as drawn (θ folded into :meth:`theta_range`) and their sectors,
        or None."""
        return None if self._sectors is None else tuple(a.copy() for a in self._sectors)

    def family(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The family as drawn (θ folded into :meth:`theta_range`), or None."""
        return None if self._family is None else (self._family[0].copy(), self._family[1].copy())

    def readout_text(self) -> str:
        return self._readout.text()

    # ------------------------------------------------------------------ coordinates

    def plot_rect(self) -> QRectF:
        """The map's rectangle in widget coordinates."""
        fm = QFontMetricsF(self._tick_font())
        left = fm.horizontalAdvance("180°") + fm.height() + 18.0
        bottom = 2.0 * fm.height() + 14.0
        right = fm.horizontalAdvance("90°") + fm.height() + 44.0
        top = 0.6 * fm.height() + 6.0
        height = self.height() - self._readout.sizeHint().height() - 4.0
        return QRectF(
            left, top, max(self.width() - left - right, 10.0), max(height - top - bottom, 10.0)
        )

    def data_to_pixel(self, d: float, theta: float) -> QPointF:
        """Widget coordinates of the plane ``(d, theta)`` (theta in radians)."""
        rect = self.plot_rect()
        d_lo, d_hi, t_lo, t_hi = self._extent
        x = rect.left() + (d - d_lo) / (d_hi - d_lo) * rect.width()
        y = rect.bottom() - (theta - t_lo) / (t_hi - t_lo) * rect.height()
        return QPointF(x, y)

    def pixel_to_data(self, x, y=None) -> tuple[float, float]:
        """``(d, theta)`` (theta in radians) at widget coordinates ``(x, y)`` or a QPoint(F)."""
        if y is None:
            x, y = x.x(), x.y()
        rect = self.plot_rect()
        d_lo, d_hi, t_lo, t_hi = self._extent
        d = d_lo + (float(x) - rect.left()) / rect.width() * (d_hi - d_lo)
        theta = t_lo + (rect.bottom() - float(y)) / rect.height() * (t_hi - t_lo)
        return d, theta

    def _clamped(self, d: float, theta: float) -> tuple[float, float]:
        d_lo, d_hi, t_lo, t_hi = self._extent
        return min(max(d, d_lo), d_hi), min(max(theta, t_lo), t_hi)

    def _hit_pick(self, pos: QPointF) -> int:
        best, best_dist = -1, self.HIT_RADIUS
        for k, (d, t) in enumerate(self._picks):
            p = self.data_to_pixel(d, t)
            dist = math.hypot(p.x() - pos.x(), p.y() - pos.y())
            if dist <= best_dist:
                best, best_dist = k, dist
        return best

    # ---------------------------------------------------------------- interaction

    def _emit_picks(self) -> None:
        self.picksChanged.emit(self.picks())

    def _set_selected(self, index: int, *, emit: bool = True) -> None:
        if index != self._selected:
            self._selected = index
            if emit:
                self.selectionChanged.emit(index)
        self.update()

    def mousePressEvent(self, event):  # noqa: N802 - Qt override
        pos = event.position()
        self.setFocus(Qt.FocusReason.MouseFocusReason)
        if self._values is None:  # no axes yet: nothing to pick on (picks wait, not drawn)
            return super().mousePressEvent(event)
        hit = self._hit_pick(pos)
        if event.button() == Qt.MouseButton.LeftButton:
            if hit >= 0:
                self._set_selected(hit)
            elif self.plot_rect().contains(pos):
                self._picks.append(self._clamped(*self.pixel_to_data(pos)))
                self._set_selected(len(self._picks) - 1)
                self._emit_picks()
                hit = self._selected
            else:
                return super().mousePressEvent(event)
            self._drag, self._drag_moved = hit, False
            self.setCursor(Qt.CursorShape.ClosedHandCursor)
            self.update()
        elif event.button() == Qt.MouseButton.RightButton and hit >= 0:
            self._remove(hit)
        else:
            super().mousePressEvent(event)

    def mouseMoveEvent(self, event):  # noqa: N802 - Qt override
        pos = event.position()
        if self._drag is not None:
            self._picks[self._drag] = self._clamped(*self.pixel_to_data(pos))
            self._drag_moved = True
            self.picksEditing.emit(self.picks())
            self.update()
        else:
            hit = self._hit_pick(pos)
            inside = self.plot_rect().contains(pos)
            self.setCursor(
                Qt.CursorShape.OpenHandCursor
                if hit >= 0
                else Qt.CursorShape.CrossCursor
                if inside
                else Qt.CursorShape.ArrowCursor
            )
        self._update_readout(pos)

    def mouseReleaseEvent(self, event):  # noqa: N802 - Qt override
        if event.button() == Qt.MouseButton.LeftButton and self._drag is not None:
            if self._drag_moved:
                self._emit_picks()
            self._drag = None
            self.setCursor(Qt.CursorShape.OpenHandCursor)
            self.update()
        else:
            super().mouseReleaseEvent(event)

    def leaveEvent(self, event):  # noqa: N802 - Qt override
        if self._drag is None:
            self._readout.setText(HINT)
        super().leaveEvent(event)

    def keyPressEvent(self, event):  # noqa: N802 - Qt override
        key = event.key()
        if key in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace) and self._selected >= 0:
            self._remove(self._selected)
        elif key == Qt.Key.Key_Escape and self._selected >= 0:
            self._set_selected(-1)
        elif (
            key in (Qt.Key.Key_Left, Qt.Key.Key_Right, Qt.Key.Key_Up, Qt.Key.Key_Down)
            and self._selected >= 0
        ):
            # One map cell per press (ten with Shift): fine placement without a steady hand.
            d_lo, d_hi, t_lo, t_hi = self._extent
            n_d, n_t = (self._d.size, self._theta.size) if self._d is not None else (100, 180)
            step = 10 if event.modifiers() & Qt.KeyboardModifier.ShiftModifier else 1
            dd = {Qt.Key.Key_Left: -1, Qt.Key.Key_Right: 1}.get(key, 0) * step * (d_hi - d_lo) / n_d
            dt = {Qt.Key.Key_Down: -1, Qt.Key.Key_Up: 1}.get(key, 0) * step * (t_hi - t_lo) / n_t
            d, t = self._picks[self._selected]
            self._picks[self._selected] = self._clamped(d + dd, t + dt)
            self._emit_picks()
            self.update()
        else:
            super().keyPressEvent(event)

    def _remove(self, index: int) -> None:
        del self._picks[index]
        self._drag = None
        self._set_selected(-1)
        self._emit_picks()
        self.update()

    def _update_readout(self, pos: QPointF) -> None:
        if not self.plot_rect().contains(pos):
            if self._drag is None:
                self._readout.setText(HINT)
            return
        d, theta = self._clamped(*self.pixel_to_data(pos))
        value = self.value_at(d, theta)
        theta_deg, value_deg = math.degrees(theta), math.degrees(value)
        text = f"d = {d:+.3f} m    θ = {theta_deg:.1f}°    ".replace("-", MINUS)
        if self._values is None:
            text += "no map yet"
        elif math.isnan(value):
            text += "the plane misses the surface"
        else:
            text += f"f(U) = {value_deg:.1f}°"
        self._readout.setText(text)
        self.hovered.emit(d, theta_deg, value_deg)

    # -------------------------------------------------------------------- drawing

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt override
        return QSize(560, 420)

    def minimumSizeHint(self) -> QSize:  # noqa: N802 - Qt override
        return QSize(320, 240)

    def _tick_font(self) -> QFont:
        font = QFont(self.font())
        size = font.pointSizeF()
        if size > 0:
            font.setPointSizeF(max(size - 1.0, 7.5))
        return font

    def _map_image(self, values: np.ndarray) -> QImage:
        degrees = np.degrees(values)
        missing = ~np.isfinite(degrees)
        index = np.clip(np.round(np.nan_to_num(degrees, nan=0.0) / 90.0 * 255.0), 0, 255).astype(
            np.intp
        )
        rgba = self._table[index].copy()
        rgba[missing] = 0  # transparent: the hatching underneath shows through
        rgba = np.ascontiguousarray(rgba[::-1])  # row 0 is the top of the image: largest theta
        height, width = rgba.shape[:2]
        return QImage(rgba.data, width, height, 4 * width, QImage.Format.Format_RGBA8888).copy()

    def _colorbar_image(self) -> QImage:
        rgba = np.ascontiguousarray(self._table[::-1].reshape(256, 1, 4))
        return QImage(rgba.data, 1, 256, 4, QImage.Format.Format_RGBA8888).copy()

    def paintEvent(self, event):  # noqa: N802 - Qt override
        painter = QPainter(self)
        try:
            self._paint(painter)
        finally:
            painter.end()

    def _paint(self, painter: QPainter) -> None:
        palette = self.palette()
        text_color = palette.color(palette.ColorRole.WindowText)
        painter.fillRect(self.rect(), palette.color(palette.ColorRole.Window))
        rect = self.plot_rect()
        font = self._tick_font()
        painter.setFont(font)
        fm = QFontMetricsF(font)

        # The map over the hatching that marks planes missing the surface.
        if self._image is not None:
            painter.fillRect(rect, MISS_COLOR)
            painter.fillRect(rect, QBrush(MISS_HATCH, Qt.BrushStyle.BDiagPattern))
            painter.drawImage(rect, self._image)
        else:
            # no axes yet: the picks, the family and the sectors wait for the map (drawn on a
            # placeholder axis they would sit in the wrong places)
            painter.fillRect(rect, palette.color(palette.ColorRole.Base))
            painter.setPen(text_color)
            waiting = (
                f"\n{len(self._picks)} plane picks kept: shown with the map" if self._picks else ""
            )
            painter.drawText(
                rect,
                Qt.AlignmentFlag.AlignCenter,
                "No quality map yet\nload a surface to compute f(U)" + waiting,
            )
            painter.setPen(QPen(text_color, 1))
            painter.drawRect(rect)
            self._paint_colorbar(painter, rect, fm, text_color)
            return

        painter.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        self._paint_family(painter, rect)
        self._paint_sectors(painter, rect)
        painter.save()
        margin = self.PICK_RADIUS + 6.0
        painter.setClipRect(rect.adjusted(-margin, -margin, margin, margin))
        self._paint_picks(painter)
        painter.restore()

        painter.setRenderHint(QPainter.RenderHint.Antialiasing, False)
        painter.setPen(QPen(text_color, 1))
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.drawRect(rect)
        self._paint_axes(painter, rect, fm, text_color)
        self._paint_colorbar(painter, rect, fm, text_color)

    def _paint_axes(
        self, painter: QPainter, rect: QRectF, fm: QFontMetricsF, color: QColor
    ) -> None:
        d_lo, d_hi, t_lo, t_hi = self._extent
        tick = 4.0
        ticks, step = nice_ticks(d_lo, d_hi, max(2, int(rect.width() // 80)))
        for value in ticks:
            x = self.data_to_pixel(value, t_lo).x()
            painter.drawLine(QPointF(x, rect.bottom()), QPointF(x, rect.bottom() + tick))
            label = format_number(value, step)
            w = fm.horizontalAdvance(label)
            painter.drawText(QPointF(x - w / 2, rect.bottom() + tick + fm.ascent() + 2), label)
        # theta in degrees: steps that divide 180 evenly
        span = math.degrees(t_hi - t_lo)
        fits = max(2.0, rect.height() / (3.2 * fm.height()))
        t_step = next((s for s in (5, 10, 15, 30, 45, 90) if span / s <= fits), 90)
        first = math.ceil(math.degrees(t_lo) / t_step - 1e-9) * t_step
        for deg in np.arange(first, math.degrees(t_hi) + 1e-9, t_step):
            y = self.data_to_pixel(d_lo, math.radians(deg)).y()
            painter.drawLine(QPointF(rect.left() - tick, y), QPointF(rect.left(), y))
            label = f"{deg:.0f}°"
            w = fm.horizontalAdvance(label)
            painter.drawText(QPointF(rect.left() - tick - 3 - w, y + fm.ascent() / 2 - 1), label)

        title_font = QFont(self.font())
        painter.setFont(title_font)
        tfm = QFontMetricsF(title_font)
        xlabel = "d [m]: the plane's distance from the centroid"
        painter.drawText(
            QPointF(
                rect.center().x() - tfm.horizontalAdvance(xlabel) / 2,
                rect.bottom() + tick + fm.height() + tfm.ascent() + 4,
            ),
            xlabel,
        )
        painter.save()
        painter.translate(
            rect.left() - tick - 8 - fm.horizontalAdvance("180°") - tfm.descent(), rect.center().y()
        )
        painter.rotate(-90)
        ylabel = "θ [°]: its normal's direction in plan"
        painter.drawText(QPointF(-tfm.horizontalAdvance(ylabel) / 2, 0), ylabel)
        painter.restore()
        painter.setFont(self._tick_font())

    def _paint_colorbar(
        self, painter: QPainter, rect: QRectF, fm: QFontMetricsF, color: QColor
    ) -> None:
        bar = QRectF(rect.right() + 16.0, rect.top(), 14.0, rect.height() * 0.8)
        painter.drawImage(bar, self._colorbar)
        painter.setPen(QPen(color, 1))
        painter.drawRect(bar)
        for deg in range(0, 91, 15 if bar.height() > 6 * fm.height() else 30):
            y = bar.bottom() - deg / 90.0 * bar.height()
            painter.drawLine(QPointF(bar.right(), y), QPointF(bar.right() + 3, y))
            painter.drawText(QPointF(bar.right() + 5, y + fm.ascent() / 2 - 1), f"{deg}°")
        # swatch for "the plane misses the surface"
        swatch = QRectF(
            bar.left(),
            bar.bottom() + 0.06 * rect.height(),
            bar.width(),
            min(12.0, 0.08 * rect.height()),
        )
        painter.fillRect(swatch, MISS_COLOR)
        painter.fillRect(swatch, QBrush(MISS_HATCH, Qt.BrushStyle.BDiagPattern))
        painter.drawRect(swatch)
        painter.drawText(
            QPointF(swatch.right() + 5, swatch.center().y() + fm.ascent() / 2 - 1), "miss"
        )
        painter.save()
        painter.translate(
            bar.right() + 10 + fm.horizontalAdvance("90°") + fm.ascent(), bar.center().y()
        )
        painter.rotate(90)
        label = "f(U) = min α: higher is better"
        painter.drawText(QPointF(-fm.horizontalAdvance(label) / 2, 0), label)
        painter.restore()

    def _paint_family(self, painter: QPainter, rect: QRectF) -> None:
        if self._family is None:
            return
        painter.save()
        painter.setClipRect(rect)
        d, theta = self._family
        points = [self.data_to_pixel(a, b) for a, b in zip(d, theta, strict=True)]
        path = QPainterPath()
        for k, p in enumerate(points):
            # a jump across θ = 0/180° is the same plane seen from the other side: break the line
            if k == 0 or abs(theta[k] - theta[k - 1]) > math.pi / 2:
                path.moveTo(p)
            else:
                path.lineTo(p)
        shadow = QColor(0, 0, 0, 140)
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.setPen(
            QPen(
                shadow,
                3.5,
                Qt.PenStyle.SolidLine,
                Qt.PenCapStyle.RoundCap,
                Qt.PenJoinStyle.RoundJoin,
            )
        )
        painter.drawPath(path)
        painter.setPen(
            QPen(
                FAMILY_COLOR,
                1.5,
                Qt.PenStyle.DashLine,
                Qt.PenCapStyle.RoundCap,
                Qt.PenJoinStyle.RoundJoin,
            )
        )
        painter.drawPath(path)
        painter.setPen(QPen(shadow, 1.0))
        painter.setBrush(FAMILY_COLOR)
        for p in points:
            painter.drawEllipse(p, 2.6, 2.6)
        painter.restore()

    def _paint_sectors(self, painter: QPainter, rect: QRectF) -> None:
        if self._sectors is None:
            return
        painter.save()
        painter.setClipRect(rect)
        d, theta, groups = self._sectors
        shadow = QColor(0, 0, 0, 160)
        for n, g in enumerate(np.unique(groups)):
            colour = QColor(SECTOR_COLORS[n % len(SECTOR_COLORS)])
            pick = np.flatnonzero(groups == g)
            points = [self.data_to_pixel(d[k], theta[k]) for k in pick]
            painter.setPen(QPen(shadow, 1.0))
            painter.setBrush(colour)
            for p in points:
                painter.drawEllipse(p, 3.0, 3.0)
            if len(np.unique(groups)) > 1:
                # the sector's number beside its highest point
                top = min(points, key=lambda q: q.y())
                pos = QPointF(top.x() + 5.0, top.y() - 4.0)
                outline = QPainterPath()
                outline.addText(pos, painter.font(), str(n + 1))
                painter.setPen(QPen(shadow, 2.5))
                painter.setBrush(Qt.BrushStyle.NoBrush)
                painter.drawPath(outline)
                painter.setPen(colour)
                painter.drawText(pos, str(n + 1))
        painter.restore()

    def _paint_picks(self, painter: QPainter) -> None:
        for k, (d, t) in enumerate(self._picks):
            p = self.data_to_pixel(d, t)
            selected = k == self._selected
            r = self.PICK_RADIUS + (2.0 if selected else 0.0)
            if selected:
                painter.setPen(QPen(QColor(0, 0, 0, 200), 2.0))
                painter.setBrush(Qt.BrushStyle.NoBrush)
                painter.drawEllipse(p, r + 3.0, r + 3.0)
            painter.setPen(QPen(QColor("#ffffff"), 2.0))
            painter.setBrush(PICK_COLOR)
            painter.drawEllipse(p, r, r)
            # the pick's number (its row in the plane table), white with a dark halo
            label = str(k + 1)
            pos = QPointF(p.x() + r + 3, p.y() - r)
            outline = QPainterPath()
            outline.addText(pos, painter.font(), label)
            painter.setPen(QPen(QColor(0, 0, 0, 170), 2.5))
            painter.setBrush(Qt.BrushStyle.NoBrush)
            painter.drawPath(outline)
            painter.setPen(QColor("#ffffff"))
            painter.drawText(pos, label)
