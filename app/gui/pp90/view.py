"""What the PP+90° controller asks of its view (:class:`~app.gui.pp90.panel.PP90Panel`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from app.gui.modes import ModeView

__all__ = ["PP90View"]


class PP90View(ModeView):
    """The PP+90° mode's view: the base curve, the Wunderlich surface, the edit and its beams."""

    def show_curve(self, points: np.ndarray) -> None:
        """The base-curve points being edited ``(k, 2)`` (the table, the points drawn)."""
        raise NotImplementedError

    def show_parameters(self, parameters: Mapping, options: Mapping) -> None:
        """The surface's parameters (closed, origin, a0, a1, m, n) and the edit options
        (horizontal family, ground boundary, soft orthogonality, iterations), set in the
        widgets without a signal."""
        raise NotImplementedError

    def show_surface_figures(self, text: str) -> None:
        """What the sampled surface is (u range, midline deviation, warnings), or why not."""
        raise NotImplementedError

    def show_weights(self, weights: Mapping[str, float]) -> None:
        raise NotImplementedError

    def show_mesh(self, vertices, faces, u_polylines, v_polylines) -> None:
        """The mesh and its planar beams (Fig. 24(c,d)), one family per colour."""
        raise NotImplementedError

    def show_edits(self, fixed_points, handles: dict[int, np.ndarray]) -> None:
        """The fixed vertices (pink) and the handles (yellow) with their targets."""
        raise NotImplementedError

    def show_report(self, report: Mapping | None) -> None:
        raise NotImplementedError

    def show_history(
        self, history: Sequence[Mapping[str, float]], *, phase_start: int | None = None
    ) -> None:
        """The energies of the edit; the constraint phase follows entry ``phase_start``."""
        raise NotImplementedError

    def show_progress(
        self, iteration: int, iterations: int, energies: Mapping[str, float], *, phase: str
    ):
        """One more iteration of the edit in progress ("weighted" or "constraints" phase)."""
        raise NotImplementedError

    def show_stage(self, message: str) -> None:
        raise NotImplementedError

    def set_running(self, running: bool) -> None:
        raise NotImplementedError

    def frame(self) -> None:
        """Frame the mesh in the 3D view (an isometric view of all of it)."""
        raise NotImplementedError
