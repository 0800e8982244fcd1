"""``planarlines bench``: the optimiser on synthetic problems with the sizes of paper Table 2.

Each case runs in its own process so that its peak memory (max RSS) is its own.  Reports V, F,
variables, constraints, median seconds per iteration and the linear solver; a baseline
(rebuilding JᵀJ with scipy and calling ``spsolve`` every iteration, as a straightforward
implementation would) is timed on the smaller cases for comparison.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

from app.cli.bench_common import peak_mib
from solver.core.errors import InputError

# name: (grid ni, nj, description, weights, plane options)
CASES = {
    "fig8b": (
        30,
        30,
        "Fig. 8(b): E_PP on one family, E_PQ, fairness, tangent proximity",
        {"pp": 1, "pq": 1, "fair": 0.15, "prox_tan": 0.3},
        {"every": 1},
    ),
    "fig23": (
        70,
        30,
        "Fig. 23: every fifth polyline planar, E_PQ, fairness, tangent proximity",
        {"pp": 1, "pq": 1, "fair": 0.1, "prox_tan": 0.1},
        {"every": 5},
    ),
    "fig22": (
        79,
        79,
        "Fig. 22: E_PP on one family, E_PQ, fairness, proximity",
        {"pp": 1, "pq": 1, "fair": 0.1, "prox": 0.1},
        {"every": 1},
    ),
    "fig22x4": (
        158,
        158,
        "four times Fig. 22",
        {"pp": 1, "pq": 1, "fair": 0.1, "prox": 0.1},
        {"every": 1},
    ),
}
# pipeline cases (the quality map, the whole rationalize command): (grid points per side, description)
PIPELINE_CASES = {
    "topology90k": (
        300,
        "QuadMesh.from_grid of a 300 x 300 grid (90,000 vertices): edges, boundary and the "
        "two polyline families",
    ),
    "quality20k": (
        101,
        "quality map 200 x 180 of a 20,000-triangle surface (jet fitting not included)",
    ),
    "remesh20k": (
        101,
        "conjugate field and field-aligned remesh of a 20,000-triangle surface, 39 planes",
    ),
    "exact6k": (
        101,
        "rationalize a 20,000-triangle roof into ~6,100 vertices (Fig. 22 size), --auto 90, "
        "with and without the constraint phase",
    ),
    "fabricate6k": (
        0,
        "fabricate and a 12-sun shading study of a 6,000-vertex PP+90° result (Wunderlich "
        "60 x 100)",
    ),
    "boundary": (
        0,
        "rationalize --auto 12 of eight designer-style roofs (Delaunay ellipse, L, courtyard, "
        "3 mm noisy dome, rectangle, the ellipse in mm, a 3 mm noisy dome on a rectangle, a "
        "trapezoid), cut to their boundary or, on four-sided plans whose walls follow the "
        "families, a grid from wall to wall, and P+F of vaults on their walls (ellipse, L, "
        "courtyard)",
    ),
    "table3": (
        0,
        "the rest of Table 3: P+90° of the designer-style roofs (--auto 12) and of the L-plan at "
        "~2,000 vertices; PP+F and P+PQ+F of the vaults on their walls (--auto 12) and at "
        "larger sizes",
    ),
    "singular": (
        0,
        "P+PQ around a singular vertex, --auto 12 and 16: the lilium example, a monkey saddle "
        "and a gaussian hill; around two: the twin saddles (found, --auto 16) and the twin "
        "hills (given) (targets: delta_f, delta_P 1e-3, mean distance 0.5 %, area within "
        "5 %, > 100 quads, < 60 s)",
    ),
    "formfind201": (
        201,
        "formfind --kind vault --grid 201 201 (the grid, loads and one force density solve) "
        "against compas_fd's fd_numpy on the same network, medians of 3",
    ),
    "pq100k": (
        317,
        "a 100,000-quad P+PQ problem end to end: topology of a 316 x 316 grid, jet fitting, "
        "conjugate field and remesh of a 200,000-triangle roof with 365 planes, 10 optimiser "
        "iterations; time and peak memory per stage",
    ),
    "rationalize100k": (
        225,
        "the whole rationalize command on a 100,000-triangle surface, --auto 40",
    ),
    "rationalize1m": (
        708,
        "the whole rationalize command on a 1,000,000-triangle surface, --auto 40",
    ),
}
# the window's case (app.gui.bench, run as its own program): needs a display
GUI_CASES = {"gui6k": "event-loop latency while the window remeshes and solves ~6,000 V"}
ALL_CASES = list(CASES) + list(PIPELINE_CASES) + list(GUI_CASES)


def _surface(x, y):
    return 2.0 * np.sin(0.15 * x) * np.cos(0.12 * y) + 0.01 * x * y


def build_problem(name: str):
    from solver.core.mesh import QuadMesh
    from solver.core.problem import Problem, Weights, plane_constraints

    ni, nj, _, weights, popt = CASES[name]
    rng = np.random.default_rng(0)
    x, y = np.meshgrid(np.arange(ni, dtype=float), np.arange(nj, dtype=float), indexing="ij")
    p = np.stack([x, y, _surface(x, y)], -1)
    p += rng.normal(scale=0.03, size=p.shape)
    mesh = QuadMesh.from_grid(p)
    k = int(1.5 * max(ni, nj))
    rx, ry = np.meshgrid(np.linspace(-1, ni, k), np.linspace(-1, nj, k), indexing="ij")
    rv = np.stack([rx, ry, _surface(rx, ry)], -1).reshape(-1, 3)
    a = (np.arange(k - 1)[:, None] * k + np.arange(k - 1)).ravel()
    rf = np.r_[np.c_[a, a + k, a + 1], np.c_[a + 1, a + k, a + k + 1]]
    planes = plane_constraints(mesh, "U", every=popt["every"], orientation="vertical")
    return Problem(mesh=mesh, weights=Weights(**weights), planes=planes, reference=(rv, rf))


def _roof_surface(n: int):
    """A 40 m x 30 m roof z = f(x, y) with positive and negative curvature, 2 (n-1)^2 triangles."""
    from solver.core.surface import TriangleSurface

    x, y = np.meshgrid(np.linspace(-20, 20, n), np.linspace(-15, 15, n), indexing="ij")
    z = 6.0 - 0.012 * x**2 - 0.008 * y**2 + 0.6 * np.sin(0.25 * x)
    v = np.stack([x, y, z], -1).reshape(-1, 3)
    a = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)).ravel()
    f = np.r_[np.c_[a, a + n, a + 1], np.c_[a + 1, a + n, a + n + 1]]
    return TriangleSurface(v, f, name=f"roof{f.shape[0]}")


def run_pipeline_case(name: str) -> dict:
    import tempfile

    n, desc = PIPELINE_CASES[name]
    if name == "fabricate6k":
        return _fabricate_case(desc)
    if name == "boundary":
        return _boundary_case(desc)
    if name == "table3":
        from app.cli.bench_table3 import table3_case

        return table3_case(desc)
    if name == "singular":
        from app.cli.bench_singular import singular_case

        return singular_case(desc)
    if name == "topology90k":
        return _topology_case(n, desc)
    if name == "formfind201":
        return _formfind_case(n, desc)
    if name == "pq100k":
        return _pq100k_case(n, desc)
    surf = _roof_surface(n)
    out = {"name": name, "description": desc, "triangles": surf.n_faces}
    if name == "quality20k":
        from solver.pq.curvature import jet_fit_curvature
        from solver.pq.quality import quality_map

        curv = jet_fit_curvature(surf)
        quality_map(surf, curv)  # warm-up
        ts = []
        for _ in range(5):
            t = time.perf_counter()
            quality_map(surf, curv, n_d=200, n_theta=180)
            ts.append(time.perf_counter() - t)
        out["seconds"] = float(np.median(ts))
    elif name == "remesh20k":
        from solver.core.planes import PlaneFamily
        from solver.pq.curvature import jet_fit_curvature
        from solver.pq.field import conjugate_field, plane_parameter
        from solver.pq.remesh import remesh

        curv = jet_fit_curvature(surf)
        lo, hi = np.percentile(surf.vertices[:, 0], [2, 98])
        planes = PlaneFamily.parallel([1.0, 0.0, 0.0], np.linspace(lo, hi, 39))
        h = float((hi - lo) / 38)
        ts = []
        for _ in range(3):
            t = time.perf_counter()
            phi = plane_parameter(surf, planes.normals, planes.offsets)
            field = conjugate_field(surf, curv, phi)
            result = remesh(surf, field, phi, planes=planes, edge_length=h)
            ts.append(time.perf_counter() - t)
        out["seconds"] = float(np.median(ts))
        out["V"] = int(result.mesh.n_vertices)
        out["delta_f_max"] = float(result.stats.planarity_max)
    elif name == "exact6k":
        out.update(_exact_case(surf))
    else:
        from app.cli.rationalize import run_rationalize
        from app.io.surfaces import save_surface

        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "roof.obj")
            save_surface(path, surf)
            t = time.perf_counter()
            rep = run_rationalize(path, out=os.path.join(tmp, "out"), auto=40, quiet=True)
            out["seconds"] = time.perf_counter() - t
        out["stages"] = rep["seconds"]
        out["V"] = rep["V"]
        out["delta_f_max"] = rep["delta_f_max"]
    out["peak_rss_mib"] = peak_mib()
    return out


def _topology_case(n: int, desc: str, repeats: int = 3) -> dict:
    """The median time of building a grid mesh's topology and families (target 0.2 s)."""
    from solver.core.mesh import QuadMesh

    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    points = np.stack([x, y, _surface(x, y)], -1)
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        mesh = QuadMesh.from_grid(points)
        ts.append(time.perf_counter() - t)
    return {
        "name": "topology90k",
        "description": desc,
        "V": mesh.n_vertices,
        "seconds": float(np.median(ts)),
        "polylines": len(mesh.families[0].polylines) + len(mesh.families[1].polylines),
        "peak_rss_mib": peak_mib(),
    }


