"""Orthogonal parameter lines by equal diagonals, E_orth (paper Eq. 10).

For a quad (v0, v1, v2, v3) the lines joining opposite edge midpoints are orthogonal exactly when
the diagonals have equal length (Section 4.2, Fig. 16): r_i = |v2 − v0|² − |v3 − v1|².
Its violation is the difference of the diagonals' lengths over their mean length.
"""

from __future__ import annotations

import numpy as np

from solver.core.energies.base import Layout, Term, xyz_cols


class Orthogonality(Term):
    def __init__(self, layout: Layout, faces: np.ndarray):
        super().__init__(name="orth", measure="diagonals", element="face")
        self.layout = layout
        self.f = np.asarray(faces, np.int64)
        m = self.f.shape[0]
        self.n_residuals = m
        r = np.repeat(np.arange(m), 3)
        self.rows = np.concatenate([r, r, r, r])
        self.cols = np.concatenate([xyz_cols(0, self.f[:, k]).ravel() for k in (2, 0, 3, 1)])

    def evaluate(self, x):
        v = self.layout.vertices(x)
        f = self.f
        d1 = v[f[:, 2]] - v[f[:, 0]]
        d2 = v[f[:, 3]] - v[f[:, 1]]
        r = np.einsum("ij,ij->i", d1, d1) - np.einsum("ij,ij->i", d2, d2)
        vals = np.concatenate(
            [(2 * d1).ravel(), (-2 * d1).ravel(), (-2 * d2).ravel(), (2 * d2).ravel()]
        )
        return r, vals

    def violation(self, x):
        v = self.layout.vertices(x)
        f = self.f
        a = np.linalg.norm(v[f[:, 2]] - v[f[:, 0]], axis=1)
        b = np.linalg.norm(v[f[:, 3]] - v[f[:, 1]], axis=1)
        return np.abs(a - b) / np.maximum(0.5 * (a + b), 1e-300), np.arange(f.shape[0])
