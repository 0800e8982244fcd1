"""Static equilibrium with vertical loads, E_static (paper Eq. 11).

Convention (used everywhere in planarlines): at every free (unsupported) vertex i,

    Σ_j w_ij (v_i − v_j) = (0, 0, p_i),

with p_i > 0 a downward (gravity) load and w_ij > 0 compression, w_ij < 0 tension (Section 3.1).
Supports carry no equilibrium condition.  A force density per edge is an auxiliary variable.
With a sign constraint the variable is u_ij and w_ij = ±u_ij² (compression-only: +, tension-only:
−), which keeps the constraint quadratic in the spirit of Tang et al. 2014.

Loads come from an area load times the barycentric vertex area (a quarter of each incident
quad, a polygon's area over its corners; of the surface or of its top view), as functions of
the current vertices whose derivative is part of the Jacobian, or are given per vertex.  The
violation at a free vertex is the length of its force residual over the mean load (the
residuals are in units of the mean load).
"""

from __future__ import annotations

import numpy as np

from solver.core.energies.base import Layout, Term


class Equilibrium(Term):
    def __init__(
        self,
        layout: Layout,
        mesh,
        free: np.ndarray,
        *,
        sign: int = 0,
        loads: np.ndarray | None = None,
        area_load: float | None = None,
        plan_area: bool = False,
        load_scale: float = 1.0,
        length_scale: float = 1.0,
    ):
        super().__init__(name="static", measure="equilibrium", element="vertex")
        self.layout = layout
        self.mesh = mesh
        self.sign = int(sign)
        self.free = np.asarray(free, np.int64)
        self.area_load = area_load
        self.plan_area = plan_area
        self.load_scale = load_scale
        self.length_scale = length_scale
        n = mesh.n_vertices
        self.row_of = -np.ones(n, np.int64)
        self.row_of[self.free] = np.arange(self.free.size)
        e = mesh.edges
        # (vertex i, other j, edge e, sign of v_i - v_j) for both ends of every edge
        vi = np.concatenate([e[:, 0], e[:, 1]])
        vj = np.concatenate([e[:, 1], e[:, 0]])
        ee = np.concatenate([np.arange(len(e)), np.arange(len(e))])
        keep = self.row_of[vi] >= 0
        self.vi, self.vj, self.ee = vi[keep], vj[keep], ee[keep]
        r = 3 * self.row_of[self.vi][:, None] + np.arange(3)  # (k, 3)
        self.n_residuals = 3 * self.free.size
        self.rows = np.concatenate([r.ravel(), r.ravel(), r.ravel()])
        self.cols = np.concatenate(
            [
                (3 * self.vi[:, None] + np.arange(3)).ravel(),
                (3 * self.vj[:, None] + np.arange(3)).ravel(),
                np.repeat(layout.off_force + self.ee, 3),
            ]
        )
        self.loads = np.zeros(n) if loads is None else np.asarray(loads, np.float64).copy()
        if area_load is not None:
            # loads follow the geometry: d p_i / d v enters the Jacobian (Newton, not lagged)
            f = mesh.faces
            vf = np.repeat(np.arange(f.shape[0]), 4)
            corner_v = f.ravel()
            keep = self.row_of[corner_v] >= 0
            self.load_vertex = corner_v[keep]  # the loaded vertex i
            self.load_face = vf[keep]  # a face around it
            rr = 3 * self.row_of[self.load_vertex] + 2
            cc = 3 * f[self.load_face][:, :, None] + np.arange(3)  # (k, 4 corners, 3)
            self.rows = np.concatenate([self.rows, np.repeat(rr, 12)])
            self.cols = np.concatenate([self.cols, cc.reshape(-1)])
            # the polygons' loads too: (loaded corner a, any corner b) of each polygon
            flat, _, _, pid = mesh.polygon_corners()
            sizes = np.bincount(pid, minlength=mesh.n_polygons)
            start = (np.cumsum(sizes) - sizes)[pid]  # each corner's polygon's first corner
            per = sizes[pid]
            pa = np.repeat(np.arange(flat.size), per)
            pb = start[pa] + np.arange(pa.size) - np.repeat(np.cumsum(per) - per, per)
            keep = self.row_of[flat[pa]] >= 0
            self.poly_a, self.poly_b = pa[keep], pb[keep]
            self.poly_share = 1.0 / per[self.poly_b]  # a polygon's area over its corners
            rr = 3 * self.row_of[flat[self.poly_a]] + 2
            cc = 3 * flat[self.poly_b][:, None] + np.arange(3)
            self.rows = np.concatenate([self.rows, np.repeat(rr, 3)])
            self.cols = np.concatenate([self.cols, cc.reshape(-1)])

    def forces(self, x: np.ndarray) -> np.ndarray:
        u = self.layout.force(x)
        return u if self.sign == 0 else self.sign * u * u

    def update(self, x):
        self._update_loads(self.layout.vertices(x))

    def _update_loads(self, v):
        if self.area_load is not None:
            areas = self.mesh.vertex_areas(v, plan=self.plan_area)  # scaled units
            self.loads = self.area_load * areas * self.length_scale**2 / self.load_scale

    def evaluate(self, x):
        v = self.layout.vertices(x)
        self._update_loads(v)
        u = self.layout.force(x)
        w = self.forces(x)
        d = v[self.vi] - v[self.vj]  # (k, 3)
        we = w[self.ee]
        contrib = we[:, None] * d
        rows = self.row_of[self.vi]
        res: np.ndarray = np.stack(
            [np.bincount(rows, weights=contrib[:, c], minlength=self.free.size) for c in range(3)],
            1,
        )
        res[:, 2] -= self.loads[self.free]
        dwdu = np.ones_like(we) if self.sign == 0 else 2.0 * self.sign * u[self.ee]
        vals = [np.repeat(we, 3), np.repeat(-we, 3), (dwdu[:, None] * d).ravel()]
        if self.area_load is not None:
            vals.append(-self._load_gradient(v).reshape(-1))
            vals.append(-self._polygon_load_gradient(v).reshape(-1))
        return res.ravel(), np.concatenate(vals)

    def _polygon_load_gradient(self, v: np.ndarray) -> np.ndarray:
        """d p_a / d (corner b) for the (loaded corner a, corner b) pairs of the polygons,
        shape (k, 3), in scaled units: p_a = load · A / (corners), A = |n| / 2 with
        n = Σ v_k × v_{k+1}, so dA/dv_b = n̂ × (v_{b−1} − v_{b+1}) / 2."""
        if self.poly_a.size == 0:
            return np.zeros((0, 3))
        flat, prv, nxt, pid = self.mesh.polygon_corners()
        if self.plan_area:
            v = v.copy()
            v[:, 2] = 0.0
        n = self.mesh.polygon_vector_areas(v)
        if self.plan_area:
            nhat = np.zeros_like(n)
            nhat[:, 2] = np.sign(n[:, 2])
        else:
            nhat = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        b = self.poly_b
        g = 0.5 * np.cross(nhat[pid[b]], v[prv[b]] - v[nxt[b]])
        assert self.area_load is not None  # only called with area loads
        factor = self.area_load * self.length_scale**2 / self.load_scale
        return (factor * self.poly_share)[:, None] * g

    def _load_gradient(self, v: np.ndarray) -> np.ndarray:
        """d p_i / d (corners of each incident face), shape (k, 4, 3), in scaled units."""
        f = self.mesh.faces[self.load_face]
        d1 = v[f[:, 2]] - v[f[:, 0]]
        d2 = v[f[:, 3]] - v[f[:, 1]]
        c = np.cross(d1, d2)
        if self.plan_area:
            chat = np.zeros_like(c)
            chat[:, 2] = np.sign(c[:, 2])
        else:
            chat = c / np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-300)
        # A = |d1 x d2| / 2: dA/dd1 = (d2 x ĉ)/2, dA/dd2 = (ĉ x d1)/2
        g1 = 0.5 * np.cross(d2, chat)
        g2 = 0.5 * np.cross(chat, d1)
        assert self.area_load is not None  # only called with area loads
        factor = self.area_load * self.length_scale**2 / self.load_scale / 4.0
        return factor * np.stack([-g1, -g2, g1, g2], axis=1)

    def violation(self, x):
        r, _ = self.evaluate(x)
        return np.linalg.norm(r.reshape(-1, 3), axis=1), self.free
