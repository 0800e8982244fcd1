"""P+PQ around two or more singular vertices (solver.pq.chain): the layouts tile the plan, the
welded grids have the valences and straight planar pieces they are made with, the records
round-trip, and the pipeline meshes two roofs with two singular places: two monkey-saddle
twists (chosen when the sectors around one vertex fail) and two hills (given)."""

import numpy as np
import pytest

from resources.designs import TWIN_CENTRES, twin_designs
from solver.core.errors import InputError
from solver.pq.chain import ChainLayout, chain_layout, chain_mesh
from solver.pq.chain_search import chain_quality, rank_chains
from solver.pq.curvature import jet_fit_curvature
from solver.pq.pipeline import PlaneSpec, RationalizeOptions, rationalize
from solver.pq.sectors import SectorSpec, piece_constraints
from tests.solver.pq.test_sectors import _plan_direction_error
from tests.solver.surfaces import height_field_surface

H = 1.5


def _flat():
    return height_field_surface(lambda x, y: 0.0 * x, half=(20.0, 11.0), n=61, name="flat")


def _layouts():
    """Two centres with sectors, with pencils, and one pencil end; three centres in a row."""
    c2 = [(-6.0, 0.5), (6.0, -0.5)]
    return {
        "sectors": chain_layout(c2, H, [(np.radians(80), np.radians(100))], [(3,), (2,)]),
        "pencils": chain_layout(
            c2, H, [(np.pi / 2, np.pi / 2)], [(), ()], pencil=[True, True], pencil_step=0.3
        ),
        "mixed": chain_layout(
            c2, H, [(np.radians(70), np.radians(70))], [(), (2,)], pencil=[True, False]
        ),
        "three": chain_layout(
            [(-9.0, 0.0), (0.0, 0.0), (9.0, 0.0)],
            H,
            [(np.radians(80), np.radians(80)), (np.radians(60), np.radians(60))],
            [(3,), (1, 1), (2,)],
        ),
    }


@pytest.mark.parametrize("name", ["sectors", "pencils", "mixed", "three"])
def test_the_regions_tile_the_plan(name):
    lay = _layouts()[name]
    g = np.stack(np.meshgrid(np.linspace(-30, 30, 241), np.linspace(-20, 20, 161)), -1)
    xy = g.reshape(-1, 2) + 1e-3  # off the lattice lines
    region, crossed = lay.classify(xy)
    assert (region >= 0).all() and not crossed.any()
    # the later centres sit on the first's lattice, the segment a whole number of edges
    for j in range(lay.centres.shape[0] - 1):
        theta, m = lay.segment(j)
        assert np.allclose(
            lay.centres[j + 1], lay.centres[j] + m * H * np.r_[np.cos(theta), np.sin(theta)]
        )


