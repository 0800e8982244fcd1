"""Planar beams of the supporting structure (paper Sec. 1.1.2, Figs. 22 and 24).

Every planar polyline (or planar piece of a piecewise-planar one) becomes a strip of height
``H`` that lies exactly in its plane: its first edge is the polyline projected onto the plane
(it runs along the mesh), its second edge is the polyline offset within the plane by ``H``,
perpendicular to every segment (mitred at the vertices), on the side away from the panels.
Unrolled into the plane's 2D coordinates, the strip is the outline to cut from flat sheet
(:func:`unroll`): an isometry, so its edges keep their 3D lengths.

The panels sit on the side the surface normal points to; the normal is oriented so that its
sum points up (a roof's panels on top, its beams below).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from solver.core.errors import InputError

__all__ = [
    "MITRE_LIMIT",
    "Beam",
    "PolylineSpec",
    "build_beams",
    "default_beam_height",
    "polygon_vertex_normals",
    "unroll",
]

MITRE_LIMIT = 4.0  # a mitre longer than this many heights (a turn past ~150°) is clamped


@dataclass(frozen=True, eq=False)
class PolylineSpec:
    """One polyline of a result (one entry of ``polylines.json``).

    ``normal`` and ``offset`` give its plane (points x with normal · x = offset) when the
    result constrained it; ``delta_P`` is set when the plane was only fitted afterwards (a
    design mode's export), so fabrication knows how planar the beam really is.
    """

    family: str
    index: int
    vertices: np.ndarray
    normal: np.ndarray | None = None
    offset: float | None = None
    piece: int | None = None
    closed: bool = False
    delta_P: float | None = None

    @property
    def name(self) -> str:
        """``U3``, or ``U3.1`` for the second planar piece of polyline U3."""
        base = f"{self.family}{self.index}"
        return base if self.piece is None else f"{base}.{self.piece}"


@dataclass(frozen=True, eq=False)
class Beam:
    """A planar beam: a strip of height ``height`` in the plane (normal, offset).

    ``edge`` (k, 3) is the polyline projected onto the plane, ``lower`` (k, 3) the offset
    edge; ``planarity`` is the largest distance of the mesh's polyline vertices from the
    plane over the polyline's bounding-box diameter (δ_P of the result); ``side`` (3,) is the
    in-plane direction from the panels into the beam (at the first segment).
    """

    name: str
    family: str
    index: int
    piece: int | None
    vertices: np.ndarray
    normal: np.ndarray
    offset: float
    closed: bool
    edge: np.ndarray
    lower: np.ndarray
    planarity: float
    height: float
    thickness: float

    @property
    def strip_points(self) -> np.ndarray:
        """(2k, 3): the edge's points, then the offset edge's."""
        return np.vstack([self.edge, self.lower])

    @property
    def strip_quads(self) -> np.ndarray:
        """(k - 1, 4) quads of the strip (k for a closed beam), into :attr:`strip_points`."""
        k = len(self.edge)
        a = np.arange(k if self.closed else k - 1, dtype=np.int64)
        b = (a + 1) % k
        return np.column_stack([a, b, b + k, a + k])

    @property
    def length(self) -> float:
        """Length of the beam's edge along the mesh."""
        pts = np.vstack([self.edge, self.edge[:1]]) if self.closed else self.edge
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())

    @property
    def area(self) -> float:
        """Area of the strip (one side), from its unrolled outline."""
        outline = unroll(self)
        x, y = outline[:, 0], outline[:, 1]
        if self.closed:  # a ring: the area between the two closed edges
            k = len(self.edge)
            return abs(_shoelace(x[:k], y[:k]) - _shoelace(x[k:], y[k:]))
        return abs(_shoelace(x, y))


def default_beam_height(diagonal: float) -> float:
    """A beam height for pictures and studies when none is given: 2 % of the diagonal."""
    return 0.02 * float(diagonal)


def polygon_vertex_normals(vertices: np.ndarray, faces: Sequence[np.ndarray]) -> np.ndarray:
    """Unit vertex normals of a polygon mesh: the sum of the adjacent faces' area vectors
    (Newell's formula, so any polygon size), oriented so that their sum points up (z ≥ 0)."""
    v = np.asarray(vertices, np.float64)
    out = np.zeros_like(v)
    for size, group in _by_size(faces):
        f = np.asarray(group, np.int64)
        p = v[f]  # (m, size, 3)
        area_vec = 0.5 * np.cross(p, np.roll(p, -1, axis=1)).sum(axis=1)
        for k in range(size):
            np.add.at(out, f[:, k], area_vec)
    if out[:, 2].sum() < 0:
        out = -out
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.maximum(norm, 1e-300)


