"""Procedural reference surfaces for pipeline tests (none of them is a shipped example)."""

import numpy as np

from solver.core.surface import TriangleSurface
from solver.pq.curvature import height_field_curvature


def height_field_surface(f, *, half=(12.0, 9.0), n=70, ellipse=True, seed=0, name="procedural"):
    """Triangulate z = f(x, y) over an ellipse (or rectangle) with a slightly jittered grid."""
    rng = np.random.default_rng(seed)
    ax, ay = half
    x, y = np.meshgrid(np.linspace(-ax, ax, n), np.linspace(-ay, ay, n), indexing="ij")
    h = 2 * ax / (n - 1)
    x = x + rng.uniform(-0.15, 0.15, x.shape) * h
    y = y + rng.uniform(-0.15, 0.15, y.shape) * h
    inside = (x / ax) ** 2 + (y / ay) ** 2 <= 1.0 if ellipse else np.ones_like(x, bool)
    idx = -np.ones(x.shape, np.int64)
    idx[inside] = np.arange(inside.sum())
    tris = []
    for a, b, c in (((0, 0), (1, 0), (1, 1)), ((0, 0), (1, 1), (0, 1))):
        ia = idx[a[0] : n - 1 + a[0], a[1] : n - 1 + a[1]]
        ib = idx[b[0] : n - 1 + b[0], b[1] : n - 1 + b[1]]
        ic = idx[c[0] : n - 1 + c[0], c[1] : n - 1 + c[1]]
        ok = (ia >= 0) & (ib >= 0) & (ic >= 0)
        tris.append(np.stack([ia[ok], ib[ok], ic[ok]], 1))
    faces = np.concatenate(tris)
    v = np.stack([x[inside], y[inside], f(x[inside], y[inside])], 1)
    return TriangleSurface(v, faces, name=name)


def random_roof(seed):
    """A smooth roof of random positive or negative curvature, with a gentle random wave."""
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0.01, 0.03, 2) * rng.choice([-1, 1], 2)
    c = rng.uniform(-0.004, 0.004)
    amp, k, ph = rng.uniform(0.1, 0.3), rng.uniform(0.1, 0.2), rng.uniform(0, 2 * np.pi)

    def f(x, y):
        return 4.0 - a * x**2 - b * y**2 + c * x * y + amp * np.sin(k * x + ph)

    return height_field_surface(f, seed=seed, name=f"random-roof-{seed}")


def grid_surface(height, n, half=2.0, *, jitter=0.3, seed=0, hole=None):
    """A jittered triangulated height field over [-half, half]^2, minus the triangles whose
    barycentre falls in the box ``hole = (x0, x1, y0, y1)``."""
    xs = np.linspace(-half, half, n)
    x, y = np.meshgrid(xs, xs, indexing="ij")
    rng = np.random.default_rng(seed)
    step = xs[1] - xs[0]
    interior = (np.abs(x) < half) & (np.abs(y) < half)
    x = x + jitter * step * rng.uniform(-1, 1, x.shape) * interior
    y = y + jitter * step * rng.uniform(-1, 1, y.shape) * interior
    v = np.stack([x.ravel(), y.ravel(), height(x, y).ravel()], 1)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = (
        idx[:-1, :-1].ravel(),
        idx[1:, :-1].ravel(),
        idx[1:, 1:].ravel(),
        idx[:-1, 1:].ravel(),
    )
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    if hole is not None:
        bc = v[faces].mean(1)
        x0, x1, y0, y1 = hole
        inside = (bc[:, 0] > x0) & (bc[:, 0] < x1) & (bc[:, 1] > y0) & (bc[:, 1] < y1)
        faces = faces[~inside]
    return TriangleSurface(v, faces)


def height_field(f, n=31, half=1.0):
    """A triangulated grid over [-half, half]^2 lifted by z = f(x, y)."""
    x, y = np.meshgrid(np.linspace(-half, half, n), np.linspace(-half, half, n))
    v = np.column_stack([x.ravel(), y.ravel(), f(x, y).ravel()])
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1))
    a = (j * n + i).ravel()
    faces = np.concatenate(
        [np.column_stack([a, a + 1, a + n + 1]), np.column_stack([a, a + n + 1, a + n])]
    )
    return TriangleSurface(v, faces)


def saddle(n=31, c=2.0):
    """z = (x² − y²) / c with its exact curvature at the face barycentres."""
    surface = height_field(lambda x, y: (x * x - y * y) / c, n)
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    one = np.ones_like(x)
    curv = height_field_curvature(
        b[:, :2], 2 * x / c, -2 * y / c, 2 / c * one, 0 * one, -2 / c * one, z=(x * x - y * y) / c
    )
    return surface, curv


def dome(n=31, a=3.0):
    """The elliptic paraboloid z = −(x² + y²) / a with exact curvature."""
    surface = height_field(lambda x, y: -(x * x + y * y) / a, n)
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    one = np.ones_like(x)
    curv = height_field_curvature(
        b[:, :2], -2 * x / a, -2 * y / a, -2 / a * one, 0 * one, -2 / a * one, z=b[:, 2]
    )
    return surface, curv
