"""``planarlines fabricate``: from a result folder to the files a fabricator takes.

Works on the folder of any optimising command (``rationalize``, ``funicular``,
``wunderlich``, ``propagate``, ``optimize``) or a window export, trimmed boundaries and
planar pieces included.  Writes ``beams.obj``, ``beams.dxf``, ``panels.json``/``.csv``,
``nodes.json``/``.csv``, ``model.3dm`` and ``report.json`` (see :mod:`app.io.fabrication_files`
and :mod:`app.io.rhino`).
"""

from __future__ import annotations

import os
import sys
import time

from app.cli.args import non_negative_number, positive_number

__all__ = ["add_fabricate", "cmd_fabricate", "run_fabricate"]


def add_fabricate(sub) -> None:
    p = sub.add_parser(
        "fabricate",
        help="beams, panels and nodes of a result: OBJ, DXF, CSV, JSON and Rhino 3dm",
    )
    p.add_argument("result", help="a result folder (mesh.obj, polylines.json, report.json)")
    p.add_argument(
        "--beam-height",
        type=positive_number,
        required=True,
        help="height of the beams, in the mesh's units",
    )
    p.add_argument(
        "--beam-thickness",
        type=non_negative_number,
        default=0.0,
        help="thickness of the beams, for the volume in the report (default 0)",
    )
    p.add_argument(
        "--units",
        choices=["m", "cm", "mm", "ft", "in"],
        default="m",
        help="the unit the mesh is drawn in, written into the DXF and 3dm headers (default m)",
    )
    p.add_argument(
        "--node-tolerance",
        type=positive_number,
        default=0.5,
        help="nodes whose angles agree within this many degrees are one type (default 0.5)",
    )
    p.add_argument("--out", required=True, help="folder for the fabrication files")
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")


def run_fabricate(result, *, out, force: bool = False, **options) -> dict:
    """The ``fabricate`` command as a function: the files in the folder ``out`` (written
    through :func:`app.io.results.result_folder`), ``options`` those of :func:`_fabricate`;
    returns the report."""
    from app.io.results import result_folder

    with result_folder(out, command="fabricate", force=force, inputs=(result,)) as folder:
        return _fabricate(result, out=folder, shown=out, **options)


def _fabricate(
    result,
    *,
    out,
    shown,
    beam_height: float,
    beam_thickness: float = 0.0,
    units: str = "m",
    node_tolerance: float = 0.5,
) -> dict:
    from app.io.fabrication_files import write_fabrication
    from app.io.result_folder import load_result

    t0 = time.perf_counter()
    res = load_result(result)
    report = write_fabrication(
        res,
        out,
        beam_height=beam_height,
        beam_thickness=beam_thickness,
        units=units,
        node_tolerance=node_tolerance,
        source=os.fspath(result),
        t0=t0,
    )
    for note in report["notes"]:
        print(f"planarlines: note: {note}", file=sys.stderr)
    c = report["counts"]
    longest = report["longest_beam"]
    print(
        f"fabricate: {c['beams']} beams"
        + (f" (longest {longest['name']}, {longest['length']:.4g} {units})" if longest else "")
        + f", {c['panels']} panels, {c['nodes']} nodes of {c['node_types']} types; "
        f"files in {shown}/"
    )
    return report


def cmd_fabricate(args) -> int:
    run_fabricate(
        args.result,
        out=args.out,
        force=args.force,
        beam_height=args.beam_height,
        beam_thickness=args.beam_thickness,
        units=args.units,
        node_tolerance=args.node_tolerance,
    )
    return 0