def _formfind_case(n: int, desc: str, repeats: int = 3) -> dict:
    """Our vault on a rectangle against compas_fd's ``fd_numpy`` on the same network and loads
    (target: within 1.2 × of it); compas_fd is a benchmark-only extra, its row says so when it
    is missing."""
    from solver.funicular.formfind import vault_on_rectangle

    ours = []
    for _ in range(repeats):
        t = time.perf_counter()
        model = vault_on_rectangle(n, n, 20.0, 20.0)
        ours.append(time.perf_counter() - t)
    out: dict = {
        "name": "formfind201",
        "description": desc,
        "V": int(model.mesh.n_vertices),
        "seconds": float(np.median(ours)),
    }
    try:
        from compas_fd.solvers import fd_numpy
    except ImportError:
        out["compas_fd"] = None
    else:
        m = model.mesh
        flat = m.vertices.copy()
        flat[:, 2] = 0.0
        loads = np.zeros((m.n_vertices, 3))
        loads[:, 2] = -model.loads
        args = dict(
            vertices=flat.tolist(),
            fixed=model.supports.tolist(),
            edges=m.edges.tolist(),
            forcedensities=model.w.tolist(),
            loads=loads.tolist(),
        )
        theirs = []
        for _ in range(repeats):
            t = time.perf_counter()
            res = fd_numpy(**args)
            theirs.append(time.perf_counter() - t)
        xyz = np.asarray(res.vertices if hasattr(res, "vertices") else res[0], float)
        xyz[:, 2] *= -1.0  # positive force densities under a downward load hang: the mirror
        out["compas_fd"] = float(np.median(theirs))
        out["ratio"] = out["seconds"] / out["compas_fd"]
        out["max_difference"] = float(np.abs(xyz - m.vertices).max())
    out["peak_rss_mib"] = peak_mib()
    return out


