"""The headless funicular commands: ``formfind`` and ``funicular``."""

import json

import numpy as np
import pytest

from app.io.results import read_quad_mesh, write_quad_obj
from app.io.surfaces import load_surface
from app.main import main
from solver.funicular.airy import isotropic_angles
from solver.funicular.formfind import rectangular_grid
from tests.solver.funicular.checks import assert_on_the_walls

TARGET = 1e-3


def _read_obj(path):
    v, lines, faces = [], [], []
    for line in path.read_text().splitlines():
        if not line or line.startswith("#"):
            continue
        tag, *rest = line.split()
        if tag == "v":
            v.append([float(x) for x in rest])
        elif tag == "l":
            lines.append([int(x) - 1 for x in rest])
        elif tag == "f":
            faces.append([int(x) - 1 for x in rest])
    return np.array(v), np.array(lines, np.int64), np.array(faces, np.int64)


def _forces(doc):
    e = np.array([[a, b] for a, b, _ in doc["edges"]], np.int64)
    w = np.array([x for _, _, x in doc["edges"]])
    loads = dict((i, p) for i, p in doc["loads"])
    return e, w, np.array(doc["supports"], np.int64), loads


def _residual(v, e, w, supports, loads):
    f = w[:, None] * (v[e[:, 0]] - v[e[:, 1]])
    acc = np.zeros_like(v)
    np.add.at(acc, e[:, 0], f)
    np.add.at(acc, e[:, 1], -f)
    free = np.setdiff1d(np.arange(len(v)), supports)
    p = np.array([loads.get(int(i), 0.0) for i in free])
    acc = acc[free]
    acc[:, 2] -= p
    return np.linalg.norm(acc, axis=1) / np.abs(p).mean()


