"""Headless PP+90° commands (paper Section 4): ``wunderlich`` and ``propagate``.

::

    planarlines wunderlich --curve CURVE.json --origin X Y --a0 A0 --a1 A1 --samples M N
                           [--u-max U] [--side {1,-1}] [--edit EDITS.json] --out DIR
    planarlines propagate  --u-planes U.json --v-planes V.json --boundary BOUNDARY.json
                           [--edit EDITS.json] --out DIR

``wunderlich`` samples a Wunderlich surface (Section 4.1, Eqs. 5–6, Fig. 15) through the base
curve into an M × N mesh (M samples along the steepest-descent parabolas, N along the curve);
without ``--u-max`` the range of u is chosen before the surface folds and reported.
``propagate`` builds a PP+90° mesh from a boundary polyline and two plane families (Section
4.2.1, Fig. 17).  With ``--edit`` the mesh is then edited by the optimiser under planarity of
both families, equal diagonals and fairness (:func:`solver.pp90.edit.edit_pp90`, Figs. 18–20).

Input files
-----------
``CURVE.json``: ``{"points": [[x, y, 0], ...], "closed": false}`` — the base curve in z = 0 (a
cubic spline through the points; ``closed`` optional).

``U.json``, ``V.json``: a plane family, any form :meth:`solver.pp90.propagation.PlaneFamily.from_json`
reads: ``{"normals": [...], "offsets": [...]}``, ``{"planes": [{"normal", "offset"|"point"}]}``,
``{"parallel": {"normal", "offsets"}}`` or ``{"pencil": {"point", "direction", "angles_deg"}}``.

``BOUNDARY.json``: ``{"points": [[x, y, z], ...], "first_v": [x, y, z]}`` — one boundary vertex
per V plane, on the lines U_0 ∩ V_j; ``first_v`` (optional) guesses the first vertex of row 1.

``EDITS.json`` (all keys optional)::

    {
      "fixed": [0, 1, 2],                  vertex indices of mesh.obj (0-based) held in place
      "fix_boundary": "given",             also hold: "given" (the base curve / the boundary
                                           polyline; the default), "bottom" (the lowest boundary
                                           side), "all" (the whole boundary) or "none"
      "ground": false,                     boundary vertices on z = 0 stay on the ground
      "handles": [{"vertex": 12, "target": [x, y, z]},
                  {"grid": [4, 7], "offset": [0, 0, 1.5]}],
      "horizontal": "V",                   keep that family in horizontal planes, or null;
                                           default for wunderlich: its contour lines (family V,
                                           the floor slabs of Fig. 19(b)); for propagate: null
      "soft_orthogonality": false,         λ3 = 0.1 instead of 1 (Fig. 18(e))
      "piecewise": {"family": "U", "pieces": 2},   Fig. 20(e)
      "weights": {"fair": 0.05},           overrides of λ (pp, orth, fair, handle)
      "iterations": 100,                   cap on the weighted iterations (the edit stops
                                           when it converges)
      "tolerance": 1e-6                    what δ_P and the diagonal difference over the
                                           mean diagonal must reach (the constraint phase)
    }

A handle names its vertex by ``"vertex"`` (index in mesh.obj) or ``"grid"``: ``[a, b]`` for
wunderlich (a-th sample along the steepest-descent line, b-th along the base curve; vertex
``a * N + b``), ``[i, j]`` for propagate (the vertex on U_i ∩ V_j; vertex ``j * len(U) + i``).
It gives a ``"target"`` position or an ``"offset"`` from where the vertex is.

Outputs in ``--out DIR``: ``mesh.obj``; ``polylines.json`` (both families, every polyline with its
plane, see :mod:`app.io.results`); ``splines.json`` (the smooth network of Fig. 25:
:meth:`solver.pp90.splines.SmoothNetwork.to_json`); ``report.json`` (δ_P per family, midline-angle
deviation from 90° max and mean, the equal-diagonal residual, the angle histogram, the node
crossing angles of the smooth network, and what the construction and the edit did).

Exit codes: 0 success, 2 bad input (one line on stderr naming the problem and where; this
includes a propagation that breaks down), 1 internal failure.
"""

