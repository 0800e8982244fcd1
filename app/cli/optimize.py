"""``planarlines optimize``: the optimiser of paper Section 5 on any quad mesh."""

from __future__ import annotations

import os
import sys
import time

from app.cli.args import add_convergence_args, convergence_options, weights_arg, whole_number_arg
from app.cli.limits import MAX_PLANES, check_mesh_size
from solver import __version__
from solver.core.errors import SolverError

__all__ = ["add_optimize", "cmd_optimize"]


def add_optimize(sub) -> None:
    p = sub.add_parser("optimize", help="optimise a quad mesh under the constraints of Section 5")
    p.add_argument("mesh", help="quad mesh (.obj or .off)")
    p.add_argument("--out", required=True, help="folder for mesh.obj, polylines.json, report.json")
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")
    p.add_argument(
        "--planar",
        choices=["U", "V", "both", "none"],
        default="U",
        help="which polyline families must be planar (default U)",
    )
    p.add_argument(
        "--planes",
        choices=["free", "vertical", "horizontal"],
        default="free",
        help="orientation of the planes (default free)",
    )
    p.add_argument("--every", type=int, default=1, help="only every N-th polyline planar (Fig. 23)")
    p.add_argument(
        "--pieces",
        type=whole_number_arg(1, MAX_PLANES),
        default=1,
        help="split each planar polyline into K planar pieces",
    )
    p.add_argument("--pq", action="store_true", help="planar faces (E_PQ)")
    p.add_argument("--orth", action="store_true", help="orthogonal parameter lines (E_orth)")
    p.add_argument(
        "--reference", help="reference surface for proximity (OBJ, PLY, STL, OFF, VTK, VTP, 3dm)"
    )
    p.add_argument("--fix-boundary", action="store_true", help="keep boundary vertices fixed")
    p.add_argument(
        "--weights",
        type=weights_arg,
        default={},
        help="term weights, e.g. pp=1,pq=1,fair=0.1,prox_tan=0.3",
    )
    add_convergence_args(p)
    p.add_argument("--damping", type=float, default=1e-6)


def cmd_optimize(args) -> int:
    from app.io.results import result_folder

    inputs = (args.mesh, args.reference)
    with result_folder(args.out, command="optimize", force=args.force, inputs=inputs) as out:
        return _optimize(args, out)


def _optimize(args, out) -> int:
    """Optimise ``args.mesh`` into the (temporary) result folder ``out``."""
    import numpy as np

    from app.io.results import polylines_document, read_quad_mesh, write_json, write_quad_obj
    from solver.core.metrics import distance_to_reference, face_planarity, polyline_planarity
    from solver.core.optimize import solve
    from solver.core.problem import Problem, Weights, plane_constraints

    mesh = read_quad_mesh(args.mesh)
    check_mesh_size(mesh.n_vertices, name=os.path.basename(args.mesh))
    weights = {"pp": 1.0 if args.planar != "none" else 0.0, "fair": 0.1}
    if args.pq:
        weights["pq"] = 1.0
    if args.orth:
        weights["orth"] = 1.0
    reference = None
    if args.reference:
        from app.io.surfaces import load_surface

        surf = load_surface(args.reference)
        reference = (surf.vertices, surf.faces)
        weights["prox_tan"] = 0.3
        weights["prox"] = 0.01
    weights.update(args.weights)
    fams = {"U": ["U"], "V": ["V"], "both": ["U", "V"], "none": []}[args.planar]
    planes = ()
    for fam in fams:
        planes += plane_constraints(
            mesh, fam, every=args.every, orientation=args.planes, pieces=args.pieces
        )
    fixed = np.flatnonzero(mesh.boundary_vertex_mask) if args.fix_boundary else None
    problem = Problem.create(
        mesh, weights=Weights.from_dict(weights), planes=planes, reference=reference, fixed=fixed
    )
    t0 = time.perf_counter()
    res = solve(problem, damping=args.damping, **convergence_options(args))
    seconds = time.perf_counter() - t0
    if res.status == "diverged":
        raise SolverError(res.message)
    write_quad_obj(
        out / "mesh.obj", res.vertices, mesh.faces, header=f"planarlines {__version__} optimize"
    )
    write_json(
        out / "polylines.json",
        polylines_document(
            res.mesh,
            planes=res.planes,
            plane_normals=res.plane_normals,
            plane_offsets=res.plane_offsets,
        ),
        compact=True,
    )
    df = face_planarity(res.vertices, mesh.faces)
    report = {
        "command": "optimize",
        "input": os.fspath(args.mesh),
        "V": mesh.n_vertices,
        "F": mesh.n_faces,
        "variables": res.n_variables,
        "residuals": res.n_constraints,
        "weights": Weights.from_dict(weights).as_dict(),
        **res.summary(),
        "backend": res.backend,
        "seconds": seconds,
        "energies": res.energies,
        "history": list(res.history),
        "delta_f_max": float(df.max()),
        "delta_f_mean": float(df.mean()),
        "delta_P_max": {
            f.name: float(
                polyline_planarity(res.vertices, [pl.vertices for pl in f.polylines]).max()
            )
            for f in res.mesh.families
        },
    }
    if reference is not None:
        d = distance_to_reference(res.vertices, *reference)
        diag = float(np.linalg.norm(reference[0].max(axis=0) - reference[0].min(axis=0)))
        report["distance_mean_over_diagonal"] = float(d.mean() / diag)
        report["distance_max_over_diagonal"] = float(d.max() / diag)
    write_json(out / "report.json", report)
    if not res.converged:
        print(f"planarlines: warning: {res.message}", file=sys.stderr)
    print(
        f"optimize: {res.message}; delta_f max {report['delta_f_max']:.2e}; results in {args.out}/"
    )
    return 0
