"""Fairness, E_fairness (paper Eqs. 12–13).

Second differences v_i − (v_a + v_b)/2 for every three consecutive vertices of every polyline
(which at a regular interior vertex are the two terms of Eq. 12, and along the boundary keep the
boundary curves fair as well), and the graph Laplacian v_i − mean(neighbours) at interior
singular vertices (Eq. 13).  The term is linear, so its Jacobian is constant.
"""

from __future__ import annotations

import numpy as np

from solver.core.energies.base import Layout, Term, xyz_cols


def fairness_stencils(mesh, *, boundary_polylines: bool = True):
    """Return (centres, neighbour lists) as flat arrays: triples and Laplacian stencils."""
    runs: list[np.ndarray] = []
    for fam in mesh.families:
        for pl in fam.polylines:
            v = pl.vertices
            if pl.closed:
                v = np.concatenate([v[-1:], v, v[:1]])
            if len(v) < 3:
                continue
            t = np.stack([v[1:-1], v[:-2], v[2:]], axis=1)
            if not boundary_polylines:
                t = t[~mesh.boundary_vertex_mask[t[:, 0]]]
            runs.append(t)
    triples = np.concatenate(runs) if runs else np.zeros((0, 3), np.int64)
    singular = np.flatnonzero(~mesh.boundary_vertex_mask & (mesh.valence != 4))
    return triples, singular


class Fairness(Term):
    """E_fairness; with ``uneven`` vertices (a trimmed mesh's cut points, which sit wherever the
    boundary crosses a line) the second differences that reach them use the spacing of
    ``mesh.vertices``, ``v_i − (l_b v_a + l_a v_b) / (l_a + l_b)``, which vanishes on any
    straight run however it is spaced, so fairness does not pull a cut point off the boundary."""

    def __init__(self, layout: Layout, mesh, *, boundary_polylines: bool = True, uneven=None):
        super().__init__(name="fair", constraint=False)
        self.layout = layout
        triples, singular = fairness_stencils(mesh, boundary_polylines=boundary_polylines)
        t = triples.shape[0]
        rows = [(3 * np.arange(t)[:, None] + np.arange(3)).ravel()] * 3  # one per stencil entry
        cols = [xyz_cols(0, triples[:, k]).ravel() for k in range(3)]
        wa = np.full(t, 0.5)
        if uneven is not None and len(uneven) and t:
            odd = np.zeros(mesh.n_vertices, bool)
            odd[np.asarray(uneven, np.int64)] = True
            sel = odd[triples].any(axis=1)
            v = mesh.vertices
            la = np.linalg.norm(v[triples[sel, 1]] - v[triples[sel, 0]], axis=1)
            lb = np.linalg.norm(v[triples[sel, 2]] - v[triples[sel, 0]], axis=1)
            wa[sel] = lb / np.maximum(la + lb, 1e-300)
        wa3 = np.repeat(wa, 3)
        vals = [np.ones(3 * t), -wa3, -(1.0 - wa3)]
        # Laplacian rows at singular vertices
        e = mesh.edges
        nb_center = np.concatenate([e[:, 0], e[:, 1]])
        nb_other = np.concatenate([e[:, 1], e[:, 0]])
        sel = np.isin(nb_center, singular)
        nb_center, nb_other = nb_center[sel], nb_other[sel]
        row_of = -np.ones(mesh.n_vertices, np.int64)
        row_of[singular] = t + np.arange(singular.size)
        base = row_of[nb_center]
        val = mesh.valence[nb_center].astype(float)
        rows.append((3 * row_of[singular][:, None] + np.arange(3)).ravel())
        cols.append(xyz_cols(0, singular).ravel())
        vals.append(np.ones(3 * singular.size))
        rows.append((3 * base[:, None] + np.arange(3)).ravel())
        cols.append(xyz_cols(0, nb_other).ravel())
        vals.append(np.repeat(-1.0 / val, 3))
        self.rows = np.concatenate(rows)
        self.cols = np.concatenate(cols)
        self._vals = np.concatenate(vals)
        self.n_residuals = 3 * (t + singular.size)
        self.n_triples = t
        self.n_singular = int(singular.size)

    def evaluate(self, x):
        xv = x[: 3 * self.layout.n_vertices]
        r = np.bincount(self.rows, weights=self._vals * xv[self.cols], minlength=self.n_residuals)
        return r, self._vals
