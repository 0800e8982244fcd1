"""The window's 3D layers as plain data, for the on-screen view and off-screen renders alike.

Each ``*_layer`` function turns arrays into a :class:`Layer` (a name, a pyvista dataset and
its style); :func:`app.scene.render.apply_layers` adds layers to the window's
:class:`~widgets.viewport.Viewport` (with a check box each) or to any pyvista plotter, such as
``pyvista.Plotter(off_screen=True)``, so tests and batch screenshots draw what the window
draws.

The geometry helpers are vectorised numpy: :func:`plane_sections` cuts a triangle mesh with
planes (the intersection curves of the chosen planes U_j with the reference surface,
Section 2.2.1), :func:`plane_patches` gives each plane a rectangle that just covers the
surface, :func:`field_segments` draws the conjugate directions t1, t2 of Eq. (1) as short
line glyphs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "LAYER_ORDER",
    "Layer",
    "AIRY_TITLE",
    "asymptotic_layer",
    "colour_bar",
    "field_layer",
    "sectors_layer",
    "field_segments",
    "fixed_layer",
    "plane_patches",
    "plane_sections",
    "planes_layer",
    "polylines_layer",
    "quad_mesh_layer",
    "reference_layer",
    "sections_layer",
    "segments_polydata",
    "warnings_layer",
]

# Layer names (check boxes appear in this order) and their labels.
LAYER_ORDER: dict[str, str] = {
    "reference": "Reference surface",
    "outline": "Design boundary",
    "asymptotic": "Asymptotic net",
    "planes": "Planes",
    "sections": "Plane sections",
    "field": "Conjugate field",
    "sectors": "Sectors",
    "quad_mesh": "Quad mesh (δ_f)",
    "polylines": "Planar polylines",
    "fixed": "Fixed vertices",
    "warnings": "Warning locations",
    "warning_focus": "Selected warning",
}

LAYER_TIPS: dict[str, str] = {
    "reference": "The designer's reference surface, coloured by Gaussian curvature K or by the "
    "angle α between the plane sections and their conjugate directions",
    "outline": "The design's boundary in space: its outline and holes, where the mesh ends",
    "asymptotic": "Asymptotic curves where K < 0 (Fig. 7(b)): planes must not follow them",
    "planes": "The chosen planes U_j (translucent)",
    "sections": "Intersection curves of the planes with the reference surface",
    "field": "Conjugate directions t1 (along the planes) and t2 (Eq. 1)",
    "sectors": "The rays that split the plan into sectors around the singular vertex (Fig. 8): "
    "drag the orange sphere to move the vertex",
    "quad_mesh": "The quad mesh, each face coloured by its planarity δ_f (log scale)",
    "polylines": "The planar parameter polylines (one colour per plane)",
    "fixed": "Fixed vertices (pink): click vertices in Fix mode",
    "warnings": "Where a warning of the plane family applies",
    "warning_focus": "The warning selected in the Warnings list",
}

# Okabe-Ito and friends: polylines in colours that stay apart for colour-blind readers.
POLYLINE_PALETTE = (
    "#d55e00",
    "#0072b2",
    "#009e73",
    "#cc79a7",
    "#e69f00",
    "#56b4e9",
    "#b2182b",
    "#5e3c99",
)

DELTA_F_RANGE = (-5.0, -2.0)  # log10 δ_f: 1e-5 (flat glass, pale) … 1e-2 (visibly bent, red)
DELTA_F_TITLE = "Face planarity  log₁₀ δ_f"
CURVATURE_TITLE = "Gaussian curvature K  [1/m²]"
ALPHA_TITLE = "Conjugate angle α  [°]"
# a P+90° mesh's faces are coloured by how far their midlines are from crossing at 90° (Fig. 16)
MIDLINE_NAME = "midline deviation"
MIDLINE_TITLE = "Midline angle off 90°  [°]"
MIDLINE_RANGE = (0.0, 2.0)  # within the P+90° target's maximum (pale) … 2° and above (red)

# Horizontal colour bars in the lower left corner of the view, the mesh's at the bottom and
# the surface's above it, so they never overlap however narrow the view is.
_BAR = {
    "vertical": False,
    "position_x": 0.08,
    "position_y": 0.16,
    "width": 0.40,
    "height": 0.07,
    "n_labels": 4,
    "title_font_size": 13,
    "label_font_size": 12,
    "color": "#202020",
}
# the funicular mode's Airy surface: its heights φ have gradients in kN (the force diagram's
# vertices, Sec. 3.2.1), so φ is in kN·m
AIRY_TITLE = "Airy stress function φ  [kN·m]"


def colour_bar(title: str, *, fmt: str = "%.3g", n_labels: int = 4) -> dict:
    """``scalar_bar_args`` for a layer's horizontal colour bar at the bottom left of a view
    (the style of the mesh's δ_f bar)."""
    return {"title": title, **_BAR, "position_y": 0.025, "fmt": fmt, "n_labels": n_labels}


# The colour bars each layer may show (a layer re-coloured drops the bar it had).
BAR_TITLES: dict[str, tuple[str, ...]] = {
    "reference": (CURVATURE_TITLE, ALPHA_TITLE),
    "quad_mesh": (DELTA_F_TITLE, MIDLINE_TITLE),
}

FONT_FILES = (
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/Library/Fonts/Arial Unicode.ttf",
    "C:/Windows/Fonts/segoeui.ttf",
)


# the energy terms of Eq. (16) as the energy plots name and colour them
ENERGY_LABELS = {
    "pp": "E_PP  planar lines",
    "pq": "E_PQ  planar faces",
    "orth": "E_orth",
    "static": "E_static",
    "fair": "E_fair  fairness",
    "prox": "E_prox  closeness",
    "prox_tan": "E_prox,tan  tangent",
    "handle": "E_handle",
}
ENERGY_COLORS = {
    "pp": "#d55e00",
    "pq": "#0072b2",
    "fair": "#009e73",
    "prox": "#cc79a7",
    "prox_tan": "#e69f00",
    "handle": "#7f7f7f",
    "orth": "#56b4e9",
    "static": "#000000",
}
# drawn dashed over the others: E_prox,tan equals E_prox once the vertices sit off the surface
# along its normal, and one curve hid the other
DASHED_ENERGIES = ("prox_tan",)


@dataclass
class Layer:
    """One 3D layer: ``name`` (see :data:`LAYER_ORDER`), a pyvista ``data`` set, its ``style``."""

    name: str
    data: Any
    style: dict = field(default_factory=dict)
    offset_back: bool = False  # draw behind coincident geometry (the reference surface)

    @property
    def label(self) -> str:
        return LAYER_ORDER.get(self.name, self.name)

    @property
    def tooltip(self) -> str:
        return LAYER_TIPS.get(self.name, "")


# ------------------------------------------------------------------------------ geometry


def plane_sections(vertices, faces, normals, offsets) -> list[np.ndarray]:
    """The sections of a triangle mesh with planes ``n_k · x = o_k`` as line segments.

    Returns
    -------
    list of (s_k, 2, 3) float64
        Per plane, the segments where it cuts the triangles (empty when it misses).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    o = np.asarray(offsets, dtype=np.float64).reshape(-1)
    signed = v @ n.T - o  # (nv, k)
    out = []
    corners = f[:, [0, 1, 2]]
    edges = np.stack([corners, np.roll(corners, -1, axis=1)], axis=-1)  # (m, 3, 2)
    for k in range(n.shape[0]):
        s = signed[:, k]
        s_face = s[corners]
        cut = (s_face.min(axis=1) < 0) & (s_face.max(axis=1) > 0)
        if not cut.any():
            out.append(np.zeros((0, 2, 3)))
            continue
        e = edges[cut]  # (c, 3, 2)
        sa, sb = s[e[..., 0]], s[e[..., 1]]
        crossing = (sa < 0) != (sb < 0)  # (c, 3): exactly two per cut triangle
        t = sa / np.where(sa - sb == 0, 1.0, sa - sb)
        points = v[e[..., 0]] + t[..., None] * (v[e[..., 1]] - v[e[..., 0]])  # (c, 3, 3)
        rows = np.flatnonzero(crossing.sum(axis=1) == 2)
        # the two crossing edges of each triangle, in edge order
        order = np.argsort(~crossing[rows], axis=1, kind="stable")[:, :2]
        seg = points[rows[:, None], order]  # (c', 2, 3)
        out.append(seg)
    return out


def segments_polydata(segments: np.ndarray, values=None):
    """A ``PolyData`` of 2-point lines from ``(s, 2, 3)`` segments; ``values`` per segment."""
    import pyvista as pv

    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)
    if seg.shape[0] == 0:
        return pv.PolyData()
    points = seg.reshape(-1, 3)
    index = np.arange(points.shape[0], dtype=np.int64).reshape(-1, 2)
    lines = np.hstack([np.full((index.shape[0], 1), 2, dtype=np.int64), index]).ravel()
    poly = pv.PolyData(points, lines=lines)
    if values is not None:
        poly.cell_data["value"] = np.asarray(values, dtype=np.float64).reshape(-1)
    return poly


def _plane_basis(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit in-plane axes per normal; the first horizontal unless the plane is horizontal."""
    z = np.array([0.0, 0.0, 1.0])
    u = np.cross(np.broadcast_to(z, normals.shape), normals)
    flat = np.linalg.norm(u, axis=1) < 1e-9
    u[flat] = np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(normals, u)
    return u, w


def plane_patches(normals, offsets, points, *, margin: float = 0.06):
    """One rectangle per plane covering the projection of ``points`` onto it (plus a margin).

    Returns
    -------
    corners : (k, 4, 3) float64
        The rectangles' corners in order.
    """
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    o = np.asarray(offsets, dtype=np.float64).reshape(-1)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    u, w = _plane_basis(n)
    pu, pw = p @ u.T, p @ w.T  # (np, k)
    span = max(float(np.ptp(p, axis=0).max()), 1e-9)
    lo_u, hi_u = pu.min(axis=0) - margin * span, pu.max(axis=0) + margin * span
    lo_w, hi_w = pw.min(axis=0) - margin * span, pw.max(axis=0) + margin * span
    origin = o[:, None] * n
    cu = np.stack([lo_u, hi_u, hi_u, lo_u], axis=1)  # (k, 4)
    cw = np.stack([lo_w, lo_w, hi_w, hi_w], axis=1)
    return origin[:, None, :] + cu[..., None] * u[:, None, :] + cw[..., None] * w[:, None, :]


def field_segments(
    centres, t1, t2, *, length: float, max_glyphs: int = 1500
) -> tuple[np.ndarray, np.ndarray]:
    """Short segments along t1 and t2 through face centres (every k-th face, at most ``max_glyphs``).

    Returns
    -------
    segments : (2 g, 2, 3) float64
    family : (2 g,) float64
        0 for t1, 1 for t2.
    """
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    a = np.asarray(t1, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(t2, dtype=np.float64).reshape(-1, 3)
    stride = max(1, int(np.ceil(c.shape[0] / max(max_glyphs, 1))))
    keep = np.arange(0, c.shape[0], stride)
    keep = keep[np.isfinite(a[keep]).all(axis=1) & np.isfinite(b[keep]).all(axis=1)]
    half = 0.5 * float(length)
    seg1 = np.stack([c[keep] - half * a[keep], c[keep] + half * a[keep]], axis=1)
    seg2 = np.stack([c[keep] - half * b[keep], c[keep] + half * b[keep]], axis=1)
    family = np.concatenate([np.zeros(keep.size), np.ones(keep.size)])
    return np.concatenate([seg1, seg2]), family


def _tri_polydata(vertices, faces):
    import pyvista as pv

    f = np.asarray(faces, dtype=np.int64)
    cells = np.hstack([np.full((f.shape[0], 1), f.shape[1], dtype=np.int64), f]).ravel()
    return pv.PolyData(np.asarray(vertices, dtype=np.float64), cells)


def _lines_polydata(curves: Sequence[np.ndarray], values=None):
    from widgets.plotting import polylines_polydata

    return polylines_polydata(list(curves), values=values)


# -------------------------------------------------------------------------------- layers


def reference_layer(vertices, faces, *, colour_by: str = "gaussian", gaussian=None, alpha=None):
    """The reference surface, plain or coloured per face by K (``gaussian``) or α (``alpha``)."""
    mesh = _tri_polydata(vertices, faces)
    style: dict[str, Any] = {"smooth_shading": False, "specular": 0.15, "ambient": 0.15}
    if colour_by == "gaussian" and gaussian is not None:
        k = np.asarray(gaussian, dtype=np.float64)
        finite = np.abs(k[np.isfinite(k)])
        limit = float(np.percentile(finite, 97)) if finite.size else 1.0
        limit = limit if limit > 0 else 1.0
        mesh.cell_data["K"] = k
        style.update(
            scalars="K",
            cmap="coolwarm",
            clim=(-limit, limit),
            scalar_bar_args={"title": CURVATURE_TITLE, **_BAR, "fmt": "%.1e", "n_labels": 3},
        )
    elif colour_by == "alpha" and alpha is not None:
        mesh.cell_data["alpha"] = np.degrees(np.asarray(alpha, dtype=np.float64))
        style.update(
            scalars="alpha",
            cmap="viridis",
            clim=(0.0, 90.0),
            scalar_bar_args={"title": ALPHA_TITLE, **_BAR, "fmt": "%.0f", "n_labels": 4},
        )
    else:
        style["color"] = "#d8d2c4"
    return Layer("reference", mesh, style, offset_back=True)


def asymptotic_layer(first: Sequence[np.ndarray], second: Sequence[np.ndarray]):
    """Both families of asymptotic curves (Fig. 7(b)); None when there are none (K > 0)."""
    curves = [np.asarray(c, dtype=np.float64) for c in (*first, *second)]
    if not curves:
        return None
    values = [0.0] * len(first) + [1.0] * len(second)
    poly = _lines_polydata(curves, values=values)
    if poly.n_points == 0:
        return None
    style = {
        "scalars": "value",
        "cmap": ["#1f4e79", "#6a3d9a"],
        "clim": (0.0, 1.0),
        "show_scalar_bar": False,
        "line_width": 1.5,
        "pickable": False,  # opaque: a translucent layer costs a depth-sorting pass per render
    }
    return Layer("asymptotic", poly, style)


def planes_layer(normals, offsets, points):
    """Translucent rectangles of the chosen planes (fainter when there are many: seen through
    each other, 68 sheets at one opacity made a blue fog that hid the sections)."""
    corners = plane_patches(normals, offsets, points)
    k = corners.shape[0]
    faces = np.arange(4 * k, dtype=np.int64).reshape(k, 4)
    poly = _tri_polydata(corners.reshape(-1, 3), faces)
    style = {
        "color": "#4aa3df",
        "opacity": float(np.clip(2.0 / max(k, 1), 0.03, 0.14)),
        "pickable": False,
        "show_edges": True,
        "edge_color": "#2d6e9a",
        "line_width": 0.6,
    }
    return Layer("planes", poly, style)


def sections_layer(vertices, faces, normals, offsets):
    """The intersection curves of the planes with the reference surface; None when all miss."""
    sections = plane_sections(vertices, faces, normals, offsets)
    segments = [s for s in sections if len(s)]
    if not segments:
        return None
    poly = segments_polydata(np.concatenate(segments))
    style = {"color": "#c0392b", "line_width": 2.5, "pickable": False}
    return Layer("sections", poly, style)


def field_layer(centres, t1, t2, *, length: float):
    """Conjugate-direction glyphs: t1 along the planes (orange), t2 conjugate to it (teal)."""
    segments, family = field_segments(centres, t1, t2, length=length)
    if segments.shape[0] == 0:
        return None
    poly = segments_polydata(segments, values=family)
    style = {
        "scalars": "value",
        "cmap": ["#e67e22", "#138d75"],
        "clim": (0.0, 1.0),
        "show_scalar_bar": False,
        "line_width": 1.5,
        "pickable": False,
    }
    return Layer("field", poly, style)


def quad_mesh_layer(vertices, faces, delta_f, polygons=(), *, midline_deg=None):
    """The quad mesh with its faces coloured by log10 δ_f and a colour bar; ``polygons`` are
    the boundary faces of a mesh cut to its design's outline, after the quads (``delta_f``
    holds their planarity after the quads').  With ``midline_deg`` (one value per face, NaN
    for the polygons) the faces are coloured by their midlines' deviation from 90° instead
    (a P+90° mesh, whose faces are not planar)."""
    mesh = _tri_polydata(vertices, faces)
    if len(polygons):
        import pyvista as pv

        f = np.asarray(faces, dtype=np.int64).reshape(-1, 4)
        cells = np.concatenate(
            [np.hstack([np.full((f.shape[0], 1), 4, np.int64), f]).ravel()]
            + [np.r_[len(p), np.asarray(p, np.int64)] for p in polygons]
        )
        mesh = pv.PolyData(np.asarray(vertices, dtype=np.float64), cells)
    if midline_deg is not None:
        mesh.cell_data[MIDLINE_NAME] = np.asarray(midline_deg, dtype=np.float64)
        style = {
            "scalars": MIDLINE_NAME,
            "cmap": "YlOrRd",
            "clim": MIDLINE_RANGE,
            "nan_color": "#d9d9d9",
            "show_edges": True,
            "edge_color": "#3b3b3b",
            "line_width": 1.0,
            "specular": 0.1,
            "scalar_bar_args": {
                "title": MIDLINE_TITLE,
                **_BAR,
                "position_y": 0.025,
                "fmt": "%.1f",
                "n_labels": 5,
            },
        }
        return Layer("quad_mesh", mesh, style)
    mesh.cell_data["log10 delta_f"] = np.log10(
        np.maximum(np.asarray(delta_f, dtype=np.float64), 10.0 ** (DELTA_F_RANGE[0] - 1))
    )
    style = {
        "scalars": "log10 delta_f",
        "cmap": "YlOrRd",
        "clim": DELTA_F_RANGE,
        "show_edges": True,
        "edge_color": "#3b3b3b",
        "line_width": 1.0,
        "specular": 0.1,
        "scalar_bar_args": {
            "title": DELTA_F_TITLE,
            **_BAR,
            "position_y": 0.025,
            "fmt": "%.0f",
            "n_labels": 4,
        },
    }
    return Layer("quad_mesh", mesh, style)


def outline_layer(loops):
    """The design's boundary curves (a trimmed mesh ends on them); None without any."""
    curves = [np.vstack([lp, lp[:1]]) for lp in loops if len(lp) >= 2]
    if not curves:
        return None
    poly = _lines_polydata(curves)
    style = {"color": "#1f3fbf", "line_width": 3.0, "pickable": False}
    return Layer("outline", poly, style)


def polylines_layer(vertices, polylines: Sequence[np.ndarray], *, plane_of: Sequence[int]):
    """The planar polylines, one colour per plane (``plane_of``: each polyline's plane index)."""
    v = np.asarray(vertices, dtype=np.float64)
    curves = [v[np.asarray(p, dtype=np.int64)] for p in polylines]
    if not curves:
        return None
    palette = list(POLYLINE_PALETTE)
    values = [float(int(k) % len(palette)) for k in plane_of]
    poly = _lines_polydata(curves, values=values)
    if poly.n_points == 0:
        return None
    style = {
        "scalars": "value",
        "cmap": palette,
        "clim": (-0.5, len(palette) - 0.5),
        "n_colors": len(palette),
        "show_scalar_bar": False,
        "line_width": 5.0,
        "render_lines_as_tubes": True,
        "pickable": False,
    }
    return Layer("polylines", poly, style)


def sectors_layer(rays: Sequence[np.ndarray]):
    """The rays of a sector layout on the design, from its singular vertex; None without."""
    curves = [np.asarray(r, dtype=np.float64).reshape(-1, 3) for r in rays if len(r) >= 2]
    if not curves:
        return None
    poly = _lines_polydata(curves)
    style = {
        "color": "#ff7f0e",
        "line_width": 4.0,
        "render_lines_as_tubes": True,
        "pickable": False,
    }
    return Layer("sectors", poly, style)


def fixed_layer(points):
    """Fixed vertices as pink spheres; None when there are none."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] == 0:
        return None
    import pyvista as pv

    style = {
        "color": "#ff4fa3",
        "point_size": 15.0,
        "render_points_as_spheres": True,
        "pickable": False,
    }
    return Layer("fixed", pv.PolyData(p), style)


def warnings_layer(locations, *, selected: int = -1):
    """Markers where warnings apply (the selected one larger); None when there are none."""
    p = np.asarray(locations, dtype=np.float64).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    if p.shape[0] == 0:
        return None
    import pyvista as pv

    style = {
        "color": "#ff2d2d",
        "point_size": 11.0,
        "render_points_as_spheres": True,
        "pickable": False,
    }
    return Layer("warnings", pv.PolyData(p), style)
