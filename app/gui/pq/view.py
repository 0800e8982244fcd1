"""What the P+PQ controller asks of its view (:class:`~app.gui.pq.panel.PQPanel` in the window).

Arrays are float64 ``(n, 3)`` points and int64 index arrays; angles in radians.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.gui.modes import ModeView

__all__ = ["PQView"]


class PQView(ModeView):
    """The P+PQ mode's view: quality map, planes, warnings, 3D layers, solver panel."""

    def show_reference(self, vertices, faces, *, gaussian=None, alpha=None) -> None:
        raise NotImplementedError

    def clear_reference(self) -> None:
        raise NotImplementedError

    def show_quality_map(self, d, theta, values) -> None:
        raise NotImplementedError

    def show_asymptotic(self, first: Sequence[np.ndarray], second: Sequence[np.ndarray]) -> None:
        raise NotImplementedError

    def clear_analysis(self) -> None:
        raise NotImplementedError

    def show_picks(self, picks: list[tuple[float, float]]) -> None:
        raise NotImplementedError

    def centre_map_on(self, theta: Sequence[float]) -> None:
        """Directions [rad] the program chose (automatic planes, a project opened): the
        quality map keeps them off its edges."""
        raise NotImplementedError

    def show_family(self, normals, offsets, *, d=None, theta=None, live: bool = False) -> None:
        raise NotImplementedError

    def clear_family(self) -> None:
        raise NotImplementedError

    def show_sectors(self, centre, rays, *, d, theta, groups, describe: str) -> None:
        """A mesh in sectors around singular vertices (Fig. 8): the vertices at ``centre``
        (``(k, 3)``, each draggable), the ``rays`` ((m, 3) polylines on the design), and each planar piece's
        plane ``(d, theta)`` on the quality map with its sector ``groups``; ``describe`` in
        words."""
        raise NotImplementedError

    def clear_sectors(self) -> None:
        raise NotImplementedError

    def show_field(self, centres, t1, t2, *, length: float) -> None:
        raise NotImplementedError

    def show_warnings(self, warnings: list[dict]) -> None:
        raise NotImplementedError

    def show_mesh(
        self,
        vertices,
        faces,
        delta_f,
        polylines,
        plane_of,
        *,
        polygons=(),
        live: bool = False,
        midline_deg=None,
    ):
        """The quad mesh (and the boundary ``polygons`` of a mesh cut to its design's
        outline), its faces coloured by ``delta_f`` (the quads', then the polygons'), or by
        ``midline_deg`` when given (a P+90° mesh: the midlines' deviation from 90°, NaN for
        the polygons)."""
        raise NotImplementedError

    def show_outline(self, loops) -> None:
        """The design's boundary curves, ``(k, 3)`` closed loops."""
        raise NotImplementedError

    def clear_mesh(self) -> None:
        raise NotImplementedError

    def show_fixed(self, points) -> None:
        raise NotImplementedError

    def show_handles(self, handles: dict[int, np.ndarray]) -> None:
        raise NotImplementedError

    def set_pickable(self, points) -> None:
        raise NotImplementedError

    def show_weights(self, weights: dict[str, float]) -> None:
        raise NotImplementedError

    def show_options(self, options: dict) -> None:
        raise NotImplementedError

    def show_terms(self, terms: Sequence[str]) -> None:
        """Show the sliders of these λ terms only."""
        raise NotImplementedError

    def show_stage(self, message: str) -> None:
        raise NotImplementedError

    def show_progress(
        self, iteration: int, iterations: int, energies: dict[str, float], *, phase: str
    ):
        """One more iteration: ``phase`` is "weighted" or "constraints" (the plot marks it)."""
        raise NotImplementedError

    def clear_progress(self) -> None:
        raise NotImplementedError

    def show_history(
        self, history: Sequence[dict[str, float]], *, phase_start: int | None = None
    ) -> None:
        """The energies of a whole run; the constraint phase follows entry ``phase_start``."""
        raise NotImplementedError

    def show_report(self, report: dict | None) -> None:
        raise NotImplementedError

    def show_outdated(self, reason: str | None) -> None:
        """Mark the mesh and its figures as made from other inputs than the current ones
        (``reason`` says which changed), or as current (None)."""
        raise NotImplementedError

    def set_running(self, running: bool) -> None:
        raise NotImplementedError
