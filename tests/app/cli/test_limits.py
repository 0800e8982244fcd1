"""Hostile input: one absurd number or one malformed JSON value is exit 2 and one line.

Each input here would, without its check, allocate gigabytes, run for hours or end in an
internal error (exit 1): an edge length of 1e-9 m on the saddle asks for 10^11 vertices,
10^9 planes for arrays of 8 GB, JSON nested 10^5 deep for a RecursionError.
"""

import json
import re
import warnings

import numpy as np
import pytest

from app.cli import Command
from app.cli import main as cli_main
from app.cli.limits import MAX_PLANES, MAX_VERTICES, check_plane_spec
from app.io import results
from app.io.planes_file import load_planes_file
from app.io.surfaces import load_surface, save_surface
from app.main import main
from resources import example_path
from solver.core.errors import InputError
from solver.core.planes import PlaneFamily, family_parallel_to_directions
from solver.core.surface import TriangleSurface

SADDLE = str(example_path("saddle"))
DEEP = "[" * 100_000 + "]" * 100_000


def _write(path, doc) -> str:
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return str(path)


def _refused(capsys, argv, *needles) -> str:
    """Exit 2 with exactly one line on stderr (progress lines go to stdout), naming the needles."""
    code = main(argv)
    lines = capsys.readouterr().err.splitlines()
    assert code == 2, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith("planarlines: error: "), lines[0]
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def out(tmp_path):
    return str(tmp_path / "out")


# ------------------------------------------------------------------ one number, far too large
def test_an_edge_length_longer_than_the_surface(capsys, out):
    argv = ["rationalize", SADDLE, "--auto", "6", "--edge-length", "1e308", "--out", out]
    _refused(capsys, argv, "--edge-length 1e+308", "longer than the surface")


@pytest.mark.parametrize("edge", ["1e-9", "1e-6"])
def test_a_tiny_edge_length_is_refused_with_the_least_that_works(capsys, out, edge):
    line = _refused(
        capsys,
        ["rationalize", SADDLE, "--auto", "6", "--edge-length", edge, "--out", out],
        f"--edge-length {float(edge):g}",
        "vertices",
        f"limit {MAX_VERTICES:,}",
    )
    least = float(re.search(r"use --edge-length (\S+) or more", line).group(1))
    assert 1e-6 < least < 1.0


FUNICULAR = ["funicular", SADDLE, "--supports", "boundary", "--load", "1"]


def test_funicular_edge_length(capsys, tmp_path, out):
    picks = _write(tmp_path / "picks.json", [{"d": 0, "theta": 30}])
    argv = [*FUNICULAR, "--planes", picks, "--edge-length", "1e-9", "--out", out]
    _refused(capsys, argv, "--edge-length 1e-09", "or more")


def test_funicular_auto_planes_make_square_quads(capsys, out):
    # without an edge length the quads are as long as the planes' spacing: K² vertices
    argv = [*FUNICULAR, "--auto", str(MAX_PLANES), "--out", out]
    line = _refused(capsys, argv, f"--auto: {MAX_PLANES:,} planes", "vertices")
    most = int(re.search(r"use at most ([\d,]+) planes", line).group(1).replace(",", ""))
    assert 2 < most < MAX_PLANES