from __future__ import annotations

import os
import pathlib
import sys
import time
from typing import Any

import numpy as np

from app.cli.args import whole_number_arg
from app.cli.limits import (
    MAX_ITERATIONS,
    MAX_PLANES,
    MAX_SAMPLES,
    check_count,
    check_propagation,
    check_samples,
    check_weights,
)
from app.io.planes_file import MAX_MAGNITUDE
from app.io.pp90_files import load_boundary, load_curve, load_edits, load_planes
from solver import __version__
from solver.core.errors import InputError

__all__ = ["load_edits", "run_propagate", "run_wunderlich"]


# ---------------------------------------------------------------------------------- editing
def _edits_within_limits(edits: dict) -> dict:
    """EDITS.json's numbers within the limits of :mod:`app.cli.limits` (its reader checked
    their types): the iterations, the weights and the pieces of a piecewise family."""
    label = edits["_label"]
    check_count(edits["iterations"], name=f"{label}: 'iterations'", low=1, high=MAX_ITERATIONS)
    edits["weights"] = check_weights(edits["weights"], name=f"{label}: 'weights'")
    pieces = (edits["piecewise"] or {}).get("pieces")
    if isinstance(pieces, int) and not isinstance(pieces, bool):
        check_count(pieces, name=f"{label}: 'piecewise' pieces", low=1, high=MAX_PLANES)
    return edits


def _apply_edits(mesh, edits: dict, *, given: np.ndarray, grid_vertex) -> tuple[Any, dict]:
    """Run :func:`solver.pp90.edit.edit_pp90` with the edits; returns (PP90Result, report part)."""
    from solver.core.problem import SolveOptions
    from solver.pp90.edit import bottom_boundary, edit_pp90

    label = edits["_label"]
    n = mesh.n_vertices
    fixed = [int(k) for k in edits["fixed"]]
    bad = [k for k in fixed if not 0 <= k < n]
    if bad:
        raise InputError(
            f"{label}: fixed vertex {bad[0]} does not exist (the mesh has {n} vertices)"
        )
    mode = edits["fix_boundary"]
    if mode == "given":
        fixed += given.tolist()
    elif mode == "bottom":
        fixed += bottom_boundary(mesh).tolist()
    elif mode == "all":
        fixed += np.flatnonzero(mesh.boundary_vertex_mask).tolist()
    handles: dict[int, np.ndarray] = {}
    for k, h in enumerate(edits["handles"]):
        if "vertex" in h:
            v = h["vertex"]
            if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < n:
                raise InputError(
                    f"{label}: handle {k}: vertex {v!r} does not exist (the mesh has {n} vertices)"
                )
        else:
            v = grid_vertex(h["grid"], f"{label}: handle {k}")
        try:
            xyz = np.asarray(h.get("target", h.get("offset")), np.float64).reshape(3)
        except (TypeError, ValueError):
            raise InputError(
                f"{label}: handle {k}: the target or offset must be three numbers [x, y, z]"
            ) from None
        if not (np.isfinite(xyz).all() and np.abs(xyz).max() <= MAX_MAGNITUDE):
            raise InputError(
                f"{label}: handle {k}: the target or offset must be finite numbers up to "
                f"{MAX_MAGNITUDE:g}"
            )
        if v in handles:
            raise InputError(f"{label}: handle {k}: vertex {v} is already a handle")
        handles[v] = xyz if "target" in h else mesh.vertices[v] + xyz
    clash = sorted(set(handles) & set(fixed))
    if clash:
        raise InputError(
            f"{label}: vertex {clash[0]} is both fixed (fixed / fix_boundary = {mode!r}) and a handle"
        )
    try:
        res = edit_pp90(
            mesh,
            fixed=np.asarray(fixed, np.int64),
            handles=handles,
            horizontal_family=edits["horizontal"],
            ground_boundary=edits["ground"],
            soft_orthogonality=edits["soft_orthogonality"],
            piecewise=edits["piecewise"],
            weights=edits["weights"],
            iterations=edits["iterations"],
            options=SolveOptions(tolerance=float(edits["tolerance"])),
        )
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None
    hv = res.handles
    part = {
        "fix_boundary": mode,
        "fixed_vertices": int(res.fixed.size),
        "ground_vertices": int(res.ground.size),
        "horizontal": edits["horizontal"],
        "soft_orthogonality": edits["soft_orthogonality"],
        "piecewise": edits["piecewise"],
        "weights": res.weights.as_dict(),
        **res.solve.summary(),
        "energies": res.solve.energies,
        "handles": [
            {
                "vertex": int(v),
                "target": res.handle_targets[k].tolist(),
                "reached": res.vertices[v].tolist(),
                "distance": float(np.linalg.norm(res.vertices[v] - res.handle_targets[k])),
            }
            for k, v in enumerate(hv.tolist())
        ],
        "start": res.start_report.as_dict(),
    }
    return res, part


