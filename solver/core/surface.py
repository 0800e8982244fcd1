"""Reference surfaces: validated triangle meshes with cached geometry (paper Section 2.2).

The rationalisation of Section 2.2 starts from "a given surface (represented as a dense
triangle mesh)".  :class:`TriangleSurface` is that mesh, checked once on construction so that
everything downstream (jet fitting, the quality map, remeshing, the closest-point terms of the
optimiser) can rely on it: finite coordinates, at least one face, indices in range, no
degenerate or duplicate triangles, manifold edges and vertices, consistent orientation, and an
*open* surface (every connected component has a boundary; open disk-like patches are the main
case).  Vertices that belong to no face are **dropped** (not refused): loaders commonly leave
such points behind and they carry no geometry; :attr:`TriangleSurface.source_vertex_index`
maps the kept vertices to the caller's indices.

Geometry derived from the mesh (normals, areas, barycentres, edges, boundary loops, sparse
neighbourhoods) is computed lazily and cached; all arrays are read-only.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import igl
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from solver.core.errors import InputError

__all__ = ["TriangleSurface", "fan_triangulate", "fan_triangulate_flat", "triangle_barycentric"]

# A triangle whose area is below this fraction of its longest edge squared is degenerate
# (a needle with aspect ratio ~1e12 has no usable normal).
_DEGENERATE_RELATIVE_AREA = 1e-12


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------- triangulation
def triangle_barycentric(tri: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(k, 3) barycentric coordinates of ``points`` (k, d), projected into the triangles ``tri``
    (k, 3, d) (any dimension d; a degenerate triangle gives non-finite ones)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    v0, v1, v2 = b - a, c - a, points - a
    d00 = (v0 * v0).sum(1)
    d01 = (v0 * v1).sum(1)
    d11 = (v1 * v1).sum(1)
    d20 = (v2 * v0).sum(1)
    d21 = (v2 * v1).sum(1)
    den = d00 * d11 - d01 * d01
    with np.errstate(divide="ignore", invalid="ignore"):
        lv = (d11 * d20 - d01 * d21) / den
        lw = (d00 * d21 - d01 * d20) / den
    return np.stack([1.0 - lv - lw, lv, lw], axis=1)


def fan_triangulate_flat(connectivity, offsets) -> tuple[np.ndarray, np.ndarray]:
    """Fan-triangulate polygons given in flat (CSR) form, vectorised.

    Parameters
    ----------
    connectivity : (k,) array_like of int
        The vertex indices of all polygons, one after the other.
    offsets : (p + 1,) array_like of int
        Polygon ``i`` is ``connectivity[offsets[i]:offsets[i + 1]]``.

    Returns
    -------
    triangles : (t, 3) ndarray of int64
        Polygon ``(v0, v1, ..., vk)`` becomes ``(v0, v1, v2), (v0, v2, v3), ...``; the
        orientation of the polygon is kept.
    polygon_index : (t,) ndarray of int64
        The polygon each triangle comes from.

    Raises
    ------
    InputError
        When a polygon has fewer than three vertices.
    """
    conn = np.asarray(connectivity, dtype=np.int64).ravel()
    off = np.asarray(offsets, dtype=np.int64).ravel()
    if off.size < 1 or off[0] != 0 or off[-1] != conn.size or np.any(np.diff(off) < 0):
        raise InputError("polygon offsets must rise from 0 to the length of the connectivity")
    sizes = np.diff(off)
    short = sizes < 3
    if short.any():
        i = int(np.flatnonzero(short)[0])
        raise InputError(f"polygon {i} has {int(sizes[i])} vertices; a face needs at least 3")
    ntri = sizes - 2
    polygon_index = np.repeat(np.arange(sizes.size, dtype=np.int64), ntri)
    # position of each triangle inside its polygon: 0, 1, ..., size - 3
    first_tri = np.concatenate([[0], np.cumsum(ntri)[:-1]]).astype(np.int64)
    local = np.arange(polygon_index.size, dtype=np.int64) - first_tri[polygon_index]
    start = off[:-1][polygon_index]
    tris = np.stack([conn[start], conn[start + local + 1], conn[start + local + 2]], axis=1).astype(
        np.int64
    )
    return tris, polygon_index


def fan_triangulate(polygons) -> np.ndarray:
    """Fan-triangulate polygons (for loaders).

    Parameters
    ----------
    polygons : (p, k) array_like of int, or a sequence of sequences of int
        Each polygon lists its vertex indices in order; polygons may have different sizes.

    Returns
    -------
    (t, 3) ndarray of int64
        The triangles, ``(v0, v_i, v_{i+1})`` for each polygon, orientation kept.

    Raises
    ------
    InputError
        When a polygon has fewer than three vertices.
    """
    if isinstance(polygons, np.ndarray) and polygons.ndim == 2:
        p, k = polygons.shape
        conn = polygons.reshape(-1)
        offsets = np.arange(p + 1, dtype=np.int64) * k
    else:
        polys: Sequence = list(polygons)
        sizes = np.fromiter((len(q) for q in polys), dtype=np.int64, count=len(polys))
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        conn = (
            np.concatenate([np.asarray(q, dtype=np.int64).ravel() for q in polys])
            if polys
            else np.zeros(0, np.int64)
        )
    tris, _ = fan_triangulate_flat(conn, offsets)
    return tris


# ---------------------------------------------------------------------------- the surface
class TriangleSurface:
    """A validated, open, manifold, consistently oriented triangle mesh (paper Section 2.2).

    Parameters
    ----------
    vertices : (n, 3) array_like of float
        Coordinates (stored as float64).
    faces : (m, 3) array_like of int
        Triangles (stored as int64).  Their orientation defines the normals.
    name : str, keyword-only
        Used in messages.

    Raises
    ------
    InputError
        Naming the problem and the vertex, face or edge where it is: non-finite coordinates,
        no faces, indices out of range, repeated indices or zero area (degenerate triangles),
        duplicate faces, non-manifold edges (more than two faces), non-manifold vertices (two
        or more separate fans of faces), inconsistent orientation, or a closed component
        (a surface without boundary is refused: open disk-like patches are the main case).

    Notes
    -----
    Vertices that no face references are dropped; :attr:`source_vertex_index` maps the
    kept vertices to the indices of the input.  All arrays are read-only; derived geometry is
    cached on first use.
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str
    source_vertex_index: np.ndarray

    def __init__(self, vertices, faces, *, name: str = "surface"):
        self.name = str(name)
        where = f"{self.name}: "
        v = np.array(vertices, dtype=np.float64, copy=True)
        if v.ndim != 2 or v.shape[1] != 3:
            raise InputError(f"{where}vertices must have shape (n, 3), got {v.shape}")
        f_in = np.asarray(faces)
        if f_in.size == 0:
            raise InputError(f"{where}the surface has no faces")
        if f_in.ndim != 2 or f_in.shape[1] != 3:
            raise InputError(
                f"{where}faces must have shape (m, 3) (triangles), got {f_in.shape}; "
                "triangulate polygons with fan_triangulate"
            )
        if not np.issubdtype(f_in.dtype, np.integer):
            ok = np.isfinite(f_in) & (np.mod(f_in, 1) == 0)
            if not ok.all():
                face = int(np.flatnonzero(~ok.all(axis=1))[0])
                raise InputError(f"{where}face {face} has a non-integer vertex index")
        f = f_in.astype(np.int64)
        n = v.shape[0]
        out = (f < 0) | (f >= n)
        if out.any():
            face = int(np.flatnonzero(out.any(axis=1))[0])
            raise InputError(
                f"{where}face {face} refers to vertex {int(f[face][out[face]][0])}, "
                f"outside 0..{n - 1}"
            )
        # drop unreferenced vertices before the finiteness check: they carry no geometry
        used = np.zeros(n, bool)
        used[f.ravel()] = True
        keep = np.flatnonzero(used)
        bad = ~np.isfinite(v[keep]).all(axis=1)
        if bad.any():
            vi = int(keep[np.flatnonzero(bad)[0]])
            raise InputError(
                f"{where}{int(bad.sum())} vertices have non-finite coordinates (first: vertex {vi})"
            )
        remap = -np.ones(n, np.int64)
        remap[keep] = np.arange(keep.size)
        self.source_vertex_index = _readonly(keep.astype(np.int64))
        self.vertices = _readonly(np.ascontiguousarray(v[keep]))
        self.faces = _readonly(np.ascontiguousarray(remap[f]))
        self._validate()

    def __repr__(self) -> str:
        return (
            f"TriangleSurface(name={self.name!r}, vertices={self.n_vertices}, faces={self.n_faces})"
        )

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    def flipped(self) -> TriangleSurface:
        """The same surface with reversed orientation (normals flipped)."""
        return TriangleSurface(self.vertices, self.faces[:, ::-1], name=self.name)

    # ------------------------------------------------------------------ validation
    def _validate(self) -> None:
        where = f"{self.name}: "
        f = self.faces
        m = f.shape[0]
        n = self.vertices.shape[0]
        rep = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
        if rep.any():
            face = int(np.flatnonzero(rep)[0])
            raise InputError(
                f"{where}face {face} repeats a vertex {tuple(int(i) for i in f[face])} "
                "(a degenerate triangle)"
            )
        e1 = self.vertices[f[:, 1]] - self.vertices[f[:, 0]]
        e2 = self.vertices[f[:, 2]] - self.vertices[f[:, 0]]
        e3 = self.vertices[f[:, 2]] - self.vertices[f[:, 1]]
        double_area = np.linalg.norm(np.cross(e1, e2), axis=1)
        longest2 = np.max(
            np.stack([(e1 * e1).sum(1), (e2 * e2).sum(1), (e3 * e3).sum(1)], axis=1), axis=1
        )
        degenerate = double_area <= 2.0 * _DEGENERATE_RELATIVE_AREA * longest2
        if degenerate.any():
            face = int(np.flatnonzero(degenerate)[0])
            raise InputError(
                f"{where}{int(degenerate.sum())} triangles have zero area (first: face {face}, "
                f"vertices {tuple(int(i) for i in f[face])})"
            )
        # duplicate faces (same vertex set, either orientation)
        key = np.sort(f, axis=1)
        order = np.lexsort(key.T[::-1])  # stable: a run of equal rows in ascending face order
        sorted_key = key[order]
        same = (sorted_key[1:] == sorted_key[:-1]).all(axis=1)
        if same.any():
            runs = np.flatnonzero(same)
            i = runs[np.argmin(order[runs])]  # the lowest face that has a duplicate
            a, b = int(order[i]), int(order[i + 1])
            raise InputError(f"{where}faces {a} and {b} are duplicates (same three vertices)")
        del key, order, sorted_key, same

        # half-edges h = 3 * face + k run from corner k to corner k + 1
        he_from = f.reshape(-1)
        he_to = f[:, [1, 2, 0]].reshape(-1)
        lo = np.minimum(he_from, he_to)
        hi = np.maximum(he_from, he_to)
        ukey, he_edge, ecount = np.unique(lo * n + hi, return_inverse=True, return_counts=True)
        he_edge = he_edge.ravel()
        if (ecount > 2).any():
            e = int(np.flatnonzero(ecount > 2)[0])
            fs = np.flatnonzero(he_edge == e) // 3
            raise InputError(
                f"{where}non-manifold edge between vertices {int(ukey[e] // n)} and "
                f"{int(ukey[e] % n)}: shared by {int(ecount[e])} faces ({', '.join(map(str, fs))})"
            )
        fwd = np.bincount(
            he_edge, weights=(he_from < he_to).astype(np.float64), minlength=ukey.size
        )
        inconsistent = (ecount == 2) & (fwd != 1)
        if inconsistent.any():
            e = int(np.flatnonzero(inconsistent)[0])
            fs = np.flatnonzero(he_edge == e) // 3
            raise InputError(
                f"{where}faces {int(fs[0])} and {int(fs[1])} are not consistently oriented "
                f"across their edge {int(ukey[e] // n)}-{int(ukey[e] % n)}"
            )
        ne = ukey.size
        order = np.argsort(he_edge, kind="stable")
        starts = np.concatenate([[0], np.cumsum(ecount)[:-1]])
        he_a = order[starts]  # first half-edge of each edge
        two = ecount == 2
        he_b = -np.ones(ne, np.int64)
        he_b[two] = order[starts[two] + 1]

        # non-manifold vertices: the corners at a vertex, linked across interior edges, must
        # form a single fan
        ha = he_a[two]
        hb = he_b[two]
        # corner of a half-edge's start is the half-edge id itself; its end is the next corner
        nxt = lambda h: 3 * (h // 3) + (h % 3 + 1) % 3  # noqa: E731
        rows = np.concatenate([ha, nxt(ha)])
        cols = np.concatenate([nxt(hb), hb])
        corners = sp.coo_array(
            (np.ones(rows.size, bool), (rows, cols)), shape=(3 * m, 3 * m)
        ).tocsr()
        _, corner_label = connected_components(corners, directed=False)
        # the distinct (vertex, fan) pairs, as one integer key each (both below 3 m)
        pairs = np.unique(he_from * np.int64(3 * m) + corner_label)
        fans = np.bincount(pairs // (3 * m), minlength=n)
        if (fans > 1).any():
            vi = int(np.flatnonzero(fans > 1)[0])
            raise InputError(
                f"{where}non-manifold vertex {int(self.source_vertex_index[vi])}: its faces form "
                f"{int(fans[vi])} separate fans"
            )

        # connected components of faces; each must have a boundary
        fa = ha // 3
        fb = hb // 3
        dual = sp.coo_array((np.ones(fa.size, bool), (fa, fb)), shape=(m, m)).tocsr()
        ncomp, face_label = connected_components(dual, directed=False)
        boundary_edge = ecount == 1
        comp_has_boundary = np.zeros(ncomp, bool)
        comp_has_boundary[face_label[he_a[boundary_edge] // 3]] = True
        if not comp_has_boundary.all():
            c = int(np.flatnonzero(~comp_has_boundary)[0])
            face = int(np.flatnonzero(face_label == c)[0])
            if ncomp == 1:
                raise InputError(
                    f"{where}the surface is closed (it has no boundary); an open patch is needed"
                )
            raise InputError(
                f"{where}the component containing face {face} is closed (it has no boundary); "
                "open patches are needed"
            )

        self.edges = _readonly(np.stack([ukey // n, ukey % n], axis=1).astype(np.int64))
        ef = -np.ones((ne, 2), np.int64)
        ef[:, 0] = he_a // 3
        ef[two, 1] = hb // 3
        self.edge_faces = _readonly(ef)
        self.face_edges = _readonly(he_edge.reshape(m, 3).astype(np.int64))
        self.boundary_edge_mask = _readonly(boundary_edge)
        bv = np.zeros(n, bool)
        bv[self.edges[boundary_edge].ravel()] = True
        self.boundary_vertex_mask = _readonly(bv)
        self.face_components = _readonly(face_label.astype(np.int64))
        self.n_components = int(ncomp)
        self._boundary_halfedges = he_a[boundary_edge]

    # ------------------------------------------------------------------ geometry
    @cached_property
    def _face_cross(self) -> np.ndarray:
        v = self.vertices
        f = self.faces
        return np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(m,) triangle areas."""
        return _readonly(0.5 * np.linalg.norm(self._face_cross, axis=1))

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(m, 3) unit normals, right-handed with the face orientation."""
        return _readonly(self._face_cross / (2.0 * self.face_areas[:, None]))

    @cached_property
    def barycenters(self) -> np.ndarray:
        """(m, 3) face barycentres."""
        return _readonly(self.vertices[self.faces].mean(axis=1))

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(n, 3) unit vertex normals: area-weighted means of the incident face normals."""
        acc = np.zeros((self.n_vertices, 3))
        for k in range(3):  # three corners, not a loop over faces
            np.add.at(acc, self.faces[:, k], self._face_cross)
        return _readonly(acc / np.linalg.norm(acc, axis=1, keepdims=True))

    @cached_property
    def bbox_diagonal(self) -> float:
        """Length of the diagonal of the axis-aligned bounding box."""
        return float(np.linalg.norm(self.vertices.max(axis=0) - self.vertices.min(axis=0)))

    @cached_property
    def area(self) -> float:
        """Total surface area."""
        return float(self.face_areas.sum())

    @cached_property
    def centroid(self) -> np.ndarray:
        """(3,) area-weighted centroid of the surface (the barycentre of Section 2.2)."""
        w = self.face_areas
        return _readonly((self.barycenters * w[:, None]).sum(axis=0) / w.sum())

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """(e,) lengths of :attr:`edges`."""
        d = self.vertices[self.edges[:, 1]] - self.vertices[self.edges[:, 0]]
        return _readonly(np.linalg.norm(d, axis=1))

    @cached_property
    def mean_edge_length(self) -> float:
        return float(self.edge_lengths.mean())

    @cached_property
    def boundary_loops(self) -> tuple[np.ndarray, ...]:
        """Boundary loops as ordered vertex-index arrays (first vertex not repeated).

        Each loop follows the face orientation, i.e. runs counter-clockwise around the patch
        when seen from the side the normals point to; the longest loop comes first.
        """
        h = self._boundary_halfedges
        start = self.faces.reshape(-1)[h]
        end = self.faces[:, [1, 2, 0]].reshape(-1)[h]
        nxt = -np.ones(self.n_vertices, np.int64)
        nxt[start] = end  # unique: boundary vertices are manifold, one outgoing boundary edge
        visited = np.zeros(self.n_vertices, bool)
        loops = []
        for s in start:  # walks the boundary only, O(boundary length)
            if visited[s]:
                continue
            loop = [int(s)]
            visited[s] = True
            v = int(nxt[s])
            while v != s:
                loop.append(v)
                visited[v] = True
                v = int(nxt[v])
            loops.append(_readonly(np.asarray(loop, dtype=np.int64)))
        loops.sort(key=lambda a: -a.size)
        return tuple(loops)

    # ------------------------------------------------------------------ neighbourhoods
    @cached_property
    def vertex_face_adjacency(self) -> sp.csr_array:
        """(n, m) boolean sparse incidence: entry (v, f) is True when v is a corner of f."""
        m = self.n_faces
        rows = self.faces.reshape(-1)
        cols = np.repeat(np.arange(m, dtype=np.int64), 3)
        return sp.coo_array(
            (np.ones(rows.size, bool), (rows, cols)), shape=(self.n_vertices, m)
        ).tocsr()

    @cached_property
    def vertex_adjacency(self) -> sp.csr_array:
        """(n, n) boolean symmetric sparse adjacency of the edge graph (no diagonal)."""
        e = self.edges
        rows = np.concatenate([e[:, 0], e[:, 1]])
        cols = np.concatenate([e[:, 1], e[:, 0]])
        n = self.n_vertices
        return sp.coo_array((np.ones(rows.size, bool), (rows, cols)), shape=(n, n)).tocsr()

    def k_ring(self, k: int) -> sp.csr_array:
        """(n, n) boolean sparse matrix: entry (i, j) when j is within ``k`` edges of i.

        The 0-ring of a vertex is the vertex itself (the diagonal is always set).
        """
        if k < 0:
            raise InputError(f"the ring size must be >= 0, got {k}")
        n = self.n_vertices
        ring = sp.eye_array(n, dtype=bool, format="csr")
        step = (self.vertex_adjacency + ring).astype(bool)
        for _ in range(k):  # k is a small ring count
            ring = (ring @ step).astype(bool)
        return ring.tocsr()

    def face_k_ring(self, k: int) -> sp.csr_array:
        """(m, n) boolean sparse matrix: the vertices within ``k`` rings of each face's corners.

        ``face_k_ring(0)`` holds each face's three vertices; the default neighbourhood of the
        jet fitting (:func:`solver.pq.curvature.jet_fit_curvature`) is ``face_k_ring(2)``.
        """
        fv = self.vertex_face_adjacency.T.tocsr()
        if k == 0:
            return fv
        return (fv @ self.k_ring(k)).astype(bool).tocsr()

    @cached_property
    def face_adjacency(self) -> sp.csr_array:
        """(m, m) boolean symmetric sparse adjacency of faces sharing an edge."""
        ef = self.edge_faces
        two = ef[:, 1] >= 0
        a = ef[two, 0]
        b = ef[two, 1]
        m = self.n_faces
        return sp.coo_array(
            (np.ones(2 * a.size, bool), (np.concatenate([a, b]), np.concatenate([b, a]))),
            shape=(m, m),
        ).tocsr()

    # ------------------------------------------------------------------ queries
    def closest_points(
        self, points, *, smooth_normals: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closest points on the surface (the proximity terms of Section 5), by libigl.

        Parameters
        ----------
        points : (k, 3) array_like of float
        smooth_normals : bool, keyword-only
            False: the normal of the face hit (piecewise constant).  True: the vertex normals
            interpolated barycentrically at the closest point and normalised (continuous).

        Returns
        -------
        closest : (k, 3) ndarray
            The closest points.
        face_index : (k,) ndarray of int64
            The face each closest point lies on.
        normal : (k, 3) ndarray
            Unit surface normal at the closest point.
        """
        p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        if p.shape[0] == 0:
            return np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros((0, 3))
        if not np.isfinite(p).all():
            i = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
            raise InputError(f"closest_points: query point {i} is not finite")
        # the same query as igl.point_mesh_squared_distance, with the AABB tree kept between
        # calls (the optimiser asks once per iteration)
        _, face_index, closest = self._aabb.squared_distance(self.vertices, self.faces, p)
        face_index = np.asarray(face_index, dtype=np.int64)
        closest = np.asarray(closest, dtype=np.float64)
        if not smooth_normals:
            return closest, face_index, self.face_normals[face_index].copy()
        bary = self.barycentric_coordinates(closest, face_index)
        nv = self.vertex_normals[self.faces[face_index]]  # (k, 3 corners, 3)
        normal = np.einsum("kc,kcd->kd", bary, nv)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        return closest, face_index, normal

    @cached_property
    def _aabb(self):
        tree = igl.AABB()
        tree.init(self.vertices, self.faces)
        return tree

    def __getstate__(self) -> dict:
        """Pickle without the AABB tree (a libigl object that does not pickle; rebuilt on use),
        so a surface that has answered distance queries still goes to a worker process."""
        state = dict(self.__dict__)
        state.pop("_aabb", None)
        return state

    def barycentric_coordinates(self, points, face_index) -> np.ndarray:
        """(k, 3) barycentric coordinates of points (projected) in the given faces."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        fi = np.asarray(face_index, dtype=np.int64).ravel()
        return triangle_barycentric(self.vertices[self.faces[fi]], p)
