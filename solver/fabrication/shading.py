"""The shading study: the shadows a roof's planar beams (and panels) cast on the ground.

Paper Sec. 6.1, Fig. 22: the planes of the planar polylines can be chosen parallel to the
sunlight at chosen times of the day, so that the support structure lets the light through
then; planes orthogonal to the light shade the most.  This module measures that effect.

* :func:`sun_directions` — where the sun is (declination by Spencer's Fourier series, hour
  angle 15° per hour of local solar time), as unit vectors from the ground to the sun in the
  frame x = east, y = north, z = up; :func:`solar_position` is the same without the horizon
  check and :func:`elevation_azimuth` turns directions back into angles;
* :func:`shadow_polygons` — beam strips or panels projected along the sunlight onto the
  horizontal ground plane z = ground_z;
* :class:`GroundGrid`, :func:`rasterize`, :func:`footprint_mask`, :func:`shadow_mask` and
  :func:`light_fraction` (:func:`lit_fraction` from two masks) — the ground under the roof
  (its top view) sampled at cell centres, and the share of it that no shadow covers.

The rasteriser samples each cell at its centre with the even-odd rule, so it takes non-convex,
self-intersecting and degenerate polygons alike: a beam strip seen edge-on projects to a sliver
that darkens exactly the cells whose centres it covers, and a strip of zero thickness seen
exactly edge-on (the sun in its plane) darkens none.  It is a vectorised scanline fill: every
polygon meets only the grid rows of its bounding box, in chunks of about a million (polygon,
row) pairs; there is no Python loop over cells or polygons.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.core.errors import InputError

__all__ = [
    "GroundGrid",
    "declination",
    "elevation_azimuth",
    "footprint_mask",
    "light_fraction",
    "lit_fraction",
    "pad_polygons",
    "rasterize",
    "shadow_mask",
    "shadow_polygons",
    "solar_position",
    "sun_directions",
]

#: (polygon, grid row) pairs :func:`rasterize` handles at once: bounds its memory (~0.3 GB).
_CHUNK = 1 << 20


# -------------------------------------------------------------------------------- the sun
def declination(day_of_year) -> np.ndarray:
    """The sun's declination δ [rad] on a day of the year (1 = 1 January).

    Spencer's Fourier series (J. W. Spencer, "Fourier series representation of the position of
    the sun", Search 2(5), 1971), accurate to about 0.035°, with the day angle
    Γ = 2π (d − 1) / 365.  It crosses zero near day 80 (the March equinox) and day 266.
    """
    d = np.asarray(day_of_year, np.float64)
    g = 2.0 * np.pi * (d - 1.0) / 365.0
    return (
        0.006918
        - 0.399912 * np.cos(g)
        + 0.070257 * np.sin(g)
        - 0.006758 * np.cos(2 * g)
        + 0.000907 * np.sin(2 * g)
        - 0.002697 * np.cos(3 * g)
        + 0.00148 * np.sin(3 * g)
    )


def _check_place_and_day(latitude_deg, day_of_year) -> tuple[float, int]:
    lat = float(latitude_deg)
    if not (np.isfinite(lat) and -90.0 <= lat <= 90.0):
        raise InputError(f"latitude {latitude_deg!r}: must be a number of degrees in [-90, 90]")
    day = float(day_of_year)
    if not (np.isfinite(day) and day == int(day) and 1 <= day <= 366):
        raise InputError(f"day of the year {day_of_year!r}: must be a whole number in 1..366")
    return lat, int(day)


def solar_position(latitude_deg: float, day_of_year: int, hours) -> np.ndarray:
    """Unit vectors (k, 3) from the ground to the sun, below the horizon or not.

    The frame is x = east, y = north, z = up at ``latitude_deg``; ``hours`` (k,) is local
    solar time (12.0 = solar noon).  With the declination δ (:func:`declination`) and the hour
    angle h = 15° (t − 12), the direction is the sun's position on the celestial sphere,
    (cos δ cos h, cos δ sin h, sin δ) in the equatorial frame, turned into the local horizon
    frame (the spherical astronomy formulas):

        east  = −cos δ sin h
        north =  cos φ sin δ − sin φ cos δ cos h
        up    =  sin φ sin δ + cos φ cos δ cos h  (= sin of the elevation)

    A negative ``up`` is a sun below the horizon; :func:`sun_directions` refuses those.
    """
    lat, day = _check_place_and_day(latitude_deg, day_of_year)
    t = np.atleast_1d(np.asarray(hours, np.float64)).reshape(-1)
    if not np.isfinite(t).all():
        raise InputError("hours: every time of day must be a finite number")
    phi = np.radians(lat)
    delta = float(declination(day))
    h = np.radians(15.0 * (t - 12.0))
    east = -np.cos(delta) * np.sin(h)
    north = np.cos(phi) * np.sin(delta) - np.sin(phi) * np.cos(delta) * np.cos(h)
    up = np.sin(phi) * np.sin(delta) + np.cos(phi) * np.cos(delta) * np.cos(h)
    return np.column_stack([east, north, up])


def sun_directions(latitude_deg: float, day_of_year: int, hours) -> np.ndarray:
    """Unit vectors (k, 3) from the ground to the sun, for times when the sun is up.

    Parameters
    ----------
    latitude_deg : float
        Geographic latitude in [-90, 90] (north positive).
    day_of_year : int
        1..366 (1 = 1 January); the declination is Spencer's series (:func:`declination`).
    hours : array_like
        Local solar times (12.0 = solar noon), hour angle 15° per hour.

    Returns
    -------
    ndarray (k, 3)
        Directions in the frame x = east, y = north, z = up (see :func:`solar_position`).

    Raises
    ------
    InputError
        For a latitude or day out of range, or if the sun is at or below the horizon at one
        of the times (naming the first such time and its elevation): a sun that is not up
        casts no shadow on the ground.  Use :func:`solar_position` to choose the times first.
    """
    s = solar_position(latitude_deg, day_of_year, hours)
    down = np.flatnonzero(s[:, 2] <= 0.0)
    if down.size:
        k = int(down[0])
        t = float(np.atleast_1d(np.asarray(hours, np.float64)).reshape(-1)[k])
        elev = float(np.degrees(np.arcsin(np.clip(s[k, 2], -1.0, 1.0))))
        raise InputError(
            f"the sun is below the horizon at {t:g} h (elevation {elev:.1f}°) on day "
            f"{int(day_of_year)} at latitude {float(latitude_deg):g}°"
        )
    return s


def elevation_azimuth(directions) -> tuple[np.ndarray, np.ndarray]:
    """Elevation above the horizon and azimuth (clockwise from north: 90° = east) in degrees.

    ``directions`` (k, 3) in the frame x = east, y = north, z = up; they need not be unit.
    """
    s = np.asarray(directions, np.float64).reshape(-1, 3)
    norm = np.linalg.norm(s, axis=1)
    if not (np.isfinite(s).all() and (norm > 0).all()):
        raise InputError("sun direction: must be three finite numbers, not all zero")
    elevation = np.degrees(np.arcsin(np.clip(s[:, 2] / norm, -1.0, 1.0)))
    azimuth = np.degrees(np.arctan2(s[:, 0], s[:, 1])) % 360.0
    return elevation, azimuth


# ----------------------------------------------------------------------------- projection
def shadow_polygons(points, quads, sun, *, ground_z: float) -> np.ndarray:
    """The polygons' shadows on the ground z = ``ground_z``: (q, n, 2) x, y per corner.

    A point p goes along the sunlight to p − (p_z − ground_z) / s_z · s, where ``sun`` s
    points from the ground to the sun (it need not be unit).

    Parameters
    ----------
    points : (p, 3) array_like
        Corner positions (beam strips' points, or the mesh's vertices for panels).
    quads : (q, 4) array_like of int
        Corner indices per polygon; any (q, n) works (pad shorter polygons by repeating their
        last index, :func:`pad_polygons`).
    sun : (3,) array_like
        Direction to the sun with s_z > 0.
    ground_z : float
        Height of the ground plane.

    Raises
    ------
    InputError
        If the sun is not above the horizon (s_z ≤ 0) or an index is out of range.
    """
    s = np.asarray(sun, np.float64).reshape(-1)
    if s.shape != (3,) or not np.isfinite(s).all():
        raise InputError(f"sun direction {np.asarray(sun).tolist()}: must be three finite numbers")
    if not s[2] > 0.0:
        raise InputError(
            f"sun direction {s.tolist()}: points at or below the horizon (z must be > 0)"
        )
    p = np.asarray(points, np.float64).reshape(-1, 3)
    q = np.asarray(quads, np.int64)
    if q.ndim != 2:
        raise InputError(f"quads: expected a (q, n) index array, got shape {q.shape}")
    if q.size and (q.min() < 0 or q.max() >= p.shape[0]):
        raise InputError(f"quads: an index is out of range (there are {p.shape[0]} points)")
    # the ground point of each corner, then only its x, y
    ground = p[:, :2] - np.outer((p[:, 2] - float(ground_z)) / s[2], s[:2])
    return ground[q]


def pad_polygons(polygons) -> np.ndarray:
    """Polygons of different sizes as one (q, n_max, ...) array, each padded by its last row.

    A repeated corner adds a zero-length edge, which the even-odd rule of :func:`rasterize`
    (and a projection) ignores.  Works for index polygons ((n_i,) each) and coordinate
    polygons ((n_i, 2) each); an array that is already (q, n, ...) is returned as is.
    """
    if isinstance(polygons, np.ndarray):
        return polygons
    items = [np.asarray(pg) for pg in polygons]
    if not items:
        return np.zeros((0, 0))
    n_max = max(len(pg) for pg in items)
    if any(len(pg) == 0 for pg in items):
        raise InputError("polygons: a polygon has no corners")
    return np.stack(
        [np.concatenate([pg, np.repeat(pg[-1:], n_max - len(pg), axis=0)]) for pg in items]
    )


# ----------------------------------------------------------------------------- the ground
@dataclass(frozen=True)
class GroundGrid:
    """A regular grid of square cells on the ground: ``nx`` × ``ny`` cells of side ``cell``
    from the corner (``x0``, ``y0``); masks on it are (ny, nx), row j at y, column i at x."""

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int

    @classmethod
    def around(cls, polygons, *, resolution: int = 400) -> GroundGrid:
        """The grid over the polygons' bounding box, ``resolution`` cells across its larger
        side (the smaller side gets as many cells as it needs to be covered)."""
        if isinstance(resolution, bool) or int(resolution) != resolution or resolution < 1:
            raise InputError(f"resolution {resolution!r}: must be a whole number ≥ 1")
        xy = _polygon_xy(polygons).reshape(-1, 2)
        if xy.shape[0] == 0:
            raise InputError("footprint: no polygons")
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        size = float((hi - lo).max())
        if not size > 0.0:
            raise InputError("footprint: the polygons cover no area (their top view is a point)")
        cell = size / int(resolution)
        n = np.maximum(np.ceil((hi - lo) / cell - 1e-9), 1).astype(np.int64)
        return cls(float(lo[0]), float(lo[1]), cell, int(n[0]), int(n[1]))

    @property
    def shape(self) -> tuple[int, int]:
        return self.ny, self.nx

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the cells (matplotlib's ``imshow`` extent)."""
        return (self.x0, self.x0 + self.nx * self.cell, self.y0, self.y0 + self.ny * self.cell)

    @property
    def cell_area(self) -> float:
        return self.cell * self.cell