def _pq100k_case(
    n: int, desc: str, iterations: int = 10, *, grid_side: int = 316, count: int = 365
) -> dict:
    """Each stage's time and the process's peak memory after it (cumulative)."""
    from solver.core.mesh import QuadMesh
    from solver.core.optimize import iter_solve
    from solver.core.planes import PlaneFamily
    from solver.core.problem import Problem, Weights
    from solver.core.stages import drain
    from solver.pq.curvature import jet_fit_curvature
    from solver.pq.field import conjugate_field, plane_parameter
    from solver.pq.pipeline import plane_constraints_of
    from solver.pq.remesh import remesh

    stages: dict[str, dict] = {}

    def mark(key: str, t0: float, **extra) -> None:
        stages[key] = {"seconds": time.perf_counter() - t0, "peak_mib": peak_mib(), **extra}

    x, y = np.meshgrid(np.arange(float(grid_side)), np.arange(float(grid_side)), indexing="ij")
    t = time.perf_counter()
    grid = QuadMesh.from_grid(np.stack([x, y, _surface(x, y)], -1))
    mark("topology", t, V=int(grid.n_vertices))
    del grid
    surf = _roof_surface(n)
    t = time.perf_counter()
    curv = jet_fit_curvature(surf)
    mark("curvature", t, triangles=int(surf.n_faces))
    lo, hi = np.percentile(surf.vertices[:, 0], [0.5, 99.5])
    planes = PlaneFamily.parallel([1.0, 0.0, 0.0], np.linspace(lo, hi, count))
    h = float((hi - lo) / (count - 1))
    t = time.perf_counter()
    phi = plane_parameter(surf, planes.normals, planes.offsets)
    field = conjugate_field(surf, curv, phi)
    rem = remesh(surf, field, phi, planes=planes, edge_length=h)
    mesh = rem.mesh
    mark("remesh", t, V=int(mesh.n_vertices), F=int(mesh.n_faces))
    cons = plane_constraints_of(mesh, "vertical", family=planes, plane_index=rem.plane_index)
    prob = Problem(
        mesh=mesh,
        weights=Weights(pp=1, pq=1, fair=0.1, prox=0.1),
        planes=cons,
        reference=(surf.vertices, surf.faces),
    )
    times: list[float] = []
    t = time.perf_counter()
    res = drain(
        iter_solve(prob, iterations=iterations, decrease=0.0, exact=False),
        lambda p: times.append(p.seconds),
    )
    total = time.perf_counter() - t
    mark(
        "optimize",
        t,
        iterations=len(times),
        first_iteration=times[0] if times else None,
        sec_per_iter=float(np.median(times)) if times else None,
        mean_sec_per_iter=float(np.mean(times)) if times else None,
        setup=total - float(np.sum(times)),
        vars=int(res.n_variables),
        backend=res.backend,
    )
    return {
        "name": "pq100k",
        "description": desc,
        "V": int(mesh.n_vertices),
        "F": int(mesh.n_faces),
        "stages": stages,
        "peak_rss_mib": peak_mib(),
    }