@pytest.mark.parametrize("name", ["sectors", "pencils", "mixed", "three"])
def test_the_welded_grid_has_its_valences_and_straight_planar_pieces(name):
    lay = _layouts()[name]
    surface = _flat()
    mesh, stride = chain_mesh(lay, surface, reach=40.0)
    v = mesh.vertices
    interior = ~mesh.boundary_vertex_mask
    at = [int(np.argmin(np.linalg.norm(v[:, :2] - c, axis=1))) for c in lay.centres]
    assert np.allclose(v[at, :2], lay.centres, atol=1e-9)
    assert [int(mesh.valence[i]) for i in at] == list(lay.valences)
    # a pencil's odd meridians start at its first ring (valence 3 there, as about one pole)
    starts = []
    for reg in lay.regions:
        if reg.polar:
            odd = reg.origin + H * np.column_stack(
                [np.cos(reg.meridians[1::2]), np.sin(reg.meridians[1::2])]
            )
            starts += [int(np.argmin(np.linalg.norm(v[:, :2] - q, axis=1))) for q in odd]
    assert (mesh.valence[starts] == 3).all()
    others = np.setdiff1d(np.flatnonzero(interior), at + starts)
    assert (mesh.valence[others] == 4).all()
    # one piece, every quad counter-clockwise in plan
    p = v[mesh.faces, :2]
    d1, d2 = p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]
    assert (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] > 0).all()
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    e = mesh.edges
    n, _ = connected_components(
        coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(mesh.n_vertices,) * 2)
    )
    assert n == 1
    # each planar piece runs straight along its region's planes (a meridian: through its pole)
    polar = {r for r, reg in enumerate(lay.regions) if reg.polar}
    for pl in mesh.families[0].polylines:
        angle = lay.piece_angle(pl.index, stride)
        verts = np.asarray(pl.vertices)
        if lay.sector_of_piece(pl.index, stride) in polar:
            pole = lay.centres[lay.regions[lay.sector_of_piece(pl.index, stride)].centre]
            q = v[verts, :2] - pole
            assert np.abs(q @ np.r_[-np.sin(angle), np.cos(angle)]).max() < 1e-9
        else:
            assert _plan_direction_error(v, verts, angle) < 1e-9
    # the constraints: one vertical plane per piece, through its vertices
    planes = piece_constraints(mesh, lay, stride)
    assert planes
    for pc in planes:
        assert abs(pc.normal[2]) == 0.0
        assert np.abs(v[pc.vertices] @ pc.normal - pc.offset).max() < 1e-9


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (
            lambda: chain_layout([(0, 0), (0.2, 0)], H, [(1.5, 1.5)], [(2,), (2,)]),
            "less than an edge",
        ),
        (
            lambda: chain_layout([(0, 0), (9, 0)], H, [(np.radians(20), 1.5)], [(), ()]),
            "slivers",
        ),
        (
            lambda: ChainLayout.of_rays(
                [(0, 0), (9, 0)], [[0.0, 1.5, 3.0, 4.7], [0.0, 1.6, np.pi, 4.7]], [1, 1], H
            ),
            "same ray directions",
        ),
        (
            lambda: ChainLayout.of_rays(
                [(0, 0), (9, 0)],
                [[0.0, np.pi / 2, 2.2, 2.9, 3 * np.pi / 2], [np.pi / 2, np.pi, 3 * np.pi / 2]],
                [1, 1],
                H,
                pencil=[True, False],
            ),
            "odd number of gaps",
        ),
    ],
)
def test_bad_chains_are_refused_with_the_reason(make, message):
    with pytest.raises(InputError, match=message):
        make()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"centres": ((0.0, 0.0),)}, "two or more"),
        ({"centres": ((0.0, 0.0), (5.0, 0.0)), "sectors": 5}, "with several singularities"),
        ({"centres": ((0.0, 0.0), (5.0, 0.0)), "centre": (1.0, 1.0)}, "not both"),
        ({"centres": ((0.0, 0.0), (0.0, 0.0))}, "at one point"),
        ({"kind": "chain", "sectors": 5}, "several singular vertices"),
    ],
)
def test_bad_chain_specs(kwargs, message):
    with pytest.raises(InputError, match=message):
        SectorSpec(**kwargs)


def test_a_chain_record_round_trips_and_a_bad_one_is_named():
    from app.project.sectors import check_sector_record, layout_of_record, sector_record

    lay = _layouts()["mixed"]
    record = check_sector_record(sector_record(lay, 41, pieces=2))
    back, stride, pieces = layout_of_record(record)
    assert (stride, pieces) == (41, 2) and back.kind == "chain"
    assert np.array_equal(back.centres, lay.centres) and back.valences == lay.valences
    assert [r.name for r in back.regions] == [r.name for r in lay.regions]
    bad = {**record, "pencils": [True]}
    with pytest.raises(ValueError, match="options.sectors: .*pencil"):
        check_sector_record(bad)
    with pytest.raises(ValueError, match="options.sectors.centres"):
        check_sector_record({**record, "centres": "here"})


@pytest.fixture(scope="module")
def twins():
    return twin_designs()


def _check(report):
    assert report["delta_f_max"] <= 1e-3 and report["delta_P_constrained_max"] <= 1e-3
    assert report["distance_mean_over_diagonal"] <= 5e-3
    assert abs(report["boundary"]["area_ratio"] - 1.0) <= 0.05
    assert report["quads"] > 100 and report["flipped_faces"] == report["collapsed_edges"] == 0


