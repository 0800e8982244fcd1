"""Headless pipeline commands: ``rationalize`` (P+PQ, paper Section 2) and ``example``."""

from __future__ import annotations

import os
import pathlib
import sys
import time

import numpy as np

from app.cli.args import (
    add_convergence_args,
    add_plane_count_args,
    convergence_options,
    positive_number,
    stage_printer,
    weights_arg,
    whole_number_arg,
)
from app.cli.limits import check_plane_spec
from app.io.mesh_readers import MAX_TRIANGLES
from app.io.planes_file import load_planes_file
from solver import __version__
from solver.core.errors import InputError
from solver.core.simplify import MAX_DEVIATION, MAX_REFERENCE_TRIANGLES, simplified_reference
from solver.pq.sectors import MAX_SECTORS


def add_rationalize(sub) -> None:
    p = sub.add_parser(
        "rationalize",
        help="P+PQ (or, with --orthogonal, P+90°) rationalisation of a surface (paper Section 2, Table 3)",
    )
    p.add_argument("surface", help="reference surface: OBJ, PLY, STL, OFF, VTK, VTP or 3dm")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--planes", help="PLANES.json with (d, theta) picks or (normal, offset) planes")
    add_plane_count_args(p, g)
    p.add_argument(
        "--edge-length",
        type=positive_number,
        help="target edge length [m] (default: diagonal / 40)",
    )
    p.add_argument(
        "--weights", type=weights_arg, default={}, help="e.g. pp=1,pq=1,fair=0.15,prox_tan=0.3"
    )
    m = p.add_mutually_exclusive_group()
    m.add_argument(
        "--vertical-planes",
        dest="plane_mode",
        action="store_const",
        const="vertical",
        help="keep the planes vertical while optimising (default)",
    )
    m.add_argument(
        "--free-planes",
        dest="plane_mode",
        action="store_const",
        const="free",
        help="let the planes tilt while optimising",
    )
    p.set_defaults(plane_mode="vertical")
    p.add_argument(
        "--orthogonal",
        action="store_true",
        help="P+90° instead of P+PQ: the second family of polylines crosses the planar one at "
        "right angles (equal diagonals, Eq. 10) and the faces are not planar (Table 3); default "
        "weights pp=1,orth=1,fair=0.1,prox=0.02,prox_tan=0.3",
    )
    p.add_argument(
        "--singularity",
        nargs=2,
        type=float,
        action="append",
        metavar=("X", "Y"),
        help="make the mesh in sectors around a singular vertex at (X, Y) in plan, each with its "
        "own family of vertical planes (Sec. 2.2.2, Fig. 8); with --auto K, also taken on its own "
        "when no single family of planes avoids the asymptotic directions. Give it two or three "
        "times for a chain of singular vertices joined, in that order, by strips of parallel "
        "planes",
    )
    p.add_argument(
        "--sectors",
        type=whole_number_arg(3, MAX_SECTORS),
        metavar="N",
        help="the number of sectors around the singular vertex (its valence; default: chosen)",
    )
    p.add_argument(
        "--pieces",
        type=whole_number_arg(1, 50),
        metavar="K",
        help="cut each sector's planar polylines into K planar pieces (default 1)",
    )
    p.add_argument(
        "--no-trim",
        dest="trim",
        action="store_false",
        help="keep the grid of whole quads inside the design instead of cutting the mesh to "
        "the design's boundary (by default a roof's mesh ends on its outline and holes, with "
        "planar polygons along them)",
    )
    p.add_argument(
        "--no-conforming",
        dest="conforming",
        action="store_false",
        help="cut the mesh to the outline even where the plan is four-sided with two opposite "
        "walls in planes of the family (by default such a plan gets a grid whose first and "
        "last planar polylines are those walls, every face a quad)",
    )
    p.add_argument(
        "--reference-triangles",
        type=whole_number_arg(0, MAX_TRIANGLES),
        default=MAX_REFERENCE_TRIANGLES,
        metavar="N",
        help=f"simplify a surface of more triangles to N before the pipeline, within "
        f"{MAX_DEVIATION:g} of its diagonal (default {MAX_REFERENCE_TRIANGLES:,}; 0 keeps "
        "every surface as given)",
    )
    p.add_argument(
        "--screenshot",
        action="store_true",
        help="also save screenshot.png, a 3D view of the result (rendered off screen)",
    )
    add_convergence_args(p)
    p.add_argument("--out", required=True, help="folder for the results")
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")


