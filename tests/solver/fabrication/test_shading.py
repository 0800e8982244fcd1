"""The shading study (Sec. 6.1, Fig. 22) against analytic ground truth."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.fabrication import shading
from solver.fabrication.shading import (
    GroundGrid,
    declination,
    elevation_azimuth,
    footprint_mask,
    light_fraction,
    rasterize,
    shadow_mask,
    shadow_polygons,
    solar_position,
    sun_directions,
)

EQUINOX = 80  # Spencer's declination is -0.07° on day 80


def _angle_deg(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


# ------------------------------------------------------------------------------- the sun
def test_declination_is_zero_at_the_equinoxes_and_extreme_at_the_solstices():
    assert abs(np.degrees(declination(EQUINOX))) < 0.1
    assert abs(np.degrees(declination(266))) < 0.3
    assert np.degrees(declination(172)) == pytest.approx(23.44, abs=0.1)
    assert np.degrees(declination(355)) == pytest.approx(-23.44, abs=0.1)


def test_sun_at_the_equinox():
    noon_equator = sun_directions(0.0, EQUINOX, [12.0])[0]
    assert _angle_deg(noon_equator, [0, 0, 1]) < 0.5
    elev, azim = elevation_azimuth(sun_directions(48.0, EQUINOX, [12.0]))
    assert elev[0] == pytest.approx(42.0, abs=0.5)
    assert azim[0] == pytest.approx(180.0, abs=1e-6)  # due south at noon in the north
    morning = sun_directions(0.0, EQUINOX, [6.0])[0]
    assert morning[0] > 0.99 and abs(np.degrees(np.arcsin(morning[2]))) < 0.5
    # at 48° N the 6 h sun sits on the horizon, due east (the elevation is just below 0)
    elev, azim = elevation_azimuth(solar_position(48.0, EQUINOX, [6.0, 18.0]))
    assert np.all(np.abs(elev) < 0.5)
    assert azim[0] == pytest.approx(90.0, abs=0.5) and azim[1] == pytest.approx(270.0, abs=0.5)


def test_sun_directions_are_unit_and_symmetric_about_noon():
    s = sun_directions(40.0, 172, np.linspace(7, 17, 11))
    assert s.shape == (11, 3) and s.dtype == np.float64
    assert np.allclose(np.linalg.norm(s, axis=1), 1.0)
    assert np.allclose(s[::-1] * [-1, 1, 1], s)  # the afternoon mirrors the morning
    assert np.all(np.diff(s[:, 0]) < 0)  # from the east to the west


def test_sun_below_the_horizon_and_bad_numbers_are_refused():
    with pytest.raises(InputError, match=r"below the horizon at 3 h \(elevation -\d"):
        sun_directions(48.0, 172, [12.0, 3.0])
    with pytest.raises(InputError, match="latitude"):
        sun_directions(91.0, 80, [12.0])
    for day in (0, 367, 80.5):
        with pytest.raises(InputError, match="day"):
            sun_directions(48.0, day, [12.0])
    with pytest.raises(InputError, match="hours"):
        sun_directions(48.0, 80, [np.nan])


# ------------------------------------------------------------------------------- shadows
def _square(z, lo=0.0, hi=1.0):
    return np.array([[lo, lo, z], [hi, lo, z], [hi, hi, z], [lo, hi, z]], float)


def test_shadow_of_a_horizontal_panel_is_shifted_by_its_height():
    h = 2.5
    pts = _square(h + 1.0, 0.0, 10.0)
    sun = np.array([-1.0, 0.0, 1.0]) / np.sqrt(2)  # 45° from the west
    sh = shadow_polygons(pts, [[0, 1, 2, 3]], sun, ground_z=1.0)
    assert sh.shape == (1, 4, 2)
    assert np.array_equal(sh[0], pts[:, :2] + [h, 0.0])
    with pytest.raises(InputError, match="horizon"):
        shadow_polygons(pts, [[0, 1, 2, 3]], [1.0, 0.0, 0.0], ground_z=0.0)


@pytest.mark.parametrize("resolution", [100, 400])
@pytest.mark.parametrize(
    ("sun", "lit"),
    [
        ([-1.0, 0.0, 1.0], lambda h, L: h / L),  # 45° from the west: shifted east by h
        # 45° from the south-west: shifted by h / √2 to the east and to the north
        ([-1.0, -1.0, np.sqrt(2)], lambda h, L: 1 - (L - h / np.sqrt(2)) ** 2 / L**2),
    ],
)
def test_light_fraction_of_a_panel_matches_the_overlap_area(sun, lit, resolution):
    h, L = 2.7, 10.0
    sun = np.asarray(sun) / np.linalg.norm(sun)
    shift = h / sun[2] * np.linalg.norm(sun[:2])
    sh = shadow_polygons(_square(h, 0.0, L), [[0, 1, 2, 3]], sun, ground_z=0.0)
    assert np.linalg.norm(sh[0, 0]) == pytest.approx(shift, rel=1e-12)
    footprint = [_square(0.0, 0.0, L)[:, :2]]
    got = light_fraction(sh, footprint, resolution=resolution)
    assert abs(got - lit(h, L)) <= 1.0 / resolution


def _beam_row(n, spacing, height, top, width):
    """Vertical strips of zero thickness in the planes x = k · spacing, hanging from z = top,
    spanning y in [-1, width + 1]; enough of them for a periodic shadow over x in
    [0, n · spacing] for suns down to 20°."""
    extra = int(np.ceil(top / np.tan(np.radians(20)) / spacing)) + 1
    xs = spacing * np.arange(-extra, n + extra + 1)
    pts, quads = [], []
    for k, x in enumerate(xs):
        pts += [
            [x, -1, top],
            [x, width + 1, top],
            [x, width + 1, top - height],
            [x, -1, top - height],
        ]
        quads.append(4 * k + np.arange(4))
    return np.array(pts, float), np.array(quads)


@pytest.mark.parametrize("elevation", [20.0, 35.0, 50.0, 70.0])
def test_beams_parallel_to_the_sun_let_the_light_through(elevation):
    """Fig. 22: a sun in the beams' planes leaves the ground lit; across them each beam's
    shadow is H / tan(e) wide."""
    n, spacing, height, top, width = 5, 2.0, 0.8, 4.0, 6.0
    pts, quads = _beam_row(n, spacing, height, top, width)
    footprint = [np.array([[0, 0], [n * spacing, 0], [n * spacing, width], [0, width]], float)]
    e = np.radians(elevation)
    along = [0.0, np.cos(e), np.sin(e)]
    across = [np.cos(e), 0.0, np.sin(e)]
    lit_along = light_fraction(shadow_polygons(pts, quads, along, ground_z=0), footprint)
    assert lit_along == 1.0
    lit_across = light_fraction(shadow_polygons(pts, quads, across, ground_z=0), footprint)
    expected = max(0.0, 1.0 - height / (spacing * np.tan(e)))
    assert abs(lit_across - expected) < 0.02
    # a sun in between shades in between
    mid = [np.cos(e) * np.sin(0.5), np.cos(e) * np.cos(0.5), np.sin(e)]
    lit_mid = light_fraction(shadow_polygons(pts, quads, mid, ground_z=0), footprint)
    assert lit_across - 0.02 <= lit_mid <= 1.0


# ------------------------------------------------------------------------------ rasteriser
def test_grid_covers_the_footprint_with_square_cells():
    grid = GroundGrid.around([np.array([[1.0, 2.0], [11.0, 2.0], [11.0, 5.0]])], resolution=40)
    assert grid.cell == pytest.approx(0.25)
    assert (grid.nx, grid.ny) == (40, 12)
    assert grid.extent == pytest.approx((1.0, 11.0, 2.0, 5.0))
    with pytest.raises(InputError, match="resolution"):
        GroundGrid.around([np.eye(2)], resolution=0)
    with pytest.raises(InputError, match="no area"):
        GroundGrid.around([np.zeros((3, 2))], resolution=10)


def test_rasterize_nonconvex_selfintersecting_and_mixed_polygons():
    grid = GroundGrid(0.0, 0.0, 0.01, 400, 400)
    dart = np.array([[0.0, 0.0], [4.0, 2.0], [0.0, 4.0], [1.0, 2.0]])  # non-convex, area 6
    bowtie = np.array([[0.0, 0.0], [4.0, 4.0], [4.0, 0.0], [0.0, 4.0]])  # two triangles, area 8
    triangle = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])  # area 8, padded to four corners
    for poly, area in ((dart, 6.0), (bowtie, 8.0)):
        got = rasterize(poly[None], grid).sum() * grid.cell_area
        assert got == pytest.approx(area, rel=0.01)
    assert rasterize(triangle[None], grid).sum() * grid.cell_area == pytest.approx(8.0, rel=0.01)
    both = rasterize([dart, triangle], grid)
    assert np.array_equal(both, rasterize(dart[None], grid) | rasterize(triangle[None], grid))
    # a sliver thinner than a cell darkens just the cells whose centres it covers
    off_centres = np.array([[[0.001, 0.0], [0.004, 0.0], [0.004, 4.0], [0.001, 4.0]]])
    assert not rasterize(off_centres, grid).any()
    on_centres = off_centres + [0.003, 0.0]  # x in [0.004, 0.007] holds the centres x = 0.005
    dark = rasterize(on_centres, grid)
    assert dark[:, 0].sum() == 400 and dark.sum() == 400


def test_rasterize_gives_the_same_mask_in_many_chunks(monkeypatch):
    rng = np.random.default_rng(3)
    centres = rng.uniform(0, 10, size=(300, 1, 2))
    quads = centres + rng.normal(scale=0.4, size=(300, 4, 2))
    grid = GroundGrid(0.0, 0.0, 0.05, 200, 200)
    whole = rasterize(quads, grid)
    monkeypatch.setattr(shading, "_CHUNK", 97)
    assert np.array_equal(rasterize(quads, grid), whole)
    assert 0 < whole.sum() < whole.size


def test_masks_share_the_footprint_grid():
    footprint = [_square(0.0, 0.0, 8.0)[:, :2]]
    sh = shadow_polygons(_square(2.0, 0.0, 8.0), [[0, 1, 2, 3]], [0, -1, 1], ground_z=0.0)
    fp, extent = footprint_mask(footprint, resolution=80)
    dark, extent2 = shadow_mask(sh, footprint, resolution=80)
    assert fp.shape == dark.shape == (80, 80) and extent == extent2 == (0.0, 8.0, 0.0, 8.0)
    assert fp.all()
    # a sun in the south moves the shadow 2 m north: the southern quarter (rows of small y)
    # is lit
    assert not dark[:20].any() and dark[20:].all()


def test_rasterize_matches_a_cell_by_cell_crossing_test():
    """The scanline fill against the plain even-odd test at every cell centre."""
    rng = np.random.default_rng(7)
    centres = rng.uniform(-1, 11, size=(60, 1, 2))
    polys = centres + rng.normal(scale=1.5, size=(60, 5, 2))  # non-convex, self-intersecting
    grid = GroundGrid(0.0, 0.0, 0.1, 100, 90)
    x = grid.x0 + (np.arange(grid.nx) + 0.5) * grid.cell
    y = grid.y0 + (np.arange(grid.ny) + 0.5) * grid.cell
    px, py = np.meshgrid(x, y)
    expected = np.zeros(grid.shape, bool)
    for poly in polys:
        inside = np.zeros(grid.shape, bool)
        for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            straddle = (a[1] > py) != (b[1] > py)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_cross = a[0] + (py - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            inside ^= straddle & (px < x_cross)
        expected |= inside
    got = rasterize(polys, grid)
    assert np.array_equal(got, expected)
    assert 0 < got.sum() < got.size
