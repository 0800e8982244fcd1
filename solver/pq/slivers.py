"""Slivers left by a cut (:mod:`solver.pq.trim`): faces much narrower than they were before the
cut, or smaller than a fraction of an edge squared, merged into their neighbours."""

from __future__ import annotations

import numpy as np

__all__ = ["merge_slivers", "polygon_area", "polygon_width", "quad_widths"]


def polygon_area(p: np.ndarray) -> float:
    return 0.5 * float(np.linalg.norm(np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)))


def polygon_width(p: np.ndarray) -> float:
    """Twice the area over the perimeter: about the short side of a long face."""
    perimeter = float(np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum())
    return 2.0 * polygon_area(p) / max(perimeter, 1e-300)


def quad_widths(v: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """:func:`polygon_width` of every quad."""
    p = v[faces]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), axis=1)
    perimeter = np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=2).sum(axis=1)
    return 2.0 * area / np.maximum(perimeter, 1e-300)


def merge_slivers(
    faces: list[np.ndarray],
    pos: np.ndarray,
    min_area: float,
    *,
    widths: np.ndarray | None = None,
    thin: float = 0.3,
):
    """Merge slivers into the neighbour across their longest shared edge: faces below
    ``min_area``, or narrower than ``thin`` times their width before the cut (``widths``)."""
    faces = [np.asarray(f, np.int64) for f in faces]
    alive = [True] * len(faces)
    merged = dropped = 0
    edge_face: dict[tuple[int, int], int] = {}
    for k, f in enumerate(faces):
        for a, b in zip(f, np.roll(f, -1), strict=True):
            edge_face[(int(a), int(b))] = k
    areas = [polygon_area(pos[f]) for f in faces]
    # how much of a sliver each face is: below 1 it is one (the smallest merge first)
    ratio = np.array(areas) / max(min_area, 1e-300)
    if widths is not None:
        narrow = np.array([polygon_width(pos[f]) for f in faces]) / np.maximum(
            thin * np.asarray(widths, float), 1e-300
        )
        ratio = np.minimum(ratio, narrow)
    for k in np.argsort(ratio):
        if ratio[k] >= 1.0:
            break
        if not alive[k]:
            continue
        f = faces[k]
        best, best_len = -1, -1.0
        best_edge: tuple[int, int] | None = None
        for a, b in zip(f, np.roll(f, -1), strict=True):
            g = edge_face.get((int(b), int(a)), -1)
            if g < 0 or not alive[g] or g == k:
                continue
            length = float(np.linalg.norm(pos[a] - pos[b]))
            if length > best_len:
                best, best_len, best_edge = g, length, (int(a), int(b))
        alive[k] = False
        if best < 0 or best_edge is None:
            dropped += 1
            continue
        a, b = best_edge  # a -> b in the sliver, b -> a in the neighbour
        nb = faces[best]
        nb = np.roll(nb, -int(np.flatnonzero(nb == a)[0]))  # a, ..., b (b -> a closes it)
        s = faces[k]
        s = np.roll(s, -int(np.flatnonzero(s == b)[0]))  # b, ..., a (a -> b closes it)
        union = np.concatenate([nb, s[1:-1]])
        if np.unique(union).size != union.size:
            dropped += 1
            continue
        faces[best] = union
        for c, d in zip(union, np.roll(union, -1), strict=True):
            edge_face[(int(c), int(d))] = best
        areas[best] = polygon_area(pos[union])
        merged += 1
    return [f for f, ok in zip(faces, alive, strict=True) if ok], merged, dropped
