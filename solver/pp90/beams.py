"""The supporting structure of a PP+90° mesh: a planar beam per polyline (paper Fig. 24(c,d)).

Every polyline becomes a strip swept in its own plane along the surface normal, so each beam
is exactly planar when its polyline is.
"""

from __future__ import annotations

import numpy as np

__all__ = ["beam_strips", "vertex_normals"]


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals: the sum of the adjacent quads' diagonal cross products."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    n_f = np.cross(v[f[:, 2]] - v[f[:, 0]], v[f[:, 3]] - v[f[:, 1]])
    out = np.zeros_like(v)
    for k in range(4):
        np.add.at(out, f[:, k], n_f)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.maximum(norm, 1e-300)


def beam_strips(vertices, polylines, normals, *, depth: float):
    """Planar beams of a family (Fig. 24(c,d)): each polyline swept in its own plane.

    At every vertex the strip runs a distance ``depth`` along the vertex normal projected
    into the polyline's best-fit plane, so each beam is exactly planar when the polyline is.
    Returns ``(points (2k, 3), quads (q, 4))``.
    """
    v = np.asarray(vertices, np.float64)
    pts, quads, base = [], [], 0
    for pl in polylines:
        idx = np.asarray(pl, np.int64)
        if idx.size < 2:
            continue
        p = v[idx]
        centred = p - p.mean(axis=0)
        if idx.size >= 3:
            plane_n = np.linalg.svd(centred, full_matrices=False)[2][-1]
        else:
            plane_n = np.zeros(3)
        d = normals[idx] - np.outer(normals[idx] @ plane_n, plane_n)
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        pts.append(np.vstack([p, p - depth * d]))
        k = idx.size
        a = np.arange(k - 1) + base
        quads.append(np.column_stack([a, a + 1, a + 1 + k, a + k]))
        base += 2 * k
    if not pts:
        return np.zeros((0, 3)), np.zeros((0, 4), np.int64)
    return np.vstack(pts), np.vstack(quads)
