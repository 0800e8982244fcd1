"""Headless funicular commands (paper Section 3): ``funicular`` and ``formfind``.

Convention (everywhere in planarlines): at every free vertex i, Σ_j w_ij (v_i − v_j) = (0, 0, p_i)
with p_i > 0 downward and w_ij > 0 compression, w_ij < 0 tension; supports carry no condition.

``planarlines funicular SURFACE [--forces FORCES.json] --supports boundary|corners|FILE
--load AREA_LOAD (--planes PLANES.json | --auto K) [--pq] --out DIR`` remeshes a funicular
triangle mesh by a P+F (P+PQ+F) quad mesh (Section 3.2.3) and writes

* ``mesh.obj`` the quad mesh, ``polylines.json`` its polylines with their planes;
* ``forces.json`` ``{"edges": [[i, j, w], ...], "supports": [i, ...], "loads": [[i, p], ...]}``
  (0-based indices into mesh.obj; loads of the free vertices);
* ``airy.obj`` the Airy stress surface (x, y, φ) of the result (Eq. 4: the isotropic angle
  across an edge is w_ij times its plan length), ``design_airy.obj`` the design's;
* ``reciprocal.obj`` the force diagram M̄* (Section 3.2.1) as line elements: one vertex per
  face of mesh.obj (``v x y 0``), one ``l a b`` per interior edge, whose vector is the edge's
  horizontal force rotated by −90°;
* ``report.json`` equilibrium residual (max and mean over the mean load), δ_P, δ_f, distance to
  the design over its bounding-box diagonal, counts of compression and tension edges, and
  whether each target is met (equilibrium, δ_P and with ``--pq`` δ_f below 1e-3, the mean
  distance below 1 % of the diagonal).

``planarlines formfind [PLAN] --out DIR`` form-finds a funicular surface by the force density
method, either on a rectangle (``--kind vault|corners|cable-net --size LX LY --grid NX NY
--load Q``) or on a plan mesh (OBJ; its z gives the support heights), and writes
``surface.obj`` (triangulated, as ``funicular`` reads it), ``forces.json`` (the force-carrying
edges; the triangulation's diagonals carry nothing) and ``report.json``.

With ``--auto K`` (planes not given) the command picks the remeshing itself: for a surface
supported at exactly four corners (free edges, ``--supports corners``) a boundary-conforming
grid whose boundary rows are the free edges (paper Sec. 3.1, Fig. 9; U-planes in a pencil
through the free edges' planes); with ``--pq`` vertical planes along the common conjugate net of
the surface and its Airy surface when that net's lines are nearly parallel in plan (Fig. 13).
Otherwise K vertical planes follow a principal axis of the plan when it keeps the conjugate
angle on the Airy surface within 5 % (in sin α) of the best direction's — on a supported
four-sided plan (a vault on a rectangle) as a boundary-conforming grid whose boundary rows are
the supported sides — and the edge length, unless given, is the plane spacing (square quads).
The optimiser runs passes, each ending with the constraint phase that drives equilibrium, δ_P
(and δ_f) to ``--tolerance``; more passes run while the result has not converged and they still
gain, up to ``--max-iterations`` (default 3 × ``--iterations``); the report says how many.
Given planes on a shell with free edges give a staircase boundary that cannot be balanced; the
report's ``notes`` explain it.

A FORCES.json given to ``funicular`` may list only some edges of the surface (the others carry
no force); its ``loads``, when present, are the loads the design is checked against, and its
``supports`` are used when ``--supports`` is not given.
"""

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
from app.cli.limits import (
    MAX_GRID_NODES,
    MAX_ITERATIONS,
    check_grid,
    check_plane_spec,
)
from app.io.forces_files import read_forces_file, read_supports_file, write_lines_obj
from app.io.results import forces_document
from solver import __version__
from solver.core.errors import InputError

__all__ = [
    "read_forces_file",
    "read_supports_file",
    "run_formfind",
    "run_funicular",
    "write_lines_obj",
]

TARGET = 1e-3


def _supports_for(spec, surface, forces_doc, label_forces):
    from solver.funicular.routes import corner_vertices

    if spec is None:
        if forces_doc is not None and "supports" in forces_doc:
            return forces_doc["supports"], f"{label_forces} supports"
        raise InputError(
            "give --supports boundary|corners|FILE (or a FORCES.json that lists the supports)"
        )
    if spec == "boundary":
        return np.unique(np.concatenate(surface.boundary_loops)), "boundary"
    if spec == "corners":
        return corner_vertices(surface), "corners"
    return read_supports_file(spec, surface), os.fspath(spec)


