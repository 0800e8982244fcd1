import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from tests.solver.meshes import grid, star


def test_grid_families_are_rows_and_columns():
    m = grid(6, 5)
    u, v = m.families
    assert (u.name, v.name) == ("U", "V")
    assert len(u) == 5 and len(v) == 6
    for pl in u.polylines:  # U-lines: j constant, i running
        assert np.all(m.grid_ij[pl.vertices, 1] == pl.index)
        assert np.array_equal(m.grid_ij[pl.vertices, 0], np.arange(6))
    for pl in v.polylines:
        assert np.all(m.grid_ij[pl.vertices, 0] == pl.index)


def test_boundary_and_valence():
    m = grid(4, 4)
    assert m.boundary_vertex_mask.sum() == 12
    assert np.all(m.valence[~m.boundary_vertex_mask] == 4)
    loops = m.boundary_loops()
    assert len(loops) == 1 and len(loops[0]) == 12


def test_traced_families_without_grid_indices_match_grid():
    g = grid(5, 4)
    m = QuadMesh(g.vertices, g.faces)
    lens = sorted(len(p) for f in m.families for p in f.polylines)
    assert lens == sorted([5] * 4 + [4] * 5)
    # every edge belongs to exactly one polyline
    seen = []
    for fam in m.families:
        for pl in fam.polylines:
            seen += [tuple(sorted(e)) for e in zip(pl.vertices[:-1], pl.vertices[1:], strict=True)]
    assert len(seen) == len(set(seen)) == m.edges.shape[0]


def test_trimmed_grid_polylines_run_through_concave_corners():
    x, y = np.meshgrid(np.arange(5.0), np.arange(4.0), indexing="ij")
    p = np.stack([x, y, 0 * x], -1)
    mask = np.ones((5, 4), bool)
    mask[0, 0] = False
    m = QuadMesh.from_grid(p, mask)
    u = m.families[0]
    row1 = [pl for pl in u.polylines if pl.index == 1]
    assert len(row1) == 1 and len(row1[0]) == 5


@pytest.mark.parametrize("valence", [3, 5, 6])
def test_polylines_end_at_a_singularity(valence):
    m = star(valence)
    centre = 0
    assert not m.boundary_vertex_mask[centre] and m.valence[centre] == valence
    assert not m.regular_mask[centre]
    for fam in m.families:
        for pl in fam.polylines:
            assert centre not in pl.vertices[1:-1]
    n_edges = sum(len(p) - (0 if p.closed else 1) for f in m.families for p in f.polylines)
    assert n_edges == m.edges.shape[0]
    assert any(p.closed for f in m.families for p in f.polylines)  # the boundary ring


def test_closed_loops_on_a_cylinder():
    ni, nj = 8, 4
    t = np.linspace(0, 2 * np.pi, ni, endpoint=False)
    verts = np.array([[np.cos(a), np.sin(a), z] for a in t for z in range(nj)], float)
    faces = []
    for i in range(ni):
        for j in range(nj - 1):
            a, b = i * nj + j, ((i + 1) % ni) * nj + j
            faces.append([a, b, b + 1, a + 1])
    m = QuadMesh(verts, np.array(faces))
    closed = [pl for f in m.families for pl in f.polylines if pl.closed]
    assert len(closed) == nj and all(len(pl) == ni for pl in closed)


@pytest.mark.parametrize(
    ("vertices", "faces", "message"),
    [
        (np.zeros((0, 3)), np.zeros((0, 4), int), "no vertices"),
        (np.ones((4, 3)), np.zeros((0, 4), int), "no faces"),
        (np.array([[0, 0, 0], [1, 0, 0], [1, 1, np.nan], [0, 1, 0]]), [[0, 1, 2, 3]], "non-finite"),
        (np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]]), [[0, 1, 2]], "quads"),
        (np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]), [[0, 1, 2, 7]], "must lie in"),
        (np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0]]), [[0, 1, 2, 3]], "zero-length"),
        (
            np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]),
            [[0, 1, 1, 3]],
            "repeats a vertex",
        ),
    ],
)
def test_bad_meshes_are_refused_with_a_clear_message(vertices, faces, message):
    with pytest.raises(InputError, match=message):
        QuadMesh(vertices, faces)


def test_non_manifold_edge_is_refused():
    v = np.array(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, -1, 0], [0, -1, 0], [1, 0, 1], [0, 0, 1]],
        float,
    )
    f = [[0, 1, 2, 3], [1, 0, 5, 4], [0, 1, 6, 7]]
    with pytest.raises(InputError, match="non-manifold edge"):
        QuadMesh(v, f)


def test_vertex_areas_sum_to_total_area():
    m = grid(5, 5, height=lambda x, y: 0.1 * x * y)
    assert np.isclose(m.vertex_areas().sum(), m.face_areas().sum())
    plan = m.vertex_areas(plan=True)
    assert np.isclose(plan.sum(), 16.0)


def test_grid_families_vectorised_are_the_walks_families():
    """The vectorised tracing of a grid mesh's families gives the walk's polylines, in the
    same order and direction, on full and holed grids with their vertices in any order."""
    from solver.core.mesh import QuadMesh

    rng = np.random.default_rng(18)
    compared = 0
    for trial in range(120):
        ni, nj = rng.integers(2, 20, 2)
        x, y = np.meshgrid(np.arange(ni, dtype=float), np.arange(nj, dtype=float), indexing="ij")
        p = np.stack([x, y, np.sin(x / 3) * np.cos(y / 4)], -1)
        mask = rng.random((ni, nj)) > (0.0 if trial % 3 == 0 else rng.uniform(0, 0.3))
        try:
            mesh = QuadMesh.from_grid(p, mask)
            perm = rng.permutation(mesh.n_vertices)
            shuffled = QuadMesh(
                mesh.vertices[perm], np.argsort(perm)[mesh.faces], grid_ij=mesh.grid_ij[perm]
            )
        except InputError:  # a random mask can leave a non-manifold grid
            continue
        for m in (mesh, shuffled):
            fast, walked = m._trace_grid_families(), m._walk_families()
            assert fast is not None
            for fa, fb in zip(fast, walked, strict=True):
                assert fa.name == fb.name and len(fa.polylines) == len(fb.polylines)
                for a, b in zip(fa.polylines, fb.polylines, strict=True):
                    assert np.array_equal(a.vertices, b.vertices)
                    assert (a.closed, a.index) == (b.closed, b.index)
            compared += 1
    assert compared >= 150


def test_grid_indices_that_are_no_grid_are_traced_by_the_walk():
    from solver.core.mesh import QuadMesh

    x, y = np.meshgrid(np.arange(3.0), np.arange(3.0), indexing="ij")
    mesh = QuadMesh.from_grid(np.stack([x, y, 0 * x], -1))
    twice = mesh.grid_ij.copy()
    twice[1] = twice[0]  # a repeated grid index
    odd = QuadMesh(mesh.vertices, mesh.faces, grid_ij=twice)
    assert odd._trace_grid_families() is None and len(odd.families[0].polylines) > 0
