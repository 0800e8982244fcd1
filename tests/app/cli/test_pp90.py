"""``planarlines wunderlich`` and ``planarlines propagate``: files, targets, refusals."""

import json

import numpy as np
import pytest

from app.io.results import read_quad_mesh
from app.main import main

ARCH = [[-10.0, 0.0, 0.0], [-5.0, 4.0, 0.0], [0.0, 5.0, 0.0], [5.0, 3.5, 0.0], [10.0, 0.0, 0.0]]
M, N = 8, 15
WUNDERLICH = ["--origin", "0", "-6", "--a0", "-0.3", "--a1", "1", "--samples", str(M), str(N)]


def _write(path, doc):
    path.write_text(json.dumps(doc))
    return str(path)


def _load(out):
    mesh = read_quad_mesh(out / "mesh.obj")
    polylines = json.loads((out / "polylines.json").read_text())
    splines = json.loads((out / "splines.json").read_text())
    report = json.loads((out / "report.json").read_text())
    return mesh, polylines, splines, report


def _delta_p(v, idx):
    p = v[idx]
    c = p - p.mean(axis=0)
    n = np.linalg.svd(c, full_matrices=False)[2][-1]
    return np.abs(c @ n).max() / np.linalg.norm(p.max(axis=0) - p.min(axis=0))


def _midline_deviation(v, f):
    a = 0.5 * (v[f[:, 1]] + v[f[:, 2]] - v[f[:, 3]] - v[f[:, 0]])
    b = 0.5 * (v[f[:, 2]] + v[f[:, 3]] - v[f[:, 0]] - v[f[:, 1]])
    return 90.0 - np.degrees(
        np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.abs(np.einsum("ij,ij->i", a, b)))
    )


def _check_outputs(out, *, hard=True):
    """Every output file against the targets, recomputed from the files themselves."""
    mesh, polylines, splines, report = _load(out)
    v = mesh.vertices
    size = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    fams = {f["name"]: f["polylines"] for f in polylines["families"]}
    assert set(fams) == {"U", "V"}
    for name, pls in fams.items():
        assert pls and all("plane" in pl for pl in pls)
        covered = np.unique(np.concatenate([pl["vertices"] for pl in pls]))
        assert np.array_equal(covered, np.arange(mesh.n_vertices))
        dp = max(_delta_p(v, pl["vertices"]) for pl in pls)
        assert dp < 1e-3
        assert report["delta_P_max"][name] == pytest.approx(dp, rel=1e-6, abs=1e-15)
        for pl in pls:
            n = np.array(pl["plane"]["normal"])
            assert np.abs(v[pl["vertices"]] @ n - pl["plane"]["offset"]).max() < 1e-3 * size
    dev = _midline_deviation(v, mesh.faces)
    if hard:
        assert dev.mean() < 1.0
    assert report["midline_deviation_mean"] == pytest.approx(dev.mean(), abs=1e-9)
    assert report["midline_deviation_max"] == pytest.approx(dev.max(), abs=1e-9)
    d1 = np.linalg.norm(v[mesh.faces[:, 2]] - v[mesh.faces[:, 0]], axis=1)
    d2 = np.linalg.norm(v[mesh.faces[:, 3]] - v[mesh.faces[:, 1]], axis=1)
    assert report["equal_diagonal_relative_max"] == pytest.approx(
        (np.abs(d1 - d2) / (0.5 * (d1 + d2))).max(), rel=1e-6, abs=1e-15
    )
    # the smooth network: one curve per polyline, node tangents at 90°, curves in their planes
    curves = splines["curves"]
    assert splines["format"] == "planarlines-splines"
    assert len(curves) == len(fams["U"]) + len(fams["V"])
    for c in curves:
        n = np.array(c["plane"]["normal"])
        assert np.abs(np.array(c["samples"]) @ n - c["plane"]["offset"]).max() < 1e-9 * size
        assert np.abs(np.array(c["tangents"]) @ n).max() < 1e-12
    tu = np.array(splines["nodes"]["u_tangents"])
    tv = np.array(splines["nodes"]["v_tangents"])
    ang = np.degrees(
        np.arctan2(np.linalg.norm(np.cross(tu, tv), axis=1), np.einsum("ij,ij->i", tu, tv))
    )
    assert ang.size == mesh.n_vertices and np.abs(ang - 90).max() < 1e-6
    assert report["node_angle_deviation_max"] < 1e-6
    assert np.allclose(report["node_angles_deg"], ang, atol=1e-9)
    assert sum(report["histogram"]["counts"]) + report["histogram"]["below"] == mesh.n_faces
    return mesh, polylines, splines, report