# ---------------------------------------------------------------------------------- funicular
def add_funicular(sub) -> None:
    p = sub.add_parser(
        "funicular", help="P+F / P+PQ+F remeshing of a funicular surface (paper Section 3)"
    )
    p.add_argument("surface", help="funicular triangle mesh: OBJ, PLY, STL, OFF, VTK, VTP or 3dm")
    p.add_argument(
        "--forces",
        help='FORCES.json {"edges": [[i, j, w], ...], "supports": [...], "loads": [[i, p], ...]}',
    )
    p.add_argument("--supports", help="boundary, corners, or a file of vertex indices")
    p.add_argument(
        "--load",
        type=float,
        required=True,
        metavar="AREA_LOAD",
        help="load per unit area, positive downward",
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "--planes",
        help="PLANES.json with (d, theta) picks on the Airy surface or (normal, offset) planes",
    )
    add_plane_count_args(p, g)
    p.add_argument("--pq", action="store_true", help="planar faces too (P+PQ+F)")
    p.add_argument(
        "--pp",
        action="store_true",
        help="both families planar (PP+F, form-finding: the P+F mesh and its forces are "
        "optimised until its V beams are planar too, the shape may move; Table 3)",
    )
    p.add_argument(
        "--v-planes",
        choices=("auto", "vertical", "free"),
        default="auto",
        help="with --pp: the V beams' planes vertical (a grid of arches in plan), free to tilt, "
        "or auto (default): vertical, and free when vertical ones miss the targets",
    )
    p.add_argument(
        "--no-trim",
        action="store_true",
        help="a design supported along its whole boundary: keep the grid of whole quads "
        "inside its walls instead of cutting the mesh to them",
    )
    p.add_argument(
        "--edge-length",
        type=positive_number,
        help="target edge length (default with --auto: the plane spacing, else diagonal / 30)",
    )
    p.add_argument(
        "--surface-load",
        action="store_true",
        help="the area load acts on the surface area (default: on the top view, as formfind)",
    )
    p.add_argument(
        "--force-sign",
        choices=["auto", "compression", "tension", "free"],
        default="auto",
        help="sign of the forces (default auto: the design's sign when it has one)",
    )
    p.add_argument(
        "--free-supports", action="store_true", help="let the supports move (proximity only)"
    )
    p.add_argument(
        "--weights",
        type=weights_arg,
        default={},
        help="e.g. pp=1,static=5,fair=0.1,prox=0.2,prox_tan=0.3",
    )
    add_convergence_args(p)
    p.add_argument(
        "--max-iterations",
        type=whole_number_arg(0, MAX_ITERATIONS),
        default=None,
        help="largest number of weighted iterations in all passes (default 3 x --iterations)",
    )
    p.add_argument(
        "--airy-iterations",
        type=whole_number_arg(0, MAX_ITERATIONS),
        default=10,
        help="optimiser iterations of the remeshed Airy surface (default 10)",
    )
    p.add_argument("--out", required=True, help="folder for the results")
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")


def run_funicular(surface_path, *, out, force=False, **options) -> dict:
    """The ``funicular`` command as a function: the results in the folder ``out`` (written
    through :func:`app.io.results.result_folder`), ``options`` those of :func:`_funicular`;
    returns the report."""
    from app.io.results import result_folder

    supports = options.get("supports")
    inputs = (surface_path, options.get("forces"), options.get("planes"))
    inputs += (supports,) if supports not in ("boundary", "corners") else ()
    with result_folder(out, command="funicular", force=force, inputs=inputs) as folder:
        return _funicular(surface_path, out=folder, shown=out, **options)