def _polygon_xy(polygons) -> np.ndarray:
    xy = np.asarray(pad_polygons(polygons), np.float64)
    if xy.size == 0:
        return np.zeros((0, 1, 2))
    if xy.ndim != 3 or xy.shape[2] < 2:
        raise InputError(f"polygons: expected (q, n, 2) corners, got shape {xy.shape}")
    xy = xy[..., :2]
    if not np.isfinite(xy).all():
        raise InputError("polygons: a corner is not a finite number")
    return xy


def rasterize(polygons, grid: GroundGrid) -> np.ndarray:
    """Cells of ``grid`` whose centre lies in any of the polygons: bool (ny, nx).

    ``polygons`` is (q, n, 2) or a list of (n_i, 2) arrays (a third coordinate is ignored).
    A scanline fill sampled at the cell centres with the even-odd rule, so non-convex,
    self-intersecting and degenerate polygons are fine, and a sliver thinner than a cell
    darkens just the cells whose centres it covers (possibly none).  For every polygon and
    every grid row its bounding box spans, the row's centre line crosses the polygon's edges at
    sorted x₀ ≤ x₁ ≤ …; the cells with centres in [x₀, x₁), [x₂, x₃), … are inside.  Those runs
    go into a per-row difference array (+1 where a run starts, −1 where it ends) whose running
    sum counts the polygons covering each cell; no Python loop over cells or polygons.
    """
    poly = _polygon_xy(polygons)
    mask = np.zeros(grid.shape, bool)
    if poly.shape[0] == 0:
        return mask
    c, nx, n = grid.cell, grid.nx, poly.shape[1]
    if n < 3:
        return mask  # a point or a segment covers no area
    lo, hi = poly.min(axis=1), poly.max(axis=1)
    # the first and last row whose centre y0 + (j + ½) c lies in [lo, hi], clipped to the grid
    j0 = np.maximum(np.ceil((lo[:, 1] - grid.y0) / c - 0.5), 0).astype(np.int64)
    j1 = np.minimum(np.floor((hi[:, 1] - grid.y0) / c - 0.5), grid.ny - 1).astype(np.int64)
    on_grid = (j1 >= j0) & (hi[:, 0] >= grid.x0) & (lo[:, 0] <= grid.x0 + nx * c)
    keep = np.flatnonzero(on_grid)
    if keep.size == 0:
        return mask
    poly, j0 = poly[keep], j0[keep]
    rows = j1[keep] - j0 + 1
    ends = np.cumsum(rows)
    # consecutive runs of polygons with about _CHUNK (polygon, row) pairs each
    cuts = np.searchsorted(ends, np.arange(_CHUNK, int(ends[-1]), _CHUNK), side="left") + 1
    bounds = np.unique(np.concatenate([[0], cuts, [poly.shape[0]]]))
    size = grid.ny * (nx + 1)
    runs = np.zeros(size, np.int64)
    # edge e runs from corner e to corner e + 1; it crosses a row's centre line y when
    # y_low <= y < y_high (half-open, so a corner on the line counts once and a horizontal
    # edge never), at x = ax + (y − ay) · slope
    ax, ay = poly[..., 0], poly[..., 1]
    bx, by = np.roll(ax, -1, axis=1), np.roll(ay, -1, axis=1)
    y_low, y_high = np.minimum(ay, by), np.maximum(ay, by)
    slope = (bx - ax) / np.where(y_high > y_low, by - ay, 1.0)
    pairs = n // 2
    for start, stop in zip(bounds[:-1], bounds[1:], strict=False):
        cnt = rows[start:stop]
        owner = np.repeat(np.arange(start, stop), cnt)
        row = j0[owner] + np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        py = (grid.y0 + (row + 0.5) * c)[:, None]
        crosses = (y_low[owner] <= py) & (py < y_high[owner])
        x = np.where(crosses, ax[owner] + (py - ay[owner]) * slope[owner], np.inf)
        x.sort(axis=1)
        x_in, x_out = x[:, 0 : 2 * pairs : 2], x[:, 1 : 2 * pairs : 2]
        # cells i with x_in <= x0 + (i + ½) c < x_out
        i_in = np.clip(np.ceil((x_in - grid.x0) / c - 0.5), 0, nx).astype(np.int64)
        i_out = np.clip(np.ceil((x_out - grid.x0) / c - 0.5), 0, nx).astype(np.int64)
        run = np.isfinite(x_out) & (i_out > i_in)
        base = (row * (nx + 1))[:, None]
        runs += np.bincount((base + i_in)[run], minlength=size)
        runs -= np.bincount((base + i_out)[run], minlength=size)
    covered = np.cumsum(runs.reshape(grid.ny, nx + 1), axis=1)[:, :nx]
    return covered > 0


