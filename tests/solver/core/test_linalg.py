"""The SPD solver's block elimination (a Schur complement of the face normals) against dense
solves, and the optimiser with and without it."""

import numpy as np
import pytest
import scipy.sparse as sp

from solver.core import optimize
from solver.core.linalg import SPDSolver, available_backends
from solver.core.optimize import Assembly, solve
from solver.core.problem import Problem, Weights, plane_constraints
from tests.solver.meshes import grid


def _structured(rng, cross=False):
    n_kept, n_blocks, bs = 40, 15, 3
    n = n_kept + n_blocks * bs
    j = []
    for _ in range(n_kept + 10):  # rows of a Jacobian over the kept unknowns
        row = np.zeros(n)
        row[rng.choice(n_kept, size=3, replace=False)] = rng.normal(size=3)
        j.append(row)
    blocks = n_kept + np.arange(n_blocks * bs).reshape(n_blocks, bs)
    for k, blk in enumerate(blocks):
        for _ in range(4):  # rows coupling the block to a few kept unknowns (none for some)
            row = np.zeros(n)
            row[blk] = rng.normal(size=bs)
            if k % 4:
                row[rng.choice(n_kept, size=2, replace=False)] = rng.normal(size=2)
            j.append(row)
    if cross:
        row = np.zeros(n)
        row[[blocks[0, 0], blocks[1, 1]]] = 1.0
        j.append(row)
    jm = np.array(j)
    a = jm.T @ jm + 1e-3 * np.eye(n)
    return a, blocks


@pytest.mark.parametrize("backend", available_backends())
@pytest.mark.parametrize("cross", [False, True])
def test_block_elimination_solves_as_the_whole_system(backend, cross):
    rng = np.random.default_rng(3)
    a, blocks = _structured(rng, cross=cross)
    upper = sp.csr_matrix(np.triu(a))
    upper.sort_indices()
    s = SPDSolver(upper, backend=backend, blocks=blocks)
    # blocks coupled to each other are not eliminated: the whole system is solved instead
    assert (s._elim is None) == cross
    b = rng.normal(size=a.shape[0])
    x = s.solve(upper.data, b)
    assert np.allclose(a @ x, b, atol=1e-9 * np.abs(b).max())
    bb = rng.normal(size=(a.shape[0], 3))
    xx = s.solve(upper.data, bb)
    assert xx.shape == bb.shape
    assert np.allclose(a @ xx, bb, atol=1e-9 * np.abs(bb).max())
    s.close()


def _pq_problem(ni: int, nj: int, seed: int, twist: float) -> Problem:
    """A noisy twisted grid with vertical planes on its U-lines, E_PP + E_PQ + fairness."""
    m = grid(ni, nj, noise=0.05, seed=seed, height=lambda x, y: twist * x * y)
    return Problem(
        mesh=m,
        weights=Weights(pp=1, pq=1, fair=0.1),
        planes=plane_constraints(m, "U", orientation="vertical"),
    )


def _solvers_made(monkeypatch, **forced) -> list:
    """The optimiser's SPD solvers from now on, made with ``forced`` keyword arguments."""
    made: list = []

    def make(*args, **kw):
        s = SPDSolver(*args, **{**kw, **forced})
        made.append(s)
        return s

    monkeypatch.setattr(optimize, "SPDSolver", make)
    return made


def test_the_optimiser_eliminates_the_face_normals_and_gets_the_same_steps(monkeypatch):
    prob = _pq_problem(8, 7, seed=2, twist=0.05)
    asm = Assembly(prob)
    assert asm.eliminable.shape == (prob.mesh.n_faces, 3)
    eliminating = _solvers_made(monkeypatch)
    with_elim = solve(prob, iterations=6, exact=False)
    whole = _solvers_made(monkeypatch, blocks=None)
    without = solve(prob, iterations=6, exact=False)
    assert [s._elim is not None for s in eliminating + whole] == [True, False]
    assert with_elim.iterations == without.iterations
    assert np.abs(with_elim.vertices - without.vertices).max() < 1e-8


def test_vertical_planes_leave_the_z_entries_out_of_the_pattern():
    m = grid(6, 5)
    planes = plane_constraints(m, "U", orientation="vertical")
    prob = Problem(mesh=m, weights=Weights(pp=1), planes=planes)
    asm = Assembly(prob)
    pp = asm.terms[0]
    zero = pp.always_zero(asm.x0, asm.fixed_var)
    # one z entry per vertex residual (n_z = 0 fixed), nothing else
    assert zero.sum() == sum(len(pc.vertices) for pc in planes)
    free = Problem(mesh=m, weights=Weights(pp=1), planes=plane_constraints(m, "U"))
    asm2 = Assembly(free)
    assert not asm2.terms[0].always_zero(asm2.x0, asm2.fixed_var).any()
    assert asm.normal.nnz < asm2.normal.nnz