def test_two_saddle_twists_get_a_singular_vertex_each(twins):
    """No layout around one vertex gives a mesh within the targets (each folds a face or
    misses one); the program then finds a chain of two, one at each twist."""
    res = rationalize(twins["twin saddles"], RationalizeOptions(planes=PlaneSpec(auto=16)))
    sectors = res.report["sectors"]
    assert sectors["kind"] == "chain" and "asymptotic" in sectors["reason"]
    tried = sectors["tried"]
    singles = [t for t in tried if "singular vertices" not in t["layout"]]
    assert singles and not any(t["usable"] and t["meets_tolerances"] for t in singles)
    centres = [s for s in sectors["singularities"] if s["centre"]]
    assert len(centres) == 2 and all(s["valence"] != 4 for s in centres)
    # one near each twist
    xs = sorted(s["position"][0] for s in centres)
    assert xs[0] < -5.0 and xs[1] > 5.0
    _check(res.report)


def test_two_hills_with_their_singular_vertices_given(twins):
    spec = SectorSpec(centres=TWIN_CENTRES)
    res = rationalize(
        twins["twin hills"], RationalizeOptions(planes=PlaneSpec(auto=16), sectors=spec)
    )
    sectors = res.report["sectors"]
    assert sectors["kind"] == "chain" and sectors["reason"] == "asked for"
    assert len(sectors["centres"]) == 2
    _check(res.report)
    # every planar piece in its own vertical plane
    for n, o, pc in zip(
        res.optimized.plane_normals, res.optimized.plane_offsets, res.planes, strict=True
    ):
        assert abs(n[2]) < 1e-12
        assert np.abs(res.optimized.vertices[pc.vertices] @ n - o).max() < 1e-6


def test_the_search_keeps_every_centre_singular(twins):
    surface = twins["twin hills"]
    curvature = jet_fit_curvature(surface)
    chains = rank_chains(surface, curvature, edge_length=2.4, centres=TWIN_CENTRES)
    assert chains and all(4 not in lay.valences for lay in chains)
    best = chains[0]
    again = chain_quality(surface, curvature, best, choose_strips=False)
    assert again is not None and np.allclose(again.worst_alpha, best.worst_alpha)


def test_three_singular_vertices_in_a_row(twins):
    """Three given vertices: each segment has its own strips, so the middle one is singular
    too; the mesh is within the targets."""
    spec = SectorSpec(centres=((-14.0, 0.0), (0.0, 0.0), (14.0, 0.0)))
    res = rationalize(
        twins["twin hills"], RationalizeOptions(planes=PlaneSpec(auto=16), sectors=spec)
    )
    sectors = res.report["sectors"]
    centres = [s for s in sectors["singularities"] if s["centre"]]
    assert len(centres) == 3 and all(s["valence"] != 4 for s in centres)
    at = np.array([s["position"][:2] for s in centres])
    assert np.linalg.norm(at - (-14.0, 0.0), axis=1).min() < 1e-9  # the first stays put
    _check(res.report)
    with pytest.raises(InputError, match="at most 3"):
        SectorSpec(centres=((-14.0, 0.0), (0.0, 0.0), (7.0, 0.0), (14.0, 0.0)))


def test_the_windows_options_for_several_vertices():
    from app.project.sectors import check_sector_options, sector_spec

    points = [[-11.0, 0.0], [11.0, 0.0]]
    check_sector_options({"singularity": points, "sector_layout": "chain"})
    spec = sector_spec({"singularity": points, "pieces": 2}, auto=True)
    assert spec.kind == "chain" and spec.centres == ((-11.0, 0.0), (11.0, 0.0))
    assert spec.pieces == 2 and not spec.only_if_needed
    spec = sector_spec({"sector_layout": "chain"}, auto=True)
    assert spec.kind == "chain" and spec.centres is None
    for bad, message in (
        ([[0.0, 0.0]] * 4, "2 to 3"),
        ([[0.0, 0.0], [1.0]], r"singularity\[1\] must be one point"),
        ([[0.0, 0.0], [1.0, float("nan")]], r"singularity\[1\]\[1\]"),
        ({"x": 1}, "one finite point"),
    ):
        with pytest.raises(ValueError, match=message):
            check_sector_options({"singularity": bad})
    with pytest.raises(ValueError, match="sector_layout"):
        check_sector_options({"sector_layout": "two"})