def _funicular(
    surface_path,
    *,
    out,
    shown,
    load,
    forces=None,
    supports=None,
    planes=None,
    auto=None,
    n_planes=None,
    pq=False,
    pp=False,
    v_planes="auto",
    edge_length=None,
    surface_load=False,
    force_sign="auto",
    free_supports=False,
    weights=None,
    iterations=100,
    tolerance=1e-6,
    exact=True,
    airy_iterations=10,
    max_iterations=None,
    no_trim=False,
    quiet=False,
) -> dict:
    from app.io.planes_file import load_planes_file
    from app.io.results import polylines_document, write_json, write_quad_obj
    from app.io.surfaces import load_surface
    from solver.core.stages import drain
    from solver.funicular.airy import airy_from_forces
    from solver.funicular.pipeline import FunicularOptions, iter_pf_remesh
    from solver.funicular.reciprocal import reciprocal_diagram
    from solver.funicular.report import one_sign
    from solver.pq.pipeline import PlaneSpec

    t0 = time.perf_counter()
    if not np.isfinite(load) or load == 0:
        raise InputError(f"--load must be a finite non-zero area load, got {load}")
    if iterations < 0 or airy_iterations < 0:
        raise InputError("--iterations and --airy-iterations must be >= 0")
    if max_iterations is not None and max_iterations < 0:
        raise InputError("--max-iterations must be >= 0")
    surface = load_surface(surface_path)
    fdoc = read_forces_file(forces, surface) if forces else None
    supp, supp_source = _supports_for(
        supports, surface, fdoc, pathlib.Path(forces).name if forces else ""
    )
    spec_kw = load_planes_file(planes) if planes else {"auto": auto}
    if n_planes is not None:
        spec_kw["n_planes"] = n_planes
    # how large the grid would be, before anything of it is made (with --auto and no edge
    # length the routes make square quads at the plane spacing)
    check_plane_spec(
        surface,
        spec_kw,
        planes_file=pathlib.Path(planes).name if planes else None,
        n_planes_option=n_planes is not None,
        edge_length=edge_length,
        default_edge_length=surface.bbox_diagonal / 30.0,
        square_auto=True,
    )
    spec = PlaneSpec(**spec_kw)
    # the pipeline takes its route's defaults (a shell on four corners and a supported
    # four-sided plan with --auto get boundary-conforming grids and their own λ); --weights
    # replaces those terms
    options = FunicularOptions(
        area_load=float(load),
        planes=spec,
        plan_load=not surface_load,
        edge_length=edge_length,
        pq=pq,
        pp=pp,
        v_planes=v_planes,
        iterations=iterations,
        tolerance=tolerance,
        exact=exact,
        airy_iterations=airy_iterations,
        weight_overrides=weights or None,
        max_iterations=max_iterations,
        force_sign=force_sign,
        fix_supports=None if not free_supports else False,
        trim=not no_trim,
    )
    gen = iter_pf_remesh(
        surface,
        None if fdoc is None else fdoc["w"],
        supp,
        options,
        loads=None if fdoc is None else fdoc.get("loads"),
    )

    res = drain(gen, stage_printer(t0, quiet))
    mesh = res.mesh
    header = f"planarlines {__version__} funicular {surface.name}"
    polys = mesh.polygons
    write_quad_obj(out / "mesh.obj", mesh.vertices, mesh.faces, header=header, polygons=polys)
    write_json(
        out / "polylines.json",
        polylines_document(
            mesh,
            planes=res.planes,
            plane_normals=res.plane_normals,
            plane_offsets=res.plane_offsets,
        ),
        compact=True,
    )
    write_json(
        out / "forces.json",
        forces_document(mesh.edges, res.forces, res.supports, res.loads),
        compact=True,
    )
    faces = mesh.face_lists() if polys else mesh.faces
    airy = airy_from_forces(mesh.vertices, faces, mesh.edges, res.forces)
    write_quad_obj(
        out / "airy.obj",
        airy.surface(mesh.vertices),
        mesh.faces,
        header=f"{header}\nAiry stress surface (x, y, phi) of mesh.obj (paper Eq. 4)",
        polygons=polys,
    )
    design_airy = res.airy.airy.surface(surface.vertices)
    from app.io.surfaces import save_surface
    from solver.core.surface import TriangleSurface

    save_surface(
        out / "design_airy.obj",
        TriangleSurface(design_airy, surface.faces, name="design Airy surface"),
    )
    rec = reciprocal_diagram(mesh.vertices, faces, res.forces, edges=mesh.edges, mode="plan")
    write_lines_obj(
        out / "reciprocal.obj",
        rec.vertices,
        rec.edges,
        header=f"{header}\nreciprocal force diagram: vertex k = face k of mesh.obj, "
        "edges = horizontal forces rotated by -90 degrees",
    )
    report = dict(res.report)
    targets = {
        "equilibrium": report["equilibrium_max_over_mean_load"] < TARGET,
        "delta_P": report["delta_P_max"] < TARGET,
        # PP+F is form-finding: the shape may move further from the design
        "distance": report["distance_mean_over_diagonal"] < (0.05 if pp else 0.01),
    }
    if pq:
        targets["delta_f"] = max(report["delta_f_max"], report["delta_f_polygons_max"]) < TARGET
    # no panel folds back in plan (the report counts them on its mesh, PP+F's too)
    folds = report["boundary"]
    targets["faces_not_turned_over"] = folds["flipped_faces"] == 0
    if report["force_sign"] in ("compression", "tension"):
        sign = report["force_sign"]
        targets[f"{sign}_only"] = one_sign(report, sign)
    report.update(
        {
            "command": "funicular",
            "surface": os.fspath(surface_path),
            "forces_file": forces,
            "supports_source": supp_source,
            "targets": targets,
            "targets_met": all(targets.values()),
            "reciprocal_closing_error": rec.max_closing_error,
            "airy_spread": airy.max_spread,
            "seconds_total": time.perf_counter() - t0,
        }
    )
    write_json(out / "report.json", report)
    if not report["converged"]:
        print(f"planarlines: warning: {report['message']}", file=sys.stderr)
    covered = report.get("boundary", {}).get("area_ratio")
    if covered is not None and covered < 0.98:
        print(
            f"planarlines: warning: the mesh covers {100 * covered:.0f} % of the design's area "
            "(see report.json, notes)",
            file=sys.stderr,
        )
    if folds["flipped_faces"]:
        where = folds["flipped_where"]
        print(
            f"planarlines: warning: {folds['flipped_faces']} face(s) turn over in plan, the "
            f"largest at ({where[0]:.3g}, {where[1]:.3g}) (see report.json, boundary)",
            file=sys.stderr,
        )
    for name, ok in targets.items():
        if not ok:
            print(
                f"planarlines: warning: the {name} target is not met (see report.json)",
                file=sys.stderr,
            )
    if not report["targets_met"]:
        for note in report.get("notes", []):
            print(f"planarlines: note: {note}", file=sys.stderr)
    if not quiet:
        print(
            f"funicular{' (PP+F)' if pp else ''}: {mesh.n_vertices} vertices, {mesh.n_faces} "
            + (f"quads and {mesh.n_polygons} polygons on the walls" if polys else "faces")
            + f"{_coverage(report)}; equilibrium max "
            f"{report['equilibrium_max_over_mean_load']:.1e} of the mean load, delta_P max {report['delta_P_max']:.1e}"
            + (f", delta_f max {report['delta_f_max']:.1e}" if pq else "")
            + (
                ", both families planar (V beams delta_P max {:.1e}), the shape moved {:.2f} % "
                "of the diagonal on average".format(
                    report["pp"]["delta_P_max"]["V"],
                    100 * report["pp"]["shape_moved"]["from_pf_mean_over_diagonal"],
                )
                if pp
                else ""
            )
            + f", {report['compression_edges']} compression / {report['tension_edges']} tension edges"
            + f" ({report['iterations']} iterations); results in {shown}/"
        )
    return report


