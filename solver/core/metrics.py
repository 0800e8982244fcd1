"""Quality figures of a result (paper Section 5.2), as plain functions.

``face_planarity``      δ_f per quad: the distance between its two diagonals divided by their
                        mean length (typical target 1e-4);
``polygon_planarity``   the same figure for faces that are not quads (a trimmed mesh's
                        boundary faces): the largest distance of its vertices from the
                        best-fit plane over the face's diameter;
``polyline_planarity``  δ_P per polyline: the largest distance of its vertices from the
                        best-fit plane divided by the diameter of its bounding box (1e-3);
``midline_angles``      the angle between the lines joining opposite edge midpoints (Fig. 16),
                        from :mod:`solver.core.angles`;
``equilibrium_residual`` the force residual per vertex in the convention of Eq. (11), from
                        :mod:`solver.core.equilibrium`;
``distance_to_reference`` the distance from each vertex to a triangle mesh.
"""

from __future__ import annotations

import numpy as np

from solver.core.angles import midline_angles
from solver.core.equilibrium import equilibrium_residual

__all__ = [
    "distance_to_reference",
    "equilibrium_residual",
    "face_planarity",
    "midline_angles",
    "polygon_planarity",
    "polyline_planarity",
]


def face_planarity(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """δ_f per quad: distance between the diagonals (as lines) over their mean length."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    d1 = v[f[:, 2]] - v[f[:, 0]]
    d2 = v[f[:, 3]] - v[f[:, 1]]
    c = np.cross(d1, d2)
    cn = np.linalg.norm(c, axis=1)
    w = v[f[:, 1]] - v[f[:, 0]]
    mean_len = 0.5 * (np.linalg.norm(d1, axis=1) + np.linalg.norm(d2, axis=1))
    dist = np.abs(np.einsum("ij,ij->i", w, c)) / np.maximum(cn, 1e-300)
    return dist / np.maximum(mean_len, 1e-300)


def _plane_fit_deviation(points: np.ndarray) -> tuple[float, np.ndarray, float]:
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    n = vt[-1]
    return float(np.abs((points - c) @ n).max()), n, float(n @ c)


def best_fit_plane(points) -> tuple[np.ndarray, float, float]:
    """The least-squares plane ``n · x = offset`` of points: (unit normal, offset, max distance)."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    dev, n, offset = _plane_fit_deviation(p)
    return n, offset, dev


def polyline_planarity(vertices: np.ndarray, polylines) -> np.ndarray:
    """δ_P per polyline (each an index array): max distance to the best-fit plane / bbox diameter."""
    v = np.asarray(vertices, np.float64)
    out = np.zeros(len(polylines))
    for k, idx in enumerate(polylines):
        p = v[np.asarray(idx, np.int64)]
        if len(p) < 4:
            continue  # three points are always coplanar
        dev, _, _ = _plane_fit_deviation(p)
        diam = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
        out[k] = dev / max(diam, 1e-300)
    return out


def polygon_planarity(vertices: np.ndarray, polygons) -> np.ndarray:
    """Per polygon: the largest distance of its vertices from their best-fit plane over the
    polygon's diameter (its largest vertex-to-vertex distance); 0 for triangles."""
    v = np.asarray(vertices, np.float64)
    out = np.zeros(len(polygons))
    for k, idx in enumerate(polygons):
        p = v[np.asarray(idx, np.int64)]
        if len(p) < 4:
            continue
        dev, _, _ = _plane_fit_deviation(p)
        diam = float(np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=2).max()))
        out[k] = dev / max(diam, 1e-300)
    return out


def distance_to_reference(
    vertices: np.ndarray, ref_vertices: np.ndarray, ref_faces: np.ndarray
) -> np.ndarray:
    """Unsigned distance from every vertex to the triangle mesh (ref_vertices, ref_faces)."""
    import igl

    sq, _, _ = igl.point_mesh_squared_distance(
        np.ascontiguousarray(vertices, np.float64),
        np.ascontiguousarray(ref_vertices, np.float64),
        np.ascontiguousarray(ref_faces, np.int64),
    )
    return np.sqrt(sq)
