"""Convergence of the optimiser on feasible problems, its options, and its refusals."""

import numpy as np
import pytest

from solver.core import optimize
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.metrics import equilibrium_residual, face_planarity, polyline_planarity
from solver.core.optimize import iter_solve, solve
from solver.core.problem import Problem, Weights, plane_constraints
from tests.solver.meshes import grid


def optimize_backends():
    from solver.core.linalg import available_backends

    return available_backends()


def translational(n=18, noise=0.05, seed=0):
    """z = f(x) + g(y): both families planar and all faces planar (a PP+PQ mesh), perturbed."""
    rng = np.random.default_rng(seed)
    u = np.linspace(-1, 1, n)
    x, y = np.meshgrid(10 * u, 8 * u, indexing="ij")
    z = 0.05 * x**2 - 0.04 * y**2 + 0.5 * np.sin(0.3 * x)
    p = np.stack([x, y, z], -1) + rng.normal(scale=noise, size=(n, n, 3))
    return QuadMesh.from_grid(p)


def family_deltas(res, name):
    return polyline_planarity(
        res.vertices, [pl.vertices for pl in {f.name: f for f in res.mesh.families}[name].polylines]
    )


def test_translational_surface_becomes_pp_pq_within_ten_iterations():
    m = translational()
    assert face_planarity(m.vertices, m.faces).max() > 1e-2  # the start is far from planar
    planes = plane_constraints(m, "U") + plane_constraints(m, "V")
    res = solve(
        Problem(mesh=m, weights=Weights(pp=1, pq=1, fair=0.1), planes=planes), iterations=10
    )
    # ten weighted iterations at most (the cap), then the constraint phase to the tolerance
    assert res.status == "converged", res.message
    assert res.iterations - res.phase_iterations <= 10
    assert 1 <= res.phase_iterations <= 3
    assert res.energies["pp"] < 1e-12 and res.energies["pq"] < 1e-12
    assert face_planarity(res.vertices, m.faces).max() < 1e-6
    assert family_deltas(res, "U").max() < 1e-6 and family_deltas(res, "V").max() < 1e-6
    # the energies fall overall
    assert res.history[-1]["pq"] < 1e-3 * res.history[0]["pq"]


def _height_reference(f, lo=-12, hi=12, k=90):
    x, y = np.meshgrid(np.linspace(lo, hi, k), np.linspace(lo, hi, k), indexing="ij")
    v = np.stack([x, y, f(x, y)], -1).reshape(-1, 3)
    a = (np.arange(k - 1)[:, None] * k + np.arange(k - 1)).ravel()
    return v, np.r_[np.c_[a, a + k, a + 1], np.c_[a + 1, a + k, a + k + 1]]


def test_rows_made_planar_in_vertical_planes_near_the_reference():
    def f(x, y):
        return 0.03 * x**2 + 0.02 * y**2 + 0.01 * x * y

    rng = np.random.default_rng(3)
    n = 16
    x, y = np.meshgrid(np.linspace(-10, 10, n), np.linspace(-10, 10, n), indexing="ij")
    y = y + 0.3 * np.sin(0.4 * x) + rng.normal(scale=0.1, size=x.shape)  # rows wiggle in plan
    m = QuadMesh.from_grid(np.stack([x, y, f(x, y)], -1))
    ref = _height_reference(f)
    planes = plane_constraints(m, "U", orientation="vertical")
    before = family_deltas(
        solve(
            Problem(mesh=m, weights=Weights(pp=1e-9, fair=1e-9), planes=planes),
            iterations=0,
            exact=False,
        ),
        "U",
    )
    assert before.max() > 1e-3
    res = solve(
        Problem(
            mesh=m,
            weights=Weights(pp=1, fair=0.1, prox=0.1, prox_tan=1),
            planes=planes,
            reference=ref,
        ),
        iterations=10,
    )
    assert res.energies["pp"] < 1e-3
    assert family_deltas(res, "U").max() < 1e-3
    assert np.all(res.plane_normals[:, 2] == 0.0)  # vertical planes exactly
    assert np.allclose(np.linalg.norm(res.plane_normals, axis=1), 1.0)
    # vertices lie in their planes (offsets scaled back correctly)
    for pc, n_, d in zip(res.planes, res.plane_normals, res.plane_offsets, strict=True):
        assert np.abs(res.vertices[pc.vertices] @ n_ - d).max() < 1e-2
    z_err = np.abs(res.vertices[:, 2] - f(res.vertices[:, 0], res.vertices[:, 1]))
    assert z_err.mean() < 0.02