# ---------------------------------------------------------------------------------- outputs
def _write_outputs(
    out: pathlib.Path,
    command: str,
    mesh,
    planes,
    normals,
    offsets,
    network,
    report_body: dict,
    pp90,
) -> dict:
    from app.io.results import polylines_document, write_json, write_quad_obj

    write_quad_obj(
        out / "mesh.obj", mesh.vertices, mesh.faces, header=f"planarlines {__version__} {command}"
    )
    write_json(
        out / "polylines.json",
        polylines_document(mesh, planes=planes, plane_normals=normals, plane_offsets=offsets),
        compact=True,
    )
    if network is not None:
        splines = network.to_json()
    else:
        splines = {
            "format": "planarlines-splines",
            "version": 1,
            "curves": [],
            "skipped": "one family is only piecewise planar: a spline lies in one plane",
        }
    write_json(out / "splines.json", splines, compact=True)
    quality = pp90.as_dict()
    report = {"command": command, "V": mesh.n_vertices, "F": mesh.n_faces}
    report.update(report_body)
    report.update(quality)
    if network is not None:
        from solver.pp90.splines import node_angles

        report["node_angles_deg"] = node_angles(network).tolist()
        report["spline_stats"] = splines["stats"]
    write_json(out / "report.json", report)
    for w in pp90.warnings:
        print(f"planarlines: warning: {w}", file=sys.stderr)
    return report


def _projected(mesh, planes, normals, offsets, fixed, body: dict, keep_directions):
    """An unedited mesh after the constraint phase alone (fixed vertices held; the planes of
    ``keep_directions``, None for all, keep their normals); its measures go to ``body``."""
    from solver.pp90.edit import project_pp90

    check = project_pp90(
        mesh, planes, normals, offsets, fixed=fixed, keep_directions=keep_directions
    )
    body["constraints"] = check.summary()
    if not check.converged:
        print(f"planarlines: warning: {check.message}", file=sys.stderr)
    if check.phase_iterations:
        return check.mesh, check.plane_normals, check.plane_offsets
    return mesh, normals, offsets


