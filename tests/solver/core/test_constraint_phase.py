"""The optimiser's constraint phase: hard constraints to the tolerance, stopping on convergence,
honest "stalled" results with the worst constraint and where it is (issue: exact constraints).

Every measure is recomputed here independently of the solver: δ_f and δ_P by
:mod:`solver.core.metrics`, equilibrium by an explicit sum over the edges, equal diagonals by
the diagonals' lengths.
"""

import numpy as np
import pytest

from solver.core.metrics import face_planarity, polyline_planarity
from solver.core.optimize import iter_solve, solve
from solver.core.problem import Problem, Weights, plane_constraints
from tests.solver.core.test_optimize import paraboloid_grid, translational
from tests.solver.meshes import grid

TOL = 1e-6


def _equilibrium(v, edges, w, supports, loads):
    """|Σ_j w_ij (v_i − v_j) − (0, 0, p_i)| at the free vertices over their mean load."""
    f = w[:, None] * (v[edges[:, 0]] - v[edges[:, 1]])
    acc = np.zeros_like(v)
    np.add.at(acc, edges[:, 0], f)
    np.add.at(acc, edges[:, 1], -f)
    acc[:, 2] -= loads
    free = np.setdiff1d(np.arange(v.shape[0]), supports)
    return np.linalg.norm(acc[free], axis=1) / np.abs(loads[free]).mean()


def _diagonal_difference(v, faces):
    a = np.linalg.norm(v[faces[:, 2]] - v[faces[:, 0]], axis=1)
    b = np.linalg.norm(v[faces[:, 3]] - v[faces[:, 1]], axis=1)
    return np.abs(a - b) / (0.5 * (a + b))


def _translational_reference(k=80):
    """The smooth surface the perturbed translational mesh samples (z = f(x) + g(y))."""
    x, y = np.meshgrid(np.linspace(-11, 11, k), np.linspace(-9, 9, k), indexing="ij")
    z = 0.05 * x**2 - 0.04 * y**2 + 0.5 * np.sin(0.3 * x)
    a = (np.arange(k - 1)[:, None] * k + np.arange(k - 1)).ravel()
    faces = np.r_[np.c_[a, a + k, a + 1], np.c_[a + 1, a + k, a + k + 1]]
    return np.stack([x, y, z], -1).reshape(-1, 3), faces


def _pp_pq_problem(**kw):
    """A perturbed PP+PQ mesh held near its surface (the closeness terms make the weighted
    objective settle; without them fairness keeps sliding the mesh along the constraints)."""
    m = translational()
    planes = plane_constraints(m, "U") + plane_constraints(m, "V")
    w = Weights(pp=1, pq=1, fair=0.1, prox=0.02, prox_tan=0.3)
    prob = Problem(mesh=m, weights=w, planes=planes, reference=_translational_reference(), **kw)
    return m, planes, prob


def test_pp_pq_reaches_the_tolerance_and_stops_when_converged():
    m, planes, prob = _pp_pq_problem()
    res = solve(prob)
    assert res.status == "converged" and res.converged, res.message
    # the weighted phase stopped by itself, well before the cap of 100
    assert res.iterations - res.phase_iterations < 30
    assert 1 <= res.phase_iterations <= 5
    assert face_planarity(res.vertices, m.faces).max() <= TOL
    assert polyline_planarity(res.vertices, [pc.vertices for pc in planes]).max() <= TOL
    # the report's figures are those measures
    assert res.constraints["pq"]["measure"] == "delta_f"
    assert res.constraints["pq"]["max"] == pytest.approx(
        face_planarity(res.vertices, m.faces).max(), rel=1e-6, abs=1e-15
    )
    assert res.worst is not None and res.worst["max"] <= TOL
    # fairness: the phase costs little of what the weighted phase reached
    assert res.energies["fair"] <= 1.5 * res.weighted_energies["fair"]


