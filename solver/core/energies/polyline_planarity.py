"""Planar polylines, E_PP (paper Eq. 8).

Each plane constraint is a set of vertices (a polyline, a piece of one, or several polylines
that share a plane) with an auxiliary unit normal ``n_p`` and offset ``d_p``.  The residuals are

    n_p · v_j − d_p           for every vertex j of the constraint,
    n_p · n_p − 1             once per plane (the normalisation of Eq. 8).

Differences of consecutive vertex residuals are exactly the edge terms n_p · (v_j − v_{j+1}) of
Eq. (8); the offset makes the plane explicit, so that normals can be fixed while offsets move
(given plane directions, vertical or horizontal planes).

Its violation per plane is the largest distance of its vertices from the plane (n_p, d_p) over
the diameter of their bounding box: an upper bound of δ_P, which measures from the best-fit plane.
"""

from __future__ import annotations

import numpy as np

from solver.core.energies.base import Layout, Term, xyz_cols


class PolylinePlanarity(Term):
    def __init__(self, layout: Layout, plane_vertices: list[np.ndarray]):
        super().__init__(name="pp", measure="delta_P", element="plane")
        self.layout = layout
        counts = np.array([len(v) for v in plane_vertices], np.int64)
        self.vert = (
            np.concatenate(plane_vertices).astype(np.int64)
            if len(plane_vertices)
            else np.zeros(0, np.int64)
        )
        self.plane = np.repeat(np.arange(len(plane_vertices)), counts)
        self.starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        k = self.vert.size
        p = len(plane_vertices)
        self.n_residuals = k + p
        r_vert = np.arange(k)
        cv = xyz_cols(0, self.vert)
        cn = xyz_cols(layout.off_plane_normals, self.plane)
        cd = layout.off_plane_offsets + self.plane
        rows = [np.repeat(r_vert, 3), np.repeat(r_vert, 3), r_vert]
        cols = [cv.ravel(), cn.ravel(), cd]
        r_norm = k + np.arange(p)
        rows.append(np.repeat(r_norm, 3))
        cols.append(xyz_cols(layout.off_plane_normals, np.arange(p)).ravel())
        self.rows = np.concatenate(rows)
        self.cols = np.concatenate(cols)

    def always_zero(self, x0, fixed):
        """∂/∂v of a vertex residual is the plane's normal: a component fixed at 0 (n_z of a
        vertical plane, n_x and n_y of a horizontal one) gives entries that stay 0."""
        lay = self.layout
        cn = xyz_cols(lay.off_plane_normals, self.plane).ravel()
        zero = np.zeros(self.rows.size, bool)
        zero[: cn.size] = fixed[cn] & (x0[cn] == 0.0)
        return zero

    def evaluate(self, x):
        lay = self.layout
        v = lay.vertices(x)[self.vert]
        normals = lay.plane_normals(x)
        n = normals[self.plane]
        d = lay.plane_offsets(x)[self.plane]
        r = np.concatenate(
            [np.einsum("ij,ij->i", n, v) - d, np.einsum("ij,ij->i", normals, normals) - 1.0]
        )
        vals = np.concatenate(
            [n.ravel(), v.ravel(), -np.ones(self.vert.size), 2.0 * normals.ravel()]
        )
        return r, vals

    def violation(self, x):
        lay = self.layout
        p = self.starts.size
        if p == 0:
            return np.zeros(0), np.zeros(0, np.int64)
        v = lay.vertices(x)[self.vert]
        normals = lay.plane_normals(x)
        length = np.maximum(np.linalg.norm(normals, axis=1), 1e-300)
        dist = np.abs(
            np.einsum("ij,ij->i", normals[self.plane], v) - lay.plane_offsets(x)[self.plane]
        )
        dist /= length[self.plane]
        worst = np.maximum.reduceat(dist, self.starts)
        diam = np.linalg.norm(
            np.maximum.reduceat(v, self.starts, axis=0)
            - np.minimum.reduceat(v, self.starts, axis=0),
            axis=1,
        )
        return worst / np.maximum(diam, 1e-300), np.arange(p)
