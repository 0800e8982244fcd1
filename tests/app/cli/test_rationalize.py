"""``planarlines rationalize`` and ``planarlines example``: files, figures, refusals."""

import json
import subprocess
import sys

import numpy as np
import pytest

from app.io.results import read_quad_mesh
from app.io.surfaces import load_surface
from app.main import main
from resources import example_path
from solver.core.metrics import distance_to_reference, face_planarity, polygon_planarity


def test_rationalize_with_picked_planes_writes_everything(tmp_path):
    planes = tmp_path / "planes.json"
    planes.write_text(json.dumps([{"d": -8, "theta": 0}, {"d": 8, "theta": 4}]))
    out = tmp_path / "out"
    code = main(
        [
            "rationalize",
            str(example_path("saddle")),
            "--planes",
            str(planes),
            "--n-planes",
            "10",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    for name in ("mesh.obj", "polylines.json", "report.json", "heatmap.png", "heatmap.npz"):
        assert (out / name).stat().st_size > 0
    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    report = json.loads((out / "report.json").read_text())
    assert report["delta_f_max"] < 1e-3 and report["delta_P_max"]["U"] < 1e-3
    assert report["distance_mean_over_diagonal"] < 5e-3
    assert set(report["seconds"]) >= {"curvature", "quality_map", "planes", "remesh", "optimize"}
    # the 10 planes picked from -8 to 8, continued at their spacing to the saddle's boundary
    # (its plan reaches past 13 m) so that the mesh covers the design
    added = report["family"]["continued_past_the_ends"]
    assert report["family"]["n_planes"] == 10 and added >= 4
    assert len(report["planes"]) == 10 + added
    assert report["boundary"]["area_ratio"] > 0.98
    fam = json.loads((out / "polylines.json").read_text())["families"]
    u = fam[0]
    assert u["name"] == "U"
    planar = [pl for pl in u["polylines"] if "plane" in pl]
    assert len(planar) == len(u["polylines"]) > 0
    for pl in planar:
        n = np.array(pl["plane"]["normal"])
        assert abs(n[2]) < 1e-12  # vertical
        assert np.abs(mesh.vertices[pl["vertices"]] @ n - pl["plane"]["offset"]).max() < 1e-2
    hm = np.load(out / "heatmap.npz")
    assert hm["values"].shape == (hm["theta"].size, hm["d"].size) == (180, 200)
    assert np.all(np.isnan(hm["values"]) == hm["miss"])


def test_auto_and_free_planes(tmp_path):
    out = tmp_path / "out"
    assert (
        main(
            [
                "rationalize",
                str(example_path("dome")),
                "--auto",
                "8",
                "--free-planes",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    assert report["plane_mode"] == "free" and "auto" in report


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "app", *args], capture_output=True, text=True, check=False
    )


@pytest.mark.parametrize(
    ("planes_text", "needle"),
    [
        ("not json", "not valid JSON"),
        ("[]", "non-empty list"),
        ('[{"d": 1}]', "needs either"),
        ('[{"d": "x", "theta": 3}]', "non-numeric"),
        ('[{"d": 1, "theta": 3}, {"normal": [1, 0, 0], "offset": 2}]', "mixes"),
    ],
)
def test_bad_planes_files(tmp_path, planes_text, needle):
    planes = tmp_path / "planes.json"
    planes.write_text(planes_text)
    res = _run(
        "rationalize",
        str(example_path("dome")),
        "--planes",
        str(planes),
        "--out",
        str(tmp_path / "o"),
    )
    assert res.returncode == 2
    last = res.stderr.strip().splitlines()[-1]
    assert needle in last and "Traceback" not in res.stderr


def test_no_single_family_goes_to_sectors_around_a_singularity(tmp_path):
    """The lilium roof has no family of vertical planes running boundary to boundary; with
    --auto K the command says so and makes the mesh in sectors around a singular vertex
    (the paper's Fig. 8), within the targets, recomputed here from the written files."""
    out = tmp_path / "o"
    res = _run("rationalize", str(example_path("lilium")), "--auto", "12", "--out", str(out))
    assert res.returncode == 0, res.stderr
    report = json.loads((out / "report.json").read_text())
    sectors = report["sectors"]
    assert "asymptotic direction" in sectors["reason"]
    assert [s["valence"] for s in sectors["singularities"] if s["centre"]] == [sectors["valence"]]
    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    assert mesh.n_faces > 100
    v = mesh.vertices
    assert face_planarity(v, mesh.faces).max() <= 1e-3
    assert polygon_planarity(v, mesh.polygons).max() <= 1e-3
    doc = json.loads((out / "polylines.json").read_text())
    planar = [p for p in doc["families"][0]["polylines"] if p.get("plane")]
    assert len(planar) == report["planar_polylines"]
    for p in planar:  # every piece lies in its vertical plane
        n, o = np.asarray(p["plane"]["normal"]), p["plane"]["offset"]
        assert abs(n[2]) < 1e-12
        assert np.abs(v[p["vertices"]] @ n - o).max() <= 1e-3 * report["edge_length_target"]
    surface = load_surface(example_path("lilium"))
    d = distance_to_reference(v, surface.vertices, surface.faces)
    assert d.mean() <= 5e-3 * surface.bbox_diagonal
    assert abs(report["boundary"]["area_ratio"] - 1.0) <= 0.05


@pytest.mark.parametrize(
    ("name", "theta", "needles"),
    [("lilium", 5.6, ("flipped",)), ("saddle", 45, ("delta_f", "flipped", "covering only"))],
)
def test_a_bad_family_gives_no_broken_mesh(tmp_path, name, theta, needles):
    # lilium: a plane family near asymptotic directions folds faces; saddle at 45 degrees: the
    # planes contain the asymptotic directions (the rulings), so no PQ mesh can follow them:
    # its faces stay non-planar, or fold where the constraint phase makes them planar
    planes = tmp_path / "planes.json"
    planes.write_text(json.dumps([{"d": 0, "theta": theta}]))
    out = tmp_path / "o"
    res = _run("rationalize", str(example_path(name)), "--planes", str(planes), "--out", str(out))
    assert res.returncode == 2
    last = res.stderr.strip().splitlines()[-1]
    assert any(n in last for n in needles) and "asymptotic" in last
    assert not (out / "mesh.obj").exists()
    assert json.loads((out / "report.json").read_text())["status"] == "failed"


def test_broken_surface_file(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
    res = _run("rationalize", str(bad), "--auto", "5", "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "bad.obj" in res.stderr


def test_example_command_writes_a_screenshot(tmp_path):
    out = tmp_path / "ex"
    res = _run("example", "--out", str(out))
    assert res.returncode == 0, res.stderr
    png = out / "screenshot.png"
    assert png.stat().st_size > 10000
    import pyvista as pv

    img = pv.read(str(png))
    arr = np.asarray(img.point_data[img.point_data.keys()[0]])
    assert arr.std() > 10  # not a blank image


def test_planes_parallel_to_sun_directions(tmp_path):
    # light from the east in the morning to the west in the evening, the beams' planes contain
    # it and the north-south axis; the planes fan out upwards, so consecutive ones meet below
    # the ground and the envelope condition holds
    phi = np.radians(np.linspace(115, 65, 12))
    dirs = np.stack([np.cos(phi), 0 * phi, -np.sin(phi)], 1)
    points = np.stack([np.linspace(-11, 11, 12), np.zeros(12), np.zeros(12)], 1)
    planes = tmp_path / "sun.json"
    planes.write_text(
        json.dumps({"sun": dirs.tolist(), "points": points.tolist(), "axis": [0, 1, 0]})
    )
    out = tmp_path / "out"
    assert (
        main(
            [
                "rationalize",
                str(example_path("dome")),
                "--planes",
                str(planes),
                "--free-planes",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    assert report["family"]["n_planes"] == 12 and not report["family"]["vertical"]
    assert report["delta_P_constrained_max"] < 1e-3 and report["delta_f_max"] < 1e-3
    # each planar polyline's plane still contains (nearly) its light direction
    fam = json.loads((out / "polylines.json").read_text())["families"][0]
    normals = np.array([pl["plane"]["normal"] for pl in fam["polylines"] if "plane" in pl])
    assert np.abs(normals[:, 1]).max() < 0.05  # the north-south axis lies in every plane


def test_rationalize_converges_to_the_tolerance_and_reports_it(tmp_path):
    out = tmp_path / "out"
    assert main(["rationalize", str(example_path("wave")), "--auto", "12", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "converged" and report["converged"], report["message"]
    assert report["tolerance"] == 1e-6
    assert report["delta_f_max"] <= 1e-6 and report["delta_P_constrained_max"] <= 1e-6
    assert report["distance_mean_over_diagonal"] <= 2e-3
    assert report["constraint_phase_iterations"] >= 1
    assert report["iterations"] < 100  # stopped when converged, not at the cap
    assert report["worst_constraint"]["max"] <= 1e-6
    assert report["constraints"]["pq"]["measure"] == "delta_f"
    # the mesh file carries the exact geometry: δ_f of the file is the report's
    from solver.core.metrics import face_planarity, polygon_planarity

    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    assert face_planarity(mesh.vertices, mesh.faces).max() <= 1e-6
    assert report["polygons"] == mesh.n_polygons > 0  # cut to the boundary: polygons there
    assert polygon_planarity(mesh.vertices, mesh.polygons).max() <= 1e-6


def test_rationalize_penalty_only_says_it_stalled_and_where(tmp_path):
    out = tmp_path / "out"
    res = _run(
        "rationalize",
        str(example_path("wave")),
        "--auto",
        "12",
        "--penalty-only",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "stalled" and not report["converged"]
    worst = report["worst_constraint"]
    assert worst["max"] > 1e-6 and ("face" in worst or "plane" in worst)
    assert "stalled" in res.stderr and "tolerance 1e-06" in res.stderr


@pytest.mark.parametrize("value", ["0", "-1", "nan", "abc"])
def test_a_bad_tolerance_is_one_line_and_exit_2(tmp_path, value):
    res = _run(
        "rationalize",
        str(example_path("wave")),
        "--auto",
        "12",
        "--tolerance",
        value,
        "--out",
        str(tmp_path / "o"),
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--tolerance" in lines[0] and "Traceback" not in res.stderr


def test_a_fine_surface_is_simplified_before_the_pipeline(tmp_path, capsys):
    """A 28,800-triangle roof with --reference-triangles 6000: the pipeline runs on the
    simplified surface (the report says so and by how much it moved), the mesh meets the
    tolerances and its distance to the given surface stays small; 0 keeps it as given."""
    from app.io.surfaces import load_surface, save_surface
    from solver.core.metrics import distance_to_reference
    from tests.solver.surfaces import height_field

    surface = height_field(lambda x, y: 3.0 - 0.01 * x**2 - 0.02 * y**2, n=121, half=10.0)
    path = tmp_path / "fine.ply"
    save_surface(path, surface)
    out = tmp_path / "out"
    argv = ["rationalize", str(path), "--auto", "8", "--reference-triangles", "6000"]
    assert main([*argv, "--out", str(out)]) == 0
    assert "simplified to" in capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    ref = report["reference"]
    assert ref["simplified"] and ref["given_triangles"] == 28_800 and ref["triangles"] <= 6000
    assert report["reference_triangles"] == ref["triangles"]
    assert ref["deviation_max_over_diagonal"] <= 1e-4
    assert report["meets_tolerances"] and report["boundary"]["area_ratio"] > 0.98
    given = load_surface(path)
    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    d = distance_to_reference(mesh.vertices, given.vertices, given.faces)
    assert d.mean() / given.bbox_diagonal < 5e-3
    kept = tmp_path / "kept"
    assert main([*argv[:-1], "0", "--out", str(kept)]) == 0
    assert not json.loads((kept / "report.json").read_text())["reference"]["simplified"]


def test_orthogonal_p90_on_a_roof_with_no_pq_family(tmp_path):
    """``--orthogonal``: P+90° on the lilium roof that P+PQ refuses (see above); the report
    gives the midline angles, the files hold the mesh and its boundary-to-boundary polylines."""
    out = tmp_path / "out"
    res = _run(
        "rationalize",
        str(example_path("lilium")),
        "--auto",
        "12",
        "--orthogonal",
        "--screenshot",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    assert "P+90°" in res.stdout and "midlines within" in res.stdout
    report = json.loads((out / "report.json").read_text())
    mid = report["midline_deviation_deg"]
    assert report["faces"] == "orthogonal" and report["meets_tolerances"]
    assert mid["mean"] <= 0.5 and mid["max"] <= 2.0
    assert len(mid["histogram"]["counts"]) == len(mid["histogram"]["edges_deg"]) - 1
    assert report["delta_P_constrained_max"] <= 1e-3
    assert report["energies"].get("orth") is not None and "pq" not in report["energies"]
    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    assert mesh.n_faces == report["quads"] and mesh.n_polygons == report["polygons"]
    assert (out / "screenshot.png").stat().st_size > 10_000


def test_orthogonal_without_its_weight_is_one_line_and_exit_2(tmp_path):
    res = _run(
        "rationalize",
        str(example_path("dome")),
        "--auto",
        "8",
        "--orthogonal",
        "--weights",
        "orth=0",
        "--out",
        str(tmp_path / "o"),
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "orth" in lines[0]


def _monkey_obj(tmp_path):
    from resources.designs import singular_designs
    from resources.make_examples import write_obj

    path = tmp_path / "monkey.obj"
    write_obj(path, singular_designs()["monkey"])
    return path


def test_singularity_and_sectors_from_the_command_line(tmp_path):
    surface = _monkey_obj(tmp_path)
    out = tmp_path / "o"
    res = _run(
        "rationalize", str(surface), "--auto", "12", "--singularity", "0.5", "0",
        "--sectors", "6", "--out", str(out),
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "planar pieces around a singular vertex (valence 6" in res.stdout
    sectors = json.loads((out / "report.json").read_text())["sectors"]
    assert sectors["reason"] == "asked for"
    assert sectors["centre"] == [0.5, 0.0] and sectors["valence"] == 6


def test_a_vault_around_a_courtyard_from_the_command_line(tmp_path):
    """The courtyard vault, --auto 12: a pencil of planes radiating from the courtyard (the
    command failed before: no centre on the roof), said as such, not "around a singular
    vertex ()"."""
    from resources.designs import funicular_designs
    from resources.make_examples import write_obj

    surface = tmp_path / "courtyard_vault.obj"
    write_obj(surface, funicular_designs()["courtyard"][0])
    out = tmp_path / "o"
    res = _run("rationalize", str(surface), "--auto", "12", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "a pencil of 16 meridian planes around (" in res.stdout
    assert "in a courtyard, 16 planar pieces" in res.stdout and "vertex ()" not in res.stdout
    report = json.loads((out / "report.json").read_text())
    assert abs(report["boundary"]["area_ratio"] - 1.0) <= 0.02


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (
            [
                "--auto",
                "12",
                "--singularity",
                "-6",
                "0",
                "--singularity",
                "6",
                "0",
                "--sectors",
                "5",
            ],
            "with several singularities",
        ),
        (
            ["--auto", "12", "--singularity", "-6", "0", "--singularity", "99", "0"],
            "not inside the design",
        ),
        (["--auto", "12", "--sectors", "13"], "--sectors"),
        (["--auto", "12", "--singularity", "99", "0"], "not inside the design"),
        (["--planes", "PLANES", "--sectors", "6"], "go with --auto K"),
    ],
)
def test_bad_singularity_options(tmp_path, extra, needle):
    surface = _monkey_obj(tmp_path)
    planes = tmp_path / "planes.json"
    planes.write_text(json.dumps([{"d": 0, "theta": 0.3}]))
    extra = [str(planes) if a == "PLANES" else a for a in extra]
    res = _run("rationalize", str(surface), *extra, "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert needle in lines[-1] and "Traceback" not in res.stderr


def test_two_singularities_from_the_command_line(tmp_path):
    """Two --singularity X Y: the twin hills meshed around both (a chain of two singular
    vertices, solver.pq.chain), each planar piece its own polyline with its plane."""
    from resources.designs import TWIN_CENTRES, twin_designs
    from resources.make_examples import write_obj

    surface = tmp_path / "twin_hills.obj"
    write_obj(surface, twin_designs()["twin hills"])
    out = tmp_path / "o"
    (a, b), (c, d) = TWIN_CENTRES
    res = _run(
        "rationalize", str(surface), "--auto", "16", "--singularity", str(a), str(b),
        "--singularity", str(c), str(d), "--out", str(out),
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "planar pieces around 2 singular vertices" in res.stdout
    report = json.loads((out / "report.json").read_text())
    sectors = report["sectors"]
    assert sectors["kind"] == "chain" and sectors["reason"] == "asked for"
    centres = [s for s in sectors["singularities"] if s["centre"]]
    assert len(centres) == 2 and all(s["valence"] != 4 for s in centres)
    # the designer's vertices stay where they were put (the second on the first's lattice)
    at = np.array([s["position"][:2] for s in centres])
    gap = np.linalg.norm(at[:, None, :] - np.asarray(TWIN_CENTRES)[None], axis=2).min(axis=0)
    assert gap[0] < 1e-9 and gap[1] < 0.5 * report["edge_length_target"]
    assert report["delta_f_max"] <= 1e-3 and report["delta_P_constrained_max"] <= 1e-3
    assert report["distance_mean_over_diagonal"] <= 5e-3 and report["quads"] > 100
    doc = json.loads((out / "polylines.json").read_text())
    with_plane = [e for f in doc["families"] for e in f["polylines"] if "plane" in e]
    assert len(with_plane) == sectors["planar_pieces"] == len(report["planes"])
