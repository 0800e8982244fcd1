"""The fabrication set's files: beams (OBJ, DXF), panels and nodes (JSON, CSV).

``beams.obj`` holds every beam strip as quads, one ``g`` group per beam (``g U3``);
``beams.dxf`` (ezdxf) every beam unrolled into its plane as one closed LWPOLYLINE with a text
label, a layer per family (``BEAMS_U``, ``BEAMS_V``, labels on ``LABELS_U``…), laid out in
rows without overlaps and in the units set in the header (``$INSUNITS``); ``panels.json`` and
``panels.csv`` one row per face, ``nodes.json`` and ``nodes.csv`` one row per node.  Every
file is written atomically.
"""

from __future__ import annotations

import csv
import io
import pathlib
import time
from collections.abc import Sequence

import numpy as np

from app.io.atomic import atomic_write, replacing
from app.io.results import write_json
from solver import __version__
from solver.fabrication.beams import Beam, unroll
from solver.fabrication.nodes import Node
from solver.fabrication.panels import Panel
from solver.fabrication.structure import build_structure

__all__ = [
    "FABRICATION_FILES",
    "UNITS",
    "layout_outlines",
    "write_beams_dxf",
    "write_beams_obj",
    "write_nodes",
    "write_fabrication",
    "write_panels",
]

FABRICATION_FILES = (
    "beams.obj",
    "beams.dxf",
    "panels.json",
    "panels.csv",
    "nodes.json",
    "nodes.csv",
    "model.3dm",
    "report.json",
)

# the DXF $INSUNITS code of each unit a design may be drawn in
UNITS = {"m": 6, "cm": 5, "mm": 4, "ft": 2, "in": 1}
_FAMILY_COLOURS = {"U": 1, "V": 5}  # AutoCAD colour index: red, blue; others 3 (green)


def write_beams_obj(path, beams: Sequence[Beam], *, header: str = "") -> None:
    """The beam strips as an OBJ of quads, one group per beam, exact float64 coordinates."""
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    base = 1
    for b in beams:
        pts = b.strip_points
        lines.append(f"g {b.name}")
        lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in pts]
        lines += ["f " + " ".join(str(int(i) + base) for i in q) for q in b.strip_quads]
        base += len(pts)
    atomic_write(path, "\n".join(lines) + "\n")


def layout_outlines(outlines: Sequence[np.ndarray], *, gap: float, row_width: float) -> list:
    """Translations that lay 2D outlines out in rows without overlaps (shelf packing of their
    bounding boxes, longest first, each at least ``gap`` from its neighbours)."""
    lo = np.array([o.min(axis=0) for o in outlines]).reshape(-1, 2)
    hi = np.array([o.max(axis=0) for o in outlines]).reshape(-1, 2)
    size = hi - lo
    order = np.argsort(-size[:, 0], kind="stable")
    shift = [np.zeros(2)] * len(outlines)
    x = y = row_height = 0.0
    for i in order:
        w, h = size[i]
        if x > 0 and x + w > row_width:
            x, y = 0.0, y - row_height - gap
            row_height = 0.0
        shift[i] = np.array([x, y - h]) - lo[i]
        x += w + gap
        row_height = max(row_height, h)
    return shift


def write_beams_dxf(path, beams: Sequence[Beam], *, units: str = "m") -> dict:
    """The beams unrolled for cutting; returns the layout (name → 2D outline as placed)."""
    import ezdxf
    from ezdxf.enums import TextEntityAlignment

    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = UNITS[units]
    doc.header["$MEASUREMENT"] = 0 if units in ("ft", "in") else 1
    msp = doc.modelspace()
    outlines = [unroll(b) for b in beams]
    if beams:
        heights = [b.height for b in beams]
        gap = 0.5 * max(heights)
        longest = max(float(np.ptp(o[:, 0])) for o in outlines)
        placed = layout_outlines(outlines, gap=gap, row_width=max(longest, 1e-9))
    else:
        gap, placed = 0.0, []
    for fam in sorted({b.family for b in beams}):
        colour = _FAMILY_COLOURS.get(fam, 3)
        doc.layers.add(f"BEAMS_{fam}", color=colour)
        doc.layers.add(f"LABELS_{fam}", color=colour)
    layout = {}
    for b, outline, shift in zip(beams, outlines, placed, strict=True):
        pts = outline + shift
        layout[b.name] = pts
        layer = f"BEAMS_{b.family}"
        if b.closed:  # a ring beam: its outer and inner outlines
            k = len(b.edge)
            for ring in (pts[:k], pts[k:]):
                msp.add_lwpolyline(ring.tolist(), close=True, dxfattribs={"layer": layer})
        else:
            msp.add_lwpolyline(pts.tolist(), close=True, dxfattribs={"layer": layer})
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        text = msp.add_text(
            b.name, height=0.4 * b.height, dxfattribs={"layer": f"LABELS_{b.family}"}
        )
        text.set_placement(tuple(centre), align=TextEntityAlignment.MIDDLE_CENTER)
    with replacing(path) as tmp:
        doc.saveas(tmp)
    return layout


