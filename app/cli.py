"""The ``planarlines`` command.

Exit codes: 0 success; 2 bad input (one line on stderr naming the problem, no traceback);
1 internal failure.  Set ``PLANARLINES_DEBUG=1`` to get tracebacks of internal failures.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from solver import __version__
from solver.core.errors import InputError, SolverError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise InputError(f"{self.prog}: {message}")


def _weights_arg(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, eq, val = part.partition("=")
        if not eq:
            raise argparse.ArgumentTypeError(
                f"expected name=value pairs separated by commas, got {part!r}"
            )
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{key.strip()!r} needs a number, got {val!r}"
            ) from None
    return out


def _add_optimize(sub) -> None:
    p = sub.add_parser("optimize", help="optimise a quad mesh under the constraints of Section 5")
    p.add_argument("mesh", help="quad mesh (.obj or .off)")
    p.add_argument("--out", required=True, help="folder for mesh.obj, polylines.json, report.json")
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
        "--pieces", type=int, default=1, help="split each planar polyline into K planar pieces"
    )
    p.add_argument("--pq", action="store_true", help="planar faces (E_PQ)")
    p.add_argument("--orth", action="store_true", help="orthogonal parameter lines (E_orth)")
    p.add_argument(
        "--reference", help="reference surface for proximity (OBJ, PLY, STL, OFF, VTK, VTP)"
    )
    p.add_argument("--fix-boundary", action="store_true", help="keep boundary vertices fixed")
    p.add_argument(
        "--weights",
        type=_weights_arg,
        default={},
        help="term weights, e.g. pp=1,pq=1,fair=0.1,prox_tan=0.3",
    )
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--damping", type=float, default=1e-6)


def _cmd_optimize(args) -> int:
    import numpy as np

    from app.output import (
        polylines_document,
        prepare_out_dir,
        read_quad_mesh,
        write_json,
        write_quad_obj,
    )
    from solver.core.metrics import distance_to_reference, face_planarity, polyline_planarity
    from solver.core.optimize import solve
    from solver.core.problem import Problem, Weights, plane_constraints

    mesh = read_quad_mesh(args.mesh)
    out = prepare_out_dir(args.out)
    weights = {"pp": 1.0 if args.planar != "none" else 0.0, "fair": 0.1}
    if args.pq:
        weights["pq"] = 1.0
    if args.orth:
        weights["orth"] = 1.0
    reference = None
    if args.reference:
        from app.surface_io import load_surface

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
    res = solve(problem, iterations=args.iterations, damping=args.damping)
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
        "constraints": res.n_constraints,
        "weights": Weights.from_dict(weights).as_dict(),
        "iterations": res.iterations,
        "status": res.status,
        "message": res.message,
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
    print(f"optimize: {res.message}; delta_f max {report['delta_f_max']:.2e}; results in {out}/")
    return 0


def _add_bench(sub) -> None:
    p = sub.add_parser(
        "bench", help="benchmark the optimiser on problems of the paper's Table 2 sizes"
    )
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--case", action="append", help="run only this case (repeatable)")
    p.add_argument("--iterations", type=int, default=5)


def _cmd_bench(args) -> int:
    from app import bench

    unknown = set(args.case or []) - set(bench.ALL_CASES)
    if unknown:
        raise InputError(
            f"unknown benchmark case {sorted(unknown)[0]!r}; known: {', '.join(bench.ALL_CASES)}"
        )
    return bench.run(as_json=args.json, cases=args.case, iterations=args.iterations)


COMMANDS = {
    "optimize": (_add_optimize, _cmd_optimize),
    "bench": (_add_bench, _cmd_bench),
}


def register(name, add, run) -> None:
    """Let other modules add a subcommand (name, parser builder, runner)."""
    COMMANDS[name] = (add, run)


def _load_plugins() -> None:
    # commands that live in their own modules register themselves on import
    for mod in ("app.commands", "app.funicular_cmd", "app.pp90_cmd", "app.gui_cmd"):
        try:
            __import__(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise


def build_parser() -> argparse.ArgumentParser:
    _load_plugins()
    parser = _Parser(
        prog="planarlines",
        description="Quad meshes with planar parameter lines "
        "(P+PQ, P+F, PP+90) for gridshells, roofs and facades.",
    )
    parser.add_argument("--version", action="version", version=f"planarlines {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    for add, _ in COMMANDS.values():
        add(sub)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            if "gui" in COMMANDS:
                args = parser.parse_args(["gui"])
            else:
                parser.print_help()
                return 0
        return int(COMMANDS[args.command][1](args) or 0)
    except InputError as exc:
        print(f"planarlines: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the output was piped into a program that stopped reading
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        except OSError:
            pass
        return 0
    except KeyboardInterrupt:
        print("planarlines: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal failure: say so in one line, exit 1
        if os.environ.get("PLANARLINES_DEBUG"):
            raise
        kind = (
            "solver failure"
            if isinstance(exc, SolverError)
            else f"internal error ({type(exc).__name__})"
        )
        print(f"planarlines: {kind}: {exc} (set PLANARLINES_DEBUG=1 for details)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover - use the registry of the imported module
    from app.cli import main as _main

    sys.exit(_main())
