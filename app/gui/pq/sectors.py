"""The P+PQ mode's meshes in sectors around a singular vertex (paper Sec. 2.2.2, Fig. 8).

:class:`PQSectors` is the part of :class:`~app.gui.pq.controller.PQController` that keeps a
mesh's sector layout (``options["sectors"]``, :mod:`app.project.sectors`) and the singular
vertex the designer placed (``options["singularity"]``): the planar pieces of the mesh, the
sphere to drag with the rays and each sector's planes on the quality map, and the move of the
vertex as one undoable step.
"""

from __future__ import annotations

import numpy as np

from app.project.sectors import layout_of_record
from solver.core.errors import InputError
from solver.core.planes import vertical_d_theta
from solver.pq.chain import chain_rays
from solver.pq.chain_search import long_axis_pair
from solver.pq.sectors import design_point, ray_polylines

__all__ = ["WINDOW_WORDS", "PQSectors", "window_words"]

# the command's options named in the solver's messages, and what the window offers instead
WINDOW_WORDS = {
    "give one (--singularity X Y)": "place it: choose 'Sectors around a singular vertex' beside "
    "Automatic planes and drag the orange sphere",
    "give the singularity (--singularity X Y) or the number of sectors (--sectors N)": "drag "
    "the orange sphere to place the singular vertex, or choose the number of sectors",
    "give them (--singularity X Y, twice)": "drag the two orange spheres to place them",
}


def window_words(message: str) -> str:
    """A solver message with the command's options replaced by the window's controls."""
    for cli, window in WINDOW_WORDS.items():
        message = message.replace(cli, window)
    return message


def _points(value) -> np.ndarray:
    """The designer's singular vertices: ``[x, y]`` or a list of such, as ``(k, 2)``."""
    return np.asarray(value, np.float64).reshape(-1, 2)


class PQSectors:
    """Sector layouts of the P+PQ controller: see the module docstring."""

    def _sectors_of_state(self):
        """The project's sector layout, its stride and pieces (None without one)."""
        record = self.state.options.get("sectors")
        if record is None:
            return None
        try:
            return layout_of_record(record)
        except InputError:
            return None

    def _drop_sectors(self) -> None:
        """A grid of one family replaces a grid in sectors: the layout goes with it."""
        if "sectors" in self.state.options:
            self.state.options = {k: v for k, v in self.state.options.items() if k != "sectors"}
            self._show_sectors()

    def _show_sectors(self) -> None:
        """The singular vertex, a sphere to drag, where the mesh is made in sectors, where
        the designer placed it or where sectors are asked for; with a mesh in sectors also
        its rays on the design and each sector's planes on the quality map (a column of
        points at its direction)."""
        o = self.state.options
        sectors = self._sectors_of_state()
        placed = o.get("singularity")
        asked = o.get("sector_layout", "auto") != "auto"
        if (
            self.surface is None
            or self._faces() != "planar"
            or (sectors is None and placed is None and not asked)
        ):
            self.view.clear_sectors()
            return
        rays: list[np.ndarray] = []
        d = theta = group = np.zeros(0)
        describe = "sectors around a singular vertex: drag it to place it"
        xy = None
        if sectors is not None:
            layout, stride, _ = sectors
            chain = layout.kind == "chain"
            rays = (
                chain_rays(self.surface, layout) if chain else ray_polylines(self.surface, layout)
            )
            describe = layout.describe()
            xy = layout.centres if chain else layout.centre[None]
            planes = self._job_planes_for_state()
            if planes:
                normals = np.array([pc.normal for pc in planes], np.float64)
                offsets = np.array([pc.offset for pc in planes], np.float64)
                d, theta = vertical_d_theta(normals, offsets, self.surface.centroid)
                group = (
                    np.zeros(len(planes), np.int64)  # a pencil: one family through the axis
                    if layout.kind == "pencil"
                    else np.array([layout.sector_of_piece(pc.index, stride) for pc in planes])
                )
        if placed is not None:
            xy = _points(placed)
        elif xy is None and o.get("sector_layout") == "chain":
            describe = "sectors around two singular vertices: drag them to place them"
            xy = self._chain_start()
        centres = (
            design_point(self.surface)[None]
            if xy is None
            else np.array([design_point(self.surface, p) for p in xy])
        )
        self.view.show_sectors(centres, rays, d=d, theta=theta, groups=group, describe=describe)

    def _chain_start(self) -> np.ndarray:
        """Two points to start a chain from, before a run chose them: a quarter of the plan's
        long axis either side of its middle (those the command also tries)."""
        return long_axis_pair(self.surface)

    def _placed_centres(self) -> np.ndarray | None:
        """The singular vertices as the view shows them now: the designer's, or the layout's."""
        o = self.state.options
        if o.get("singularity") is not None:
            return _points(o["singularity"])
        sectors = self._sectors_of_state()
        if sectors is not None:
            lay = sectors[0]
            return lay.centres.copy() if lay.kind == "chain" else lay.centre[None].copy()
        if o.get("sector_layout") == "chain":
            return self._chain_start()
        return None

    def move_singularity(self, point, index: int = 0) -> bool:
        """Place singular vertex ``index`` of a mesh in sectors at ``point``'s plan position
        (the others stay), and remesh and solve around them (the sectors and their planes
        are chosen for them)."""
        p = np.asarray(point, dtype=np.float64).reshape(-1)
        if p.size < 2 or not np.isfinite(p[:2]).all():
            return False
        if not self._can_run():
            return False
        if self._faces() != "planar":
            self.view.show_error(
                "Sectors are for planar faces",
                "A mesh in sectors around a singular vertex is a P+PQ mesh: switch the faces "
                "to planar first.",
            )
            self._show_family()
            return False
        centre = [float(p[0]), float(p[1])]
        current = self._placed_centres()
        if current is not None and current.shape[0] >= 2 and 0 <= int(index) < current.shape[0]:
            # one of a chain's vertices moves; the others stay where they are
            points = [[float(x), float(y)] for x, y in current[:, :2]]
            points[int(index)] = centre
            value: list = points
        else:
            value = centre
        self.session.begin("Move the singular vertex")
        self._stop_for_edit()
        self.state.picks = []
        self.state.plane_family = None
        self.family = None
        self.state.options = {**self.state.options, "singularity": value}
        self._planes_changed()
        self.view.show_status(
            f"Singular vertex at ({centre[0]:.4g}, {centre[1]:.4g}): choosing sectors around "
            + ("the vertices" if value is not centre else "it")
        )
        if not self.run(auto=True, remesh=True, step="Move the singular vertex"):
            self.session.end()  # the edit stays, as one step
            return False
        return True