def _finish(
    out, command: str, mesh, planes, normals, offsets, body: dict, edit_res, t0: float, shown
) -> dict:
    from solver.pp90.edit import pp90_network, pp90_report

    if edit_res is not None:
        network, quality = edit_res.network, edit_res.report
    else:
        network = pp90_network(mesh, planes, normals, offsets)
        quality = pp90_report(mesh, planes=planes, network=network)
    body["seconds"] = time.perf_counter() - t0
    report = _write_outputs(out, command, mesh, planes, normals, offsets, network, body, quality)
    met = quality.meets_targets()
    if edit_res is not None and not edit_res.solve.converged:
        print(f"planarlines: warning: the edit {edit_res.solve.message}", file=sys.stderr)
    if edit_res is not None and not all(met.values()):
        missed = ", ".join(k for k, ok in met.items() if not ok)
        print(
            f"planarlines: warning: the edited mesh misses a target ({missed}); see report.json",
            file=sys.stderr,
        )
    dp = max(quality.delta_P_max.values())
    node = (
        ""
        if quality.node_angle_deviation_max is None
        else f", node angles 90° ± {quality.node_angle_deviation_max:.1e}"
    )
    print(
        f"{command}: {mesh.n_vertices} vertices, {mesh.n_faces} faces; delta_P max {dp:.1e}, midline deviation "
        f"mean {quality.midline_deviation_mean:.3g}° max {quality.midline_deviation_max:.3g}°{node}; results in {shown}/"
    )
    return report


# ---------------------------------------------------------------------------------- wunderlich
def run_wunderlich(curve, *, out, force=False, **options) -> dict:
    """The ``wunderlich`` command as a function: the results in the folder ``out`` (written
    through :func:`app.io.results.result_folder`), ``options`` those of :func:`_wunderlich`;
    returns the report (see the module docstring)."""
    from app.io.results import result_folder

    inputs = (curve, options.get("edit"))
    with result_folder(out, command="wunderlich", force=force, inputs=inputs) as folder:
        return _wunderlich(curve, out=folder, shown=out, **options)


def _wunderlich(
    curve, *, origin, a0, a1, samples, out, shown, u_max=None, side=1, edit=None
) -> dict:
    from solver.pp90.edit import planes_from_families
    from solver.pp90.wunderlich import wunderlich_mesh

    t0 = time.perf_counter()
    points, closed = load_curve(curve)
    m, n = samples
    check_samples(m, n)  # before anything of the mesh is made
    try:
        w = wunderlich_mesh(points, origin, a0, a1, m, n, u_max=u_max, side=side, closed=closed)
    except InputError as exc:
        raise InputError(f"--curve {pathlib.Path(curve).name}: {exc}") from None
    # the family of contour lines (horizontal by construction) is kept horizontal by default
    z = w.mesh.vertices[:, 2]
    tol = 1e-9 * max(1.0, float(np.abs(w.mesh.vertices).max()))
    contour = next(
        (
            f.name
            for f in w.mesh.families
            if all(np.ptp(z[pl.vertices]) <= tol for pl in f.polylines)
        ),
        None,
    )
    edits = _edits_within_limits(load_edits(edit, default_horizontal=contour)) if edit else None
    rep = w.report
    reasons = {
        "fold": f"half-way to the fold at u = {rep.u_fold:.4g}, where the {rep.fold_reason}",
        "ground": f"where the surface returns to z = 0 (u = {rep.u_ground:.4g})",
        "size": f"the size of the curve c* = sqrt(c) ({rep.u_size:.4g})",
    }
    how = (
        f"chosen automatically: {reasons.get(rep.limit, rep.limit)}"
        if rep.automatic
        else "given by --u-max"
    )
    print(f"wunderlich: u in [0, {rep.u_max:.6g}] {how}")
    for msg in rep.warnings:
        print(f"planarlines: warning: {msg}", file=sys.stderr)
    body: dict[str, Any] = {
        "curve": os.fspath(curve),
        "origin": [float(o) for o in origin],
        "a0": float(a0),
        "a1": float(a1),
        "samples": [int(m), int(n)],
        "side": int(side),
        "closed": closed,
        "u_range": list(w.u_range),
        "wunderlich": rep.as_dict(),
    }
    mesh = w.mesh
    given = np.arange(n, dtype=np.int64)  # row a = 0: the base curve (vertex a * n + b)

    def grid_vertex(ab, label):
        if not (
            isinstance(ab, list)
            and len(ab) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) for x in ab)
        ):
            raise InputError(f"{label}: 'grid' must be [a, b] (two integers)")
        a, b = ab
        if not (0 <= a < m and 0 <= b < n):
            raise InputError(f"{label}: grid [{a}, {b}] is outside the {m} x {n} samples")
        return a * n + b

    edit_res = None
    if edits is not None:
        edit_res, body["edit"] = _apply_edits(mesh, edits, given=given, grid_vertex=grid_vertex)
        mesh = edit_res.mesh
        planes, normals, offsets = edit_res.planes, edit_res.plane_normals, edit_res.plane_offsets
    else:
        # the sampled surface has equal diagonals only up to its sampling: the constraint
        # phase makes them equal, the base curve held, the contour planes horizontal (the
        # other family's planes may turn by the sampling's error)
        planes, normals, offsets = planes_from_families(mesh, w.u_planes, w.v_planes)
        keep = [] if contour is None else [contour]
        mesh, normals, offsets = _projected(mesh, planes, normals, offsets, given, body, keep)
    return _finish(out, "wunderlich", mesh, planes, normals, offsets, body, edit_res, t0, shown)