def footprint_mask(
    footprint_polygons, *, resolution: int = 400
) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The ground under the roof (the union of the top-view polygons, e.g. the mesh faces' x, y)
    rasterised on :meth:`GroundGrid.around` the footprint: (mask (ny, nx), extent)."""
    grid = GroundGrid.around(footprint_polygons, resolution=resolution)
    return rasterize(footprint_polygons, grid), grid.extent


def shadow_mask(
    shadow_quads, footprint_polygons, *, resolution: int = 400
) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The shadows (q, 4, 2) from :func:`shadow_polygons` rasterised on the footprint's grid
    (the same grid as :func:`footprint_mask`): (mask (ny, nx), extent).  Shadow outside the
    footprint's bounding box is cut off."""
    grid = GroundGrid.around(footprint_polygons, resolution=resolution)
    return rasterize(shadow_quads, grid), grid.extent


def lit_fraction(shadow: np.ndarray, footprint: np.ndarray) -> float:
    """The share of the footprint's cells that no shadow covers (two masks on one grid)."""
    total = int(np.count_nonzero(footprint))
    if total == 0:
        raise InputError("footprint: covers no cell of the grid")
    return float(np.count_nonzero(footprint & ~shadow) / total)


def light_fraction(shadow_quads, footprint_polygons, *, resolution: int = 400) -> float:
    """The fraction of the ground under the roof that is lit (Sec. 6.1, Fig. 22).

    Parameters
    ----------
    shadow_quads : (q, 4, 2) array_like
        Shadows on the ground (:func:`shadow_polygons`); any (q, n, 2) works.
    footprint_polygons : list of (n_i, 2) arrays or (m, n, 2) array
        The roof's top view (e.g. the mesh faces' x, y); their union is the ground studied.
    resolution : int
        Cells across the footprint's larger side (cells are square).

    Returns
    -------
    float
        Lit cells of the footprint over all its cells, sampled at cell centres: a shadow edge
        moves the result by at most half a cell, so the error is about 1 / resolution.
    """
    grid = GroundGrid.around(footprint_polygons, resolution=resolution)
    return lit_fraction(rasterize(shadow_quads, grid), rasterize(footprint_polygons, grid))