def test_the_suggested_edge_length_passes_the_check():
    surface = load_surface(SADDLE)
    for spec in ({"auto": 6}, {"picks": ((0.0, 0.5),)}):
        kw = {"planes_file": "P.json", "n_planes_option": False, "default_edge_length": 1.0}
        with pytest.raises(InputError, match="or more") as exc:
            check_plane_spec(surface, spec, edge_length=1e-9, **kw)
        least = float(re.search(r"use --edge-length (\S+) or more", str(exc.value)).group(1))
        check_plane_spec(surface, spec, edge_length=least, **kw)  # does not raise


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["rationalize", SADDLE, "--auto", "1000000000"], "--auto"),
        (["rationalize", SADDLE, "--auto", "6", "--iterations", "1000000000"], "--iterations"),
        (["rationalize", SADDLE, "--auto", "6", "--weights", "pp=1e308"], "--weights"),
        (["rationalize", SADDLE, "--auto", "6", "--weights", "pp=inf"], "'pp'"),
        (["rationalize", SADDLE, "--auto", "6", "--n-planes", "9" * 5000], "--n-planes"),
        (
            [
                "funicular",
                SADDLE,
                "--supports",
                "boundary",
                "--load",
                "1",
                "--auto",
                "6",
                "--max-iterations",
                "1000000000",
            ],
            "--max-iterations",
        ),
        (["formfind", "--grid", "3000", "3000"], "--grid 3000 3000"),
        (["formfind", "--grid", "2", "100000000"], "--grid"),
        (["formfind", "--grid", "100000", "2"], "--grid"),
        (["formfind", "--grid", "1", "1"], "--grid"),
    ],
)
def test_absurd_arguments(capsys, out, argv, needle):
    _refused(capsys, [*argv, "--out", out], needle)


@pytest.mark.parametrize("samples", [("3000", "3000"), ("100000", "100000"), ("2", "200000")])
def test_wunderlich_samples(capsys, tmp_path, out, samples):
    curve = _write(tmp_path / "curve.json", {"points": [[0, 0, 0], [5, 1, 0], [10, 0, 0]]})
    argv = ["wunderlich", "--curve", curve, "--origin", "5", "-5", "--a0", "-0.1", "--a1", "1"]
    _refused(capsys, [*argv, "--samples", *samples, "--out", out], "--samples", "limit")


def test_optimize_iterations_and_pieces(capsys, tmp_path, out):
    from app.io.results import write_quad_obj
    from solver.core.mesh import QuadMesh

    u = np.linspace(-1, 1, 6)
    x, y = np.meshgrid(10 * u, 8 * u, indexing="ij")
    mesh = QuadMesh.from_grid(np.stack([x, y, 0.05 * x**2 - 0.04 * y**2], -1))
    path = str(tmp_path / "in.obj")
    write_quad_obj(path, mesh.vertices, mesh.faces)
    _refused(capsys, ["optimize", path, "--iterations", "1000000000", "--out", out], "--iter")
    _refused(capsys, ["optimize", path, "--pieces", "1000000000", "--out", out], "--pieces")
    _refused(capsys, ["optimize", path, "--weights", "pp=1e308", "--out", out], "'pp'")


# ------------------------------------------------------------------ PLANES.json
def _picks(**extra):
    return {"planes": [{"d": 0, "theta": 0}, {"d": 5, "theta": 10}], **extra}