def test_wunderlich_without_edits(tmp_path, capsys):
    curve = _write(tmp_path / "curve.json", {"points": ARCH})
    out = tmp_path / "raw"
    assert main(["wunderlich", "--curve", curve, *WUNDERLICH, "--out", str(out)]) == 0
    mesh, polylines, _, report = _check_outputs(out)
    assert mesh.n_vertices == M * N
    # the range was chosen automatically, and said so
    assert (
        report["wunderlich"]["automatic"]
        and report["u_range"][0] == 0.0
        and report["u_range"][1] > 0
    )
    assert "chosen automatically" in capsys.readouterr().out
    # the raw sample: the base curve at z = 0 (vertices a * N + b, a = 0), horizontal contour lines
    assert np.abs(mesh.vertices[:N, 2]).max() == 0.0
    assert np.allclose(mesh.vertices[0, :2], ARCH[0][:2]) and np.allclose(
        mesh.vertices[N - 1, :2], ARCH[-1][:2]
    )
    v_planes = {f["name"]: f for f in polylines["families"]}["V"]["polylines"]
    assert all(np.allclose(pl["plane"]["normal"], [0, 0, 1]) for pl in v_planes)
    # the sample's diagonals are equal only up to its sampling: the constraint phase makes
    # them equal to 1e-6, the base curve held and the contour planes horizontal
    assert report["constraints"]["status"] == "converged"
    assert max(report["delta_P_max"].values()) <= 1e-6
    assert report["equal_diagonal_relative_max"] <= 1e-6
    # a given range
    out2 = tmp_path / "given"
    assert (
        main(["wunderlich", "--curve", curve, *WUNDERLICH, "--u-max", "1.2", "--out", str(out2)])
        == 0
    )
    rep2 = json.loads((out2 / "report.json").read_text())
    assert rep2["u_range"] == [0.0, 1.2] and not rep2["wunderlich"]["automatic"]


def test_wunderlich_with_edits(tmp_path):
    """Fig. 20(b) / 19(b) from the command line: the base curve held (the default), one vertex
    lifted, the contour lines kept horizontal (the default for wunderlich)."""
    curve = _write(tmp_path / "curve.json", {"points": ARCH})
    raw = tmp_path / "raw"
    assert main(["wunderlich", "--curve", curve, *WUNDERLICH, "--out", str(raw)]) == 0
    start = read_quad_mesh(raw / "mesh.obj").vertices
    edits = _write(tmp_path / "edits.json", {"handles": [{"grid": [5, 7], "offset": [0, 0, 1.0]}]})
    out = tmp_path / "edited"
    assert (
        main(["wunderlich", "--curve", curve, *WUNDERLICH, "--edit", edits, "--out", str(out)]) == 0
    )
    mesh, polylines, _, report = _check_outputs(out)
    v = mesh.vertices
    h = 5 * N + 7
    # the handle's offset is from the sampled surface's vertex (the edit starts from the
    # sample, not from the projected raw output)
    target = np.array(report["edit"]["handles"][0]["target"])
    assert np.linalg.norm(target[:2] - start[h][:2]) < 0.1 and target[2] > start[h][2] + 0.9
    assert np.linalg.norm(v[h] - target) < 1e-2
    assert np.array_equal(v[:N], start[:N])  # the base curve, exactly (17 digits in mesh.obj)
    assert report["edit"]["fix_boundary"] == "given" and report["edit"]["fixed_vertices"] == N
    assert report["edit"]["horizontal"] == "V" and report["edit"]["handles"][0]["vertex"] == h
    assert all(report["meets_targets"].values())
    for pl in {f["name"]: f for f in polylines["families"]}["V"]["polylines"]:
        assert np.allclose(np.abs(pl["plane"]["normal"]), [0, 0, 1], atol=0)
        p = v[pl["vertices"]]
        assert (
            np.abs(p[:, 2] * pl["plane"]["normal"][2] - pl["plane"]["offset"]).max()
            < 1e-3 * np.ptp(p[:, :2], axis=0).max()
        )