@pytest.mark.parametrize("backend", available_backends())
def test_a_reused_factor_solves_slowly_changing_matrices_by_conjugate_gradients(backend):
    from solver.core import linalg

    rng = np.random.default_rng(5)
    a, blocks = _structured(rng)
    upper = sp.csr_matrix(np.triu(a))
    upper.sort_indices()
    s = SPDSolver(upper, backend=backend, blocks=blocks, reuse=True)
    b = rng.normal(size=a.shape[0])
    for k in range(4):  # a Gauss–Newton-like sequence: small changes of the matrix
        ak = a + 0.01 * k * np.diag(np.abs(rng.normal(size=a.shape[0])))
        uk = sp.csr_matrix((np.triu(ak)[upper.nonzero()], upper.indices, upper.indptr))
        x = s.solve(uk.data, b)
        assert np.linalg.norm(ak @ x - b) <= 10 * linalg._PCG_RTOL * np.linalg.norm(b)
    assert s.factorizations == 1 and s.pcg_iterations > 0
    # a very different matrix: conjugate gradients give up and it is factorised afresh
    far = a + 1e3 * np.diag(rng.uniform(0, 1, size=a.shape[0]) ** 8)
    uf = sp.csr_matrix((np.triu(far)[upper.nonzero()], upper.indices, upper.indptr))
    x = s.solve(uf.data, b)
    assert s.factorizations == 2
    assert np.allclose(far @ x, b, atol=1e-9 * np.abs(b).max())
    s.invalidate()  # told the matrix changed: the next solve factorises
    s.solve(uf.data, b)
    assert s.factorizations == 3


def test_the_optimiser_with_reused_factors_takes_the_same_path(monkeypatch):
    prob = _pq_problem(9, 8, seed=4, twist=0.04)
    made = _solvers_made(monkeypatch, reuse=False)
    direct = solve(prob, iterations=8, exact=True)
    again = _solvers_made(monkeypatch, reuse=True)
    reused = solve(prob, iterations=8, exact=True)
    (by_factor,), (by_reuse,) = made, again
    assert by_reuse.factorizations < by_factor.factorizations
    assert by_reuse.pcg_iterations > 0
    assert reused.status == direct.status
    assert reused.iterations == direct.iterations
    scale = np.abs(direct.vertices).max()
    assert np.abs(reused.vertices - direct.vertices).max() < 1e-6 * scale


@pytest.mark.skipif("pardiso" not in available_backends(), reason="PARDISO is not installed")
def test_a_pardiso_solver_leaves_openblas_one_thread(monkeypatch):
    """OpenBLAS's waiting threads would take the cores PARDISO factorises on."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from solver.core import linalg

    ctl = threadpoolctl.ThreadpoolController()
    openblas = ctl.select(internal_api="openblas")
    if not openblas.lib_controllers:
        pytest.skip("no OpenBLAS loaded")
    with ctl.limit(limits=2, user_api="blas"):  # as a fresh process on these machines has it
        monkeypatch.setattr(linalg, "_OPENBLAS_QUIET", False)
        rng = np.random.default_rng(0)
        a, _ = _structured(rng)
        upper = sp.csr_matrix(np.triu(a))
        upper.sort_indices()
        s = SPDSolver(upper, backend="pardiso")
        x = s.solve(upper.data, np.ones(a.shape[0]))
        s.close()
        assert np.allclose(a @ x, 1.0)
        info = ctl.select(internal_api="openblas").info()
        assert info and all(lib["num_threads"] == 1 for lib in info)


@pytest.mark.skipif("pardiso" not in available_backends(), reason="needs PARDISO")
@pytest.mark.parametrize(
    "work, analysed, kept",
    [
        ({2: 600, 0: 1000}, [2, 0, 2], 2),  # METIS needs 0.6 of the work: analysed again
        ({2: 900, 0: 1000}, [2, 0], 0),  # 0.9: not enough, minimum degree (analysed last)
    ],
)
def test_pardiso_orders_by_the_work_its_analysis_predicts(monkeypatch, work, analysed, kept):
    from solver.core import linalg

    monkeypatch.delenv("PLANARLINES_PARDISO_ORDERING", raising=False)
    monkeypatch.setattr(linalg, "_ORDERINGS", {})
    calls: list[int] = []
    real = linalg._Pardiso._call

    def call(self, phase, data, b):
        out = real(self, phase, data, b)
        if phase == 11:  # the real analysis, with the work it reports replaced
            calls.append(int(self._s.iparm[1]))
            self._s.iparm[18] = work[int(self._s.iparm[1])]
        return out

    monkeypatch.setattr(linalg._Pardiso, "_call", call)
    a, _ = _structured(np.random.default_rng(3))
    upper = sp.csr_matrix(np.triu(a))
    upper.sort_indices()
    for expected in (analysed, [kept]):  # a second solver of the same pattern: one analysis
        calls.clear()
        s = linalg._Pardiso(upper)
        s.factor(upper.data)
        x = s.apply(np.ones(a.shape[0]))
        s.free()
        assert calls == expected
        assert int(s._s.iparm[1]) == kept
        np.testing.assert_allclose(a @ x, 1.0, atol=1e-9)
    monkeypatch.setenv("PLANARLINES_PARDISO_ORDERING", str(2 - kept))  # the user's choice
    calls.clear()
    s = linalg._Pardiso(upper)
    s.factor(upper.data)
    s.free()
    assert calls == [2 - kept]