def add_wunderlich(sub) -> None:
    p = sub.add_parser(
        "wunderlich", help="PP+90° mesh sampled from a Wunderlich surface (paper Section 4.1)"
    )
    p.add_argument(
        "--curve", required=True, help='CURVE.json: {"points": [[x, y, 0], ...], "closed": false}'
    )
    p.add_argument(
        "--origin",
        required=True,
        nargs=2,
        type=float,
        metavar=("X", "Y"),
        help="origin of the conformal map: the curve must not wind around it",
    )
    p.add_argument("--a0", required=True, type=float, help="height z = a0 u² + a1 u (Eq. 6)")
    p.add_argument("--a1", required=True, type=float)
    p.add_argument(
        "--samples",
        required=True,
        nargs=2,
        type=whole_number_arg(2, MAX_SAMPLES),
        metavar=("M", "N"),
        help="M samples along the steepest-descent lines, N along the base curve",
    )
    p.add_argument(
        "--u-max", type=float, help="range u in [0, U] (default: chosen before the surface folds)"
    )
    p.add_argument(
        "--side",
        type=int,
        choices=[1, -1],
        default=1,
        help="grow to the left (+1, default) or right (-1) of the curve's direction",
    )
    p.add_argument(
        "--edit", help="EDITS.json: fixed vertices and handle targets (see the module docs)"
    )
    p.add_argument(
        "--out",
        required=True,
        help="folder for mesh.obj, polylines.json, splines.json, report.json",
    )
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")


def cmd_wunderlich(args) -> int:
    run_wunderlich(
        args.curve,
        origin=args.origin,
        a0=args.a0,
        a1=args.a1,
        samples=args.samples,
        out=args.out,
        force=args.force,
        u_max=args.u_max,
        side=args.side,
        edit=args.edit,
    )
    return 0


# ---------------------------------------------------------------------------------- propagate
def run_propagate(u_planes, v_planes, boundary, *, out, force=False, edit=None) -> dict:
    """The ``propagate`` command as a function: the results in the folder ``out`` (written
    through :func:`app.io.results.result_folder`); returns the report (see the module
    docstring)."""
    from app.io.results import result_folder

    inputs = (u_planes, v_planes, boundary, edit)
    with result_folder(out, command="propagate", force=force, inputs=inputs) as folder:
        return _propagate(u_planes, v_planes, boundary, out=folder, shown=out, edit=edit)


