"""Small meshes shared by the solver tests."""

import numpy as np

from solver.core.mesh import QuadMesh


def grid(ni=6, nj=5, *, noise=0.0, seed=0, height=None):
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(ni, dtype=float), np.arange(nj, dtype=float), indexing="ij")
    z = np.zeros_like(x) if height is None else height(x, y)
    p = np.stack([x, y, z], -1)
    p += rng.normal(scale=noise, size=p.shape)
    return QuadMesh.from_grid(p)


def star(valence=5, rings=2, seed=0, noise=0.05):
    """A quad disk whose centre vertex is interior with the given valence (a singularity)."""
    rng = np.random.default_rng(seed)
    k = valence
    # vertices: centre, then for each ring r: 2k points (spokes and mid points)
    verts = [np.zeros(3)]
    idx = {}
    for r in range(1, rings + 1):
        for s in range(2 * k):
            ang = np.pi * s / k
            idx[(r, s)] = len(verts)
            verts.append(np.array([r * np.cos(ang), r * np.sin(ang), 0.1 * r * r]))
    faces = []
    for s in range(k):
        a, b, c = 2 * s, 2 * s + 1, (2 * s + 2) % (2 * k)
        faces.append([0, idx[(1, a)], idx[(1, b)], idx[(1, c)]])
        for r in range(1, rings):
            faces.append([idx[(r, a)], idx[(r + 1, a)], idx[(r + 1, b)], idx[(r, b)]])
            faces.append([idx[(r, b)], idx[(r + 1, b)], idx[(r + 1, c)], idx[(r, c)]])
    v = np.array(verts) + rng.normal(scale=noise, size=(len(verts), 3))
    return QuadMesh(v, np.array(faces))
