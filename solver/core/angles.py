"""Discrete orthogonality of quad meshes (paper Section 4.2, Fig. 16, Eq. 10).

For a quad ``(v0, v1, v2, v3)`` the edge midpoints form a parallelogram whose edges are parallel
to the quad's diagonals and half as long (Varignon).  Its diagonals are the *midlines* of the
quad, the lines joining opposite edge midpoints,

    a = (v1 + v2 − v3 − v0) / 2,    b = (v2 + v3 − v0 − v1) / 2,

and expanding the product gives the identity used throughout Section 4.2:

    a · b = (|v2 − v0|² − |v3 − v1|²) / 4.

So the midlines cross at 90° exactly when the diagonals have equal length, which is the residual
of E_orth (Eq. 10).  Both measures are provided here: the angle α of Fig. 16 / Fig. 18(f) and the
equal-diagonal residual.
"""

from __future__ import annotations

import numpy as np

from solver.core.errors import InputError

__all__ = [
    "angle_histogram",
    "equal_diagonal_residual",
    "midline_angles",
    "midline_deviation_stats",
    "midline_vectors",
]


def _as_quads(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise InputError(f"vertices must have shape (n, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 4:
        raise InputError(f"faces must have shape (m, 4), got {f.shape}")
    f = f.astype(np.int64)
    if f.size and (f.min() < 0 or f.max() >= v.shape[0]):
        raise InputError(f"face indices must lie in [0, {v.shape[0] - 1}]")
    return v, f


def midline_vectors(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """The two midline vectors ``a`` (edge 3-0 midpoint to edge 1-2 midpoint) and ``b``
    (edge 0-1 midpoint to edge 2-3 midpoint) of every quad, each ``(m, 3)`` (Fig. 16(a))."""
    v, f = _as_quads(vertices, faces)
    v0, v1, v2, v3 = (v[f[:, k]] for k in range(4))
    a = 0.5 * (v1 + v2 - v3 - v0)
    b = 0.5 * (v2 + v3 - v0 - v1)
    return a, b


def midline_angles(vertices, faces) -> np.ndarray:
    """Angle in degrees, in [0, 90], between the lines joining opposite edge midpoints (Fig. 16).

    Computed as ``atan2(|a × b|, |a · b|)``, which keeps full precision near 90° (where an
    arccos of the normalised dot product loses half the digits).

    Parameters
    ----------
    vertices : (n, 3) array_like of float
    faces : (m, 4) array_like of int

    Returns
    -------
    (m,) ndarray of float64
    """
    a, b = midline_vectors(vertices, faces)
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    dot = np.abs(np.einsum("ij,ij->i", a, b))
    return np.degrees(np.arctan2(cross, dot))


def equal_diagonal_residual(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Residual of the discrete orthogonality constraint E_orth (Eq. 10) per face.

    Returns
    -------
    residual : (m,) ndarray
        ``|v2 − v0|² − |v3 − v1|²``, the quantity squared and summed in Eq. (10); it equals
        ``4 a · b`` for the midline vectors ``a, b``.
    relative : (m,) ndarray
        ``(|v2 − v0| − |v3 − v1|) / mean(|v2 − v0|, |v3 − v1|)``, the relative difference of the
        diagonal lengths (scale free).
    """
    v, f = _as_quads(vertices, faces)
    d1 = v[f[:, 2]] - v[f[:, 0]]
    d2 = v[f[:, 3]] - v[f[:, 1]]
    l1 = np.linalg.norm(d1, axis=1)
    l2 = np.linalg.norm(d2, axis=1)
    residual = np.einsum("ij,ij->i", d1, d1) - np.einsum("ij,ij->i", d2, d2)
    relative = (l1 - l2) / np.maximum(0.5 * (l1 + l2), 1e-300)
    return residual, relative


def midline_deviation_stats(vertices, faces) -> dict[str, float]:
    """Max and mean deviation of the midline angles from 90°, in degrees (report figures)."""
    dev = 90.0 - midline_angles(vertices, faces)
    if dev.size == 0:
        return {"max": 0.0, "mean": 0.0}
    return {"max": float(dev.max()), "mean": float(dev.mean())}


def angle_histogram(angles, *, bins: int = 18, lo: float = 0.0, hi: float = 90.0):
    """Histogram of midline angles over ``[lo, hi]`` degrees, as in Fig. 18(f).

    Returns ``(counts (bins,) int64, edges (bins + 1,) float64)``.
    """
    if bins < 1:
        raise InputError(f"bins must be at least 1, got {bins}")
    counts, edges = np.histogram(np.asarray(angles, np.float64), bins=bins, range=(lo, hi))
    return counts.astype(np.int64), edges
