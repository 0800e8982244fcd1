"""What the funicular controller asks of its view (:class:`~app.gui.funicular.panel.FunicularPanel`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from app.gui.modes import ModeView

__all__ = ["FunicularView", "run_text"]


def run_text(parameters: Mapping) -> str:
    """The Run button's text for the mesh the parameters ask for."""
    if parameters.get("pp"):
        return "Run PP+F"
    return "Run P+PQ+F" if parameters.get("pq") else "Run P+F"


class FunicularView(ModeView):
    """The funicular mode's view: the design's controls, its 3D layers and the result."""

    def show_parameters(self, parameters: Mapping) -> None:
        """The design and run parameters (design kind, grid, size, rise, area load, planes,
        iterations, P+PQ+F), set in the widgets without a signal."""
        raise NotImplementedError

    def show_weights(self, weights: Mapping[str, float]) -> None:
        raise NotImplementedError

    def show_design(self, vertices, faces, *, faded: bool) -> None:
        """The funicular design surface (``faded`` behind a result)."""
        raise NotImplementedError

    def clear_design(self) -> None:
        raise NotImplementedError

    def show_supports(self, points) -> None:
        """The supported vertices (``(k, 3)``; none: no layer)."""
        raise NotImplementedError

    def show_outcome(self, outcome) -> None:
        """A P+F result (:class:`~app.jobs.funicular.FunicularOutcome`): force tubes, loads,
        the force diagram and the Airy surface."""
        raise NotImplementedError

    def clear_outcome(self) -> None:
        raise NotImplementedError

    def show_report(self, report: Mapping | None) -> None:
        raise NotImplementedError

    def show_outdated(self, reason: str | None) -> None:
        """Mark the result as made from other inputs than the current ones (``reason`` says
        which), or not (None): a banner, greyed figures, Run highlighted, faded forces."""
        raise NotImplementedError

    def show_history(
        self,
        history: Sequence[Mapping[str, float]],
        *,
        phase_start: int | None = None,
        direct: str | None = None,
    ) -> None:
        """The energies of every iteration of the run shown; the constraint phase follows
        entry ``phase_start``; ``direct`` names the route of a result solved without any
        iteration (a PP+F grid of arches)."""
        raise NotImplementedError

    def show_progress(self, energies: Mapping[str, float], *, phase: str) -> None:
        """The energies of one more iteration of the run in progress ("weighted" or
        "constraints" phase)."""
        raise NotImplementedError

    def show_stage(self, message: str) -> None:
        raise NotImplementedError

    def set_running(self, running: bool) -> None:
        raise NotImplementedError

    def set_pickable(self, points) -> None:
        """The vertices a click can pick (the design's), or None."""
        raise NotImplementedError

    def frame(self) -> None:
        """Frame the design in the 3D view (an isometric view of all of it)."""
        raise NotImplementedError