def write_panels(json_path, csv_path, panels: Sequence[Panel], *, units: str) -> None:
    """``panels.json`` (every field of :meth:`Panel.as_dict`) and ``panels.csv`` (one row per
    face; corners and outline as ``x y z; x y z; …``)."""
    write_json(
        json_path,
        {"format": "planarlines-panels", "units": units, "panels": [p.as_dict() for p in panels]},
        compact=True,
    )
    rows = [
        [
            "id",
            "corners",
            "area",
            "planarity",
            "delta_f",
            "edge_lengths",
            "beams",
            "corners_3d",
            "outline_2d",
        ]
    ]
    for p in panels:
        rows.append(
            [
                p.id,
                len(p.vertices),
                _num(p.area),
                _num(p.planarity),
                "" if p.delta_f is None else _num(p.delta_f),
                " ".join(_num(x) for x in p.edge_lengths),
                " ".join(p.beams),
                _points(p.corners_3d),
                _points(p.outline_2d),
            ]
        )
    atomic_write(csv_path, _csv(rows))


def write_nodes(json_path, csv_path, nodes: Sequence[Node], summary: dict, *, units: str) -> None:
    """``nodes.json`` (the nodes and their types) and ``nodes.csv`` (one row per node)."""
    write_json(
        json_path,
        {
            "format": "planarlines-nodes",
            "units": units,
            "node_types": summary.get("node_types", []),
            "nodes": [n.as_dict() for n in nodes],
        },
        compact=True,
    )
    rows = [
        [
            "vertex",
            "type",
            "valence",
            "x",
            "y",
            "z",
            "beams",
            "angles_deg",
            "plane_angles_deg",
            "torsion_deg",
        ]
    ]
    for n in nodes:
        rows.append(
            [
                n.vertex,
                n.type,
                n.valence,
                *(_num(c) for c in n.position),
                " ".join(n.beams),
                " ".join(f"{a:.6f}" for a in n.angles_deg),
                " ".join(f"{a:.6f}" for a in n.plane_angles_deg),
                " ".join(f"{a:.6f}" for a in n.torsion_deg),
            ]
        )
    atomic_write(csv_path, _csv(rows))


def _num(x: float) -> str:
    return f"{float(x):.17g}"


def _points(points: np.ndarray) -> str:
    return "; ".join(" ".join(_num(c) for c in p) for p in points)


def _csv(rows) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def write_fabrication(
    res,
    out,
    *,
    beam_height: float,
    beam_thickness: float = 0.0,
    units: str = "m",
    node_tolerance: float = 0.5,
    source: str = "",
    t0: float | None = None,
) -> dict:
    """Write the fabrication set of a :class:`~app.io.result_folder.ResultFolder` into the
    existing folder ``out`` (the command and the window's File › Export alike); returns the
    report, whose ``notes`` say what is missing and why."""
    from app.io.rhino import write_model_3dm
    from app.io.surfaces import load_surface

    t0 = time.perf_counter() if t0 is None else t0
    out = pathlib.Path(out)
    structure = build_structure(
        res.vertices,
        res.faces,
        res.polylines,
        height=beam_height,
        thickness=beam_thickness,
        node_tolerance_deg=node_tolerance,
    )
    summary = structure.summary()
    header = f"planarlines {__version__} fabricate {source}".rstrip()
    write_beams_obj(out / "beams.obj", structure.beams, header=header)
    write_beams_dxf(out / "beams.dxf", structure.beams, units=units)
    write_panels(out / "panels.json", out / "panels.csv", structure.panels, units=units)
    write_nodes(out / "nodes.json", out / "nodes.csv", structure.nodes, summary, units=units)
    notes = []
    surface = res.surface
    if surface is None and res.surface_path is not None:
        s = load_surface(res.surface_path)
        surface = (s.vertices, s.faces)
    elif surface is None and res.report.get("surface"):
        notes.append(
            f"the design surface {res.report['surface']} was not found: model.3dm has no "
            "design-surface layer"
        )
    supports = forces = None
    if res.forces is not None:
        f = res.forces
        supports = res.vertices[f["supports"]]
        forces = (res.vertices[f["edges"]], f["w"])
    write_model_3dm(
        out / "model.3dm",
        units=units,
        surface=surface,
        mesh=(res.vertices, res.faces),
        polylines=[
            (pl.name, pl.family, res.vertices[pl.vertices], pl.closed) for pl in res.polylines
        ],
        beams=[(b.name, b.family, b.strip_points, b.strip_quads) for b in structure.beams],
        supports=supports,
        forces=forces,
        notes=header,
    )
    if structure.skipped:
        families = sorted({name.rstrip("0123456789.") for name in structure.skipped})
        notes.append(
            f"{len(structure.skipped)} polylines of family {', '.join(families)} are not planar "
            "in this result (no plane, or a fitted one above delta_P 1e-3): no beams for them"
        )
    if not structure.nodes and structure.beams:
        notes.append("the beams do not cross (one family of planar beams): no nodes")
    report = {
        "command": "fabricate",
        "result": source,
        "source_command": res.command,
        "units": units,
        **summary,
        "beam_volume": sum(b.area for b in structure.beams) * beam_thickness,
        "node_tolerance_deg": node_tolerance,
        "files": list(FABRICATION_FILES),
        "notes": notes,
        "seconds": time.perf_counter() - t0,
    }
    write_json(out / "report.json", report)
    return report