def paraboloid_grid(n=13, a=20.0, c=5.0, h=1.0):
    """z = c − (x² + y²)/a on a square grid: PQ, and in equilibrium under a uniform plan load
    q with w = q a / 4 on every edge (second differences of z are −2h²/a)."""
    u = (np.arange(n) - (n - 1) / 2) * h
    x, y = np.meshgrid(u, u, indexing="ij")
    return QuadMesh.from_grid(np.stack([x, y, c - (x**2 + y**2) / a], -1))


def test_paraboloid_closed_form_equilibrium():
    q, a = 2.0, 20.0
    m = paraboloid_grid(a=a)
    supports = np.flatnonzero(m.boundary_vertex_mask)
    loads = q * m.vertex_areas(plan=True)
    w = np.full(m.edges.shape[0], q * a / 4)
    res = equilibrium_residual(m.vertices, m.edges, w, supports, loads)
    assert np.abs(res).max() < 1e-12


def test_paraboloid_under_plan_load_reaches_pq_and_equilibrium():
    q, a = 2.0, 20.0
    m0 = paraboloid_grid(a=a)
    rng = np.random.default_rng(5)
    supports = np.flatnonzero(m0.boundary_vertex_mask)
    v = m0.vertices.copy()
    inner = ~m0.boundary_vertex_mask
    v[inner] += rng.normal(scale=0.05, size=(inner.sum(), 3))
    m = m0.with_vertices(v)
    prob = Problem(
        mesh=m,
        weights=Weights(pq=1, static=1, fair=0.01),
        supports=supports,
        fixed=supports,
        area_load=q,
        plan_load=True,
        force_sign="compression",
    )
    res = solve(prob, iterations=10)
    assert res.energies["pq"] < 1e-3 and res.energies["static"] < 1e-3
    assert face_planarity(res.vertices, m.faces).max() < 1e-4
    r = equilibrium_residual(res.vertices, m.edges, res.forces, supports, res.loads)
    mean_load = res.loads[inner].mean()
    assert np.linalg.norm(r[inner], axis=1).max() < 1e-3 * mean_load
    assert np.all(res.forces > 0)  # compression only
    assert np.array_equal(res.vertices[supports], m.vertices[supports])


def test_tension_only_cable_net_keeps_negative_forces():
    m = grid(7, 7, height=lambda x, y: 0.02 * (x - 3) ** 2 - 0.02 * (y - 3) ** 2)
    b = np.flatnonzero(m.boundary_vertex_mask)
    res = solve(
        Problem(
            mesh=m,
            weights=Weights(static=1, fair=0.01),
            supports=b,
            fixed=b,
            loads=np.zeros(m.n_vertices),
            forces=-np.ones(m.edges.shape[0]),
            force_sign="tension",
        ),
        iterations=10,
    )
    assert np.all(res.forces < 0)
    r = equilibrium_residual(res.vertices, m.edges, res.forces, b, np.zeros(m.n_vertices))
    assert np.abs(r).max() < 1e-3 * np.abs(res.forces).mean()


def test_every_nth_polyline_and_pieces():
    m = translational(n=16, noise=0.0)
    every = plane_constraints(m, "U", every=5)
    assert [pc.index for pc in every] == [0, 5, 10, 15]
    pieces = plane_constraints(m, "V", pieces=3)
    assert len(pieces) == 3 * 16
    first = [pc for pc in pieces if pc.index == 0]
    assert first[0].vertices[-1] == first[1].vertices[0]  # pieces share their joint vertex
    explicit = plane_constraints(m, "V", split_at={2: [5]})
    assert sum(pc.index == 2 for pc in explicit) == 2


def test_fixed_ground_and_handles():
    m = grid(6, 6, height=lambda x, y: 0.2 + 0.05 * x * y, noise=0.02)
    fixed = np.array([0, 1, 2])
    ground = np.flatnonzero(m.grid_ij[:, 1] == 0)
    handle = int(np.flatnonzero((m.grid_ij == [3, 3]).all(axis=1))[0])
    target = m.vertices[handle] + [0, 0, 1.0]
    res = solve(
        Problem(
            mesh=m,
            weights=Weights(pp=1, fair=0.1, handle=1),
            planes=plane_constraints(m, "U"),
            fixed=fixed,
            ground=ground,
            handles=[handle],
            handle_targets=[target],
        ),
        iterations=10,
    )
    assert np.all(res.vertices[ground, 2] == 0.0)
    assert res.vertices[handle, 2] > m.vertices[handle, 2] + 0.5
    keep = np.setdiff1d(fixed, ground)
    assert np.array_equal(res.vertices[keep], m.vertices[keep])