def _boundary_case(desc: str) -> dict:
    """The boundary-true figures of the designer-style roofs (targets: area within 2 %,
    boundary deviation and polyline ends within 0.5 % of the diagonal) and of vaults on their
    walls (equilibrium within 1e-3 of the mean load)."""
    from resources.designs import (
        delaunay_design,
        designs,
        dome_height,
        funicular_designs,
        rectangle,
    )
    from solver.funicular.pipeline import FunicularOptions, pf_remesh
    from solver.pq.pipeline import PlaneSpec, RationalizeOptions, rationalize

    def row(name: str, surface, seconds: float, rep: dict, **figures) -> dict:
        b = rep["boundary"]
        dev = b.get("boundary_deviation_over_diagonal")
        return {
            "design": name,
            "triangles": surface.n_faces,
            "seconds": seconds,
            "trimmed": bool(b["trimmed"]),
            # a four-sided plan's grid from wall to wall, or cut to the outline
            "grid": "wall to wall"
            if "conforming" in b
            else ("cut" if b["trimmed"] else "whole quads"),
            "area_ratio": b.get("area_ratio", rep.get("area_covered", float("nan"))),
            "boundary_deviation": max(dev["design_to_mesh"], dev["mesh_to_design"])
            if dev
            else float("nan"),
            "polyline_ends": b.get("polyline_end_distance_max_over_diagonal", float("nan")),
            "status": rep["status"],
            **figures,
        }

    rows = []
    roofs = dict(designs())
    # four-sided plans: a dome (walls turned to: the map's best planes are ~10° off them) and
    # a trapezoid (its slanted walls do not follow the families: cut after all)
    roofs["rect_dome"] = delaunay_design(
        rectangle(-10, 10, -7, 7), height=dome_height, noise=0.003, name="rect_dome"
    )
    roofs["trapezoid"] = delaunay_design(
        np.array([[-12, -9], [12, -9], [8, 9], [-8, 9]], float), name="trapezoid"
    )
    for key, surface in roofs.items():
        t = time.perf_counter()
        rep = rationalize(surface, RationalizeOptions(planes=PlaneSpec(auto=12))).report
        delta_f = max(rep["delta_f_max"], rep["delta_f_polygons_max"])
        rows.append(row(key, surface, time.perf_counter() - t, rep, delta_f_max=delta_f))
    for key, (surface, w, walls, loads) in funicular_designs().items():
        t = time.perf_counter()
        opts = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12))
        rep = pf_remesh(surface, w, walls, loads=loads, options=opts).report
        eq = rep["equilibrium_max_over_mean_load"]
        rows.append(row(f"P+F {key}", surface, time.perf_counter() - t, rep, equilibrium=eq))
    return {
        "name": "boundary",
        "description": desc,
        "designs": rows,
        "peak_rss_mib": peak_mib(),
    }


