"""Putting layers on screen or off: the one scene builder of the window and the commands.

:func:`apply_layers` adds :mod:`app.scene.layers` to the window's
:class:`~widgets.viewport.Viewport` (a check box each, the user's choice of visibility kept)
or to any pyvista plotter; :func:`render_result_png` is the headless screenshot of a P+PQ
result that ``planarlines example`` writes, drawn with the same layers as the window.  No Qt
here: the commands import this module.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from app.scene.layers import (
    BAR_TITLES,
    FONT_FILES,
    Layer,
    polylines_layer,
    quad_mesh_layer,
    reference_layer,
)
from widgets.plotting import add_layer, remove_layer

__all__ = [
    "apply_layers",
    "deferred_render",
    "render_result_png",
    "scalar_bar_title",
    "show_colour_bar",
]


def _font_file() -> str | None:
    import os

    return next((f for f in FONT_FILES if os.path.exists(f)), None)


def _style_scalar_bar(plotter, layer: Layer, visible: bool) -> None:
    """Show or hide a layer's colour bar; give it a font with Greek letters and subscripts."""
    title = layer.style.get("scalar_bar_args", {}).get("title")
    if title:
        show_colour_bar(plotter, title, visible)


def show_colour_bar(plotter, title: str, visible: bool) -> None:
    """Show or hide the colour bar ``title`` (if the plotter has it), in a font with Greek
    letters and subscripts."""
    if title not in plotter.scalar_bars.keys():
        return
    bar = plotter.scalar_bars[title]
    bar.SetVisibility(bool(visible))
    font = _font_file()
    if font is not None:
        import vtk

        for prop in (bar.GetTitleTextProperty(), bar.GetLabelTextProperty()):
            prop.SetFontFamily(vtk.VTK_FONT_FILE)
            prop.SetFontFile(font)


def scalar_bar_title(style: Mapping) -> str | None:
    """The colour bar a layer's style asks for (None when it has none)."""
    if style.get("show_scalar_bar") is False or "scalars" not in style:
        return None
    return style.get("scalar_bar_args", {}).get("title")


def apply_layers(
    target, layers: Sequence[Layer | None], *, remove: Sequence[str] = (), render: bool = True
) -> None:
    """Add or replace ``layers`` on a :class:`~widgets.viewport.Viewport` or a pyvista plotter.

    ``None`` entries are skipped; ``remove`` names layers to take away (a layer that has no
    content any more).  On a Viewport each new layer gets a labelled check box, and a
    replaced layer keeps the visibility the user chose.  The scene is rendered once at the
    end (``render=False`` leaves it to the caller, who may merge several updates).
    """
    is_viewport = hasattr(target, "layer_check")  # a widgets.viewport.Viewport
    plotter = target.plotter if is_viewport else target
    with deferred_render(plotter):
        changed = _apply(target, plotter, is_viewport, layers, remove)
    if render and changed:
        plotter.render()


class deferred_render:
    """Within the block the plotter does not render (the Viewport renders after every layer
    change, pyvista on some of its own); the caller renders once afterwards.  On a software
    OpenGL a render of a large scene takes tens of milliseconds, so this keeps an update of
    several layers to one render of the GUI thread."""

    def __init__(self, plotter):
        self._plotter = plotter

    def __enter__(self):
        self._outer = "render" in self._plotter.__dict__  # nested: the outer block restores
        if not self._outer:
            self._plotter.render = _no_render
        return self

    def __exit__(self, *exc):
        if not self._outer:
            del self._plotter.render  # the class's method again
        return False


def _no_render(*args, **kwargs) -> None:
    return None


def _apply(target, plotter, is_viewport: bool, layers, remove) -> bool:
    """Remove and add the layers; True when the scene changed."""
    changed = False
    for name in remove:
        for title in BAR_TITLES.get(name, ()):
            if title in plotter.scalar_bars.keys():
                plotter.remove_scalar_bar(title, render=False)
        if is_viewport:
            if name in target.layer_names():
                target.remove_layer(name)
                changed = True
        else:
            changed |= remove_layer(plotter, name)
    for layer in layers:
        if layer is None:
            continue
        changed = True
        keep = scalar_bar_title(layer.style)
        for title in BAR_TITLES.get(layer.name, ()):
            if title != keep and title in plotter.scalar_bars.keys():
                plotter.remove_scalar_bar(title, render=False)
        style = dict(layer.style)
        if is_viewport and layer.name not in target.layer_names():
            actor = target.add_layer(
                layer.name, layer.data, label=layer.label, tooltip=layer.tooltip, **style
            )
        else:
            if is_viewport:  # replace the actor without a render per layer; keep the choice
                style["visible"] = target.layer_check(layer.name).isChecked()
                actor = target.draw_actor(layer.name, layer.data, **style)
            else:
                actor = add_layer(plotter, layer.name, layer.data, **style)
        if layer.offset_back:
            mapper = actor.GetMapper()
            mapper.SetResolveCoincidentTopologyToPolygonOffset()
            mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(2.0, 4.0)
        _style_scalar_bar(plotter, layer, bool(actor.GetVisibility()))
    return changed


def render_result_png(path, *, surface, result, window_size=(1400, 900)) -> None:
    """A headless screenshot of a P+PQ result: the mesh coloured by δ_f (a P+90° one by its
    midlines' deviation from 90°), the planar polylines
    one colour per plane, the reference surface beneath, as the window shows them."""
    _headless_vtk()
    import pyvista as pv

    from solver.core.angles import midline_angles
    from solver.core.metrics import face_planarity, polygon_planarity

    opt = result.optimized
    orthogonal = result.report.get("faces") == "orthogonal"
    v = opt.vertices
    faces = opt.mesh.faces
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    try:
        plotter.set_background("#f4f2ee", top="#d6dde6")
        # each piece of a planar polyline on its own (a hole splits a plane's polyline: one
        # line through all of its vertices would cross the hole)
        u_lines = opt.mesh.families[0].polylines
        layers = [
            reference_layer(
                surface.vertices - [0, 0, 0.02 * surface.bbox_diagonal],
                surface.faces,
                colour_by="plain",
            ),
            quad_mesh_layer(
                v,
                faces,
                np.concatenate([face_planarity(v, faces), polygon_planarity(v, opt.mesh.polygons)]),
                opt.mesh.polygons,
                midline_deg=(
                    np.concatenate(
                        [90.0 - midline_angles(v, faces), np.full(opt.mesh.n_polygons, np.nan)]
                    )
                    if orthogonal
                    else None
                ),
            ),
            polylines_layer(
                v, [pl.vertices for pl in u_lines], plane_of=[int(pl.index) for pl in u_lines]
            ),
        ]
        apply_layers(plotter, layers, render=False)
        plotter.add_text(
            f"{surface.name}: {'P+90°' if orthogonal else 'P+PQ'} mesh, "
            f"{opt.mesh.n_vertices} vertices, "
            f"{len(opt.planes)} planar beams",
            font_size=12,
            color="#202020",
        )
        plotter.view_isometric()
        plotter.camera.zoom(1.2)
        plotter.screenshot(str(path))
    finally:
        plotter.close()


def _headless_vtk() -> None:
    """Without a display, render through EGL (VTK would first try X and print a warning)."""
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