def _coverage(report: dict) -> str:
    b = report.get("boundary", {})
    if not b.get("trimmed"):
        return ""
    dev = max(
        b["boundary_deviation_over_diagonal"][k] for k in ("design_to_mesh", "mesh_to_design")
    )
    return (
        f", covering {100 * b['area_ratio']:.1f} % of the design's area, its boundary within "
        f"{100 * dev:.2f} % of the diagonal"
    )


def cmd_funicular(args) -> int:
    run_funicular(
        args.surface,
        out=args.out,
        force=args.force,
        load=args.load,
        forces=args.forces,
        supports=args.supports,
        planes=args.planes,
        auto=args.auto,
        n_planes=args.n_planes,
        pq=args.pq,
        pp=args.pp,
        v_planes=args.v_planes,
        edge_length=args.edge_length,
        surface_load=args.surface_load,
        force_sign=args.force_sign,
        free_supports=args.free_supports,
        weights=args.weights,
        **convergence_options(args),
        airy_iterations=args.airy_iterations,
        max_iterations=args.max_iterations,
        no_trim=args.no_trim,
    )
    return 0


# ---------------------------------------------------------------------------------- formfind
KINDS = ("vault", "corners", "cable-net")


def add_formfind(sub) -> None:
    p = sub.add_parser("formfind", help="form-find a funicular surface by the force density method")
    p.add_argument(
        "plan",
        nargs="?",
        help="plan mesh (OBJ, any polygons; z = support heights); without it a rectangle of --kind",
    )
    p.add_argument(
        "--kind",
        choices=KINDS,
        default="vault",
        help="on a rectangle: vault (boundary supported), corners (shell on its corners), cable-net",
    )
    p.add_argument("--size", type=float, nargs=2, default=[10.0, 8.0], metavar=("LX", "LY"))
    p.add_argument(
        "--grid",
        type=whole_number_arg(2, MAX_GRID_NODES),
        nargs=2,
        default=[20, 16],
        metavar=("NX", "NY"),
        help="quads along x and y, at least 2 each (a free node inside; default 20 16)",
    )
    p.add_argument(
        "--load",
        type=float,
        default=1.0,
        metavar="Q",
        help="load per unit plan area (not for cable nets)",
    )
    p.add_argument("--w", type=float, help="force density (default 1; cable net -1)")
    p.add_argument(
        "--boundary-w", type=float, help="force density of the boundary edges (corners: 4 w)"
    )
    p.add_argument("--rise", type=float, help="scale the force densities so the crown is this high")
    p.add_argument(
        "--height", type=float, default=1.0, help="cable net: corner heights of the saddle"
    )
    p.add_argument(
        "--supports",
        help="plan: boundary (default), corners or FILE; cable net: corners or boundary",
    )
    p.add_argument("--out", required=True, help="folder for surface.obj, forces.json, report.json")
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")