def _fabricate_case(desc: str, repeats: int = 3) -> dict:
    """``fabricate`` and ``shading`` (12 suns) on a Wunderlich result of 6,000 vertices,
    medians of ``repeats`` runs each."""
    import tempfile

    from app.cli.fabricate import run_fabricate
    from app.cli.pp90 import run_wunderlich
    from app.cli.shading import run_shading

    arch = [[-20.0, 0.0, 0.0], [-10.0, 8.0, 0.0], [0.0, 10.0, 0.0], [10.0, 7.0, 0.0], [20, 0, 0]]
    with tempfile.TemporaryDirectory() as tmp:
        curve = os.path.join(tmp, "curve.json")
        with open(curve, "w", encoding="utf-8") as fh:
            json.dump({"points": arch}, fh)
        result = os.path.join(tmp, "result")
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            rep = run_wunderlich(
                curve, origin=(0.0, -12.0), a0=-0.15, a1=1.0, samples=(60, 100), out=result
            )
            fab, shade = [], []
            for k in range(repeats):
                t = time.perf_counter()
                frep = run_fabricate(result, out=os.path.join(tmp, f"fab{k}"), beam_height=0.5)
                fab.append(time.perf_counter() - t)
                t = time.perf_counter()
                srep = run_shading(
                    result,
                    out=os.path.join(tmp, f"shade{k}"),
                    latitude=48.0,
                    day=172,
                    times=np.linspace(6.5, 17.5, 12),
                    beam_height=0.5,
                    quiet=True,
                )
                shade.append(time.perf_counter() - t)
    return {
        "name": "fabricate6k",
        "description": desc,
        "V": int(rep["V"]),
        "fabricate_seconds": float(np.median(fab)),
        "shading_seconds": float(np.median(shade)),
        "beams": frep["counts"]["beams"],
        "nodes": frep["counts"]["nodes"],
        "light_fraction": [float(x) for x in srep["light_fraction"]],
        "peak_rss_mib": peak_mib(),
    }