def run_rationalize(surface_path, *, out, force=False, **options) -> dict:
    """The ``rationalize`` command as a function: the results in the folder ``out`` (written
    through :func:`app.io.results.result_folder`), ``options`` those of :func:`_rationalize`;
    returns the report."""
    from app.io.results import result_folder

    inputs = (surface_path, options.get("planes"))
    with result_folder(out, command="rationalize", force=force, inputs=inputs) as folder:
        return _rationalize(surface_path, out=folder, shown=out, **options)


def _rationalize(
    surface_path,
    *,
    out,
    shown,
    planes=None,
    auto=None,
    n_planes=None,
    edge_length=None,
    weights=None,
    plane_mode="vertical",
    iterations=100,
    tolerance=1e-6,
    exact=True,
    trim=True,
    conforming=True,
    orthogonal=False,
    singularity=None,
    sectors=None,
    pieces=None,
    screenshot=False,
    quiet=False,
    reference_triangles=MAX_REFERENCE_TRIANGLES,
) -> dict:
    from app.io.atomic import replacing
    from app.io.figures import save_heatmap_png
    from app.io.results import FailedRun, polylines_document, write_json, write_quad_obj
    from app.io.surfaces import load_surface
    from solver.core.problem import Weights
    from solver.core.stages import Stage, drain
    from solver.pq.pipeline import (
        DEFAULT_DIVISIONS,
        DEFAULT_WEIGHTS,
        ORTHOGONAL_TARGETS,
        ORTHOGONAL_WEIGHTS,
        TARGETS,
        PlaneSpec,
        RationalizeOptions,
        broken_mesh_message,
        iter_rationalize,
    )
    from solver.pq.sectors import SectorSpec

    t0 = time.perf_counter()
    given = load_surface(surface_path)
    spec_kw = load_planes_file(planes) if planes else {"auto": auto}
    if n_planes is not None:
        spec_kw["n_planes"] = n_planes

    def check_size(on, triangles=None) -> None:
        """How large the grid would be, before anything of it is made."""
        check_plane_spec(
            on,
            spec_kw,
            planes_file=pathlib.Path(planes).name if planes else None,
            n_planes_option=n_planes is not None,
            edge_length=edge_length,
            default_edge_length=on.bbox_diagonal / DEFAULT_DIVISIONS,
            triangles=triangles,
        )

    # on as many triangles as the pipeline will run on: a finer surface is simplified first
    check_size(given, min(given.n_faces, reference_triangles or given.n_faces))
    simplification = simplified_reference(given, max_triangles=reference_triangles)
    surface = simplification.surface
    show = stage_printer(t0, quiet)
    note = simplification.note(reference_triangles)
    if simplification.simplified:
        show(Stage("reference", note))
    elif note:
        check_size(surface)  # kept as given: with all of its triangles
        if not quiet:
            print(f"planarlines: warning: {note}", file=sys.stderr)
    del given
    sector_spec = None
    if singularity or sectors is not None or pieces is not None:
        if auto is None:
            raise InputError("--singularity, --sectors and --pieces go with --auto K")
        several = bool(singularity) and len(singularity) > 1
        sector_spec = SectorSpec(
            centre=tuple(singularity[0]) if singularity and not several else None,
            centres=tuple(tuple(p) for p in singularity) if several else None,
            sectors=sectors,
            pieces=pieces or 1,
        )
    w = (ORTHOGONAL_WEIGHTS if orthogonal else DEFAULT_WEIGHTS).as_dict()
    w.update(weights or {})
    opts = RationalizeOptions(
        planes=PlaneSpec(**spec_kw),
        edge_length=edge_length,
        weights=Weights.from_dict(w),
        plane_mode=plane_mode,
        iterations=iterations,
        tolerance=tolerance,
        exact=exact,
        trim=trim,
        conforming=conforming,
        faces="orthogonal" if orthogonal else "planar",
        sectors=sector_spec,
    )

    res = drain(iter_rationalize(surface, opts), show)
    opt = res.optimized
    report = dict(res.report)
    report.update(
        {
            "command": "rationalize",
            "surface": os.fspath(surface_path),
            "reference_triangles": surface.n_faces,
            "reference": simplification.as_dict(),
            "plane_mode": plane_mode,
        }
    )
    q = res.quality
    fam_d, fam_t = (
        res.family.d_theta(q.centroid)
        if res.family is not None and res.family.vertical
        else (None, None)
    )
    picks = np.asarray(spec_kw["picks"], float) if "picks" in spec_kw else None
    save_heatmap_png(
        out / "heatmap.png",
        q.d,
        q.theta,
        q.values,
        family_d=fam_d,
        family_theta=fam_t,
        picks=picks,
        title=f"quality f(U) of vertical planes — {surface.name}",
    )
    with replacing(out / "heatmap.npz") as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(
            fh, d=q.d, theta=q.theta, values=q.values, miss=q.miss, centroid=q.centroid
        )
    broken = broken_mesh_message(report)
    if broken:
        # no broken mesh is handed out: the report and the heatmap say what went wrong
        report["status"] = "failed"
        report["failure"] = broken
        write_json(out / "report.json", report)
        raise FailedRun(broken)
    if not quiet:  # after the refusal above, so that a refused run ends with one line on stderr
        if report.get("sectors", {}).get("warning"):
            print(f"planarlines: warning: {report['sectors']['warning']}", file=sys.stderr)
        for wmsg in res.warnings[:5]:
            print(f"planarlines: warning: {wmsg.message}", file=sys.stderr)
        if len(res.warnings) > 5:
            print(
                f"planarlines: warning: ... and {len(res.warnings) - 5} more (see report.json)",
                file=sys.stderr,
            )
    mesh = opt.mesh
    write_quad_obj(
        out / "mesh.obj",
        opt.vertices,
        mesh.faces,
        polygons=mesh.polygons,
        header=f"planarlines {__version__} rationalize {surface.name}",
    )
    write_json(
        out / "polylines.json",
        polylines_document(
            mesh,
            planes=opt.planes,
            plane_normals=opt.plane_normals,
            plane_offsets=opt.plane_offsets,
        ),
        compact=True,
    )
    if screenshot:
        from app.scene.render import render_result_png

        t = time.perf_counter()
        with replacing(out / "screenshot.png") as tmp:
            render_result_png(tmp, surface=surface, result=res)
        report["seconds"]["screenshot"] = time.perf_counter() - t
    report["seconds_total"] = time.perf_counter() - t0
    write_json(out / "report.json", report)
    if not report["converged"]:
        print(f"planarlines: warning: {report['message']}", file=sys.stderr)
    if not report["meets_tolerances"]:
        first = (
            f"midline deviation mean < {ORTHOGONAL_TARGETS['midline_mean_deg']:g}°, max < "
            f"{ORTHOGONAL_TARGETS['midline_max_deg']:g}°, delta_P < {TARGETS['delta_P']:.0e}"
            if orthogonal
            else f"delta_f, delta_P < {TARGETS['delta_f']:.0e}"
        )
        print(
            f"planarlines: warning: the result misses a target ({first}, mean distance < "
            f"{100 * TARGETS['distance_mean']:g} % of the diagonal); see report.json",
            file=sys.stderr,
        )
    boundary = report["boundary"]
    if not quiet:
        if not boundary["trimmed"] and trim:
            print(
                f"planarlines: warning: not cut to the boundary: {boundary['reason']}",
                file=sys.stderr,
            )
        for wmsg in boundary.get("warnings", [])[:5]:
            print(f"planarlines: warning: {wmsg['message']}", file=sys.stderr)
    if not quiet:
        faces = f"{mesh.n_faces} quads" + (
            f" and {mesh.n_polygons} boundary polygons" if mesh.n_polygons else ""
        )
        reach = (
            f"; covers {100 * boundary['area_ratio']:.1f} % of the design's area"
            if boundary["trimmed"]
            else ""
        )
        shape = (
            "midlines within {:.1e}° of 90° (mean {:.1e}°)".format(
                report["midline_deviation_deg"]["max"], report["midline_deviation_deg"]["mean"]
            )
            if orthogonal
            else f"delta_f max {report['delta_f_max']:.1e}"
        )
        if "sectors" in report:
            sec = report["sectors"]
            where = ", ".join(
                f"valence {x['valence']} at ({x['position'][0]:.4g}, {x['position'][1]:.4g})"
                for x in sec["singularities"]
                if x["centre"]
            )
            if sec["kind"] == "pencil":
                layout = f"a pencil of {sec['meridian_planes']} meridian planes"
            elif sec["kind"] == "chain":
                layout = f"{len(sec['regions'])} regions of parallel or meridian planes"
            else:
                layout = f"{sec['valence']} sectors of parallel planes"
            around = (
                f"around {len(sec['centres'])} singular vertices ({where})"
                if sec["kind"] == "chain"
                else f"around a singular vertex ({where})"
                if where
                # its centre in a courtyard: the cut took the singular vertex away
                else "around ({:.4g}, {:.4g}), in a courtyard".format(*sec["centre"])
            )
            print(
                f"rationalize: no single family of planes fits, so the planes are {layout} "
                f"{around}, {sec['planar_pieces']} planar pieces"
                if sec["reason"] != "asked for"
                else f"rationalize: {sec['planar_pieces']} planar pieces {around}"
            )
        print(
            f"rationalize{' (P+90°)' if orthogonal else ''}: {mesh.n_vertices} vertices, "
            f"{faces}{reach}; {shape}, "
            f"delta_P max {report['delta_P_constrained_max']:.1e}, mean distance "
            f"{100 * report['distance_mean_over_diagonal']:.3f} % of the diagonal; "
            f"{report['status']} after {report['iterations']} iterations; results in {shown}/"
        )
    return report