def _propagate(u_planes, v_planes, boundary, *, out, shown, edit=None) -> dict:
    from app.io.results import FailedRun, write_json
    from solver.pp90.edit import planes_from_families
    from solver.pp90.propagation import propagate

    t0 = time.perf_counter()
    up = load_planes(u_planes, "--u-planes")
    vp = load_planes(v_planes, "--v-planes")
    check_propagation(
        len(up),
        len(vp),
        u_name=f"--u-planes {pathlib.Path(u_planes).name}",
        v_name=f"--v-planes {pathlib.Path(v_planes).name}",
    )
    bnd, first = load_boundary(boundary)
    edits = _edits_within_limits(load_edits(edit, default_horizontal=None)) if edit else None
    bname = pathlib.Path(boundary).name
    try:
        res = propagate(up, vp, bnd, first_v=first)
    except InputError as exc:
        raise InputError(f"--boundary {bname}: {exc}") from None
    body: dict[str, Any] = {
        "u_planes": os.fspath(u_planes),
        "v_planes": os.fspath(v_planes),
        "boundary": os.fspath(boundary),
        "propagation": {
            "ok": res.ok,
            "failures": [f.as_dict() for f in res.failures],
            **{k: v for k, v in res.stats.items() if k != "projected"},
            "projected": [list(p) for p in res.stats.get("projected", [])],
        },
    }
    if res.ok:  # a failed run's warnings are in its report: its refusal is one line on stderr
        for msg in res.stats.get("warnings", []):
            print(f"planarlines: warning: {msg}", file=sys.stderr)
    else:
        # no broken mesh is handed out: the report says where the construction stopped
        f = res.failures[0]
        body.update(
            {"command": "propagate", "status": "failed", "seconds": time.perf_counter() - t0}
        )
        write_json(out / "report.json", body)
        more = (
            f" (and {len(res.failures) - 1} more, see report.json)" if len(res.failures) > 1 else ""
        )
        raise FailedRun(
            f"--boundary {bname}: the propagation broke down in row {f.u_index} (plane U_{f.u_index}): "
            f"{f.reason}{more}"
        )
    mesh = res.mesh
    nu = len(up)
    given = np.flatnonzero(mesh.grid_ij[:, 1] == 0)  # the boundary polyline in U_0

    def grid_vertex(ij, label):
        if not (
            isinstance(ij, list)
            and len(ij) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) for x in ij)
        ):
            raise InputError(f"{label}: 'grid' must be [i, j] (two integers)")
        i, j = ij
        if not (0 <= i < nu and 0 <= j < len(vp)):
            raise InputError(
                f"{label}: grid [{i}, {j}] is outside the {nu} U planes x {len(vp)} V planes"
            )
        return j * nu + i

    edit_res = None
    if edits is not None:
        edit_res, body["edit"] = _apply_edits(mesh, edits, given=given, grid_vertex=grid_vertex)
        mesh = edit_res.mesh
        planes, normals, offsets = edit_res.planes, edit_res.plane_normals, edit_res.plane_offsets
    else:
        # the propagation meets the constraints by construction, up to where a vertex had to
        # be projected onto its line: measure them, and run the constraint phase if need be
        planes, normals, offsets = planes_from_families(mesh, up, vp)
        mesh, normals, offsets = _projected(mesh, planes, normals, offsets, given, body, None)
    body["status"] = "ok"
    return _finish(out, "propagate", mesh, planes, normals, offsets, body, edit_res, t0, shown)


def add_propagate(sub) -> None:
    p = sub.add_parser(
        "propagate",
        help="PP+90° mesh by propagation from a boundary polyline (paper Section 4.2.1)",
    )
    p.add_argument("--u-planes", required=True, help="U.json: the planes U_0, U_1, ... of the rows")
    p.add_argument("--v-planes", required=True, help="V.json: the planes V_0, V_1, ... across")
    p.add_argument(
        "--boundary", required=True, help='BOUNDARY.json: {"points": [[x, y, z], ...]} on U_0 ∩ V_j'
    )
    p.add_argument(
        "--edit", help="EDITS.json: fixed vertices and handle targets (see the module docs)"
    )
    p.add_argument(
        "--out",
        required=True,
        help="folder for mesh.obj, polylines.json, splines.json, report.json",
    )
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")


def cmd_propagate(args) -> int:
    run_propagate(
        args.u_planes, args.v_planes, args.boundary, out=args.out, force=args.force, edit=args.edit
    )
    return 0
