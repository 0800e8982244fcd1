"""Write the example roof surfaces into ``resources/examples/`` (the built-in examples).

Run ``python -m resources.make_examples`` (optionally ``--out DIR``).  Every example is a
height field ``z = f(x, y)`` over an open disk-like footprint 28-36 m across (metres, z up),
triangulated with 5,000-7,000 triangles whose normals point up, and written as OBJ with six
decimals.  The height functions are kept here (:data:`HEIGHTS`) so that tests can compare the
meshes with the smooth surfaces they sample.
"""

from __future__ import annotations

import argparse
import pathlib
from collections.abc import Callable

import numpy as np
from scipy.spatial import Delaunay

from solver.core.surface import TriangleSurface

EXAMPLES_DIR = pathlib.Path(__file__).resolve().parent / "examples"


# ---------------------------------------------------------------------------- footprints
def _rectangle(width: float, depth: float, cells_x: int, cells_y: int):
    """A rectangle triangulated on a regular grid, diagonals alternating like a checkerboard."""
    x, y = np.meshgrid(
        np.linspace(-width / 2, width / 2, cells_x + 1),
        np.linspace(-depth / 2, depth / 2, cells_y + 1),
        indexing="ij",
    )
    idx = np.arange(x.size).reshape(x.shape)
    a = idx[:-1, :-1]
    b = idx[1:, :-1]
    c = idx[1:, 1:]
    d = idx[:-1, 1:]
    ii, jj = np.meshgrid(np.arange(cells_x), np.arange(cells_y), indexing="ij")
    even = ((ii + jj) % 2 == 0).ravel()
    a, b, c, d = (q.ravel() for q in (a, b, c, d))
    t1 = np.where(even[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(even[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    faces = np.concatenate([t1, t2])
    return np.stack([x.ravel(), y.ravel()], axis=1), faces


def _disk(spacing: float):
    """The unit disk: a hexagonal lattice inside, evenly spaced boundary points, Delaunay."""
    rows = np.arange(-1.0, 1.0 + spacing, spacing * np.sqrt(3) / 2)
    pts = []
    for k, yy in enumerate(rows):  # a few dozen lattice rows, not a hot path
        shift = 0.5 * spacing * (k % 2)
        xx = np.arange(-1.0 - shift, 1.0 + spacing, spacing) + shift
        pts.append(np.column_stack([xx, np.full(xx.size, yy)]))
    inner = np.concatenate(pts)
    inner = inner[np.linalg.norm(inner, axis=1) < 1.0 - 0.6 * spacing]
    nb = int(np.ceil(2 * np.pi / spacing))
    phi = np.linspace(0.0, 2 * np.pi, nb, endpoint=False)
    ring = np.column_stack([np.cos(phi), np.sin(phi)])
    xy = np.concatenate([inner, ring])
    faces = Delaunay(xy).simplices.astype(np.int64)
    return xy, faces


def _orient_up(xy: np.ndarray, faces: np.ndarray) -> np.ndarray:
    e1 = xy[faces[:, 1]] - xy[faces[:, 0]]
    e2 = xy[faces[:, 2]] - xy[faces[:, 0]]
    cw = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    faces = faces.copy()
    faces[cw] = faces[cw][:, ::-1]
    return faces


# ---------------------------------------------------------------------------- heights
def _gauss(x, y, cx, cy, s):
    return np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s * s))


def dome_height(x, y):
    """A spherical cap of radius 25 m over a 30 m circle, 5 m high: K = 1/625 everywhere."""
    r_sphere = 25.0
    return np.sqrt(r_sphere**2 - x * x - y * y) - np.sqrt(r_sphere**2 - 15.0**2)


def saddle_height(x, y):
    """A hyperbolic paraboloid z = 6 + (x^2 - y^2) / 40 over a 28 m square: K < 0."""
    return 6.0 + (x * x - y * y) / 40.0


def mixed_height(x, y):
    """Two domes joined by a saddle over a 36 x 24 m rectangle.

    A translational surface z = f(x) + g(y): f has two crests (at x = ±11 m) with a valley
    between them, g is a barrel.  The crests are domes (K > 0), the valley is a saddle (K < 0),
    and the x- and y-lines are conjugate everywhere, as for any translational surface.
    """
    s = x / 11.0
    return 8.0 + 3.0 * (2.0 * s * s - s**4) - 0.015 * y * y


def wave_height(x, y):
    """Waves along x on a barrel vault along y, 32 x 20 m: crests K > 0, troughs K < 0."""
    return 5.0 + 1.2 * np.sin(2 * np.pi * x / 16.0) - 0.025 * y * y


def lilium_height(x, y):
    """A flowing roof with several bumps, dips and saddles (after the Lilium Tower, Fig. 8)."""
    s = x / 17.0
    t = y / 17.0
    return (
        9.0
        - 3.0 * (s * s + t * t)
        + 1.6 * (s**3 - 3 * s * t * t)  # a monkey-saddle twist
        + 2.2 * _gauss(x, y, 6.0, 5.0, 4.0)
        + 1.8 * _gauss(x, y, -7.0, 3.0, 3.5)
        - 1.5 * _gauss(x, y, -1.0, -7.0, 4.0)
        + 1.2 * _gauss(x, y, 2.0, -1.0, 3.0)
        + 0.6 * np.sin(0.35 * x + 0.2 * y)
    )


def _lilium_radius(phi):
    return 17.0 * (1.0 + 0.12 * np.cos(3 * phi) + 0.05 * np.sin(2 * phi + 0.5))


HEIGHTS: dict[str, Callable] = {
    "dome": dome_height,
    "saddle": saddle_height,
    "mixed": mixed_height,
    "wave": wave_height,
    "lilium": lilium_height,
}


def build_example(name: str) -> TriangleSurface:
    """The triangulated surface of one example."""
    if name == "dome":
        xy, faces = _disk(0.033)
        xy = 15.0 * xy
    elif name == "saddle":
        xy, faces = _rectangle(28.0, 28.0, 56, 56)
    elif name == "mixed":
        xy, faces = _rectangle(36.0, 24.0, 72, 44)
    elif name == "wave":
        xy, faces = _rectangle(32.0, 20.0, 72, 44)
    elif name == "lilium":
        xy, faces = _disk(0.032)
        phi = np.arctan2(xy[:, 1], xy[:, 0])
        xy = xy * _lilium_radius(phi)[:, None]
    else:
        raise KeyError(name)
    faces = _orient_up(xy, faces)
    z = HEIGHTS[name](xy[:, 0], xy[:, 1])
    vertices = np.column_stack([xy, z])
    return TriangleSurface(vertices, faces, name=name)


def write_obj(path: pathlib.Path, surface: TriangleSurface, *, comment: str = "") -> None:
    """Write an OBJ with coordinates to six decimals (commit-friendly)."""
    lines = [f"# {comment}"] if comment else []
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in surface.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in surface.faces]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def main(argv=None) -> int:
    from resources import EXAMPLES

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=EXAMPLES_DIR)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, description in EXAMPLES.items():
        surface = build_example(name)
        path = args.out / f"{name}.obj"
        write_obj(
            path, surface, comment=f"planarlines example '{name}': {description} (metres, z up)"
        )
        print(f"{path}: {surface.n_vertices} vertices, {surface.n_faces} triangles")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
