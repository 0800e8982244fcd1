"""What the modes' panels share: their docks' description, energies as plotted, numbers.

A panel lists the docks it wants as :class:`DockSpec` s (the window makes the dock widgets);
the energy plots draw :func:`shown_energies`; :func:`hide_solver_options` keeps only the λ of
a weight-slider block for a mode with options of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QGroupBox, QWidget

from widgets.weights import WeightSliders

__all__ = ["ENERGY_FLOOR", "DockSpec", "format_exponent", "hide_solver_options", "shown_energies"]

ENERGY_FLOOR = 1e-10  # energies below are drawn here: "zero" to plotting precision


@dataclass(frozen=True)
class DockSpec:
    """A dock a mode's panel asks the window for: ``below`` names a dock it goes under."""

    title: str
    name: str
    widget: QWidget
    area: Qt.DockWidgetArea
    below: str | None = None


def shown_energies(energies) -> dict[str, float]:
    """Energies as the plots draw them (round-off ones at :data:`ENERGY_FLOOR`)."""
    return {k: max(float(v), ENERGY_FLOOR) for k, v in energies.items() if np.isfinite(v)}


def format_exponent(value: float) -> str:
    return f"{value:.1e}".replace("e-0", "e−").replace("e+0", "e").replace("-", "−")


def hide_solver_options(sliders: WeightSliders) -> None:
    """Hide the sliders' solver options (iterations, damping, plane orientation): a mode
    panel has its own, and its planes are not chosen this way."""
    for box in sliders.findChildren(QGroupBox):
        if not box.title().startswith("Weights"):
            box.hide()