def test_without_closeness_the_cap_ends_the_weighted_phase_and_says_so():
    m = translational()
    planes = plane_constraints(m, "U") + plane_constraints(m, "V")
    res = solve(Problem(mesh=m, weights=Weights(pp=1, pq=1, fair=0.1), planes=planes))
    # fairness slides the mesh along the constraints (2 % a step): the objective never stops
    # falling, the cap of 100 ends the run; the constraints hold, and the message says it
    assert res.iterations - res.phase_iterations == 100
    assert res.converged and "cap of 100" in res.message
    assert face_planarity(res.vertices, m.faces).max() <= TOL


def test_without_the_phase_the_penalty_balance_is_reported_as_stalled():
    m, planes, prob = _pp_pq_problem()
    res = solve(prob, exact=False)
    assert res.phase_iterations == 0 and res.phase_start is None
    assert res.status == "stalled" and "phase is off" in res.message
    assert res.worst["max"] > TOL
    assert face_planarity(res.vertices, m.faces).max() > TOL


def test_progress_marks_the_phase_and_its_violation_falls_to_the_tolerance():
    _, _, prob = _pp_pq_problem()
    gen = iter_solve(prob)
    items = []
    try:
        while True:
            items.append(next(gen))
    except StopIteration as stop:
        res = stop.value
    phases = [p.phase for p in items]
    k = phases.index("constraints")
    assert set(phases[:k]) == {"weighted"} and set(phases[k:]) == {"constraints"}
    assert all(p.violation is None for p in items[:k])
    assert items[-1].violation <= TOL
    # history[0] is the start; the phase begins after history[phase_start]
    assert res.phase_start == k and len(res.history) == len(items) + 1


def test_equilibrium_and_planar_faces_to_the_tolerance_against_an_explicit_sum():
    q, a = 2.0, 20.0
    m0 = paraboloid_grid(a=a)
    rng = np.random.default_rng(5)
    supports = np.flatnonzero(m0.boundary_vertex_mask)
    v = m0.vertices.copy()
    inner = ~m0.boundary_vertex_mask
    v[inner] += rng.normal(scale=0.05, size=(inner.sum(), 3))
    m = m0.with_vertices(v)
    res = solve(
        Problem(
            mesh=m,
            weights=Weights(pq=1, static=1, fair=0.01),
            supports=supports,
            fixed=supports,
            area_load=q,
            plan_load=True,
            force_sign="compression",
        )
    )
    assert res.converged, res.message
    loads = q * res.mesh.vertex_areas(plan=True)  # the loads of the final geometry
    assert _equilibrium(res.vertices, m.edges, res.forces, supports, loads).max() <= TOL
    assert face_planarity(res.vertices, m.faces).max() <= TOL
    assert np.all(res.forces > 0)
    assert np.array_equal(res.vertices[supports], m.vertices[supports])


def test_equal_diagonals_to_the_tolerance():
    m = grid(8, 7, noise=0.08, seed=2, height=lambda x, y: 0.05 * x * y)
    planes = plane_constraints(m, "U") + plane_constraints(m, "V")
    res = solve(Problem(mesh=m, weights=Weights(pp=1, orth=1, fair=0.03), planes=planes))
    assert res.converged, res.message
    assert _diagonal_difference(res.vertices, m.faces).max() <= TOL
    assert res.constraints["orth"]["measure"] == "diagonals"
    assert polyline_planarity(res.vertices, [pc.vertices for pc in planes]).max() <= TOL


def test_a_soft_constraint_is_left_to_the_penalty():
    m = grid(8, 7, noise=0.08, seed=2, height=lambda x, y: 0.05 * x * y)
    planes = plane_constraints(m, "U") + plane_constraints(m, "V")
    w = Weights(pp=1, orth=0.1, fair=0.03)
    soft = solve(Problem(mesh=m, weights=w, planes=planes, soft=("orth",)), iterations=3)
    hard = solve(Problem(mesh=m, weights=w, planes=planes), iterations=3)
    assert "orth" not in soft.constraints and set(soft.constraints) == {"pp"}
    assert soft.converged and hard.converged
    assert polyline_planarity(soft.vertices, [pc.vertices for pc in planes]).max() <= TOL
    # the diagonals stay as the penalty left them; a hard E_orth is driven to the tolerance
    assert _diagonal_difference(soft.vertices, m.faces).max() > 10 * TOL
    assert _diagonal_difference(hard.vertices, m.faces).max() <= TOL


