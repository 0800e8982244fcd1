"""The headless conventions: files in --out, exit codes, one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from app.io.results import read_quad_mesh, write_quad_obj
from app.main import main
from solver.core.mesh import QuadMesh


@pytest.fixture
def quad_obj(tmp_path):
    rng = np.random.default_rng(0)
    n = 12
    u = np.linspace(-1, 1, n)
    x, y = np.meshgrid(10 * u, 8 * u, indexing="ij")
    p = np.stack([x, y, 0.05 * x**2 - 0.04 * y**2], -1) + rng.normal(scale=0.05, size=(n, n, 3))
    m = QuadMesh.from_grid(p)
    path = tmp_path / "in.obj"
    write_quad_obj(path, m.vertices, m.faces)
    return path


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert "planarlines 0." in capsys.readouterr().out


def test_optimize_writes_the_three_files(quad_obj, tmp_path):
    out = tmp_path / "out"
    assert main(["optimize", str(quad_obj), "--out", str(out), "--planar", "both", "--pq"]) == 0
    mesh = read_quad_mesh(out / "mesh.obj")
    report = json.loads((out / "report.json").read_text())
    polylines = json.loads((out / "polylines.json").read_text())
    assert report["delta_f_max"] < 1e-4 and max(report["delta_P_max"].values()) < 1e-3
    names = [f["name"] for f in polylines["families"]]
    assert names == ["U", "V"]
    for fam in polylines["families"]:
        assert len(fam["polylines"]) == 12
        for pl in fam["polylines"]:
            idx = np.array(pl["vertices"])
            assert idx.min() >= 0 and idx.max() < mesh.n_vertices
            n, d = np.array(pl["plane"]["normal"]), pl["plane"]["offset"]
            assert np.isclose(np.linalg.norm(n), 1.0)
            assert np.abs(mesh.vertices[idx] @ n - d).max() < 1e-3


def test_vertical_planes_only_every_third(quad_obj, tmp_path):
    out = tmp_path / "out"
    assert (
        main(["optimize", str(quad_obj), "--out", str(out), "--planes", "vertical", "--every", "3"])
        == 0
    )
    fam = json.loads((out / "polylines.json").read_text())["families"][0]
    with_plane = [pl for pl in fam["polylines"] if "plane" in pl]
    assert len(with_plane) == 4 and len(fam["polylines"]) == 12
    assert all(pl["plane"]["normal"][2] == 0.0 for pl in with_plane)


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "app", *args], capture_output=True, text=True, check=False
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["optimize", "missing.obj", "--out", "x"], "no such file"),
        (["optimize", "{quad}", "--out", "x", "--weights", "pp=abc"], "needs a number"),
        (
            ["optimize", "{quad}", "--out", "x", "--weights", "pp=0,fair=0"],
            "no energy term is active",
        ),
        (["optimize", "{tri}", "--out", "x"], "needs 4 per face"),
        (["optimize", "{garbled}", "--out", "x"], "cannot read"),
        (["optimize"], "required"),
        (["nonsense"], "invalid choice"),
    ],
)
def test_bad_input_exit_2_with_one_line(args, needle, quad_obj, tmp_path):
    tri = tmp_path / "tri.obj"
    tri.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    garbled = tmp_path / "garbled.obj"
    garbled.write_text("v 0 0 zero\nf 1 2 3 4\n")
    args = [a.format(quad=quad_obj, tri=tri, garbled=garbled) for a in args]
    res = _run(*args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr


def test_bench_json_structure(tmp_path):
    res = _run("bench", "--json", "--case", "fig8b", "--iterations", "2")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    (case,) = doc["cases"]
    assert case["name"] == "fig8b" and case["V"] == 900
    for key in ("F", "vars", "constraints", "sec_per_iter", "backend", "peak_rss_mib"):
        assert key in case
    assert case["vars"] > 5000


def test_bench_gui_case_says_it_needs_a_display():
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run(
        [sys.executable, "-m", "app", "bench", "--json", "--case", "gui6k"],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    (case,) = json.loads(res.stdout)["cases"]
    assert case == {"name": "gui6k", "error": "needs a display: run under xvfb-run -a"}


def test_bench_formfind_case_matches_compas_fd():
    pytest.importorskip("compas_fd")
    from app.cli.bench import _formfind_case

    row = _formfind_case(12, "small", repeats=1)
    assert row["V"] == 13 * 13
    assert row["compas_fd"] > 0 and row["ratio"] > 0
    # the same network, loads and force densities: the same vault (compas_fd's hangs)
    assert row["max_difference"] < 1e-9


def test_bench_large_pq_case_reports_every_stage():
    from app.cli.bench import _pq100k_case

    row = _pq100k_case(31, "small", iterations=2, grid_side=12, count=10)
    assert list(row["stages"]) == ["topology", "curvature", "remesh", "optimize"]
    assert row["stages"]["topology"]["V"] == 144
    opt = row["stages"]["optimize"]
    assert opt["iterations"] == 2 and opt["sec_per_iter"] > 0
    assert row["V"] == row["stages"]["remesh"]["V"] > 50
    peaks = [s["peak_mib"] for s in row["stages"].values()]
    assert peaks == sorted(peaks)  # the process's peak so far, after each stage
