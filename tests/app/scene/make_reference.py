"""Make the stored reference image of the fixed 3D scene (tests/app/scene/data/scene.png).

    xvfb-run -a -s "-screen 0 1920x1200x24" .venv/bin/python -m tests.app.scene.make_reference

The scene is built from closed forms only (no solver run), with the layer functions of
:mod:`app.scene.layers` that the window uses: the hyperbolic paraboloid z = (x² − y²) / c as
the reference surface coloured by its Gaussian curvature K = −4 c² / (c² + 4x² + 4y²)²,
three vertical planes and their sections, a quad grid of the same surface lifted by a bump
(so its faces are not planar) coloured by δ_f, its U-lines as polylines and two fixed
vertices.  Regenerate the image only when the look of the layers changes on purpose, and
look at it before committing it.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

DATA = pathlib.Path(__file__).resolve().parent / "data"
REFERENCE = DATA / "scene.png"
WINDOW_SIZE = (640, 480)
C = 12.0  # z = (x^2 - y^2) / C


def height(x, y):
    return (x**2 - y**2) / C


def gaussian_curvature(x, y):
    """K of the graph z = (x² − y²)/c: −4/c² / (1 + 4(x² + y²)/c²)²."""
    return -4.0 / C**2 / (1.0 + 4.0 * (x**2 + y**2) / C**2) ** 2


def reference_surface(n: int = 25, half: float = 6.0):
    """A triangulated grid of the paraboloid over [−half, half]²: (vertices, faces, K per face)."""
    u = np.linspace(-half, half, n)
    x, y = np.meshgrid(u, u, indexing="ij")
    vertices = np.stack([x, y, height(x, y)], axis=-1).reshape(-1, 3)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    centres = vertices[faces].mean(axis=1)
    return vertices, faces, gaussian_curvature(centres[:, 0], centres[:, 1])


def quad_grid(n: int = 9, half: float = 5.0, bump: float = 0.6):
    """A quad grid on the paraboloid lifted by a smooth bump: (vertices, quads, U-lines)."""
    u = np.linspace(-half, half, n)
    x, y = np.meshgrid(u, u, indexing="ij")
    z = height(x, y) + 0.3 + bump * np.exp(-((x - 1.5) ** 2 + (y + 1.0) ** 2) / 4.0)
    vertices = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    idx = np.arange(n * n).reshape(n, n)
    quads = np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()], 1
    )
    u_lines = [idx[i, :] for i in range(n)]  # x = const: planar in the vertical planes
    return vertices, quads, u_lines


def render_scene(window_size=WINDOW_SIZE) -> np.ndarray:
    """The fixed scene as an ``(h, w, 3) uint8`` image, rendered off screen."""
    import pyvista as pv

    from app.scene import layers as scene_gui
    from app.scene import render as scene_render
    from solver.core.metrics import face_planarity

    ref_v, ref_f, k = reference_surface()
    quad_v, quads, u_lines = quad_grid()
    normals = np.array([[1.0, 0.0, 0.0]] * 3)
    offsets = np.array([-3.75, 0.0, 3.75])
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    try:
        plotter.set_background("#f4f4f2", top="#d9dee4")
        layers = [
            scene_gui.reference_layer(ref_v, ref_f, colour_by="gaussian", gaussian=k),
            scene_gui.planes_layer(normals, offsets, ref_v),
            scene_gui.sections_layer(ref_v, ref_f, normals, offsets),
            scene_gui.quad_mesh_layer(quad_v, quads, face_planarity(quad_v, quads)),
            scene_gui.polylines_layer(quad_v, u_lines, plane_of=range(len(u_lines))),
            scene_gui.fixed_layer(quad_v[[0, 80]]),
        ]
        scene_render.apply_layers(plotter, layers)
        plotter.camera_position = [(24.0, -30.0, 22.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
        return np.asarray(plotter.screenshot(return_img=True))[..., :3].copy()
    finally:
        plotter.close()


def main() -> int:
    from PIL import Image

    DATA.mkdir(parents=True, exist_ok=True)
    Image.fromarray(render_scene()).save(REFERENCE)
    print(f"wrote {REFERENCE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
