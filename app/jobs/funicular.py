"""The window's funicular job (paper Section 3): P+F and P+PQ+F in a child process.

:class:`FunicularJob` holds what a run needs as plain arrays (it pickles into the solver's
child process) and, called, runs :func:`solver.funicular.pipeline.iter_pf_remesh`, then the
reciprocal force diagram and the Airy stress surface of the result (Sec. 3.2.1); it returns a
:class:`FunicularOutcome`.  :func:`form_find_design` form-finds the designs the mode offers
(Sec. 3.1, Fig. 9) and :func:`design_default_weights` gives the λ the pipeline takes for a
design and its supports.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.project.meshes import mesh_arrays, quad_mesh
from app.project.state import TRIM_ARRAYS, MeshArrays, TrimArrays

__all__ = [
    "REFERENCE_LOAD",
    "FunicularJob",
    "FunicularOutcome",
    "OUTCOME_ARRAYS",
    "design_default_weights",
    "form_find_design",
]

# the cable net (Sec. 3.1, Fig. 9): its prestress (the force density of its cables, the boundary
# cables 4 times it) is fixed by the design — the one that sags it by the *rise* under
# REFERENCE_LOAD — and the load slider loads that prestressed net, which is form-found again:
# the sag grows in proportion to the load (z ∝ q / w).
REFERENCE_LOAD = 1.0


@dataclass(frozen=True, kw_only=True, eq=False)
class FunicularJob:
    """What a funicular run needs, as plain arrays (it pickles into the child process)."""

    vertices: np.ndarray
    faces: np.ndarray  # triangles of the design surface
    supports: np.ndarray
    area_load: float
    forces: np.ndarray | None = None  # per edge of the design, when known (form-found)
    loads: np.ndarray | None = None  # per vertex, with the forces
    pq: bool = False
    pp: bool = False  # PP+F: both families planar (Table 3)
    n_planes: int = 8
    iterations: int = 10
    airy_iterations: int = 6
    # the λ the designer set (any value, a default's included): they replace those terms of
    # the defaults of the route the pipeline takes
    weight_overrides: dict = field(default_factory=dict)

    def __call__(self) -> Generator[Any, None, FunicularOutcome]:
        return funicular_job(self)


@dataclass(frozen=True, eq=False)
class FunicularOutcome:
    """A P+F result for the window: the mesh, its forces, the force diagram and Φ.

    ``forces`` (E,) per ``edges`` (w > 0 compression, Section 3.1); ``airy`` (n, 3) is the
    Airy surface (x, y, Φ) on the mesh's faces; ``reciprocal_vertices`` / ``reciprocal_edges``
    the force diagram M̄* (vertex k = face k, the quads' then the polygons'); ``history`` the
    optimiser's energies; ``trim`` the polygons and polylines of a mesh cut to its walls (the
    project's :class:`~app.project.state.TrimArrays`; None for a mesh of quads, whose
    polylines are traced from them).
    """

    vertices: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    forces: np.ndarray
    supports: np.ndarray
    loads: np.ndarray
    airy: np.ndarray
    reciprocal_vertices: np.ndarray
    reciprocal_edges: np.ndarray
    report: dict
    history: tuple[dict, ...]
    trim: TrimArrays | None = None

    def face_lists(self) -> list[np.ndarray]:
        """Every face, the quads' then the polygons' (the order of the force diagram)."""
        polygons = self.trim.polygons() if self.trim is not None else []
        return [np.asarray(f, np.int64) for f in self.faces] + polygons

    def unbalanced(self, tol: float) -> tuple[np.ndarray, np.ndarray]:
        """The free vertices out of balance: ``(indices, residuals)``, the worst first, where
        ‖Σ_j w_ij (v_i − v_j) − (0, 0, p_i)‖ (Eq. 3) exceeds ``tol`` times the mean load of
        the free vertices (the report's ``equilibrium_max_over_mean_load`` measure)."""
        from solver.core.equilibrium import equilibrium_residual

        v = np.asarray(self.vertices, np.float64)
        loads = np.asarray(self.loads, np.float64).reshape(-1)
        free = np.ones(v.shape[0], bool)
        free[np.asarray(self.supports, np.int64)] = False
        if not free.any():
            return np.zeros(0, np.int64), np.zeros(0)
        res = equilibrium_residual(v, self.edges, self.forces, self.supports, loads)
        mean_load = float(np.abs(loads[free]).mean())
        rel = np.linalg.norm(res, axis=1) / (mean_load if mean_load > 0 else 1.0)
        rel[~free] = 0.0
        bad = np.flatnonzero(rel > tol)
        bad = bad[np.argsort(-rel[bad], kind="stable")]
        return bad, rel[bad]

    def quad_mesh(self):
        """The result as a :class:`~solver.core.mesh.QuadMesh` (its polylines kept)."""
        return quad_mesh(MeshArrays(self.vertices, self.faces, trim=self.trim))

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays a mode state's "outcome" holds (:data:`OUTCOME_ARRAYS`, and the trim's
        :data:`~app.project.state.TRIM_ARRAYS` for a mesh cut to its walls)."""
        out = {name: getattr(self, name) for name in OUTCOME_ARRAYS}
        if self.trim is not None:
            out.update({name: getattr(self.trim, name) for name in TRIM_ARRAYS})
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping, *, report: dict, history) -> FunicularOutcome:
        """The outcome of :meth:`arrays` (a state saved before meshes were cut to their walls
        has no trim)."""
        trim = (
            TrimArrays(**{name: arrays[name] for name in TRIM_ARRAYS})
            if TRIM_ARRAYS[0] in arrays
            else None
        )
        return cls(
            **{name: arrays[name] for name in OUTCOME_ARRAYS},
            report=report,
            history=tuple(history),
            trim=trim,
        )


def funicular_job(job: FunicularJob) -> Generator[Any, None, FunicularOutcome]:
    """Run P+F (or P+PQ+F) remeshing and derive the force diagram and the Airy surface.

    Yields the :class:`~solver.core.stages.Stage` and :class:`~solver.core.problem.Progress`
    items of :func:`solver.funicular.pipeline.iter_pf_remesh` (Section 3.2.3).
    """
    from solver.core.stages import Stage
    from solver.core.surface import TriangleSurface
    from solver.funicular.airy import airy_from_forces
    from solver.funicular.pipeline import FunicularOptions, iter_pf_remesh
    from solver.funicular.reciprocal import reciprocal_diagram
    from solver.pq.pipeline import PlaneSpec

    design = TriangleSurface(
        np.asarray(job.vertices, np.float64), np.asarray(job.faces, np.int64), name="design"
    )
    options = FunicularOptions(
        area_load=float(job.area_load),
        planes=PlaneSpec(auto=int(job.n_planes)),
        pq=bool(job.pq),
        pp=bool(job.pp),
        iterations=int(job.iterations),
        airy_iterations=int(job.airy_iterations),
        weight_overrides={k: float(v) for k, v in job.weight_overrides.items()} or None,
    )
    res = yield from iter_pf_remesh(
        design, job.forces, np.asarray(job.supports, np.int64), options, loads=job.loads
    )
    yield Stage("diagrams", "Reciprocal force diagram and Airy stress surface")
    mesh = res.mesh
    faces = mesh.face_lists() if mesh.n_polygons else mesh.faces
    airy = airy_from_forces(mesh.vertices, faces, mesh.edges, res.forces)
    rec = reciprocal_diagram(mesh.vertices, faces, res.forces, edges=mesh.edges, mode="plan")
    return FunicularOutcome(
        vertices=mesh.vertices.copy(),
        faces=mesh.faces.copy(),
        edges=mesh.edges.copy(),
        forces=np.asarray(res.forces, np.float64).copy(),
        supports=np.asarray(res.supports, np.int64).copy(),
        loads=np.asarray(res.loads, np.float64).copy(),
        airy=np.asarray(airy.surface(mesh.vertices), np.float64),
        reciprocal_vertices=np.asarray(rec.vertices, np.float64),
        reciprocal_edges=np.asarray(rec.edges, np.int64),
        report=dict(res.report),
        history=tuple(dict(h) for h in res.optimized.history),
        # cut to the walls: the polygons and the polylines are kept (quads: None)
        trim=mesh_arrays(mesh).trim,
    )


def design_default_weights(design, supports, *, pq: bool):
    """The λ the P+F pipeline takes by default for this design and supports
    (:func:`solver.funicular.weights.default_weights`): free edges (four corner supports) and a
    supported four-sided boundary get the weights of their boundary-conforming grids."""
    from solver.funicular.routes import corner_patch_sides, supported_patch_sides
    from solver.funicular.weights import default_weights

    supports = np.asarray(supports, np.int64)
    free_edges = supports.size == 4 and corner_patch_sides(design, supports) is not None
    supported = not free_edges and supported_patch_sides(design, supports, 0.0) is not None
    return default_weights(pq=pq, conforming=free_edges, supported=supported)


def form_find_design(
    kind: str, *, nx: int, ny: int, lx: float, ly: float, rise: float, area_load: float = 1.0
):
    """A funicular design by the force density method (Section 3, :mod:`solver.funicular.formfind`).

    Returns ``(vertices (n, 3), triangles (t, 3), supports (k,), forces, loads)``: the force
    densities per edge of the triangulated design (``TriangleSurface(vertices,
    triangles).edges``; the diagonals carry none) and the vertex loads it balances (Eq. 3).
    Both scale linearly with the load.
    """
    from solver.core.surface import TriangleSurface
    from solver.funicular.forces import edge_lookup
    from solver.funicular.formfind import cable_net, shell_on_corners, vault_on_rectangle

    if kind == "vault":
        model = vault_on_rectangle(nx, ny, lx, ly, area_load=area_load, rise=rise)
    elif kind == "corners":
        model = shell_on_corners(nx, ny, lx, ly, area_load=area_load, rise=rise)
    elif kind == "cable":
        # the prestress that sags the net by ``rise`` under REFERENCE_LOAD (z ∝ q / w, Eq. 3)
        probe = cable_net(
            nx,
            ny,
            lx,
            ly,
            supports="corners",
            w=-1.0,
            area_load=REFERENCE_LOAD,
            support_height=_level_corners,
        )
        prestress = -float(np.abs(probe.mesh.vertices[:, 2]).max()) / rise
        # four corners at one height: the prestress is fixed and the load sags the net (and
        # its free boundary cables, in planes tilted outwards); a saddle's twisted boundary
        # cables have planes that cut through the net, which the boundary-conforming remesh
        # cannot follow
        model = cable_net(
            nx,
            ny,
            lx,
            ly,
            supports="corners",
            w=prestress,
            area_load=area_load,
            support_height=_level_corners,
        )
    else:
        raise ValueError(f"unknown design kind {kind!r}")
    mesh = model.mesh
    tri = mesh.triangulated()
    edges = TriangleSurface(mesh.vertices, tri, name=kind).edges
    w = np.zeros(edges.shape[0])
    idx = edge_lookup(edges, mesh.edges[:, 0], mesh.edges[:, 1], mesh.n_vertices)
    w[idx] = model.w
    loads = np.asarray(model.loads, np.float64).copy()
    return mesh.vertices.copy(), tri, np.asarray(model.supports, np.int64), w, loads


def _level_corners(x, y):
    return np.zeros_like(np.asarray(x, np.float64))


# the arrays of a FunicularOutcome (a mode state's "outcome" holds them by these names)
OUTCOME_ARRAYS = (
    "vertices",
    "faces",
    "edges",
    "forces",
    "supports",
    "loads",
    "airy",
    "reciprocal_vertices",
    "reciprocal_edges",
)