def _sphere_inputs(tmp_path):
    phis = np.linspace(0.0, 60.0, 7)
    zs = np.linspace(-3.0, 3.0, 9)
    r = np.sqrt(25.0 - zs**2)
    u = _write(
        tmp_path / "U.json",
        {
            "pencil": {
                "point": [0, 0, 0],
                "direction": [0, 0, 1],
                "angles_deg": (phis + 90).tolist(),
                "reference": [1, 0, 0],
            }
        },
    )
    v = _write(tmp_path / "V.json", {"parallel": {"normal": [0, 0, 1], "offsets": zs.tolist()}})
    b = _write(tmp_path / "B.json", {"points": np.stack([r, 0 * r, zs], 1).tolist()})
    return u, v, b, len(phis), len(zs)


def test_propagate_with_and_without_edits(tmp_path):
    u, v, b, nu, nv = _sphere_inputs(tmp_path)
    raw = tmp_path / "raw"
    assert (
        main(["propagate", "--u-planes", u, "--v-planes", v, "--boundary", b, "--out", str(raw)])
        == 0
    )
    mesh, polylines, _, report = _check_outputs(raw)
    assert mesh.n_vertices == nu * nv and report["propagation"]["ok"]
    # propagation: equal diagonals to rounding, each U polyline in its pencil plane
    assert report["equal_diagonal_relative_max"] < 1e-10
    fam_u = {f["name"]: f for f in polylines["families"]}["U"]["polylines"]
    phis = np.radians(np.linspace(0.0, 60.0, nu))
    for pl in fam_u:
        p = mesh.vertices[pl["vertices"]]
        az = np.arctan2(p[:, 1], p[:, 0])
        assert np.ptp(az) < 1e-9 and np.min(np.abs(az[0] - phis)) < 1e-9
    edits = _write(tmp_path / "E.json", {"handles": [{"grid": [4, 5], "offset": [0.3, 0.2, 0.0]}]})
    out = tmp_path / "edited"
    assert (
        main(
            [
                "propagate",
                "--u-planes",
                u,
                "--v-planes",
                v,
                "--boundary",
                b,
                "--edit",
                edits,
                "--out",
                str(out),
            ]
        )
        == 0
    )
    mesh2, _, _, rep2 = _check_outputs(out)
    h = 5 * nu + 4  # the vertex on U_4 ∩ V_5
    assert np.linalg.norm(mesh2.vertices[h] - mesh.vertices[h] - [0.3, 0.2, 0.0]) < 1e-2
    given = np.arange(nv) * nu  # the boundary polyline in U_0
    assert np.array_equal(mesh2.vertices[given], mesh.vertices[given])
    assert rep2["edit"]["horizontal"] is None and all(rep2["meets_targets"].values())
    # the propagation meets the constraints by construction (no constraint phase needed);
    # the edit ends with the constraint phase: both families planar, diagonals equal, to 1e-6
    assert report["constraints"]["converged"] and report["constraints"]["tolerance"] == 1e-6
    assert report["constraints"]["constraint_phase_iterations"] == 0
    edit = rep2["edit"]
    assert edit["status"] == "converged", edit["message"]
    assert edit["constraint_phase_iterations"] >= 1
    assert rep2["equal_diagonal_relative_max"] <= 1e-6
    assert max(rep2["delta_P_max"].values()) <= 1e-6


