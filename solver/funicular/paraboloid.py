"""Self-Airy paraboloids: PP+PQ+F meshes (paper Fig. 12).

A paraboloid z = c − (x² + y²)/a under a load uniform over the plan is its own Airy surface up
to scale, φ = −(q a² / 8) z + affine, so a grid of two families of vertical planes in
orthogonal plan directions is a PP+PQ+F mesh; :func:`pp_pq_f_paraboloid` builds a perturbed
such grid and optimises it back.
"""

from __future__ import annotations

import numpy as np

from solver.core.errors import InputError, SolverError
from solver.core.mesh import QuadMesh
from solver.core.optimize import solve
from solver.core.problem import PlaneConstraint, Problem, Weights
from solver.funicular.report import FunicularResult, funicular_report

__all__ = [
    "paraboloid_grid",
    "pp_pq_f_paraboloid",
]


# ---------------------------------------------------------------------------------- Fig. 12
def paraboloid_grid(
    nx: int,
    ny: int,
    lx: float,
    ly: float,
    *,
    a: float,
    c: float = 0.0,
    angle: float = 0.0,
    perturb: float = 0.0,
    seed: int = 0,
) -> QuadMesh:
    """A grid on the paraboloid z = c − (x² + y²)/a over a rectangle rotated by ``angle``.

    The grid lines run in the plan directions ``angle`` and ``angle + 90°`` (conjugate on the
    paraboloid, whose second form is a multiple of the plan metric), so the unperturbed grid is
    a translational net: planar faces, both families in vertical planes.  ``perturb`` moves the
    interior vertices in plan by a uniform random offset of up to that fraction of the spacing
    and lifts them back onto the paraboloid (a non-planar, unbalanced start).
    """
    if int(nx) < 2 or int(ny) < 2:
        raise InputError(f"the paraboloid grid needs at least 2 x 2 quads, got {nx} x {ny}")
    if not (np.isfinite(a) and a != 0):
        raise InputError(f"the paraboloid parameter a must be finite and non-zero, got {a}")
    u = np.linspace(-0.5 * lx, 0.5 * lx, int(nx) + 1)
    w = np.linspace(-0.5 * ly, 0.5 * ly, int(ny) + 1)
    U, W = np.meshgrid(u, w, indexing="ij")
    ca, sa = np.cos(angle), np.sin(angle)
    X = ca * U - sa * W
    Y = sa * U + ca * W
    if perturb:
        rng = np.random.default_rng(seed)
        h = min(lx / nx, ly / ny)
        d = rng.uniform(-perturb * h, perturb * h, size=(*X.shape, 2))
        d[[0, -1], :] = 0.0
        d[:, [0, -1]] = 0.0
        X = X + d[..., 0]
        Y = Y + d[..., 1]
    Z = c - (X**2 + Y**2) / a
    return QuadMesh.from_grid(np.stack([X, Y, Z], axis=2))


def _paraboloid_reference(lx: float, ly: float, a: float, c: float, angle: float, n: int = 48):
    u = np.linspace(-0.6 * lx, 0.6 * lx, n + 1)
    w = np.linspace(-0.6 * ly, 0.6 * ly, n + 1)
    U, W = np.meshgrid(u, w, indexing="ij")
    X = np.cos(angle) * U - np.sin(angle) * W
    Y = np.sin(angle) * U + np.cos(angle) * W
    ref = QuadMesh.from_grid(np.stack([X, Y, c - (X**2 + Y**2) / a], axis=2))
    return ref.vertices, ref.triangulated()


def pp_pq_f_paraboloid(
    nx: int = 10,
    ny: int = 8,
    lx: float = 10.0,
    ly: float = 8.0,
    *,
    a: float = 12.0,
    c: float = 3.0,
    area_load: float = 1.0,
    angle: float = 0.0,
    perturb: float = 0.2,
    seed: int = 0,
    iterations: int = 20,
    weights: Weights | None = None,
) -> FunicularResult:
    """PP+PQ+F mesh on the self-Airy paraboloid (Fig. 12), optimised from a perturbed grid.

    Both families are constrained to vertical planes (E_PP), faces to be planar (E_PQ), the
    mesh to be in equilibrium under ``area_load`` over the top view (E_static), close to the
    exact paraboloid; the boundary is supported and fixed.  Forces start from least squares.
    The exact solution family is known: any grid of lines in two orthogonal plan directions on
    the paraboloid balances the plan load with φ = −(q a² / 8) z + affine as Airy surface.

    Measured (20 iterations): from ``perturb`` = 0.25 of the spacing the 10 × 8 and 14 × 11 grids
    reach equilibrium 3e-5, δ_P 5e-6, δ_f 3e-4; the 20 × 16 grid does from 0.1 but stalls at
    1.4e-2 from 0.25 (a local minimum of the Gauss–Newton iteration, also with 40 iterations).
    """
    mesh = paraboloid_grid(nx, ny, lx, ly, a=a, c=c, angle=angle, perturb=perturb, seed=seed)
    supports = np.flatnonzero(mesh.boundary_vertex_mask)
    ref = _paraboloid_reference(lx, ly, a, c, angle)
    planes = tuple(_vertical_planes(mesh, "U")) + tuple(_vertical_planes(mesh, "V"))
    wts = (
        weights
        if weights is not None
        else Weights(pp=1.0, pq=1.0, static=1.0, fair=0.02, prox=0.1, prox_tan=0.2)
    )
    problem = Problem(
        mesh=mesh,
        weights=wts,
        planes=planes,
        reference=ref,
        fixed=supports,
        supports=supports,
        area_load=float(area_load),
        plan_load=True,
        force_sign="compression" if area_load * a > 0 else "tension",
    )
    result = solve(problem, iterations=iterations)
    if result.status == "diverged" or result.forces is None:
        raise SolverError(f"the PP+PQ+F optimisation failed: {result.message}")
    out = result.mesh
    loads = area_load * out.vertex_areas(plan=True)
    report = funicular_report(
        out, result.forces, supports, loads, result.planes, reference=ref, pq=True
    )
    report.update(
        {
            "iterations": result.iterations,
            "status": result.status,
            "energies": result.energies,
            "force_sign": problem.force_sign,
        }
    )
    return FunicularResult(
        mesh=out,
        forces=result.forces,
        loads=loads,
        supports=supports,
        planes=result.planes,
        plane_normals=result.plane_normals,
        plane_offsets=result.plane_offsets,
        optimized=result,
        report=report,
    )


def _vertical_planes(mesh: QuadMesh, family: str):
    fam = {f.name: f for f in mesh.families}[family]
    for pl in fam.polylines:
        if len(pl.vertices) >= 3:
            yield PlaneConstraint(
                vertices=pl.vertices, orientation="vertical", family=family, index=pl.index
            )
