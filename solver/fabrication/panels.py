"""Flat panels: every face of a result with its outline to cut (paper Sec. 1.1.2).

A face (a quad, or a triangle or pentagon where a boundary trims the mesh) is fitted by its
least-squares plane; its outline is its corners in that plane's 2D coordinates, exact for a
planar face (the edges keep their lengths to the square of the face's planarity).  The
planarity is the largest distance of a corner from the plane over the face's diameter; for
quads δ_f (the distance of the diagonals over their mean length, Eq. (9)) is given too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from solver.core.metrics import face_planarity

__all__ = ["Panel", "build_panels", "edge_key"]


@dataclass(frozen=True, eq=False)
class Panel:
    """One face: ``corners_3d`` (k, 3), ``outline_2d`` (k, 2) in its plane (first edge along
    x), edge lengths in 3D (edge j from corner j to j + 1), area, planarity and the names of
    the beams it rests on (the beams that run along one of its edges)."""

    id: int
    vertices: np.ndarray
    corners_3d: np.ndarray
    outline_2d: np.ndarray
    normal: np.ndarray
    edge_lengths: np.ndarray
    area: float
    planarity: float
    delta_f: float | None
    beams: tuple[str, ...]

    def as_dict(self) -> dict:
        d = {
            "id": self.id,
            "vertices": self.vertices.tolist(),
            "corners_3d": self.corners_3d.tolist(),
            "outline_2d": self.outline_2d.tolist(),
            "edge_lengths": self.edge_lengths.tolist(),
            "area": self.area,
            "planarity": self.planarity,
            "beams": list(self.beams),
        }
        if self.delta_f is not None:
            d["delta_f"] = self.delta_f
        return d


def edge_key(a, b) -> tuple[int, int]:
    """An undirected edge as a sorted pair of vertex indices."""
    a, b = int(a), int(b)
    return (a, b) if a < b else (b, a)


def build_panels(
    vertices: np.ndarray,
    faces: Sequence[np.ndarray],
    *,
    edge_beams: Mapping[tuple[int, int], Sequence[str]] | None = None,
) -> list[Panel]:
    """One :class:`Panel` per face, in the faces' order (vectorised per polygon size).

    ``edge_beams`` maps an undirected edge (:func:`edge_key`) to the beams along it.
    """
    v = np.asarray(vertices, np.float64)
    edge_beams = edge_beams or {}
    panels: list[Panel | None] = [None] * len(faces)
    groups: dict[int, list[int]] = {}
    for i, f in enumerate(faces):
        groups.setdefault(len(f), []).append(i)
    for size, ids in groups.items():
        f = np.asarray([faces[i] for i in ids], np.int64).reshape(len(ids), size)
        p = v[f]  # (m, k, 3)
        centre = p.mean(axis=1, keepdims=True)
        # the least-squares plane of each face: the last right singular vector
        normal = np.linalg.svd(p - centre, full_matrices=False)[2][:, -1, :]
        # orient as the polygon runs (Newell's area vector)
        area_vec = np.cross(p, np.roll(p, -1, axis=1)).sum(axis=1)
        flip = np.einsum("ij,ij->i", normal, area_vec) < 0
        normal[flip] *= -1
        dist = np.einsum("mkj,mj->mk", p - centre, normal)
        e1 = p[:, 1] - p[:, 0]
        e1 -= np.einsum("ij,ij->i", e1, normal)[:, None] * normal
        e1 /= np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-300)
        e2 = np.cross(normal, e1)
        rel = p - p[:, :1]
        outline = np.stack(
            [np.einsum("mkj,mj->mk", rel, e1), np.einsum("mkj,mj->mk", rel, e2)], axis=-1
        )
        edges = np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=2)
        x, y = outline[..., 0], outline[..., 1]
        area = 0.5 * np.abs((x * np.roll(y, -1, axis=1) - y * np.roll(x, -1, axis=1)).sum(axis=1))
        diam = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1).max(axis=(1, 2))
        planarity = np.abs(dist).max(axis=1) / np.maximum(diam, 1e-300)
        delta_f = face_planarity(v, f) if size == 4 else None
        rows = f.tolist()
        for row, i in enumerate(ids):
            corners = rows[row]
            names: list[str] = []
            for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
                for name in edge_beams.get((a, b) if a < b else (b, a), ()):
                    if name not in names:
                        names.append(name)
            panels[i] = Panel(
                id=i,
                vertices=f[row],
                corners_3d=p[row].copy(),
                outline_2d=outline[row],
                normal=normal[row],
                edge_lengths=edges[row],
                area=float(area[row]),
                planarity=float(planarity[row]),
                delta_f=None if delta_f is None else float(delta_f[row]),
                beams=tuple(names),
            )
    return [p for p in panels if p is not None]