def _exact_case(surf, repeats: int = 3) -> dict:
    """The whole P+PQ pipeline with the constraint phase and without (penalty only), medians
    of ``repeats`` runs each, alternating; the phase's share is their ratio."""
    from solver.pq.pipeline import PlaneSpec, RationalizeOptions, rationalize

    runs: dict[bool, list] = {False: [], True: []}
    for _ in range(repeats):
        for exact in (False, True):
            opts = RationalizeOptions(planes=PlaneSpec(auto=90), edge_length=0.45, exact=exact)
            t = time.perf_counter()
            res = rationalize(surf, opts)
            runs[exact].append((time.perf_counter() - t, res))
    out: dict = {}
    for exact, key in ((False, "penalty"), (True, "exact")):
        ts = [t for t, _ in runs[exact]]
        res = runs[exact][-1][1]
        opt = res.optimized
        out[key] = {
            "seconds": float(np.median(ts)),
            "optimize_seconds": float(
                np.median([r.report["seconds"]["optimize"] for _, r in runs[exact]])
            ),
            "weighted_iterations": int(opt.iterations - opt.phase_iterations),
            "constraint_iterations": int(opt.phase_iterations),
            "status": opt.status,
            "delta_f_max": float(res.report["delta_f_max"]),
            "delta_P_max": float(res.report["delta_P_constrained_max"]),
        }
    out["V"] = int(runs[True][-1][1].report["V"])
    out["seconds"] = out["exact"]["seconds"]
    out["overhead"] = out["exact"]["seconds"] / out["penalty"]["seconds"] - 1.0
    return out


def _converge(prob) -> dict:
    """The problem solved to convergence with the defaults: iterations per phase, status."""
    from solver.core.optimize import solve

    t = time.perf_counter()
    res = solve(prob)
    return {
        "weighted_iterations": int(res.iterations - res.phase_iterations),
        "constraint_iterations": int(res.phase_iterations),
        "status": res.status,
        "worst": None if res.worst is None else float(res.worst["max"]),
        "seconds": time.perf_counter() - t,
    }


def run_case(name: str, iterations: int = 5, baseline: bool = False) -> dict:
    from solver.core.optimize import iter_solve
    from solver.core.stages import drain

    prob = build_problem(name)
    t0 = time.perf_counter()
    # a fixed number of weighted iterations: the time per iteration, not to convergence
    gen = iter_solve(prob, iterations=iterations, decrease=0.0, exact=False)
    times: list[float] = []
    res = drain(gen, lambda p: times.append(p.seconds))
    total = time.perf_counter() - t0
    out = {
        "name": name,
        "description": CASES[name][2],
        "V": prob.mesh.n_vertices,
        "F": prob.mesh.n_faces,
        "vars": res.n_variables,
        "constraints": res.n_constraints,
        "iterations": len(times),
        "sec_per_iter": float(np.median(times)) if times else None,
        "setup_sec": total - float(np.sum(times)),
        "backend": res.backend,
    }
    out["converge"] = _converge(prob)
    if baseline:
        out["baseline_sec_per_iter"] = _baseline(prob)
        if out["sec_per_iter"]:
            out["speedup_vs_baseline"] = out["baseline_sec_per_iter"] / out["sec_per_iter"]
    out["peak_rss_mib"] = peak_mib()
    return out