def test_an_impossible_constraint_stalls_and_names_the_face():
    m = grid(6, 5, noise=0.0)
    v = m.vertices.copy()
    f = m.faces[7]
    v[f[0], 2] += 0.3  # one quad bent out of plane ...
    m = m.with_vertices(v)
    res = solve(Problem(mesh=m, weights=Weights(pq=1, fair=0.1), fixed=f))  # ... and held there
    assert res.status == "stalled" and not res.converged
    assert res.worst["term"] == "pq" and res.worst["face"] == 7
    assert np.allclose(res.worst["position"], m.vertices[f].mean(axis=0))
    assert "face 7" in res.message and "delta_f" in res.message
    assert res.summary()["worst_constraint"]["face"] == 7


def test_leaving_the_design_is_not_converged():
    def f(x, y):
        return 0.03 * x**2 + 0.02 * y**2

    x, y = np.meshgrid(np.linspace(-12, 12, 60), np.linspace(-12, 12, 60), indexing="ij")
    rv = np.stack([x, y, f(x, y)], -1).reshape(-1, 3)
    a = (np.arange(59)[:, None] * 60 + np.arange(59)).ravel()
    rf = np.r_[np.c_[a, a + 60, a + 1], np.c_[a + 1, a + 60, a + 61]]
    rng = np.random.default_rng(1)
    g, h = np.meshgrid(np.linspace(-10, 10, 12), np.linspace(-10, 10, 12), indexing="ij")
    p = np.stack([g, h + 0.4 * np.sin(0.5 * g), f(g, h)], -1) + rng.normal(
        scale=0.05, size=(12, 12, 3)
    )
    from solver.core.mesh import QuadMesh

    m = QuadMesh.from_grid(p)
    prob = Problem(
        mesh=m,
        weights=Weights(pp=1, pq=1, fair=0.1, prox=0.02, prox_tan=0.3),
        planes=plane_constraints(m, "U", orientation="vertical"),
        reference=(rv, rf),
    )
    near = solve(prob)
    assert near.converged and near.closeness < 2e-3
    # the same result against a bound it does not meet: the constraints hold, but it is
    # reported as stalled, with the reason
    far = solve(prob, closeness=0.1 * near.closeness)
    assert far.status == "stalled" and "left the design" in far.message
    assert far.worst["max"] <= TOL


def test_only_the_constraint_phase_projects_onto_the_constraints():
    m = translational(noise=0.02)
    planes = plane_constraints(m, "U") + plane_constraints(m, "V")
    prob = Problem(mesh=m, weights=Weights(pp=1, pq=1, fair=0.1), planes=planes)
    res = solve(prob, iterations=0)
    assert res.iterations == res.phase_iterations >= 1 and res.phase_start == 0
    assert res.converged and face_planarity(res.vertices, m.faces).max() <= TOL
    # the projection lands about as far from the unperturbed PP+PQ mesh as the noise put the
    # input (measured: 0.033 against 0.031 on average)
    clean = translational(noise=0.0).vertices
    noise = np.linalg.norm(m.vertices - clean, axis=1).mean()
    assert np.linalg.norm(res.vertices - clean, axis=1).mean() < 1.5 * noise


def test_a_looser_tolerance_stops_sooner():
    _, _, prob = _pp_pq_problem()
    tight = solve(prob)
    loose = solve(prob, tolerance=1e-3)
    assert loose.converged and loose.worst["max"] <= 1e-3
    assert loose.phase_iterations <= tight.phase_iterations


@pytest.mark.parametrize("value", [0.0, -1e-6, float("nan"), float("inf")])
def test_a_bad_tolerance_is_refused(value):
    from solver.core.errors import InputError

    m = translational(n=6)
    with pytest.raises(InputError, match="tolerance"):
        solve(Problem(mesh=m, weights=Weights(pq=1)), tolerance=value)


def test_an_unknown_soft_term_is_refused():
    from solver.core.errors import InputError

    with pytest.raises(InputError, match="soft"):
        Problem(mesh=translational(n=6), weights=Weights(pq=1), soft=("fair",))