def test_horizontal_and_given_normals():
    m = grid(6, 5, height=lambda x, y: 0.1 * x, noise=0.05)
    res = solve(
        Problem(
            mesh=m,
            weights=Weights(pp=1, fair=0.05),
            planes=plane_constraints(m, "V", orientation="horizontal"),
        ),
        iterations=10,
    )
    assert np.allclose(np.abs(res.plane_normals[:, 2]), 1.0)
    for pc in res.planes:
        z = res.vertices[pc.vertices, 2]
        assert z.max() - z.min() < 1e-3
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    res = solve(
        Problem(
            mesh=m, weights=Weights(pp=1, fair=0.05), planes=plane_constraints(m, "U", normals=[n])
        ),
        iterations=10,
    )
    assert np.allclose(res.plane_normals, n)


def test_progress_is_reported_and_cancel_stops_between_iterations():
    m = translational(n=10)
    prob = Problem(mesh=m, weights=Weights(pp=1, pq=1, fair=0.1), planes=plane_constraints(m, "U"))
    gen = iter_solve(prob, iterations=10)
    p1 = next(gen)
    p2 = next(gen)
    assert (p1.iteration, p2.iteration) == (1, 2)
    assert set(p1.energies) == {"pp", "pq", "fair"}
    assert p2.total <= p1.total
    p2.vertices[:] = 0.0  # a copy: does not touch the solver's state
    gen.close()
    with pytest.raises(StopIteration):
        next(gen)


def test_a_divergent_step_is_rejected_and_reported(monkeypatch):
    m = translational(n=8)

    class Broken:
        backend = "broken"

        def __init__(self, *a, **k):
            pass

        def solve(self, data, b):
            return np.full_like(b, np.nan)

        def close(self):
            pass

    monkeypatch.setattr(optimize, "SPDSolver", Broken)
    res = solve(Problem(mesh=m, weights=Weights(pq=1, fair=0.1)), iterations=5)
    assert res.status == "diverged" and "no step" in res.message
    assert res.iterations == 0
    assert np.allclose(res.vertices, m.vertices)  # the last accepted state, never the NaN step
    assert np.all(np.isfinite(res.vertices))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"colour": 1}, "unknown option 'colour'"),
        (
            {
                "weights": {
                    "pp": 0,
                    "pq": 0,
                    "orth": 0,
                    "static": 0,
                    "fair": 0,
                    "prox": 0,
                    "prox_tan": 0,
                    "handle": 0,
                }
            },
            "all weights are zero",
        ),
        ({"weights": {"planarity": 1}}, "unknown weight 'planarity'"),
        ({"weights": {"pq": -1}}, ">= 0"),
        ({"weights": {"prox": 1}}, "no reference surface"),
        ({"handles": [1]}, "handle_targets"),
        ({"fixed": [999]}, "vertex indices"),
        ({"force_sign": "both"}, "force_sign"),
        ({"loads": np.ones(3)}, "one per vertex"),
        (
            {"boundary_curves": (np.eye(3),), "boundary_corners": (np.array([0]),) * 2},
            "2 lists of boundary corners for 1 boundary curves",
        ),
        (
            {"boundary_curves": (np.eye(3),), "boundary_corners": (np.array([3]),)},
            "corners of boundary curve 0",
        ),
    ],
)
def test_bad_options_are_refused(options, message):
    with pytest.raises(InputError, match=message):
        Problem.create(grid(4, 4), **options)


def test_unknown_solver_option_is_refused():
    prob = Problem(mesh=grid(4, 4), weights=Weights(fair=1))
    with pytest.raises(InputError, match="unknown solver option"):
        solve(prob, sweeps=3)


@pytest.mark.parametrize("backend", optimize_backends())
def test_every_linear_solver_backend_gives_the_same_result(backend):
    m = translational(n=10)
    prob = Problem(mesh=m, weights=Weights(pp=1, pq=1, fair=0.1), planes=plane_constraints(m, "U"))
    ref = solve(prob, iterations=4, backend="scipy")
    res = solve(prob, iterations=4, backend=backend)
    assert res.backend == backend
    assert np.abs(res.vertices - ref.vertices).max() < 1e-8


def test_unknown_backend_is_refused():
    from solver.core.linalg import SPDSolver

    with pytest.raises(ValueError, match="unknown linear solver"):
        SPDSolver(None, backend="magic")