def _baseline(prob, repeats: int = 1) -> float:
    """One Gauss–Newton iteration the straightforward way: J as a scipy matrix, JᵀJ rebuilt,
    ``scipy.sparse.linalg.spsolve``."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from solver.core.optimize import Assembly

    asm = Assembly(prob)
    x = asm.x0.copy()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        asm.update(x)
        r, _, jv = asm.evaluate(x)
        j = asm.normal.jacobian(jv)
        a = (j.T @ j + 1e-6 * sp.identity(j.shape[1])).tocsc()
        spla.spsolve(a, -(j.T @ r))
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def _child(name: str, iterations: int, baseline: bool) -> dict:
    """Run one case in a fresh interpreter (its peak memory is its own); its JSON row."""
    if name in GUI_CASES:  # the window's case runs in its own program, which loads Qt
        cmd = [sys.executable, "-m", "app.gui.bench"]
    else:
        call = (
            f"run_pipeline_case({name!r})"
            if name in PIPELINE_CASES
            else f"run_case({name!r}, {iterations}, {baseline})"
        )
        cmd = [
            sys.executable,
            "-c",
            f"import json; from app.cli.bench import run_case, run_pipeline_case; print(json.dumps({call}))",
        ]
    out = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        return {
            "name": name,
            "error": out.stderr.strip().splitlines()[-1] if out.stderr else "failed",
        }
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(*, as_json: bool = False, cases=None, iterations: int = 5) -> int:
    names = list(cases or ALL_CASES)
    results = []
    t0 = time.perf_counter()
    for name in names:
        results.append(_child(name, iterations, baseline=name in ("fig8b", "fig22")))
        if not as_json:
            _print_row(results[-1])
    report = {"machine": _machine(), "cases": results}
    big = {r["name"]: r for r in results if "sec_per_iter" in r}
    if "fig22" in big and "fig22x4" in big:
        r1, r2 = big["fig22"], big["fig22x4"]
        report["scaling_exponent"] = float(
            np.log(r2["sec_per_iter"] / r1["sec_per_iter"]) / np.log(r2["V"] / r1["V"])
        )
    report["seconds"] = time.perf_counter() - t0
    if as_json:
        print(json.dumps(report, indent=2))
    else:
        if "scaling_exponent" in report:
            print(
                f"time per iteration grows as V^{report['scaling_exponent']:.2f} from fig22 to fig22x4"
            )
        print(f"machine: {report['machine']}; whole benchmark {report['seconds']:.1f} s")
    return 0


def _print_row(r: dict) -> None:
    if "error" in r:
        print(f"{r['name']:>8}: failed: {r['error']}")
        return
    if "worst_ms" in r:
        runs = ", ".join(f"{x['worst_ms']:.0f}/{x['p99_ms']:.0f}" for x in r["runs"])
        print(
            f"{r['name']:>8}: V={r['V']:6d} event-loop latency worst {r['worst_ms']:.0f} ms, "
            f"99th percentile {r['p99_ms']:.0f} ms (medians of {len(r['runs'])} runs: {runs}; "
            f"target < 50 ms; {r['renderer'] or 'OpenGL unknown'}"
            f"{', economy rendering' if r['economy'] else ''})"
        )
        return
    if "designs" in r:
        print(f"{r['name']:>8}: {r['description']}  peak {r['peak_rss_mib']:.0f} MiB")
        for d in r["designs"]:
            print(
                f"          {d['design']:>11}: {d['triangles']} triangles, {d['seconds']:.1f} s, "
                f"area {100 * d['area_ratio']:.2f} %, boundary {100 * d['boundary_deviation']:.3f} % "
                f"and polyline ends {100 * d['polyline_ends']:.3f} % of the diagonal (targets "
                f"98-102 %, 0.5 %), "
                + (
                    f"equilibrium {d['equilibrium']:.1e} of the mean load (target 1e-3)"
                    if "equilibrium" in d
                    else f"delta_f {d['delta_f_max']:.1e}"
                )
                + f", {d['status']}"
                + (f", {d['grid']}" if "grid" in d else "")
            )
        return
    if r.get("name") == "singular":
        from app.cli.bench_singular import print_singular

        print_singular(r)
        return
    if r.get("name") == "table3":
        from app.cli.bench_table3 import print_table3

        print_table3(r)
        return
    if "fabricate_seconds" in r:
        print(
            f"{r['name']:>8}: V={r['V']}: fabricate {r['fabricate_seconds']:.2f} s ({r['beams']} "
            f"beams, {r['nodes']} nodes; target < 10 s), shading with 12 suns "
            f"{r['shading_seconds']:.2f} s (target < 20 s)  (medians)  peak "
            f"{r['peak_rss_mib']:.0f} MiB"
        )
        return
    if "overhead" in r:
        a, b = r["penalty"], r["exact"]
        print(
            f"{r['name']:>8}: V={r['V']}: {a['seconds']:.2f} s penalty only ({a['weighted_iterations']} "
            f"iterations, delta_f {a['delta_f_max']:.1e}), {b['seconds']:.2f} s with the constraint "
            f"phase ({b['weighted_iterations']} + {b['constraint_iterations']} iterations, delta_f "
            f"{b['delta_f_max']:.1e}, {b['status']}): {100 * r['overhead']:+.0f} %  "
            f"(medians; target <= +30 %)"
        )
        return
    if r.get("name") == "formfind201":
        peer = (
            f"compas_fd fd_numpy {r['compas_fd']:.3f} s: {r['ratio']:.2f}x its time (target "
            f"<= 1.2x), same vertices within {r['max_difference']:.1e} m"
            if r.get("compas_fd") is not None
            else "compas_fd is not installed (pip install compas_fd) to compare against"
        )
        print(f"{r['name']:>8}: V={r['V']}: {r['seconds']:.3f} s (median), {peer}")
        return
    if r.get("name") == "pq100k":
        parts = []
        for key, st in r["stages"].items():
            part = f"{key} {st['seconds']:.1f} s"
            if key == "optimize":
                part += (
                    f" ({st['iterations']} iterations: {st['sec_per_iter']:.2f} s median, "
                    f"{st['mean_sec_per_iter']:.2f} s mean per iteration, target <= 4 s; "
                    f"{st['vars']} unknowns, {st['backend']})"
                )
            parts.append(f"{part}, peak {st['peak_mib'] / 1024:.2f} GiB")
        print(f"{r['name']:>8}: V={r['V']} F={r['F']}: " + "; ".join(parts) + " (target <= 6 GiB)")
        return
    if "polylines" in r:
        print(
            f"{r['name']:>8}: V={r['V']}: {r['seconds']:.3f} s (median; target <= 0.2 s), "
            f"{r['polylines']} polylines  peak {r['peak_rss_mib']:.0f} MiB  ({r['description']})"
        )
        return
    if "triangles" in r:
        extra = f", V={r['V']}, delta_f max {r['delta_f_max']:.1e}" if "V" in r else ""
        print(
            f"{r['name']:>8}: {r['triangles']} triangles: {r['seconds']:.2f} s{extra}  peak {r['peak_rss_mib']:.0f} MiB"
            f"  ({r['description']})"
        )
        return
    extra = ""
    if "baseline_sec_per_iter" in r:
        extra = f"  baseline {r['baseline_sec_per_iter']:.3f} s ({r['speedup_vs_baseline']:.0f}x)"
    c = r.get("converge")
    if c:
        extra += (
            f"  converges in {c['weighted_iterations']} + {c['constraint_iterations']} "
            f"iterations ({c['status']}, {c['seconds']:.1f} s)"
        )
    print(
        f"{r['name']:>8}: V={r['V']:6d} F={r['F']:6d} vars={r['vars']:6d} cons={r['constraints']:6d}  "
        f"{r['sec_per_iter']:.4f} s/iter (median of {r['iterations']}, {r['backend']})  "
        f"peak {r['peak_rss_mib']:.0f} MiB{extra}"
    )


def _machine() -> str:
    return f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} {platform.python_version()}"


def add_bench(sub) -> None:
    p = sub.add_parser(
        "bench", help="benchmark the optimiser on problems of the paper's Table 2 sizes"
    )
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--case", action="append", help="run only this case (repeatable)")
    p.add_argument("--iterations", type=int, default=5)


def cmd_bench(args) -> int:
    unknown = set(args.case or []) - set(ALL_CASES)
    if unknown:
        raise InputError(
            f"unknown benchmark case {sorted(unknown)[0]!r}; known: {', '.join(ALL_CASES)}"
        )
    return run(as_json=args.json, cases=args.case, iterations=args.iterations)
