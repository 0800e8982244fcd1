"""Designer-style roofs for the tests and ``planarlines bench``, made the way designers' files
come: irregular Delaunay triangulations of curved, L-shaped and holed plans with their outline
sampled along the curve, scan noise of a few millimetres, millimetre units (made in code, not
shipped as example files)."""

import numpy as np
from scipy.spatial import Delaunay

from solver.core.surface import TriangleSurface


def roof_height(x, y):
    """A gentle synclastic roof with a wave, in metres (about 24 m x 18 m)."""
    return 5.0 - 0.015 * x**2 - 0.01 * y**2 + 0.3 * np.sin(0.2 * x + 0.5)


def dome_height(x, y):
    return np.sqrt(np.maximum(20.0**2 - x**2 - y**2, 0.0)) - 14.0


def _resample(loop: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a closed polygon at about ``spacing``, keeping its vertices (corners)."""
    out = []
    for a, b in zip(loop, np.roll(loop, -1, axis=0), strict=True):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        t = np.arange(k)[:, None] / k
        out.append(a + t * (b - a))
    return np.concatenate(out)


def _inside(p, outer, holes):
    from solver.pq.outline import points_inside

    return points_inside(p, [outer, *holes])


def delaunay_design(
    outer,
    holes=(),
    *,
    height=roof_height,
    spacing=0.45,
    noise=0.0,
    scale=1.0,
    seed=7,
    name="design",
):
    """A Delaunay triangulation of random points in a plan with the outline sampled along it.

    ``outer`` (and each hole) is a closed plan polygon ``(k, 2)``, sampled at ``spacing``;
    the interior gets random points about ``spacing`` apart (a jittered grid thinned at the
    outline); ``noise`` (in metres) is added to every coordinate of the interior points and
    to the heights of the outline's; ``scale`` converts the units (1000: millimetres).
    """
    rng = np.random.default_rng(seed)
    outer = np.asarray(outer, float)
    holes = [np.asarray(h, float) for h in holes]
    rim = [_resample(outer, spacing)] + [_resample(h, spacing) for h in holes]
    lo, hi = outer.min(axis=0), outer.max(axis=0)
    gx, gy = np.meshgrid(
        np.arange(lo[0], hi[0] + spacing, spacing), np.arange(lo[1], hi[1] + spacing, spacing)
    )
    p = np.column_stack([gx.ravel(), gy.ravel()])
    p = p + rng.uniform(-0.35, 0.35, p.shape) * spacing
    p = p[_inside(p, outer, holes)]
    from scipy.spatial import cKDTree

    rim_all = np.concatenate(rim)
    d, _ = cKDTree(rim_all).query(p)
    p = p[d > 0.6 * spacing]
    pts = np.concatenate([rim_all, p])
    tri = Delaunay(pts)
    c = pts[tri.simplices].mean(axis=1)
    s = tri.simplices[_inside(c, outer, holes)]
    e1, e2 = pts[s[:, 1]] - pts[s[:, 0]], pts[s[:, 2]] - pts[s[:, 0]]
    s = s[np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) > 1e-6 * spacing**2]  # no flat ones
    used = np.unique(s)
    remap = -np.ones(len(pts), np.int64)
    remap[used] = np.arange(used.size)
    q = pts[used]
    n_rim = rim_all.shape[0]
    z = height(q[:, 0], q[:, 1])
    if noise:
        interior = used >= n_rim
        q = q + rng.normal(scale=noise, size=q.shape) * interior[:, None]
        z = z + rng.normal(scale=noise, size=z.shape)
    v = np.column_stack([q, z]) * scale
    return TriangleSurface(v, remap[s], name=name)


def ellipse(a=12.0, b=9.0, k=160):
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    return np.column_stack([a * np.cos(t), b * np.sin(t)])


def rectangle(x0, x1, y0, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)


# an L-shaped plan and a courtyard (outer rectangle, its hole clockwise), in metres
L_PLAN = np.array([[-12, -9], [12, -9], [12, 0], [0, 0], [0, 9], [-12, 9]], float)
COURTYARD = (rectangle(-12, 12, -9, 9), [rectangle(-4, 4, -3, 3)[::-1]])


def designs() -> dict:
    """The designer-style test roofs by name."""
    return {
        "ellipse": delaunay_design(ellipse(), name="ellipse"),
        "l_plan": delaunay_design(L_PLAN, name="l_plan"),
        "courtyard": delaunay_design(*COURTYARD, name="courtyard"),
        "dome_noise": delaunay_design(
            ellipse(12.0, 12.0), height=dome_height, noise=0.003, name="dome_noise"
        ),
        "rectangle": delaunay_design(rectangle(-12, 12, -9, 9), name="rectangle"),
        "ellipse_mm": delaunay_design(ellipse(), scale=1000.0, name="ellipse_mm"),
    }


def funicular_vault(outer, holes=(), *, load=1.0, rise=3.0, spacing=0.6, name="vault"):
    """A compression vault on its walls: a Delaunay plan (as :func:`delaunay_design`, flat)
    form-found by the force density method with one force density on every edge, scaled so
    its crown rises ``rise`` under the plan ``load``; the whole boundary supported.

    Returns (surface, force densities per ``surface.edges``, support indices, vertex loads).
    """
    from solver.funicular.formfind import fdm

    plan = delaunay_design(outer, holes, height=lambda x, y: 0.0 * x, spacing=spacing, name=name)
    p, f = plan.vertices[:, :2], plan.faces
    e1, e2 = p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    loads = load * np.bincount(f.ravel(), np.repeat(area / 3.0, 3), minlength=p.shape[0])
    walls = np.unique(np.concatenate(plan.boundary_loops))
    z = fdm(plan.vertices, plan.edges, walls, 1.0, loads)[:, 2]
    w = np.full(plan.edges.shape[0], float(np.abs(z).max()) / rise)  # z scales as 1 / w
    v = fdm(plan.vertices, plan.edges, walls, w, loads)
    return TriangleSurface(v, f, name=name), w, walls, loads


def funicular_designs() -> dict:
    """Vaults on walls, on the curved, L-shaped and holed plans of :func:`designs`."""
    return {
        "ellipse": funicular_vault(ellipse(), name="ellipse vault"),
        "l_plan": funicular_vault(L_PLAN, name="L vault"),
        "courtyard": funicular_vault(*COURTYARD, name="courtyard vault"),
    }


SINGULAR_RADIUS = 15.0


def monkey_height(x, y):
    """A monkey saddle over a disc of radius 15 m, 6 m high at its centre: z = 6 + 6 (s³ −
    3 s t²) with s, t the plan over the radius.  It is flat at the centre and every horizontal
    direction is asymptotic somewhere (along the rays at 30° + k 60° it is a straight line)."""
    s, t = x / SINGULAR_RADIUS, y / SINGULAR_RADIUS
    return 6.0 + 6.0 * (s**3 - 3 * s * t * t)


def hill_height(x, y):
    """A gaussian hill 8 m high: a dome on top, saddle-shaped flanks around it."""
    return 8.0 * np.exp(-(x * x + y * y) / (2 * 6.0**2))


def singular_designs() -> dict:
    """Roofs that no single family of vertical planes fits (solver.pq.sectors), on irregular
    Delaunay triangulations of a disc: the monkey saddle and the gaussian hill."""
    disc = ellipse(SINGULAR_RADIUS, SINGULAR_RADIUS)
    return {
        "monkey": delaunay_design(disc, height=monkey_height, spacing=0.6, name="monkey"),
        "hill": delaunay_design(disc, height=hill_height, spacing=0.6, name="hill"),
    }


def _bump(x, y, cx, sigma):
    return np.exp(-((x - cx) ** 2 + y * y) / (2 * sigma * sigma))


def twin_saddles_height(x, y):
    """Two monkey-saddle twists 22 m apart on a long roof, 6 m high: each a monkey saddle
    (flat at its centre, every direction asymptotic around it) faded out by a gaussian of 7 m.
    One singular vertex between them leaves the planes of some sector along asymptotic
    directions or folds a face: the roof wants one at each twist (solver.pq.chain)."""
    z = np.full(np.shape(x), 6.0)
    for c in TWIN_CENTRES:
        s, t = (x - c[0]) / 10.0, y / 10.0
        z = z + 6.0 * _bump(x, y, c[0], 7.0) * (s**3 - 3 * s * t * t)
    return z


def twin_hills_height(x, y):
    """Two gaussian hills 5 m high and 22 m apart on a shallow dome: around each hill top its
    meridian planes fit (as on the single hill), so a pencil about each joined by a strip."""
    return (
        5.0 * _bump(x, y, TWIN_CENTRES[0][0], 6.0)
        + 5.0 * _bump(x, y, TWIN_CENTRES[1][0], 6.0)
        - 0.004 * (x * x + 2.0 * y * y)
    )


TWIN_CENTRES = ((-11.0, 0.0), (11.0, 0.0))


def twin_designs() -> dict:
    """Long roofs with two singular places, on irregular Delaunay triangulations of ellipses
    (52 x 26 m and 52 x 28 m): two monkey-saddle twists, and two hills (with
    :data:`TWIN_CENTRES` given as their singular vertices)."""
    return {
        "twin saddles": delaunay_design(
            ellipse(26.0, 13.0), height=twin_saddles_height, spacing=0.7, name="twin saddles"
        ),
        "twin hills": delaunay_design(
            ellipse(26.0, 14.0), height=twin_hills_height, spacing=0.7, name="twin hills"
        ),
    }
