"""Closeness to a reference surface: E_prox (paper Eq. 14) and E_prox_tan (Eq. 15).

The closest points v_ref and the reference normals n_ref are recomputed once per iteration with
libigl's AABB tree and held fixed during the step, so both terms are linear in the vertices:

    E_prox:     v_i − v_i,ref                (three residuals per vertex)
    E_prox_tan: (v_i − v_i,ref) · n_i,ref    (one residual per vertex)
"""

from __future__ import annotations

import numpy as np

from solver.core.energies.base import Layout, Term, xyz_cols


class ReferenceSurface:
    """A triangle mesh with an AABB tree for closest-point queries (scaled coordinates)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        import igl

        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        e1 = self.vertices[self.faces[:, 1]] - self.vertices[self.faces[:, 0]]
        e2 = self.vertices[self.faces[:, 2]] - self.vertices[self.faces[:, 0]]
        fn = np.cross(e1, e2)
        self.face_normals = fn / np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
        self._tree = igl.AABB()
        self._tree.init(self.vertices, self.faces)

    def closest_points(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(squared distances, closest points, normals at them) for ``points`` (k, 3)."""
        sq, idx, c = self._tree.squared_distance(
            self.vertices, self.faces, np.ascontiguousarray(points)
        )
        return sq, c, self.face_normals[idx]


class Proximity(Term):
    def __init__(self, layout: Layout, reference: ReferenceSurface, vertices: np.ndarray):
        super().__init__(name="prox", constraint=False)
        self.layout = layout
        self.reference = reference
        self.vert = np.asarray(vertices, np.int64)
        k = self.vert.size
        self.n_residuals = 3 * k
        self.rows = np.arange(3 * k)
        self.cols = xyz_cols(0, self.vert).ravel()
        self._vals = np.ones(3 * k)
        self.closest = np.zeros((k, 3))

    def update(self, x):
        _, self.closest, _ = self.reference.closest_points(self.layout.vertices(x)[self.vert])

    def evaluate(self, x):
        r = (self.layout.vertices(x)[self.vert] - self.closest).ravel()
        return r, self._vals


class TangentProximity(Term):
    def __init__(self, layout: Layout, reference: ReferenceSurface, vertices: np.ndarray):
        super().__init__(name="prox_tan", constraint=False)
        self.layout = layout
        self.reference = reference
        self.vert = np.asarray(vertices, np.int64)
        k = self.vert.size
        self.n_residuals = k
        self.rows = np.repeat(np.arange(k), 3)
        self.cols = xyz_cols(0, self.vert).ravel()
        self.closest = np.zeros((k, 3))
        self.normals = np.zeros((k, 3))

    def update(self, x):
        _, self.closest, self.normals = self.reference.closest_points(
            self.layout.vertices(x)[self.vert]
        )

    def evaluate(self, x):
        d = self.layout.vertices(x)[self.vert] - self.closest
        return np.einsum("ij,ij->i", d, self.normals), self.normals.ravel()
