"""What the modes' panels share: their docks' description, energies as plotted, numbers.

A panel lists the docks it wants as :class:`DockSpec` s (the window makes the dock widgets);
the energy plots draw :func:`shown_energies`; :func:`hide_solver_options` keeps only the λ of
a weight-slider block for a mode with options of its own; :func:`convergence_text` says how a
run ended, :func:`progress_format` what the progress bar shows in each phase;
:class:`OutdatedBanner` marks a result made from other inputs than the ones shown.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QGroupBox, QLabel, QPushButton, QWidget

from widgets.weights import WeightSliders

__all__ = [
    "ENERGY_FLOOR",
    "OUTDATED_OPACITY",
    "DockSpec",
    "OutdatedBanner",
    "convergence_text",
    "format_exponent",
    "hide_solver_options",
    "progress_format",
    "shown_energies",
]

ENERGY_FLOOR = 1e-10  # energies below are drawn here: "zero" to plotting precision
OUTDATED_OPACITY = 0.35  # a result made from other inputs than the current ones: drawn faded


class OutdatedBanner(QLabel):
    """ "Out of date: <why> — press Run (F5)" above a result whose inputs changed; the
    result's figures are greyed and Run is the default button, in bold, meanwhile."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__("", parent)
        self.setObjectName("outdated")
        self.setWordWrap(True)
        self.setStyleSheet(
            "QLabel { background: #fff4e5; color: #8a4b00; border: 1px solid #f0b46a;"
            " border-radius: 3px; padding: 4px; }"
        )
        self.hide()

    def show_reason(
        self, reason: str | None, *, figures: tuple[QWidget, ...], run_button: QPushButton
    ) -> bool:
        """Show why the result is out of date (None: it is not); True when it is."""
        outdated = bool(reason)
        self.setText(f"Out of date: {reason} — press Run (F5)" if outdated else "")
        self.setVisible(outdated)
        for widget in figures:
            widget.setEnabled(not outdated)
        run_button.setDefault(outdated)
        font = run_button.font()
        font.setBold(outdated)
        run_button.setFont(font)
        return outdated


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


STATUS_WORDS = {
    "converged": "converged",
    "stalled": "stalled",
    "max_iterations": "stopped at the iteration cap",
    "cancelled": "stopped",
    "diverged": "diverged",
}
MEASURE_NAMES = {
    "delta_f": "δ_f",
    "delta_P": "δ_P",
    "equilibrium": "equilibrium",
    "diagonals": "diagonal difference",
}


def convergence_text(report: Mapping) -> str:
    """How a run ended, for a result panel: its status and iterations (those of the constraint
    phase), and for a run that did not converge the worst constraint and where it is."""
    status = str(report.get("status", ""))
    text = STATUS_WORDS.get(status, status)
    iterations = int(report.get("iterations", 0))
    phase = int(report.get("constraint_phase_iterations", 0))
    text += f", {iterations} iterations" + (f" ({phase} in the constraint phase)" if phase else "")
    worst = report.get("worst_constraint")
    if status not in ("converged", "cancelled") and worst:
        where = next((k for k in ("face", "plane", "vertex") if k in worst), None)
        name = MEASURE_NAMES.get(worst.get("measure", ""), worst.get("measure", ""))
        text += f"; worst {name} {format_exponent(float(worst['max']))}"
        if where is not None:
            text += f" at {where} {worst[where]}"
    return text


def progress_format(phase: str) -> str:
    """The progress bar's text: the weighted iterations run up to a cap, the constraint phase
    until the tolerance holds."""
    if phase == "constraints":
        return "constraint phase, iteration %v"
    return "iteration %v (at most %m)"