@pytest.mark.parametrize(
    ("doc", "needles"),
    [
        (_picks(n_planes=10**6), ("'n_planes'", f"{MAX_PLANES:,}")),
        (_picks(n_planes=10**9), ("'n_planes'",)),
        (_picks(n_planes="abc"), ("'n_planes'", "'abc'")),
        (_picks(n_planes=[3]), ("'n_planes'", "[3]")),
        (_picks(n_planes=7.5), ("'n_planes'", "7.5")),
        (_picks(n_planes=True), ("'n_planes'",)),
        (json.dumps(_picks()).replace("}]}", '}], "n_planes": NaN}'), ("NaN",)),
        (json.dumps(_picks()).replace("}]}", '}], "n_planes": 1e400}'), ("1e400",)),
        (json.dumps(_picks()).replace("}]}", f'}}], "n_planes": {"9" * 400}}}'), ("digits",)),
        (json.dumps(_picks()).replace("}]}", f'}}], "n_planes": {"9" * 5000}}}'), ("digits",)),
        (
            [{"normal": [1, 0, 0], "offset": -14 + 28 * k / 20_000} for k in range(20_000)],
            ("planes",),
        ),
        ([{"d": -10 + 20 * k / 1e5, "theta": 30} for k in range(100_000)], ("picks",)),
        (
            {
                "sun": [[np.cos(t), np.sin(t), -1] for t in np.linspace(0, 3, 20_000)],
                "points": [0, 0, 0],
            },
            ("planes", "20,000"),
        ),
        ({"sun": [[1e308, 0, 1e308]], "points": [[0, 0, 0]]}, ("sun direction 0",)),
        (
            [{"normal": [1e308, 1e308, 0], "offset": 1}, {"normal": [1, 0, 0], "offset": 2}],
            ("plane 0",),
        ),
        ({"sun": [[1, 0, "x"]], "points": [0, 0, 0]}, ("sun direction 0",)),
        ([{"normal": [0, 0, 0], "offset": 1}, {"normal": [1, 0, 0], "offset": 1}], ("plane 0",)),
        ([{"d": "3", "theta": 1}, {"d": 1, "theta": 1}], ("plane 0",)),
        (DEEP, ("nested",)),
    ],
)
def test_bad_planes_files(capsys, tmp_path, out, doc, needles):
    planes = _write(tmp_path / "P.json", doc)
    _refused(capsys, ["rationalize", SADDLE, "--planes", planes, "--out", out], "P.json", *needles)


def test_sun_directions_of_any_length_within_the_bound(tmp_path):
    doc = {"sun": [[1e9, 1e9, -1e9], [1e-300, -1e-300, -1e-300]], "points": [0, 0, 0]}
    planes = load_planes_file(_write(tmp_path / "P.json", doc))
    assert np.isfinite(planes["normals"]).all() and np.isfinite(planes["offsets"]).all()
    assert np.allclose(np.linalg.norm(planes["normals"], axis=1), 1.0)
    assert abs(planes["normals"][0] @ np.array([1, 1, -1])) < 1e-12  # contains the direction


def test_plane_families_take_directions_of_any_size():
    # the solver's side of the same input (the window, scripts): no overflow, no warning
    family = PlaneFamily([[0, 0, 1e308], [0, 0, 1]], [1e308, 2.0])
    assert np.allclose(family.normals, [[0, 0, 1], [0, 0, 1]]) and np.allclose(
        family.offsets, [1, 2]
    )
    assert np.allclose(PlaneFamily.parallel([1e308, 0, 0], [0, 1]).normals[:, 0], 1.0)
    assert np.isfinite(PlaneFamily.pencil([0, 0, 0], [0, 1e308, 0], [0.0, 0.5]).normals).all()
    sun = family_parallel_to_directions([[1e308, 1e308, -1e308], [1, -1, -1]], [0, 0, 0])
    assert np.isfinite(sun.normals).all()
    with pytest.raises(InputError, match="light direction 0 is zero or not finite"):
        family_parallel_to_directions([[np.inf, 0, 0], [1, 0, -1]], [0, 0, 0])


def test_a_json_file_over_the_size_limit_is_not_read(capsys, tmp_path, out, monkeypatch):
    monkeypatch.setattr(results, "MAX_INPUT_BYTES", 100)
    planes = _write(tmp_path / "P.json", [{"d": float(k), "theta": 0.0} for k in range(50)])
    _refused(capsys, ["rationalize", SADDLE, "--planes", planes, "--out", out], "P.json", "MB")


# ------------------------------------------------------------------ degenerate results
def _holed_grid(path, n=12, hole=(4, 8), size=10.0):
    """A 10 m square, slightly saddle-shaped, with a square hole in the middle."""
    u = np.linspace(0.0, size, n + 1)
    x, y = np.meshgrid(u, u, indexing="ij")
    v = np.stack([x, y, 0.05 * ((x - size / 2) ** 2 - (y - size / 2) ** 2)], -1).reshape(-1, 3)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    tris = []
    for i in range(n):
        for j in range(n):
            if hole[0] <= i < hole[1] and hole[0] <= j < hole[1]:
                continue
            a, b, c, d = idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]
            tris += [(a, b, c), (a, c, d)]
    save_surface(path, TriangleSurface(v, np.array(tris), name="holed"))
    return str(path)


