"""Planar faces, E_PQ (paper Eq. 9).

Every quad i has an auxiliary unit normal n_i; the residuals are n_i · (v_ij − v_ik) for its
four edges (k = j + 1 mod 4) and n_i · n_i − 1.  Its violation is δ_f of the geometry (the
distance between the diagonals over their mean length), whatever the auxiliary normals say.
The polygons of a trimmed mesh (triangles, pentagons) get the same residuals over their own
edges, their normals after the quads'; their violation is the distance from the best-fit plane
over the diameter (:func:`solver.core.metrics.polygon_planarity`).
"""

from __future__ import annotations

import numpy as np

from solver.core.energies.base import Layout, Term, xyz_cols
from solver.core.metrics import face_planarity, polygon_planarity


class FacePlanarity(Term):
    def __init__(self, layout: Layout, faces: np.ndarray, polygons=()):
        super().__init__(name="pq", measure="delta_f", element="face")
        self.layout = layout
        f = np.asarray(faces, np.int64).reshape(-1, 4)
        self.polygons = tuple(np.asarray(p, np.int64) for p in polygons)
        q = f.shape[0]
        m = q + len(self.polygons)
        # edge start and end, face-major: (face, corner); the polygons after the quads
        self.a = np.concatenate([f.reshape(-1), *self.polygons])
        self.b = np.concatenate(
            [np.roll(f, -1, axis=1).reshape(-1), *(np.roll(p, -1) for p in self.polygons)]
        )
        self.faces = f
        self.face = np.concatenate(
            [np.repeat(np.arange(q), 4)]
            + [np.full(p.size, q + k, np.int64) for k, p in enumerate(self.polygons)]
        )
        ne = self.a.size
        self.n_residuals = ne + m
        r_e = np.arange(ne)
        cn = xyz_cols(layout.off_face_normals, self.face)
        self.rows = np.concatenate(
            [
                np.repeat(r_e, 3),
                np.repeat(r_e, 3),
                np.repeat(r_e, 3),
                np.repeat(ne + np.arange(m), 3),
            ]
        )
        self.cols = np.concatenate(
            [
                xyz_cols(0, self.a).ravel(),
                xyz_cols(0, self.b).ravel(),
                cn.ravel(),
                xyz_cols(layout.off_face_normals, np.arange(m)).ravel(),
            ]
        )

    def evaluate(self, x):
        lay = self.layout
        v = lay.vertices(x)
        normals = lay.face_normals(x)
        n = normals[self.face]
        e = v[self.a] - v[self.b]
        r = np.concatenate(
            [np.einsum("ij,ij->i", n, e), np.einsum("ij,ij->i", normals, normals) - 1.0]
        )
        vals = np.concatenate([n.ravel(), (-n).ravel(), e.ravel(), 2.0 * normals.ravel()])
        return r, vals

    def violation(self, x):
        v = self.layout.vertices(x)
        values = np.concatenate(
            [face_planarity(v, self.faces), polygon_planarity(v, self.polygons)]
        )
        return values, np.arange(values.size)