def build_beams(
    vertices: np.ndarray,
    faces: Sequence[np.ndarray],
    polylines: Sequence[PolylineSpec],
    *,
    height: float,
    thickness: float = 0.0,
) -> list[Beam]:
    """One :class:`Beam` per polyline (a polyline without a plane gets its best-fit plane).

    Parameters
    ----------
    vertices, faces
        The result's mesh; faces are polygons of any size (index arrays).
    polylines
        The polylines to turn into beams, with their planes where the result has them.
    height
        The strip's height, in the mesh's units (> 0).
    thickness
        The beam's thickness (≥ 0), kept for the volume and the shadows.
    """
    if not (np.isfinite(height) and height > 0):
        raise InputError(f"the beam height must be a positive number, got {height}")
    if not (np.isfinite(thickness) and thickness >= 0):
        raise InputError(f"the beam thickness must be a number ≥ 0, got {thickness}")
    v = np.asarray(vertices, np.float64)
    normals = polygon_vertex_normals(v, faces)
    beams = []
    for pl in polylines:
        idx = np.asarray(pl.vertices, np.int64)
        if idx.size < 2:
            continue
        if idx.min() < 0 or idx.max() >= len(v):
            raise InputError(f"polyline {pl.name}: a vertex index is outside the mesh")
        beams.append(_beam(v, normals, pl, idx, float(height), float(thickness)))
    return beams


def _beam(v, vertex_normals, pl: PolylineSpec, idx, height, thickness) -> Beam:
    p = v[idx]
    if pl.normal is not None and pl.offset is not None:
        n = np.asarray(pl.normal, np.float64)
        n = n / np.linalg.norm(n)
        o = float(pl.offset) / float(np.linalg.norm(pl.normal))
    else:
        n, o = _fit_plane(p)
    dist = p @ n - o
    edge = p - np.outer(dist, n)
    diameter = float(np.linalg.norm(np.ptp(p, axis=0)))
    planarity = float(np.abs(dist).max() / diameter) if diameter > 0 else 0.0
    closed = bool(pl.closed) and idx.size >= 3
    seg = (np.roll(edge, -1, axis=0) - edge) if closed else np.diff(edge, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    tangent = seg / np.maximum(seg_len, 1e-300)[:, None]
    side = np.cross(n, tangent)  # in the plane, perpendicular to each segment
    # away from the panels: against the surface normal, summed over the polyline
    if np.einsum("ij,ij->", side, _segment_mean(vertex_normals[idx], closed)) > 0:
        side = -side
    lower = edge + height * _mitre(side, closed)
    return Beam(
        name=pl.name,
        family=pl.family,
        index=int(pl.index),
        piece=pl.piece,
        vertices=idx.copy(),
        normal=n,
        offset=o,
        closed=closed,
        edge=edge,
        lower=lower,
        planarity=planarity,
        height=height,
        thickness=thickness,
    )


def _segment_mean(values: np.ndarray, closed: bool) -> np.ndarray:
    nxt = np.roll(values, -1, axis=0)
    mean = 0.5 * (values + nxt)
    return mean if closed else mean[:-1]


def _mitre(side: np.ndarray, closed: bool) -> np.ndarray:
    """Offset vectors (per unit height) at the vertices from the segments' side directions.

    At a vertex between segments with unit sides m1 and m2 the offset (m1 + m2) / (1 + m1·m2)
    projects to exactly 1 on both, so both offset segments are at the full height.
    """
    if closed:
        before, after = np.roll(side, 1, axis=0), side
    else:
        before = np.vstack([side[:1], side])
        after = np.vstack([side, side[-1:]])
    cos = np.einsum("ij,ij->i", before, after)
    denom = np.maximum(1.0 + cos, 2.0 / MITRE_LIMIT**2)
    return (before + after) / denom[:, None]


def _fit_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    centre = points.mean(axis=0)
    if len(points) < 3:
        return np.array([0.0, 0.0, 1.0]), float(centre[2])
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][-1]
    return normal, float(normal @ centre)


def unroll(beam: Beam) -> np.ndarray:
    """The beam's outline in its plane's 2D coordinates: (2k, 2), the edge then the offset
    edge reversed, a closed outline to cut (for a ring beam: the outer then the inner ring).

    The frame has its x axis along the beam's chord (its principal axis for a ring), the edge
    above the offset edge, and no mirroring (x, y, normal right-handed); lengths are exact.
    """
    n = beam.normal
    pts = beam.edge
    chord = pts[-1] - pts[0]
    if beam.closed or np.linalg.norm(chord) < 1e-12 * max(1.0, np.abs(pts).max()):
        chord = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)[2][0]
    e1 = chord - (chord @ n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    if (beam.lower - beam.edge).sum(axis=0) @ e2 > 0:  # the offset edge below: turn by 180°
        e1, e2 = -e1, -e2
    origin = pts[0]
    edge = np.column_stack([(pts - origin) @ e1, (pts - origin) @ e2])
    low = np.column_stack([(beam.lower - origin) @ e1, (beam.lower - origin) @ e2])
    return np.vstack([edge, low[::-1]]) if not beam.closed else np.vstack([edge, low])


def _shoelace(x: np.ndarray, y: np.ndarray) -> float:
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _by_size(faces: Sequence[np.ndarray]):
    """Faces grouped by their number of vertices: yields (size, list of faces)."""
    groups: dict[int, list] = {}
    for f in faces:
        groups.setdefault(len(f), []).append(f)
    for size, group in sorted(groups.items()):
        if size >= 3:
            yield size, group