def cmd_rationalize(args) -> int:
    run_rationalize(
        args.surface,
        out=args.out,
        force=args.force,
        planes=args.planes,
        auto=args.auto,
        n_planes=args.n_planes,
        edge_length=args.edge_length,
        weights=args.weights,
        plane_mode=args.plane_mode,
        trim=args.trim,
        conforming=args.conforming,
        orthogonal=args.orthogonal,
        singularity=args.singularity,
        sectors=args.sectors,
        pieces=args.pieces,
        screenshot=args.screenshot,
        reference_triangles=args.reference_triangles,
        **convergence_options(args),
    )
    return 0


def add_example(sub) -> None:
    from resources import DEFAULT_EXAMPLE, EXAMPLES

    p = sub.add_parser(
        "example", help="run the P+PQ pipeline on a built-in example (the README's main job)"
    )
    p.add_argument(
        "--name",
        default=DEFAULT_EXAMPLE,
        choices=sorted(EXAMPLES),
        help=f"default {DEFAULT_EXAMPLE}",
    )
    p.add_argument(
        "--out",
        default="planarlines-example",
        help="folder for the results (default planarlines-example)",
    )
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")


def cmd_example(args) -> int:
    from resources import EXAMPLE_PLANES, example_path

    run_rationalize(
        example_path(args.name),
        out=args.out,
        force=args.force,
        auto=EXAMPLE_PLANES.get(args.name, 16),
        screenshot=True,
    )
    print(f"example: see {args.out}/screenshot.png and {args.out}/heatmap.png")
    return 0