@pytest.mark.parametrize("planes", ["--auto 3", "given"])
def test_a_grid_broken_by_a_hole_is_not_a_success(capsys, tmp_path, out, planes):
    """Without the cut to the boundary, three planes leave a broken ring of whole quads."""
    surface = _holed_grid(tmp_path / "holed.obj")
    if planes == "given":
        doc = [{"normal": [1, 0, 0], "offset": x} for x in (2.0, 5.0, 8.0)]
        args = ["--planes", _write(tmp_path / "P.json", doc)]
    else:
        args = planes.split()
    argv = ["rationalize", surface, *args, "--no-trim", "--out", out]
    _refused(capsys, argv, "of the design's area")
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["status"] == "failed" and report["area_covered"] < 0.5
    assert not (tmp_path / "out" / "mesh.obj").exists()


@pytest.mark.parametrize("planes", ["--auto 3", "given"])
def test_the_same_holed_roof_cut_to_its_boundary_is_covered(capsys, tmp_path, out, planes):
    surface = _holed_grid(tmp_path / "holed.obj")
    if planes == "given":
        doc = [{"normal": [1, 0, 0], "offset": x} for x in (2.0, 5.0, 8.0)]
        args = ["--planes", _write(tmp_path / "P.json", doc)]
    else:
        args = planes.split()
    assert main(["rationalize", surface, *args, "--out", out]) == 0
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    boundary = report["boundary"]
    assert report["status"] == "converged" and report["flipped_faces"] == 0
    assert abs(boundary["area_ratio"] - 1.0) < 0.02 and boundary["corners"] == 8
    assert (
        max(
            boundary["boundary_deviation_over_diagonal"][k]
            for k in ("design_to_mesh", "mesh_to_design")
        )
        < 0.01
    )


def test_horizontal_planes_on_the_saddle_are_refused(capsys, tmp_path, out):
    doc = [{"normal": [0, 0, 1], "offset": z} for z in (2.0, 4.0, 6.0, 8.0, 10.0)]
    planes = _write(tmp_path / "P.json", doc)
    _refused(capsys, ["rationalize", SADDLE, "--planes", planes, "--out", out])
    assert not (tmp_path / "out" / "mesh.obj").exists()


# ------------------------------------------------------------------ the other input files
@pytest.fixture
def vault(tmp_path):
    """A small form-found vault: surface.obj and forces.json."""
    folder = tmp_path / "vault"
    assert main(["formfind", "--size", "10", "8", "--grid", "8", "6", "--out", str(folder)]) == 0
    return folder


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (DEEP, "nested"),
        ('{"edges": [[0, 1, 1], [1e20, 1, 1]]}', "outside"),
        ('{"edges": [[0, 1, 1], [9223372036854775900, 1, 1]]}', "outside"),
        ('{"edges": [[0, 1, 1], [-3, 1, 1]]}', "outside"),
        ('{"edges": [[0, 1, 1]], "supports": [1e20]}', "outside"),
        ('{"edges": [[0, 1, 1]], "loads": [[1e20, 1]]}', "outside"),
        (f'{{"edges": [[0, 1, {"9" * 400}]]}}', "digits"),
        ('{"edges": [[0, 1, Infinity]]}', "Infinity"),
    ],
)
def test_bad_forces_files(capsys, vault, tmp_path, out, text, needle):
    forces = _write(tmp_path / "F.json", text)
    argv = ["funicular", str(vault / "surface.obj"), "--forces", forces, "--supports", "boundary"]
    _refused(capsys, [*argv, "--load", "1", "--auto", "4", "--out", out], "F.json", needle)