def _read_plan(path):
    from app.io.surfaces import GarbledFile, parse_obj

    p = pathlib.Path(path)
    if p.suffix.lower() != ".obj":
        raise InputError(f"{p.name}: a plan must be an .obj file")
    try:
        v, conn, offsets = parse_obj(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{p.name}: no such file ({p})") from None
    except GarbledFile as exc:
        raise InputError(f"{p.name}: cannot read the OBJ file: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p.name}: cannot read the file: {exc}") from None
    if offsets.size <= 1:
        raise InputError(f"{p.name}: the plan has no faces")
    return v, conn, offsets


def _plan_model(path, *, w, boundary_w, load, rise, supports):
    """FDM on a plan mesh: constant force density, loads of the plan's barycentric areas."""
    from solver.core.surface import TriangleSurface, fan_triangulate_flat
    from solver.funicular.forces import polygon_halfedges, vertex_loads
    from solver.funicular.formfind import fdm, scaled_to_rise
    from solver.funicular.routes import corner_vertices

    v, conn, offsets = _read_plan(path)
    label = pathlib.Path(path).name
    polys = [conn[offsets[k] : offsets[k + 1]] for k in range(offsets.size - 1)]
    try:
        tri, _ = fan_triangulate_flat(conn, offsets)
        flat = TriangleSurface(v, tri, name=label)  # validates the plan (manifold, oriented, open)
        he = polygon_halfedges(polys, v.shape[0])
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None
    if flat.n_vertices != v.shape[0]:
        raise InputError(f"{label}: {v.shape[0] - flat.n_vertices} vertices belong to no face")
    edges = he.edges
    boundary = np.zeros(edges.shape[0], bool)
    boundary[he.edge[he.twin < 0]] = True
    if supports in (None, "boundary"):
        supp = np.unique(np.concatenate(flat.boundary_loops))
    elif supports == "corners":
        supp = corner_vertices(flat)
    else:
        supp = read_supports_file(supports, flat)
    wv = 1.0 if w is None else float(w)
    wd = np.full(edges.shape[0], wv)
    if boundary_w is not None:
        wd[boundary] = float(boundary_w)
    loads = vertex_loads(v, polys, load, plan=True)
    x = fdm(v, edges, supp, wd, loads)
    if rise is not None:
        x, wd = scaled_to_rise(x, wd, supp, rise)
    return x, tri, edges, supp, wd, loads


def run_formfind(plan=None, *, out, force=False, **options) -> dict:
    """The ``formfind`` command as a function: the results in the folder ``out`` (written
    through :func:`app.io.results.result_folder`), ``options`` those of :func:`_formfind`;
    returns the report."""
    from app.io.results import result_folder

    supports = options.get("supports")
    inputs = (plan,) + ((supports,) if supports not in ("boundary", "corners") else ())
    with result_folder(out, command="formfind", force=force, inputs=inputs) as folder:
        return _formfind(plan, out=folder, shown=out, **options)


def _formfind(
    plan=None,
    *,
    out,
    shown,
    kind="vault",
    size=(10.0, 8.0),
    grid=(20, 16),
    load=1.0,
    w=None,
    boundary_w=None,
    rise=None,
    height=1.0,
    supports=None,
    quiet=False,
) -> dict:
    from app.io.results import write_json
    from app.io.surfaces import save_surface
    from solver.core.equilibrium import equilibrium_residual
    from solver.core.surface import TriangleSurface
    from solver.funicular.formfind import cable_net, shell_on_corners, vault_on_rectangle

    t0 = time.perf_counter()
    if not np.isfinite(load):
        raise InputError(f"--load must be finite, got {load}")
    if plan is not None:
        x, tri, edges, supp, wd, loads = _plan_model(
            plan, w=w, boundary_w=boundary_w, load=load, rise=rise, supports=supports
        )
        kind_used = "plan"
    else:
        nx, ny = (int(g) for g in grid)
        check_grid(nx, ny)  # before anything of the grid is made
        lx, ly = (float(s) for s in size)
        if kind == "vault":
            model = vault_on_rectangle(
                nx, ny, lx, ly, area_load=load, w=1.0 if w is None else w, rise=rise
            )
        elif kind == "corners":
            model = shell_on_corners(
                nx,
                ny,
                lx,
                ly,
                area_load=load,
                w=1.0 if w is None else w,
                boundary_w=4.0 if boundary_w is None else boundary_w / (1.0 if w is None else w),
                rise=rise,
            )
        elif kind == "cable-net":
            if supports not in (None, "corners", "boundary"):
                raise InputError("a cable net takes --supports corners or boundary")
            model = cable_net(
                nx,
                ny,
                lx,
                ly,
                supports=supports or "corners",
                height=height,
                w=-1.0 if w is None else w,
                boundary_w=boundary_w,
            )
        else:
            raise InputError(f"unknown --kind {kind!r}; choose from {', '.join(KINDS)}")
        mesh = model.mesh
        x, tri, edges, supp, wd, loads = (
            mesh.vertices,
            mesh.triangulated(),
            mesh.edges,
            model.supports,
            model.w,
            model.loads,
        )
        kind_used = kind
    surface = TriangleSurface(x, tri, name=f"formfind {kind_used}")
    save_surface(out / "surface.obj", surface)
    write_json(out / "forces.json", forces_document(edges, wd, supp, loads), compact=True)
    res = equilibrium_residual(x, edges, wd, supp, loads)
    free = np.setdiff1d(np.arange(x.shape[0]), supp)
    ref = float(np.abs(loads[free]).mean()) if free.size else 0.0
    norms = np.linalg.norm(res[free], axis=1)
    ref_force = float(np.mean(np.abs(wd) * np.linalg.norm(x[edges[:, 0]] - x[edges[:, 1]], axis=1)))
    denom = ref if ref > 0 else ref_force
    report = {
        "command": "formfind",
        "kind": kind_used,
        "plan": os.fspath(plan) if plan is not None else None,
        "V": int(x.shape[0]),
        "triangles": int(tri.shape[0]),
        "E": int(edges.shape[0]),
        "supports": int(np.asarray(supp).size),
        "area_load": float(load),
        "total_load": float(loads[free].sum()),
        "equilibrium_max_over_mean_load" if ref > 0 else "equilibrium_max_over_mean_force": float(
            norms.max() / denom
        )
        if norms.size
        else 0.0,
        "compression_edges": int((wd > 0).sum()),
        "tension_edges": int((wd < 0).sum()),
        "force_density_range": [float(wd.min()), float(wd.max())],
        "rise": float(np.ptp(x[:, 2])),
        "bbox_diagonal": surface.bbox_diagonal,
        "seconds": time.perf_counter() - t0,
    }
    write_json(out / "report.json", report)
    if not quiet:
        print(
            f"formfind: {kind_used}, {x.shape[0]} vertices, {int(np.asarray(supp).size)} supports, rise "
            f"{report['rise']:.3g}; results in {shown}/"
        )
    return report


def cmd_formfind(args) -> int:
    run_formfind(
        args.plan,
        out=args.out,
        force=args.force,
        kind=args.kind,
        size=args.size,
        grid=args.grid,
        load=args.load,
        w=args.w,
        boundary_w=args.boundary_w,
        rise=args.rise,
        height=args.height,
        supports=args.supports,
    )
    return 0