def _fails(argv, capsys, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def test_bad_inputs_exit_2_with_one_line_naming_the_place(tmp_path, capsys):
    out = str(tmp_path / "out")
    # a closed-ish curve winding around the origin
    th = np.linspace(0, 2.2 * np.pi, 12)
    wind = _write(
        tmp_path / "wind.json",
        {"points": np.stack([5 * np.cos(th), 5 * np.sin(th) + 0.01 * th, 0 * th], 1).tolist()},
    )
    _fails(
        [
            "wunderlich",
            "--curve",
            wind,
            "--origin",
            "0",
            "0",
            "--a0",
            "-0.3",
            "--a1",
            "1",
            "--samples",
            "6",
            "12",
            "--out",
            out,
        ],
        capsys,
        "wind.json",
        "around the origin",
    )
    bad = tmp_path / "bad.json"
    bad.write_text('{"points": [[0, 0, 0],\n')
    _fails(
        ["wunderlich", "--curve", str(bad), *WUNDERLICH, "--out", out],
        capsys,
        "bad.json",
        "not valid JSON",
        "line 2",
    )
    curve = _write(tmp_path / "curve.json", {"points": ARCH})
    _fails(
        ["wunderlich", "--curve", curve, *WUNDERLICH, "--edit", str(bad), "--out", out],
        capsys,
        "--edit bad.json",
        "not valid JSON",
    )
    unknown = _write(tmp_path / "unknown.json", {"handle": []})
    _fails(
        ["wunderlich", "--curve", curve, *WUNDERLICH, "--edit", unknown, "--out", out],
        capsys,
        "unknown.json",
        "unknown key 'handle'",
    )
    far = _write(tmp_path / "far.json", {"handles": [{"vertex": 10_000, "target": [0, 0, 0]}]})
    _fails(
        ["wunderlich", "--curve", curve, *WUNDERLICH, "--edit", far, "--out", out],
        capsys,
        "far.json",
        "handle 0",
        "10000",
    )
    clash = _write(tmp_path / "clash.json", {"handles": [{"grid": [0, 3], "offset": [0, 0, 1]}]})
    _fails(
        ["wunderlich", "--curve", curve, *WUNDERLICH, "--edit", clash, "--out", out],
        capsys,
        "clash.json",
        "both fixed",
        "fix_boundary",
    )
    z = _write(tmp_path / "z.json", {"points": [[0, 0, 1], [1, 1, 0]]})
    _fails(["wunderlich", "--curve", z, *WUNDERLICH, "--out", out], capsys, "z.json", "z = 0")
    u, v, b, _, _ = _sphere_inputs(tmp_path)
    _fails(
        ["propagate", "--u-planes", str(bad), "--v-planes", v, "--boundary", b, "--out", out],
        capsys,
        "--u-planes bad.json",
        "not valid JSON",
    )
    nop = _write(tmp_path / "noplanes.json", {"normals": [[0, 0, 1]]})
    _fails(
        ["propagate", "--u-planes", u, "--v-planes", nop, "--boundary", b, "--out", out],
        capsys,
        "--v-planes noplanes.json",
    )
    short = _write(tmp_path / "short.json", {"points": [[4, 0, -3], [4.4, 0, -2.4]]})
    _fails(
        ["propagate", "--u-planes", u, "--v-planes", v, "--boundary", short, "--out", out],
        capsys,
        "short.json",
        "one vertex per V plane",
    )


def test_propagation_breakdown_exits_2_and_says_where(tmp_path, capsys):
    """Rows z = 0, 1, 2 and a tilted fourth row z = 3 + x/2 over the columns x = 0 … 5 from a
    straight boundary: the sphere about v[2,0] misses the line U_3 ∩ V_1 (by √(1 + 1.5²) − √2)."""
    u = _write(
        tmp_path / "U.json",
        {"normals": [[0, 0, 1], [0, 0, 1], [0, 0, 1], [-0.5, 0, 1]], "offsets": [0, 1, 2, 3]},
    )
    v = _write(tmp_path / "V.json", {"parallel": {"normal": [1, 0, 0], "offsets": list(range(6))}})
    b = _write(tmp_path / "B.json", {"points": [[x, 0, 0] for x in range(6)]})
    out = tmp_path / "out"
    out.mkdir()
    (out / "mesh.obj").write_text("stale")
    line = _fails(
        ["propagate", "--u-planes", u, "--v-planes", v, "--boundary", b, "--out", str(out)],
        capsys,
        "B.json",
        "row 3",
        "U_3 ∩ V_1",
        "misses the line",
    )
    assert f"{np.sqrt(1 + 1.5**2) - np.sqrt(2):.4g}" in line
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "failed" and report["propagation"]["failures"][0]["u_index"] == 3
    assert report["propagation"]["rows_completed"] == 3
    assert not (out / "mesh.obj").exists()  # no stale or broken mesh is left behind
