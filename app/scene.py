"""Scene building shared by the window and headless screenshots.

``build_*`` functions take a plotter (a pyvistaqt ``QtInteractor`` or a
``pyvista.Plotter(off_screen=True)``) and plain arrays, so the same code renders in the GUI, in
tests and in batch screenshots.
"""

from __future__ import annotations

import numpy as np

POLYLINE_COLORS = ["#d7263d", "#1b998b", "#2e86ab", "#f46036", "#c5d86d"]


def quad_polydata(vertices, faces):
    import pyvista as pv

    f = np.asarray(faces, np.int64)
    cells = np.hstack([np.full((f.shape[0], 1), 4, np.int64), f]).ravel()
    return pv.PolyData(np.asarray(vertices, np.float64), cells)


def tri_polydata(vertices, faces):
    import pyvista as pv

    f = np.asarray(faces, np.int64)
    cells = np.hstack([np.full((f.shape[0], 1), 3, np.int64), f]).ravel()
    return pv.PolyData(np.asarray(vertices, np.float64), cells)


def polylines_polydata(vertices, polylines):
    import pyvista as pv

    v = np.asarray(vertices, np.float64)
    pts, lines, off = [], [], 0
    for idx in polylines:
        idx = np.asarray(idx, np.int64)
        if len(idx) < 2:
            continue
        pts.append(v[idx])
        lines.append(np.concatenate([[len(idx)], off + np.arange(len(idx))]))
        off += len(idx)
    if not pts:
        return pv.PolyData()
    return pv.PolyData(np.concatenate(pts), lines=np.concatenate(lines))


def build_reference(
    plotter,
    vertices,
    faces,
    *,
    scalars=None,
    scalar_name="",
    opacity=1.0,
    name="reference",
    cmap="coolwarm",
    clim=None,
):
    mesh = tri_polydata(vertices, faces)
    kw = (
        {"color": "#d9d4c7"}
        if scalars is None
        else {
            "scalars": np.asarray(scalars),
            "cmap": cmap,
            "clim": clim,
            "scalar_bar_args": {"title": scalar_name},
        }
    )
    if scalars is not None:
        mesh.cell_data[scalar_name or "value"] = np.asarray(scalars)
        kw["scalars"] = scalar_name or "value"
    return plotter.add_mesh(mesh, opacity=opacity, name=name, smooth_shading=True, **kw)


def build_quad_mesh(plotter, vertices, faces, *, delta_f=None, name="quad mesh", show_edges=True):
    mesh = quad_polydata(vertices, faces)
    if delta_f is not None:
        mesh.cell_data["log10 delta_f"] = np.log10(np.maximum(np.asarray(delta_f, float), 1e-12))
        return plotter.add_mesh(
            mesh,
            scalars="log10 delta_f",
            cmap="magma_r",
            clim=(-6, -2),
            show_edges=show_edges,
            edge_color="#303030",
            line_width=1,
            name=name,
            scalar_bar_args={
                "title": "face planarity log10(delta_f)",
                "n_labels": 5,
                "fmt": "%.0f",
            },
        )
    return plotter.add_mesh(
        mesh, color="#e8e2d0", show_edges=show_edges, edge_color="#303030", name=name
    )


def build_polylines(
    plotter, vertices, polylines, *, color="#d7263d", width=4.0, name="planar polylines"
):
    pd = polylines_polydata(vertices, polylines)
    if pd.n_points == 0:
        return None
    return plotter.add_mesh(
        pd, color=color, line_width=width, render_lines_as_tubes=True, name=name
    )


def build_curves(plotter, curves, *, color="#2e86ab", width=2.0, name="curves"):
    import pyvista as pv

    pts, lines, off = [], [], 0
    for c in curves:
        c = np.asarray(c, float)
        if len(c) < 2:
            continue
        pts.append(c)
        lines.append(np.concatenate([[len(c)], off + np.arange(len(c))]))
        off += len(c)
    if not pts:
        return None
    return plotter.add_mesh(
        pv.PolyData(np.concatenate(pts), lines=np.concatenate(lines)),
        color=color,
        line_width=width,
        name=name,
    )


def build_planes(
    plotter, normals, offsets, center, size, *, name="planes", opacity=0.12, color="#2e86ab"
):
    import pyvista as pv

    blocks = pv.MultiBlock()
    for n, o in zip(np.asarray(normals, float), np.asarray(offsets, float), strict=True):
        c = np.asarray(center, float)
        c = c - (n @ c - o) * n
        blocks.append(pv.Plane(center=c, direction=n, i_size=size, j_size=size))
    if len(blocks) == 0:
        return None
    return plotter.add_mesh(blocks.combine(), color=color, opacity=opacity, name=name)


def render_result_png(path, *, surface, result, window_size=(1400, 900)) -> None:
    """A headless screenshot of a rationalisation result: the mesh coloured by δ_f, planar
    polylines in red, the reference surface faint beneath."""
    _headless_vtk()
    import pyvista as pv

    from solver.core.metrics import face_planarity

    opt = result.optimized
    v = opt.vertices
    f = opt.mesh.faces
    pl = pv.Plotter(off_screen=True, window_size=list(window_size))
    pl.set_background("#f4f2ee", top="#d6dde6")
    build_reference(
        pl, surface.vertices - [0, 0, 0.02 * surface.bbox_diagonal], surface.faces, opacity=0.35
    )
    build_quad_mesh(pl, v, f, delta_f=face_planarity(v, f))
    build_polylines(
        pl, v, [pc.vertices[np.argsort(_order_along(v[pc.vertices]))] for pc in opt.planes]
    )
    pl.add_text(
        f"{surface.name}: P+PQ mesh, {opt.mesh.n_vertices} vertices, {len(opt.planes)} planar beams",
        font_size=12,
        color="#202020",
    )
    pl.view_isometric()
    pl.camera.zoom(1.2)
    pl.screenshot(str(path))
    pl.close()


def _order_along(points: np.ndarray) -> np.ndarray:
    """A 1-D order for points of one planar polyline: their coordinate along the main axis."""
    c = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    return c @ vt[0]


def _headless_vtk() -> None:
    """Without a display, render through EGL (VTK would first try X and print a warning)."""
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