@pytest.fixture(scope="module")
def vault_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("vault")
    assert (
        main(
            [
                "formfind",
                "--kind",
                "vault",
                "--size",
                "12",
                "8",
                "--grid",
                "18",
                "12",
                "--rise",
                "3",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    return out


@pytest.fixture(scope="module")
def corners_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("corners")
    assert (
        main(
            [
                "formfind",
                "--kind",
                "corners",
                "--size",
                "8",
                "8",
                "--grid",
                "10",
                "10",
                "--rise",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    return out


def test_formfind_writes_a_balanced_triangulated_surface(vault_dir):
    surface = load_surface(vault_dir / "surface.obj")
    doc = json.loads((vault_dir / "forces.json").read_text())
    e, w, supports, loads = _forces(doc)
    assert surface.n_vertices == 19 * 13 and surface.faces.shape == (2 * 18 * 12, 3)
    assert _residual(surface.vertices, e, w, supports, loads).max() < 1e-10
    assert (w > 0).all()  # a compression vault
    report = json.loads((vault_dir / "report.json").read_text())
    assert report["equilibrium_max_over_mean_load"] < 1e-10
    assert report["rise"] == pytest.approx(3.0) and np.ptp(surface.vertices[:, 2]) == pytest.approx(
        3.0
    )
    boundary = np.unique(np.concatenate(surface.boundary_loops))
    assert np.array_equal(np.sort(supports), boundary)


def test_funicular_on_a_form_found_vault_meets_the_targets(vault_dir, tmp_path):
    out = tmp_path / "pf"
    code = main(
        [
            "funicular",
            str(vault_dir / "surface.obj"),
            "--forces",
            str(vault_dir / "forces.json"),
            "--load",
            "1",
            "--auto",
            "12",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    for name in (
        "mesh.obj",
        "polylines.json",
        "forces.json",
        "airy.obj",
        "reciprocal.obj",
        "report.json",
    ):
        assert (out / name).is_file(), name
    mesh = read_quad_mesh(out / "mesh.obj")
    v = mesh.vertices
    doc = json.loads((out / "forces.json").read_text())
    e, w, supports, loads = _forces(doc)
    # the loads are the area load times the plan vertex areas of the result
    plan_areas = mesh.vertex_areas(plan=True)
    free = np.setdiff1d(np.arange(mesh.n_vertices), supports)
    assert np.allclose([loads[int(i)] for i in free], plan_areas[free])
    assert _residual(v, e, w, supports, loads).max() < TARGET
    assert (w > 0).all()  # compression only
    report = json.loads((out / "report.json").read_text())
    assert report["targets_met"] and report["delta_P_max"] < TARGET
    assert report["distance_mean_over_diagonal"] < 0.01
    assert report["tension_edges"] == 0 and report["compression_edges"] == len(w)
    # polylines.json: the planar polylines lie in vertical planes
    fams = json.loads((out / "polylines.json").read_text())["families"]
    planar = [pl for pl in fams[0]["polylines"] if "plane" in pl]
    assert len(planar) >= 8
    for pl in planar:
        n, o = np.array(pl["plane"]["normal"]), pl["plane"]["offset"]
        assert abs(n[2]) < 1e-12
        assert np.abs(v[pl["vertices"]] @ n - o).max() < TARGET * 15
    # airy.obj is the stress surface: isotropic angles = w × plan length (Eq. 4)
    av, _, af = _read_obj(out / "airy.obj")
    assert np.allclose(av[:, :2], v[:, :2])
    beta = isotropic_angles(av, af, av[:, 2], edges=e)
    plan = np.linalg.norm(v[e[:, 1], :2] - v[e[:, 0], :2], axis=1)
    assert np.array_equal(e, mesh.edges)  # forces.json lists the edges in mesh order
    interior = ~mesh.boundary_edge_mask
    assert np.all(beta[~interior] == 0)
    assert np.allclose(beta[interior], (w * plan)[interior], rtol=0, atol=1e-2 * (w * plan).max())
    # reciprocal.obj: one vertex per face, one line per interior edge, each as long as the
    # horizontal force it stands for
    rv, rl, _ = _read_obj(out / "reciprocal.obj")
    assert rv.shape[0] == mesh.n_faces and rl.shape[0] == interior.sum()
    lengths = np.sort(np.linalg.norm(rv[rl[:, 0]] - rv[rl[:, 1]], axis=1))
    assert np.allclose(lengths, np.sort((w * plan)[interior]), rtol=0, atol=1e-2 * (w * plan).max())


@pytest.fixture(scope="module")
def wide_corners_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("corners_12x8")
    args = ["formfind", "--kind", "corners", "--size", "12", "8", "--grid", "14", "10"]
    assert main([*args, "--rise", "3", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize(
    "shell, planes",
    [
        ("corners_dir", 13),
        # four passes ended at equilibrium 1.1e-3 of the mean load here, six meet it
        ("wide_corners_dir", 20),
    ],
)
def test_pp_f_of_a_shell_on_four_corners_meets_the_targets(shell, planes, request, tmp_path):
    """PP+F of a shell on four corners with free edges: no straight arches there, the
    optimiser makes both families planar and balanced.  One run stopped at its penalty
    balance (measured at 13 planes: δ_P 1.4e-3 on the V beams, equilibrium 9.4e-4); passes
    with a tenth of the fairness and closeness meet the targets.  Checked from the files."""
    corners_dir = request.getfixturevalue(shell)
    out = tmp_path / "pp"
    args = ["funicular", str(corners_dir / "surface.obj"), "--forces"]
    args += [str(corners_dir / "forces.json"), "--supports", "corners", "--load", "1"]
    assert main([*args, "--auto", str(planes), "--pp", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["pp"]["route"] == "optimised" and report["pp"]["meets_targets"]
    mesh = read_quad_mesh(out / "mesh.obj")
    v = mesh.vertices
    e, w, supports, loads = _forces(json.loads((out / "forces.json").read_text()))
    assert supports.size == 4 and (w > 0).all()  # all compression
    assert _residual(v, e, w, supports, loads).max() <= 1e-3
    # every polyline of both families lies in its written plane (δ_P over its extent)
    fams = {
        f["name"]: f["polylines"]
        for f in json.loads((out / "polylines.json").read_text())["families"]
    }
    for name in ("U", "V"):
        planar = [pl for pl in fams[name] if "plane" in pl]
        assert len(planar) >= 10
        for pl in planar:
            n, o = np.array(pl["plane"]["normal"]), pl["plane"]["offset"]
            p = v[pl["vertices"]]
            assert np.abs(p @ n - o).max() <= 1e-3 * np.linalg.norm(p.max(0) - p.min(0))
    # form-finding: the shape moves, within 5 % of the diagonal on average
    design = load_surface(corners_dir / "surface.obj")
    assert report["pp"]["shape_moved"]["distance_to_design_mean_over_diagonal"] <= 0.05
    assert np.allclose(
        np.sort(v[supports], 0),
        np.sort(
            design.vertices[json.loads((corners_dir / "forces.json").read_text())["supports"]], 0
        ),
    )


def test_formfind_shell_on_corners_and_funicular(corners_dir, tmp_path):
    surface = load_surface(corners_dir / "surface.obj")
    e, w, supports, loads = _forces(json.loads((corners_dir / "forces.json").read_text()))
    assert supports.size == 4 and (w > 0).all()
    assert _residual(surface.vertices, e, w, supports, loads).max() < 1e-10
    out = tmp_path / "pf"
    assert (
        main(
            [
                "funicular",
                str(corners_dir / "surface.obj"),
                "--forces",
                str(corners_dir / "forces.json"),
                "--supports",
                "corners",
                "--load",
                "1",
                "--planes",
                str(_planes(tmp_path)),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    assert (
        report["design"]["forces"] == "given"
        and report["design"]["equilibrium_max_over_mean_load"] < 1e-10
    )
    assert report["supports"] == 4
    w1 = np.array([x for _, _, x in json.loads((out / "forces.json").read_text())["edges"]])
    assert (w1 > 0).all() and report["targets"]["compression_only"]
    assert report["distance_mean_over_diagonal"] < 0.01
    assert report["notes"]  # the static obstruction of free edges is explained


def test_funicular_shell_on_corners_equilibrium(corners_dir, tmp_path):
    """Free edges (Sec. 3.1, Fig. 9): with --auto on four corner supports the remesh is
    boundary-conforming, its boundary rows run along the free edges, and every free vertex,
    boundary ones included, is balanced (residual recomputed here from the written files)."""
    out = tmp_path / "pf"
    assert (
        main(
            [
                "funicular",
                str(corners_dir / "surface.obj"),
                "--forces",
                str(corners_dir / "forces.json"),
                "--supports",
                "corners",
                "--load",
                "1",
                "--auto",
                "11",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    mesh = read_quad_mesh(out / "mesh.obj")
    v = mesh.vertices
    e, w, supports, loads = _forces(json.loads((out / "forces.json").read_text()))
    assert np.array_equal(e, mesh.edges)
    # the four supports are the grid's corners, held at the design's corners
    design = load_surface(corners_dir / "surface.obj")
    design_supports = json.loads((corners_dir / "forces.json").read_text())["supports"]
    assert supports.size == 4 and np.all(mesh.valence[supports] == 2)
    assert np.allclose(
        np.sort(v[supports], axis=0), np.sort(design.vertices[design_supports], axis=0), atol=1e-12
    )
    # every other boundary vertex is free and balanced: the free edges are boundary rows
    free_boundary = np.setdiff1d(np.flatnonzero(mesh.boundary_vertex_mask), supports)
    assert free_boundary.size > 20
    res = _residual(v, e, w, supports, loads)
    assert res.max() < TARGET
    assert report["equilibrium_max_over_mean_load"] == pytest.approx(res.max(), rel=1e-6)
    # boundary edges carry force (compression), as the free edges must (Sec. 3.1)
    assert (w[mesh.boundary_edge_mask] > 0).all() and (w > 0).all()
    # the planar polylines: every U-line, including the two boundary rows, in a (tilted) plane
    fams = json.loads((out / "polylines.json").read_text())["families"]
    planar = [pl for pl in fams[0]["polylines"] if "plane" in pl]
    assert len(planar) == 11
    tilted = 0
    for pl in planar:
        n, o = np.array(pl["plane"]["normal"]), pl["plane"]["offset"]
        p = v[pl["vertices"]]
        assert np.abs(p @ n - o).max() < TARGET * np.linalg.norm(p.max(0) - p.min(0))
        tilted += abs(n[2]) > 0.1
    assert tilted >= 8  # the pencil through the free edges' planes is not vertical
    assert report["delta_P_max"] < TARGET and report["distance_mean_over_diagonal"] < 0.01
    assert report["targets_met"] and report["boundary_conforming"]["U_lines"] == 11


def _planes(tmp_path):
    p = tmp_path / "planes.json"
    p.write_text(json.dumps({"planes": [{"d": 0.0, "theta": 90.0}], "n_planes": 11}))
    return p


def test_formfind_on_a_plan_obj(tmp_path):
    plan = rectangular_grid(8, 6, 8.0, 6.0)
    path = tmp_path / "plan.obj"
    write_quad_obj(path, plan.vertices, plan.faces)
    out = tmp_path / "ff"
    assert (
        main(
            [
                "formfind",
                str(path),
                "--supports",
                "corners",
                "--boundary-w",
                "6",
                "--load",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    surface = load_surface(out / "surface.obj")
    e, w, supports, loads = _forces(json.loads((out / "forces.json").read_text()))
    assert supports.size == 4
    assert _residual(surface.vertices, e, w, supports, loads).max() < 1e-10
    # loads: 2 × the plan's barycentric vertex areas, as given to the form-finding
    free = np.setdiff1d(np.arange(plan.n_vertices), supports)
    assert np.allclose([loads[int(i)] for i in free], 2 * plan.vertex_areas(plan=True)[free])
    assert np.sort(w)[-1] == 6.0 and (w == 1.0).sum() == (~plan.boundary_edge_mask).sum()


def test_formfind_cable_net_is_in_tension(tmp_path):
    out = tmp_path / "net"
    assert (
        main(
            [
                "formfind",
                "--kind",
                "cable-net",
                "--grid",
                "8",
                "8",
                "--size",
                "6",
                "6",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    e, w, supports, _ = _forces(json.loads((out / "forces.json").read_text()))
    assert (w < 0).all() and supports.size == 4
    report = json.loads((out / "report.json").read_text())
    assert report["equilibrium_max_over_mean_force"] < 1e-10 and report["tension_edges"] == len(w)


# ---------------------------------------------------------------------------------- bad input
def _fails(capsys, argv, *needles):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    errors = [line for line in err if line.startswith("planarlines: error:")]
    assert len(errors) == 1 and "Traceback" not in "\n".join(err)
    for needle in needles:
        assert needle in errors[0], errors[0]
    return errors[0]


def test_surface_not_in_equilibrium_is_refused_with_the_worst_vertices(
    corners_dir, tmp_path, capsys
):
    # without its forces file the corner shell is checked against the loads of its triangles,
    # which its geometry cannot balance
    msg = _fails(
        capsys,
        [
            "funicular",
            str(corners_dir / "surface.obj"),
            "--supports",
            "corners",
            "--load",
            "1",
            "--auto",
            "8",
            "--out",
            str(tmp_path / "x"),
        ],
        "equilibrium",
        "worst: vertex",
    )
    assert "of the mean load" in msg


def test_bad_forces_files(vault_dir, tmp_path, capsys):
    surface = str(vault_dir / "surface.obj")
    base = [
        "funicular",
        surface,
        "--load",
        "1",
        "--auto",
        "8",
        "--supports",
        "boundary",
        "--out",
        str(tmp_path / "x"),
    ]
    cases = {
        "syntax.json": ('{"edges": [[0, 1, 1.0]', "not valid JSON"),
        "shape.json": ('{"edges": [[0, 1]]}', "edge entry 0"),
        "value.json": ('{"edges": [[0, 1, "a"]]}', "edge entry 0"),
        "missing.json": ('{"edges": [[0, 100, 1.0]]}', "not an edge of the surface"),
        "range.json": ('{"edges": [[0, 100000, 1.0]]}', "outside"),
        "twice.json": ('{"edges": [[0, 1, 1.0], [1, 0, 2.0]]}', "listed twice"),
        "kind.json": ("[1, 2, 3]", "expected"),
    }
    for name, (text, needle) in cases.items():
        p = tmp_path / name
        p.write_text(text)
        _fails(capsys, base + ["--forces", str(p)], name, needle)
    _fails(capsys, base + ["--forces", str(tmp_path / "nope.json")], "no such")
    # valid JSON but forces that do not balance the loads
    doc = json.loads((vault_dir / "forces.json").read_text())
    for item in doc["edges"]:
        item[2] *= 1.5
    p = tmp_path / "scaled.json"
    p.write_text(json.dumps(doc))
    _fails(capsys, base + ["--forces", str(p)], "cannot be brought into equilibrium")


def test_bad_supports_files(vault_dir, tmp_path, capsys):
    base = [
        "funicular",
        str(vault_dir / "surface.obj"),
        "--load",
        "1",
        "--auto",
        "8",
        "--out",
        str(tmp_path / "x"),
    ]
    cases = {
        "words.txt": ("1 2 three", "three"),
        "range.json": ("[0, 1, 99999]", "outside"),
        "empty.json": ("[]", "lists no vertex"),
        "float.json": ("[0, 1.5]", "not a vertex index"),
        "object.json": ('{"fixed": [1]}', "supports"),
    }
    for name, (text, needle) in cases.items():
        p = tmp_path / name
        p.write_text(text)
        _fails(capsys, base + ["--supports", str(p)], name, needle)
    _fails(capsys, base, "--supports")  # neither --supports nor a forces file with supports
    _fails(capsys, base + ["--supports", str(tmp_path / "none.txt")], "no such supports file")


def test_supports_from_a_plain_text_file_and_bad_planes(vault_dir, tmp_path, capsys):
    surface = load_surface(vault_dir / "surface.obj")
    idx = np.unique(np.concatenate(surface.boundary_loops))
    p = tmp_path / "supports.txt"
    p.write_text(" ".join(str(i) for i in idx))
    out = tmp_path / "pf"
    assert (
        main(
            [
                "funicular",
                str(vault_dir / "surface.obj"),
                "--supports",
                str(p),
                "--load",
                "1",
                "--auto",
                "8",
                "--iterations",
                "3",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    assert report["design"]["supports"] == idx.size and report["design"]["forces"] == "compression"
    bad = tmp_path / "planes.json"
    bad.write_text('{"planes": [{"d": 0}]}')
    _fails(
        capsys,
        [
            "funicular",
            str(vault_dir / "surface.obj"),
            "--supports",
            "boundary",
            "--load",
            "1",
            "--planes",
            str(bad),
            "--out",
            str(tmp_path / "y"),
        ],
        "planes.json",
    )
    _fails(
        capsys,
        [
            "funicular",
            str(vault_dir / "surface.obj"),
            "--supports",
            "boundary",
            "--load",
            "0",
            "--auto",
            "4",
            "--out",
            str(tmp_path / "y"),
        ],
        "--load",
    )
    _fails(
        capsys, ["formfind", str(tmp_path / "nope.obj"), "--out", str(tmp_path / "z")], "nope.obj"
    )


def test_funicular_pq_on_a_surface_that_is_not_self_airy(tmp_path):
    """P+PQ+F (Fig. 13) through the command: an elliptic paraboloid z = c − u²/a − w²/b (axes
    turned by 25°) carrying its plan load by an isotropic thrust, so Φ ∝ u² + w² is not an
    affine image of z; --auto with --pq puts the planes along the common conjugate net."""
    from app.io.surfaces import save_surface
    from solver.core.mesh import QuadMesh
    from solver.core.surface import TriangleSurface

    ang, a, b, c = np.radians(25.0), 12.0, 24.0, 3.0
    nu, nw, lu, lw = 20, 16, 10.0, 8.0
    U, W = np.meshgrid(
        np.linspace(-lu / 2, lu / 2, nu + 1), np.linspace(-lw / 2, lw / 2, nw + 1), indexing="ij"
    )
    X, Y = np.cos(ang) * U - np.sin(ang) * W, np.sin(ang) * U + np.cos(ang) * W
    g = QuadMesh.from_grid(np.stack([X, Y, c - U**2 / a - W**2 / b], axis=2))
    hu, hw = lu / nu, lw / nw
    thrust = hu * hw / (2 * hu * hw / a + 2 * hu * hw / b)
    d = g.vertices[g.edges[:, 1]] - g.vertices[g.edges[:, 0]]
    along_u = np.abs(-d[:, 0] * np.sin(ang) + d[:, 1] * np.cos(ang)) < 1e-9
    w = np.where(along_u, thrust * hw / hu, thrust * hu / hw)
    supports = np.flatnonzero(g.boundary_vertex_mask)
    loads = g.vertex_areas(plan=True)
    assert _residual(g.vertices, g.edges, w, supports, dict(enumerate(loads))).max() < 1e-10
    save_surface(
        tmp_path / "ellipse.obj", TriangleSurface(g.vertices, g.triangulated(), name="ellipse")
    )
    free = np.setdiff1d(np.arange(g.n_vertices), supports)
    (tmp_path / "forces.json").write_text(
        json.dumps(
            {
                "edges": [[int(i), int(j), float(x)] for (i, j), x in zip(g.edges, w, strict=True)],
                "supports": supports.tolist(),
                "loads": [[int(i), float(loads[i])] for i in free],
            }
        )
    )
    out = tmp_path / "pf"
    assert (
        main(
            [
                "funicular",
                str(tmp_path / "ellipse.obj"),
                "--forces",
                str(tmp_path / "forces.json"),
                "--load",
                "1",
                "--auto",
                "13",
                "--pq",
                "--edge-length",
                "0.7",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    assert report["airy"]["fit_rms_over_diagonal"] > 0.005  # not self-Airy
    assert report["common_conjugate"]["used"]
    # on its walls: cut to them, the panels there triangles (mesh.obj holds polygons)
    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    assert report["boundary"]["trimmed"] and report["boundary"]["wall_struts"] > 0
    assert mesh.n_polygons > 0 and all(len(p) == 3 for p in mesh.polygons)
    assert abs(report["boundary"]["area_ratio"] - 1.0) <= 0.02
    e, w1, supp1, loads1 = _forces(json.loads((out / "forces.json").read_text()))
    assert _residual(mesh.vertices, e, w1, supp1, loads1).max() < TARGET
    assert report["delta_f_max"] < TARGET and report["delta_P_max"] < TARGET
    assert report["targets_met"] and report["targets"]["delta_f"] and (w1 > 0).all()


def test_funicular_pq_on_the_vault_meets_the_targets_with_the_default_iterations(
    vault_dir, tmp_path
):
    """20 iterations a pass stopped at equilibrium 1.0e-3 and δ_f 3.2e-3; passes now continue
    until the targets are met (within 10 × 20 iterations), and the report says how many ran."""
    out = tmp_path / "pq"
    assert (
        main(
            [
                "funicular",
                str(vault_dir / "surface.obj"),
                "--forces",
                str(vault_dir / "forces.json"),
                "--load",
                "1",
                "--auto",
                "12",
                "--pq",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    assert report["targets_met"] and report["converged"], report["message"]
    assert report["delta_f_max"] < 1e-6 and report["equilibrium_max_over_mean_load"] < 1e-6
    assert report["delta_P_max"] < 1e-6 and report["distance_mean_over_diagonal"] < 2e-3
    assert 20 < report["iterations"] <= 300 and report["optimizer_passes"] >= 2
    capped = tmp_path / "capped"
    assert (
        main(
            [
                "funicular",
                str(vault_dir / "surface.obj"),
                "--forces",
                str(vault_dir / "forces.json"),
                "--load",
                "1",
                "--auto",
                "12",
                "--pq",
                "--max-iterations",
                "20",
                "--out",
                str(capped),
            ]
        )
        == 0
    )
    report = json.loads((capped / "report.json").read_text())
    # the cap holds for the weighted iterations; the constraint phase runs after them, and the
    # report calls the run converged only when the constraints and the closeness both hold
    assert report["iterations"] - report["constraint_phase_iterations"] <= 20
    assert report["constraint_phase_iterations"] >= 1
    holds = (
        max(
            report["equilibrium_max_over_mean_load"],
            report["delta_P_max"],
            report["delta_f_max"],
        )
        <= 1e-6
        and report["distance_mean_over_diagonal"] <= 2e-3
    )
    assert report["converged"] == holds, report["message"]


def test_funicular_auto_on_the_vault_follows_its_sides(vault_dir, tmp_path):
    out = tmp_path / "pf"
    assert (
        main(
            [
                "funicular",
                str(vault_dir / "surface.obj"),
                "--forces",
                str(vault_dir / "forces.json"),
                "--load",
                "1",
                "--auto",
                "9",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    info = report["boundary_conforming"]
    assert info["supported_boundary"] and info["U_lines"] == 9
    assert report["V"] == info["U_lines"] * info["V_lines"] and report["targets_met"]
    mesh = read_quad_mesh(out / "mesh.obj")
    assert np.allclose(np.ptp(mesh.vertices[:, :2], axis=0), [12.0, 8.0])
    for plane in report["planes"]:  # vertical, across the 12 m side
        assert abs(plane["normal"][2]) < 1e-12 and abs(abs(plane["normal"][0]) - 1.0) < 1e-6


def test_funicular_on_an_elliptical_vault_is_cut_to_its_walls(tmp_path):
    """A vault on its walls over an elliptical plan (an irregular Delaunay triangulation): the
    mesh reaches the walls, every vertex on them a support, and the files follow it (polygons in
    mesh.obj and airy.obj, one reciprocal vertex per face of either kind)."""
    from app.io.surfaces import save_surface
    from resources.designs import ellipse, funicular_vault

    design, _, _, _ = funicular_vault(ellipse(), name="ellipse vault")
    path = tmp_path / "vault.obj"
    save_surface(path, design)
    out = tmp_path / "pf"
    argv = ["funicular", str(path), "--supports", "boundary", "--load", "1", "--auto", "12"]
    assert main([*argv, "--out", str(out)]) == 0
    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    assert mesh.n_polygons > 0
    report = json.loads((out / "report.json").read_text())
    b = report["boundary"]
    assert_on_the_walls(b)
    assert report["targets_met"] and report["polygons"] == mesh.n_polygons
    e, w, supports, loads = _forces(json.loads((out / "forces.json").read_text()))
    assert np.array_equal(e, mesh.edges)
    assert _residual(mesh.vertices, e, w, supports, loads).max() < TARGET
    assert np.isin(np.flatnonzero(mesh.boundary_vertex_mask), supports).all()
    # the Airy surface on the same faces, quads and polygons: isotropic angles = w × plan length
    airy = read_quad_mesh(out / "airy.obj", polygons=True)
    assert np.array_equal(airy.faces, mesh.faces)
    assert [p.tolist() for p in airy.polygons] == [p.tolist() for p in mesh.polygons]
    av = airy.vertices
    beta = isotropic_angles(av, mesh.face_lists(), av[:, 2], edges=e)
    plan = np.linalg.norm(mesh.vertices[e[:, 1], :2] - mesh.vertices[e[:, 0], :2], axis=1)
    inner = ~mesh.boundary_edge_mask
    assert np.allclose(beta[inner], (w * plan)[inner], rtol=0, atol=1e-2 * (w * plan).max())
    rv, rl, _ = _read_obj_lines(out / "reciprocal.obj")
    assert rv.shape[0] == mesh.n_faces + mesh.n_polygons and rl.shape[0] == inner.sum()
    # --no-trim: whole quads inside the walls
    assert main([*argv, "--no-trim", "--out", str(tmp_path / "whole")]) == 0
    whole = json.loads((tmp_path / "whole" / "report.json").read_text())
    assert not whole["boundary"]["trimmed"] and whole["polygons"] == 0


def _read_obj_lines(path):
    v, lines = [], []
    for line in path.read_text().splitlines():
        tag, *rest = line.split() or ["#"]
        if tag == "v":
            v.append([float(x) for x in rest])
        elif tag == "l":
            lines.append([int(x) - 1 for x in rest])
    return np.array(v), np.array(lines, np.int64), None


@pytest.fixture(scope="module")
def ellipse_vault_dir(tmp_path_factory):
    """A compression vault on an elliptical plan's walls, form-found on an irregular
    triangulation (resources.designs), as surface.obj and forces.json."""
    from app.io.results import forces_document, write_json
    from app.io.surfaces import save_surface
    from resources.designs import funicular_designs

    out = tmp_path_factory.mktemp("ellipse_vault")
    surface, w, walls, loads = funicular_designs()["ellipse"]
    save_surface(out / "surface.obj", surface)
    write_json(out / "forces.json", forces_document(surface.edges, w, walls, loads))
    return out


def test_pp_f_makes_both_families_planar_and_balanced(ellipse_vault_dir, tmp_path, capsys):
    """``funicular --pp`` (PP+F, Table 3): the P+F mesh of an elliptical vault and its forces
    optimised until the V beams are planar (vertical planes) too, still balanced, in
    compression, the supports on the walls; the report says how far the shape moved."""
    out = tmp_path / "ppf"
    argv = [
        "funicular",
        str(ellipse_vault_dir / "surface.obj"),
        "--forces",
        str(ellipse_vault_dir / "forces.json"),
        "--load",
        "1",
        "--auto",
        "12",
        "--pp",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    assert "PP+F" in capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    pp = report["pp"]
    assert report["targets_met"] and pp["meets_targets"]
    assert max(pp["delta_P_max"].values()) < TARGET
    # the P+F mesh's V lines were not planar: PP+F changed the mesh
    assert report["pf"]["delta_P_V_beams_max"] > 5 * TARGET
    assert pp["v_beams"] >= 5 and pp["supports"] == "slide along the walls"
    assert pp["supports_off_walls_max_over_diagonal"] < 1e-6
    assert 0 < pp["shape_moved"]["from_pf_mean_over_diagonal"] < 0.05
    assert pp["shape_moved"]["distance_to_design_mean_over_diagonal"] < 0.05
    # checked again on the files, as a fabricator reads them
    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    v = mesh.vertices
    e, w, supports, loads = _forces(json.loads((out / "forces.json").read_text()))
    assert _residual(v, e, w, supports, loads).max() < TARGET
    assert (w > 0).all()
    fams = {
        f["name"]: f["polylines"]
        for f in json.loads((out / "polylines.json").read_text())["families"]
    }
    for name in ("U", "V"):
        planar = [pl for pl in fams[name] if "plane" in pl]
        assert len(planar) >= 5, name
        for pl in planar:
            n, o = np.array(pl["plane"]["normal"]), pl["plane"]["offset"]
            assert abs(n[2]) < 1e-9  # vertical planes: a grid of arches in plan
            span = np.ptp(v[pl["vertices"]], axis=0).max()
            assert np.abs(v[pl["vertices"]] @ n - o).max() < TARGET * span


def test_pp_f_and_pq_together_are_refused(vault_dir, tmp_path, capsys):
    _fails(
        capsys,
        [
            "funicular",
            str(vault_dir / "surface.obj"),
            "--forces",
            str(vault_dir / "forces.json"),
            "--load",
            "1",
            "--auto",
            "10",
            "--pp",
            "--pq",
            "--out",
            str(tmp_path / "o"),
        ],
        "--pp or --pq",
    )
