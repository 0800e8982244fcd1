"""Quad meshes with two families of polylines (paper Section 2.1.1).

A :class:`QuadMesh` holds vertices ``(n, 3) float64`` and faces ``(m, 4) int64`` and derives
from them what the optimiser needs: the unique edges, the boundary, and the two families of
discrete parameter lines.  A polyline runs *straight through* a regular vertex (interior
valence 4, or boundary valence 3 along the boundary) and ends at the boundary, at a corner, or
at a combinatorial singularity, so meshes with singular vertices are handled: their polylines
end at the singularity and the fairness term uses the Laplacian there (Eq. 13).

A mesh trimmed to a design's boundary (:mod:`solver.pq.trim`) also holds *polygons*: the
planar faces that a boundary cuts out of quads (triangles, pentagons, ...).  They take part in
the topology (edges, boundary) and in face planarity, but ``faces`` keeps the quads only, and
such a mesh is given its polyline families (the clipped grid lines) rather than tracing them.

When a mesh comes from a grid (:meth:`QuadMesh.from_grid`) it also knows the grid index
``(i, j)`` of every vertex; family ``"U"`` holds the lines ``j = const`` (running along ``i``,
lying in the planes ``U_j`` of the paper) and family ``"V"`` the lines ``i = const``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.core.errors import InputError

__all__ = ["Polyline", "PolylineFamily", "QuadMesh"]


@dataclass(frozen=True, eq=False)
class Polyline:
    """An ordered run of vertex indices along one discrete parameter line.

    ``index`` is the grid line index (``j`` for family U, ``i`` for family V) when the mesh
    has grid indices, otherwise the polyline's position in its family.
    """

    vertices: np.ndarray
    closed: bool = False
    index: int = 0

    def __len__(self) -> int:
        return int(self.vertices.shape[0])


@dataclass(frozen=True, eq=False)
class PolylineFamily:
    name: str
    polylines: tuple[Polyline, ...]

    def __len__(self) -> int:
        return len(self.polylines)


def _as_vertices(vertices) -> np.ndarray:
    v = np.array(vertices, dtype=np.float64, copy=True)
    if v.ndim != 2 or v.shape[1] != 3:
        raise InputError(f"vertices must have shape (n, 3), got {v.shape}")
    if v.shape[0] == 0:
        raise InputError("the mesh has no vertices")
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise InputError(
            f"{int(bad.sum())} vertices have non-finite coordinates (first: vertex {int(np.flatnonzero(bad)[0])})"
        )
    return v


def _as_polygons(polygons, n: int) -> tuple[np.ndarray, ...]:
    if polygons is None:
        return ()
    out = []
    for k, poly in enumerate(polygons):
        p = np.asarray(poly)
        if p.ndim != 1 or p.size < 3 or not np.issubdtype(p.dtype, np.integer):
            raise InputError(f"polygon {k} must be a list of at least 3 vertex indices")
        p = p.astype(np.int64)
        if p.min() < 0 or p.max() >= n:
            raise InputError(f"polygon {k}: vertex indices must lie in [0, {n - 1}]")
        if np.unique(p).size != p.size:
            raise InputError(f"polygon {k} repeats a vertex")
        out.append(p)
    return tuple(out)


def _checked_families(families, n: int) -> tuple[PolylineFamily, PolylineFamily]:
    fams = tuple(families)
    if len(fams) != 2 or [f.name for f in fams] != ["U", "V"]:
        raise InputError("a mesh's polyline families are U and V, in that order")
    for fam in fams:
        for pl in fam.polylines:
            v = np.asarray(pl.vertices)
            if v.size and (v.min() < 0 or v.max() >= n):
                raise InputError(
                    f"a polyline of family {fam.name} names a vertex outside [0, {n - 1}]"
                )
    return fams[0], fams[1]


class QuadMesh:
    """A quad mesh with boundary, edges and its two polyline families.

    Parameters
    ----------
    vertices : (n, 3) array_like of float
    faces : (m, 4) array_like of int
        Counter-clockwise quads.  Anything that is not a quad is refused.
    grid_ij : (n, 2) array_like of int, optional
        Grid indices of the vertices, when the mesh has grid combinatorics.
    polygons : sequence of 1-D array_like of int, optional
        Counter-clockwise faces that are not quads (three or five and more vertices).
    families : (PolylineFamily, PolylineFamily), optional
        The U and V polylines, given instead of traced (a trimmed mesh's clipped grid lines).
    """

    def __init__(self, vertices, faces, *, grid_ij=None, polygons=None, families=None):
        self.vertices = _as_vertices(vertices)
        self.polygons = _as_polygons(polygons, self.vertices.shape[0])
        f = np.asarray(faces)
        if f.size == 0 and self.polygons:
            f = np.zeros((0, 4), np.int64)
        if f.ndim != 2 or (f.shape[0] == 0 and not self.polygons):
            raise InputError("the mesh has no faces")
        if f.shape[1] != 4:
            raise InputError(f"faces must be quads (4 vertices each), got {f.shape[1]} per face")
        if not np.issubdtype(f.dtype, np.integer):
            if not np.all(np.equal(np.mod(f, 1), 0)):
                raise InputError("face indices must be integers")
        f = f.astype(np.int64)
        n = self.vertices.shape[0]
        if f.size and (f.min() < 0 or f.max() >= n):
            raise InputError(f"face indices must lie in [0, {n - 1}], found {f.min()}..{f.max()}")
        dup = (
            (f[:, 0] == f[:, 1])
            | (f[:, 0] == f[:, 2])
            | (f[:, 0] == f[:, 3])
            | (f[:, 1] == f[:, 2])
            | (f[:, 1] == f[:, 3])
            | (f[:, 2] == f[:, 3])
        )
        if dup.any():
            raise InputError(
                f"face {int(np.flatnonzero(dup)[0])} repeats a vertex (a degenerate quad)"
            )
        self.faces = f
        self.grid_ij = None if grid_ij is None else np.asarray(grid_ij, dtype=np.int64).copy()
        if self.grid_ij is not None and self.grid_ij.shape != (n, 2):
            raise InputError(f"grid_ij must have shape ({n}, 2)")
        self._build_topology(families)
        lengths = self.edge_lengths()
        zero = lengths <= 1e-12 * max(1.0, float(np.abs(self.vertices).max()))
        if zero.any():
            a, b = self.edges[np.flatnonzero(zero)[0]]
            raise InputError(
                f"{int(zero.sum())} zero-length edges (first between vertices {a} and {b})"
            )

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_grid(cls, points, mask=None) -> "QuadMesh":
        """Build a mesh from grid points ``(ni, nj, 3)``; ``mask`` marks the points that exist.

        A face ``(i, j)–(i+1, j)–(i+1, j+1)–(i, j+1)`` exists when its four corners do; points
        that belong to no face are dropped.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 3 or pts.shape[2] != 3 or pts.shape[0] < 2 or pts.shape[1] < 2:
            raise InputError(
                f"grid points must have shape (ni, nj, 3) with ni, nj >= 2, got {pts.shape}"
            )
        ni, nj = pts.shape[:2]
        m = np.ones((ni, nj), bool) if mask is None else np.asarray(mask, bool)
        if m.shape != (ni, nj):
            raise InputError("mask must have the grid's shape")
        fm = m[:-1, :-1] & m[1:, :-1] & m[1:, 1:] & m[:-1, 1:]
        if not fm.any():
            raise InputError("the grid has no complete face")
        used = np.zeros((ni, nj), bool)
        used[:-1, :-1] |= fm
        used[1:, :-1] |= fm
        used[1:, 1:] |= fm
        used[:-1, 1:] |= fm
        index = -np.ones((ni, nj), np.int64)
        index[used] = np.arange(int(used.sum()))
        ii, jj = np.nonzero(fm)
        faces = np.stack(
            [index[ii, jj], index[ii + 1, jj], index[ii + 1, jj + 1], index[ii, jj + 1]], axis=1
        )
        gi, gj = np.nonzero(used)
        return cls(pts[used], faces, grid_ij=np.stack([gi, gj], axis=1))

    # ------------------------------------------------------------------ topology
    def _build_topology(self, families=None) -> None:
        f = self.faces
        m = f.shape[0]
        n = self.vertices.shape[0]
        he_from, he_to, he_face = self.half_edges()
        lo = np.minimum(he_from, he_to)
        hi = np.maximum(he_from, he_to)
        key = lo * n + hi
        ukey, he_edge, counts = np.unique(key, return_inverse=True, return_counts=True)
        if (counts > 2).any():
            e = int(np.flatnonzero(counts > 2)[0])
            raise InputError(
                f"non-manifold edge between vertices {int(ukey[e] // n)} and {int(ukey[e] % n)} "
                f"(shared by {int(counts[e])} faces)"
            )
        # orientation consistency: an interior edge must be traversed once in each direction
        fwd = np.bincount(he_edge, weights=(he_from < he_to).astype(float), minlength=ukey.size)
        inconsistent = (counts == 2) & (fwd != 1)
        if inconsistent.any():
            e = int(np.flatnonzero(inconsistent)[0])
            raise InputError(
                f"faces are not consistently oriented across the edge {int(ukey[e] // n)}-{int(ukey[e] % n)}"
            )
        self.edges = np.stack([ukey // n, ukey % n], axis=1).astype(np.int64)
        self.face_edges = he_edge[: 4 * m].reshape(m, 4).astype(np.int64)
        self.edge_face_count = counts.astype(np.int64)
        self.boundary_edge_mask = counts == 1
        self.boundary_vertex_mask = np.zeros(n, bool)
        self.boundary_vertex_mask[self.edges[self.boundary_edge_mask].ravel()] = True
        self.valence = np.bincount(self.edges.ravel(), minlength=n)
        isolated = self.valence == 0
        if isolated.any():
            raise InputError(
                f"{int(isolated.sum())} vertices belong to no face (first: {int(np.flatnonzero(isolated)[0])})"
            )
        self.regular_mask = np.where(
            self.boundary_vertex_mask, self.valence == 3, self.valence == 4
        )
        # faces of each edge (-1 when boundary); polygon p is face m + p here
        order = np.argsort(he_edge, kind="stable")
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        ef = -np.ones((ukey.size, 2), np.int64)
        ef[:, 0] = he_face[order[starts]]
        two = counts == 2
        ef[two, 1] = he_face[order[starts[two] + 1]]
        self.edge_faces = ef
        if families is not None:
            self.families = _checked_families(families, n)
        elif self.polygons:
            raise InputError("a mesh with polygons must be given its polyline families")
        else:
            self.families = self._trace_families()

    def half_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(from, to, face) of every half-edge: the quads' (face-major) then the polygons'
        (polygon ``p`` counted as face ``n_faces + p``)."""
        f = self.faces
        m = f.shape[0]
        he_from = [f.reshape(-1)]
        he_to = [np.roll(f, -1, axis=1).reshape(-1)]
        he_face = [np.repeat(np.arange(m, dtype=np.int64), 4)]
        for p, poly in enumerate(self.polygons):
            he_from.append(poly)
            he_to.append(np.roll(poly, -1))
            he_face.append(np.full(poly.size, m + p, np.int64))
        return np.concatenate(he_from), np.concatenate(he_to), np.concatenate(he_face)

    def _trace_families(self) -> tuple[PolylineFamily, PolylineFamily]:
        if self.grid_ij is not None:
            traced = self._trace_grid_families()
            if traced is not None:
                return traced
        return self._walk_families()

    def _trace_grid_families(self) -> tuple[PolylineFamily, PolylineFamily] | None:
        """The families of a grid mesh, vectorised: the U lines are the runs of edges along i
        at one j, the V lines along j at one i (what :meth:`_walk_families` traces, in the
        same direction and order); None when the grid indices are not those of a grid (a
        repeated index, an edge that is no unit step), for the walk to trace."""
        grid = self.grid_ij
        if grid is None:
            return None
        edges = self.edges
        n = self.vertices.shape[0]
        gmin = grid.min(axis=0)
        span = grid.max(axis=0) - gmin + 1
        flat = (grid[:, 0] - gmin[0]) * span[1] + (grid[:, 1] - gmin[1])
        if int(span[0]) * int(span[1]) <= 4 * n:  # a dense grid: count the indices
            repeated = np.bincount(flat, minlength=int(span[0] * span[1])).max() > 1
        else:
            ordered = np.sort(flat)
            repeated = bool((ordered[1:] == ordered[:-1]).any())
        if repeated:
            return None
        d = grid[edges[:, 1]] - grid[edges[:, 0]]
        if not (np.abs(d).sum(axis=1) == 1).all():
            return None
        out = []
        for k, name in enumerate(("U", "V")):
            along, across = (0, 1) if k == 0 else (1, 0)
            ids = np.flatnonzero(d[:, across] == 0)  # edges of this family
            a, b = edges[ids, 0], edges[ids, 1]
            flip = grid[a, along] > grid[b, along]
            lo = np.where(flip, b, a)  # the end at the smaller grid index along the line
            hi = np.where(flip, a, b)
            line, pos = grid[lo, across], grid[lo, along]
            order = np.lexsort((pos, line))
            ids, lo, hi, line, pos = ids[order], lo[order], hi[order], line[order], pos[order]
            starts = np.ones(ids.size, bool)
            starts[1:] = (line[1:] != line[:-1]) | (pos[1:] != pos[:-1] + 1)
            first = np.flatnonzero(starts)
            last = np.append(first[1:], ids.size) - 1
            # the walk starts at the end edge met first (the smaller edge id), from its end
            # vertex; a one-edge line from the edge's smaller vertex
            backward = ids[last] < ids[first]
            single = first == last
            backward[single] = lo[first[single]] > hi[first[single]]
            polys = []
            for r in range(first.size):
                f0, f1 = int(first[r]), int(last[r])
                verts = np.concatenate([[lo[f0]], hi[f0 : f1 + 1]]).astype(np.int64)
                if backward[r]:
                    verts = verts[::-1].copy()
                polys.append(Polyline(verts, False, int(line[f0])))
            polys.sort(key=lambda p: (p.index, int(grid[p.vertices[0], along])))
            out.append(PolylineFamily(name, tuple(polys)))
        return out[0], out[1]

    def _walk_families(self) -> tuple[PolylineFamily, PolylineFamily]:
        edges = self.edges
        ne = edges.shape[0]
        # vertex -> incident edges (CSR)
        ends = edges.ravel()
        eid = np.repeat(np.arange(ne), 2)
        order = np.argsort(ends, kind="stable")
        vstart = np.concatenate([[0], np.cumsum(self.valence)])
        v_edges = eid[order]
        face_sets = [set(r[r >= 0].tolist()) for r in self.edge_faces]

        def continuation(e: int, v: int) -> int:
            """The edge that continues edge ``e`` straight through vertex ``v``, or -1."""
            if self.grid_ij is not None:
                # grid meshes: continue in the same grid direction, also through the concave
                # corners of a trimmed boundary
                a, b = edges[e]
                u = int(b if a == v else a)
                step = self.grid_ij[v] - self.grid_ij[u]
                want = self.grid_ij[v] + step
                for o in v_edges[vstart[v] : vstart[v + 1]]:
                    w = int(edges[o, 1] if edges[o, 0] == v else edges[o, 0])
                    if (self.grid_ij[w] == want).all():
                        return int(o)
                return -1
            if not self.regular_mask[v]:
                return -1
            cands = [
                o
                for o in v_edges[vstart[v] : vstart[v + 1]]
                if o != e and not (face_sets[o] & face_sets[e])
            ]
            return int(cands[0]) if len(cands) == 1 else -1

        visited = np.zeros(ne, bool)
        lines: list[tuple[list[int], list[int], bool]] = []  # (vertices, edges, closed)

        def walk(e0: int, v_start: int) -> tuple[list[int], list[int], bool]:
            verts = [v_start]
            es: list[int] = []
            e, v = e0, v_start
            while True:
                visited[e] = True
                es.append(e)
                a, b = edges[e]
                w = int(b if a == v else a)
                verts.append(w)
                nxt = continuation(e, w)
                if nxt < 0:
                    return verts, es, False
                if visited[nxt]:
                    return verts[:-1] if w == v_start else verts, es, w == v_start
                e, v = nxt, w

        # open polylines start at an edge end with no continuation
        for e in range(ne):
            if visited[e]:
                continue
            for v in edges[e]:
                if continuation(e, int(v)) < 0:
                    lines.append(walk(e, int(v)))
                    break
        for e in range(ne):  # what is left forms closed loops
            if not visited[e]:
                lines.append(walk(e, int(edges[e, 0])))

        labels = self._edge_family_labels()
        fam: list[list[tuple[list[int], bool]]] = [[], []]
        for verts, es, closed in lines:
            lab = int(np.round(np.mean(labels[es])))
            fam[lab].append((verts, closed))
        out = []
        for k, name in enumerate(("U", "V")):
            polys = []
            for pos, (verts, closed) in enumerate(fam[k]):
                arr = np.asarray(verts, np.int64)
                idx = pos
                if self.grid_ij is not None:
                    const = self.grid_ij[arr, 1 if k == 0 else 0]
                    idx = int(const[0])
                polys.append(Polyline(arr, closed, idx))
            grid = self.grid_ij
            if grid is not None:
                polys.sort(key=lambda p: (p.index, int(grid[p.vertices[0], 0 if k == 0 else 1])))
            out.append(PolylineFamily(name, tuple(polys)))
        return out[0], out[1]

    def _edge_family_labels(self) -> np.ndarray:
        """0 for edges of family U, 1 for family V (majority vote around singularities)."""
        ne = self.edges.shape[0]
        if self.grid_ij is not None:
            d = self.grid_ij[self.edges[:, 1]] - self.grid_ij[self.edges[:, 0]]
            return (d[:, 0] == 0).astype(np.int64)  # i constant -> a V-line edge
        m = self.faces.shape[0]
        shift = -np.ones(m, np.int64)
        label = -np.ones(ne, np.int64)
        for seed in range(m):
            if shift[seed] >= 0:
                continue
            shift[seed] = 0
            stack = [seed]
            while stack:
                fi = stack.pop()
                for k in range(4):
                    e = self.face_edges[fi, k]
                    lab = (k + shift[fi]) % 2
                    if label[e] < 0:
                        label[e] = lab
                    for g in self.edge_faces[e]:
                        if g >= 0 and shift[g] < 0:
                            kk = int(np.flatnonzero(self.face_edges[g] == e)[0])
                            shift[g] = (label[e] - kk) % 2
                            stack.append(int(g))
        return label

    # ------------------------------------------------------------------ geometry
    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        """The number of quads (the polygons are :attr:`n_polygons`)."""
        return int(self.faces.shape[0])

    @property
    def n_polygons(self) -> int:
        return len(self.polygons)

    def face_lists(self) -> list[list[int]]:
        """Every face as a list of vertex indices: the quads, then the polygons."""
        return self.faces.tolist() + [p.tolist() for p in self.polygons]

    def polygon_corners(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The polygons' corners in order, flattened: (vertex, previous vertex, next vertex,
        polygon) of each (computed once; a mesh from :meth:`with_vertices` shares it)."""
        cached = self.__dict__.get("_polygon_corners")
        if cached is None:
            sizes = np.array([p.size for p in self.polygons], np.int64)
            if sizes.size:
                flat = np.concatenate(self.polygons)
                pid = np.repeat(np.arange(sizes.size), sizes)
                start = np.repeat(np.cumsum(sizes) - sizes, sizes)
                k = np.arange(flat.size) - start
                nxt = flat[start + (k + 1) % sizes[pid]]
                prv = flat[start + (k - 1) % sizes[pid]]
            else:
                flat = prv = nxt = pid = np.zeros(0, np.int64)
            cached = (flat, prv, nxt, pid)
            self.__dict__["_polygon_corners"] = cached
        return cached

    def polygon_vector_areas(self, vertices: np.ndarray | None = None) -> np.ndarray:
        """Twice the vector area of each polygon, ``Σ p_k × p_{k+1}``, ``(n_polygons, 3)``."""
        v = self.vertices if vertices is None else vertices
        flat, _, nxt, pid = self.polygon_corners()
        c = np.cross(v[flat], v[nxt])
        n = self.n_polygons
        return np.stack([np.bincount(pid, weights=c[:, i], minlength=n) for i in range(3)], 1)

    def polygon_areas(self, vertices: np.ndarray | None = None) -> np.ndarray:
        """Area of each polygon: half the norm of its vector area (exact for planar ones)."""
        return 0.5 * np.linalg.norm(self.polygon_vector_areas(vertices), axis=1)

    def area(self, vertices: np.ndarray | None = None) -> float:
        """The total area of the quads and the polygons."""
        return float(self.face_areas(vertices).sum() + self.polygon_areas(vertices).sum())

    def edge_lengths(self, vertices: np.ndarray | None = None) -> np.ndarray:
        v = self.vertices if vertices is None else vertices
        return np.linalg.norm(v[self.edges[:, 1]] - v[self.edges[:, 0]], axis=1)

    def mean_edge_length(self, vertices: np.ndarray | None = None) -> float:
        return float(self.edge_lengths(vertices).mean())

    def with_vertices(self, vertices) -> "QuadMesh":
        """The same combinatorics with new vertex positions (topology is shared, not rebuilt)."""
        new = object.__new__(QuadMesh)
        new.__dict__.update(self.__dict__)
        new.vertices = _as_vertices(vertices)
        if new.vertices.shape != self.vertices.shape:
            raise InputError("new vertices must have the same shape as the old ones")
        return new

    def face_areas(self, vertices: np.ndarray | None = None) -> np.ndarray:
        """Area of each quad, as half the norm of the cross product of its diagonals."""
        v = self.vertices if vertices is None else vertices
        f = self.faces
        d1 = v[f[:, 2]] - v[f[:, 0]]
        d2 = v[f[:, 3]] - v[f[:, 1]]
        return 0.5 * np.linalg.norm(np.cross(d1, d2), axis=1)

    def vertex_areas(self, vertices: np.ndarray | None = None, *, plan: bool = False) -> np.ndarray:
        """Barycentric vertex areas: a quarter of each incident face's area.

        With ``plan=True`` the areas of the faces' top views (projection to z = 0) are used.
        """
        v = self.vertices if vertices is None else vertices
        if plan:
            v = v.copy()
            v[:, 2] = 0.0
        a = self.face_areas(v)
        out = np.bincount(
            self.faces.ravel(), weights=np.repeat(a / 4.0, 4), minlength=self.n_vertices
        )
        if self.polygons:
            flat, _, _, pid = self.polygon_corners()
            share = self.polygon_areas(v) / np.bincount(pid)
            out += np.bincount(flat, weights=share[pid], minlength=self.n_vertices)
        return out

    def triangulated(self) -> np.ndarray:
        """Faces split along the 0–2 diagonal, ``(2m, 3)``, then the polygons' fans."""
        f = self.faces
        parts = [f[:, [0, 1, 2]], f[:, [0, 2, 3]]]
        for poly in self.polygons:
            k = poly.size
            parts.append(np.stack([np.full(k - 2, poly[0]), poly[1:-1], poly[2:]], axis=1))
        return np.concatenate(parts, axis=0)

    def boundary_loops(self) -> list[np.ndarray]:
        """Boundary vertex loops, each in order."""
        be = self.edges[self.boundary_edge_mask]
        # orient boundary edges as they appear in their face
        nxt: dict[int, int] = {}
        he_from, he_to, _ = self.half_edges()
        bset = {(int(a), int(b)) for a, b in be}
        for a, b in zip(he_from.tolist(), he_to.tolist(), strict=True):
            if (min(a, b), max(a, b)) in bset:
                nxt[a] = b
        loops = []
        seen: set[int] = set()
        for s in list(nxt):
            if s in seen:
                continue
            loop = [s]
            seen.add(s)
            c = nxt[s]
            while c != s and c not in seen:
                loop.append(c)
                seen.add(c)
                c = nxt.get(c, s)
            loops.append(np.asarray(loop, np.int64))
        return loops