@pytest.mark.parametrize(
    ("text", "needle"),
    [("--3", "'--3'"), ("0 1 1e20", "'1e20'"), ("0 " + "9" * 5000, "found '999"), (DEEP, "nested")],
)
def test_bad_supports_files(capsys, vault, tmp_path, out, text, needle):
    supports = _write(tmp_path / "S.txt", text)
    argv = ["funicular", str(vault / "surface.obj"), "--supports", supports]
    _refused(capsys, [*argv, "--load", "1", "--auto", "4", "--out", out], "S.txt", needle)


def test_a_face_index_beyond_int64_in_a_surface(capsys, tmp_path, out):
    obj = tmp_path / "s.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n")
    _refused(capsys, ["rationalize", str(obj), "--auto", "3", "--out", out], "s.obj")


@pytest.fixture
def pp90_inputs(tmp_path):
    u = _write(tmp_path / "U.json", {"parallel": {"normal": [0, 0, 1], "offsets": [0, 1, 2, 3]}})
    v = _write(tmp_path / "V.json", {"parallel": {"normal": [1, 0, 0], "offsets": [0, 1, 2, 3]}})
    b = _write(tmp_path / "B.json", {"points": [[x, 0, 0] for x in range(4)]})
    return u, v, b


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        (DEEP, "nested"),
        ({"handles": [{"vertex": 1e20, "target": [0, 0, 0]}]}, "1e+20"),
        ({"fixed": [1e20]}, "'fixed'"),
        ('{"fixed": [99999999999999999999999999999999]}', "digits"),
        ({"iterations": 1_000_000_000}, "'iterations'"),
        ({"weights": {"fair": 1e308}}, "'weights'"),
        ({"piecewise": {"family": "U", "pieces": 1_000_000_000}}, "'piecewise'"),
    ],
)
def test_bad_edits_files(capsys, pp90_inputs, tmp_path, out, doc, needle):
    u, v, b = pp90_inputs
    edits = _write(tmp_path / "E.json", doc)
    argv = ["propagate", "--u-planes", u, "--v-planes", v, "--boundary", b, "--edit", edits]
    _refused(capsys, [*argv, "--out", out], "E.json", needle)


PENCIL = {"point": [0, 0, 0], "direction": [0, 1, 0], "angles_deg": np.linspace(0, 90, 20_000)}


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        (DEEP, "nested"),
        ({"pencil": {**PENCIL, "angles_deg": PENCIL["angles_deg"].tolist()}}, "20,000"),
        ({"parallel": {"normal": [0, 0, 1], "offsets": list(range(20_000))}}, "20,000"),
        ({"parallel": {"normal": [0, 0, 1e308], "offsets": [0, 1, 2, 3]}}, "beyond"),
    ],
)
def test_bad_plane_families(capsys, pp90_inputs, tmp_path, out, doc, needle):
    _, v, b = pp90_inputs
    u = _write(tmp_path / "U2.json", doc)
    argv = ["propagate", "--u-planes", u, "--v-planes", v, "--boundary", b, "--out", out]
    _refused(capsys, argv, "--u-planes U2.json", needle)


# ------------------------------------------------------------------ warnings
def _warning_command(category):
    def run(args):
        warnings.warn("numbers went wrong on the way to an error", category, stacklevel=1)
        raise InputError("the problem")

    return {"warn": Command(lambda sub: sub.add_parser("warn"), run)}


@pytest.mark.parametrize("category", [RuntimeWarning, FutureWarning])
def test_the_program_keeps_warnings_off_stderr(capsys, category):
    code = cli_main(["warn"], commands=_warning_command(category), quiet_warnings=True)
    assert code == 2
    assert capsys.readouterr().err.splitlines() == ["planarlines: error: the problem"]


def test_a_caller_passing_argv_keeps_its_warning_filters(capsys):
    # pytest turns warnings into errors: a warning in a command is then a failure, not hidden
    code = cli_main(["warn"], commands=_warning_command(RuntimeWarning))
    assert code == 1
    assert "RuntimeWarning" in capsys.readouterr().err
