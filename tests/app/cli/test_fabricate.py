"""``planarlines fabricate``: the files a fabricator takes, read back with ezdxf and rhino3dm."""

import csv
import json

import ezdxf
import numpy as np
import pytest
import rhino3dm

from app.main import main

ARCH = [[-10.0, 0.0, 0.0], [-5.0, 4.0, 0.0], [0.0, 5.0, 0.0], [5.0, 3.5, 0.0], [10.0, 0.0, 0.0]]
WUNDERLICH = ["--origin", "0", "-6", "--a0", "-0.3", "--a1", "1", "--samples", "8", "15"]


@pytest.fixture(scope="module")
def pp90_result(tmp_path_factory):
    root = tmp_path_factory.mktemp("pp90")
    curve = root / "curve.json"
    curve.write_text(json.dumps({"points": ARCH}))
    out = root / "result"
    assert main(["wunderlich", "--curve", str(curve), *WUNDERLICH, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def pp90_fabrication(pp90_result, tmp_path_factory):
    out = tmp_path_factory.mktemp("fab") / "set"
    args = ["fabricate", str(pp90_result), "--beam-height", "0.3", "--out", str(out)]
    assert main([*args, "--beam-thickness", "0.04"]) == 0
    return out


def _obj_groups(path):
    groups, v, name = {}, [], None
    for line in path.read_text().splitlines():
        tag, *rest = line.split() or [""]
        if tag == "g":
            name = rest[0]
            groups[name] = []
        elif tag == "v":
            v.append([float(x) for x in rest])
        elif tag == "f":
            groups[name].append([int(x) - 1 for x in rest])
    return np.array(v), groups


def _planes(result):
    doc = json.loads((result / "polylines.json").read_text())
    out = {}
    for fam in doc["families"]:
        for k, e in enumerate(fam["polylines"]):
            out[f"{fam['name']}{k}"] = (np.array(e["plane"]["normal"]), e["plane"]["offset"])
    return out


def test_beams_obj_lies_in_the_planes_of_polylines_json(pp90_result, pp90_fabrication):
    v, groups = _obj_groups(pp90_fabrication / "beams.obj")
    planes = _planes(pp90_result)
    assert set(groups) == set(planes)  # both families of a PP+90° mesh are beams
    diag = np.linalg.norm(np.ptp(v, axis=0))
    for name, quads in groups.items():
        n, o = planes[name]
        idx = np.unique(np.array(quads))
        assert np.abs(v[idx] @ n / np.linalg.norm(n) - o / np.linalg.norm(n)).max() <= 1e-9 * diag
        assert all(len(q) == 4 for q in quads)


def test_dxf_outlines_are_the_beams_unrolled_without_overlaps(pp90_result, pp90_fabrication):
    doc = ezdxf.readfile(pp90_fabrication / "beams.dxf")
    assert doc.header["$INSUNITS"] == 6  # metres
    msp = doc.modelspace()
    outlines = list(msp.query("LWPOLYLINE"))
    labels = {}
    for t in msp.query("TEXT"):
        at = t.get_placement()[1]  # the middle of a MIDDLE_CENTER text
        labels[t.dxf.text] = np.array([at.x, at.y])
    report = json.loads((pp90_fabrication / "report.json").read_text())
    assert len(outlines) == report["counts"]["beams"] == len(labels)
    assert {o.dxf.layer for o in outlines} == {"BEAMS_U", "BEAMS_V"}
    assert all(o.closed for o in outlines)
    # the 3D beams, from beams.obj: each outline is its beam's strip unrolled
    v, groups = _obj_groups(pp90_fabrication / "beams.obj")
    boxes = []
    for outline in outlines:
        pts = np.array([p[:2] for p in outline.get_points("xy")])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        boxes.append((lo, hi))
        inside = [name for name, t in labels.items() if (lo <= t).all() and (t <= hi).all()]
        assert len(inside) == 1
        quads = np.array(groups[inside[0]])
        k = len(quads) + 1
        strip = v[np.unique(quads)]  # the edge's k points, then the offset edge's k points
        edge3d, low3d = strip[:k], strip[k:]
        ring = np.vstack([edge3d, low3d[::-1]])
        len3d = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
        len2d = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
        np.testing.assert_allclose(len2d, len3d, rtol=0, atol=1e-9)
    for i, (lo1, hi1) in enumerate(boxes):
        for lo2, hi2 in boxes[i + 1 :]:
            assert (hi1 < lo2).any() or (hi2 < lo1).any(), "two outlines overlap"


def test_panels_and_nodes_files(pp90_result, pp90_fabrication):
    mesh_faces = [
        line for line in (pp90_result / "mesh.obj").read_text().splitlines() if line[:2] == "f "
    ]
    panels = json.loads((pp90_fabrication / "panels.json").read_text())["panels"]
    assert len(panels) == len(mesh_faces)
    for p in panels:
        c3 = np.array(p["corners_3d"])
        c2 = np.array(p["outline_2d"])
        len3 = np.linalg.norm(np.roll(c3, -1, axis=0) - c3, axis=1)
        np.testing.assert_allclose(p["edge_lengths"], len3, rtol=1e-12)
        if p["delta_f"] <= 1e-6:
            len2 = np.linalg.norm(np.roll(c2, -1, axis=0) - c2, axis=1)
            np.testing.assert_allclose(len2, len3, atol=1e-6)
        assert 1 <= len(p["beams"]) <= 4
    with open(pp90_fabrication / "panels.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(panels) and float(rows[5]["area"]) == pytest.approx(panels[5]["area"])
    nodes = json.loads((pp90_fabrication / "nodes.json").read_text())
    assert len(nodes["nodes"]) == 8 * 15  # every vertex of the grid is on a U and a V beam
    report = json.loads((pp90_fabrication / "report.json").read_text())
    assert sum(t["count"] for t in nodes["node_types"]) == len(nodes["nodes"])
    assert report["counts"]["node_types"] == len(nodes["node_types"])
    # a Wunderlich surface's polylines cross at right angles up to the sampling (Fig. 25(a):
    # a discrete mesh's node angles are not exact); the coarse 8 x 15 grid's are within 1.5°
    angles = np.array([n["angles_deg"][0] for n in nodes["nodes"]])
    off = np.abs(np.minimum(angles, 180 - angles) - 90)
    interior = np.array([n["valence"] == 4 for n in nodes["nodes"]])
    assert off.max() < 1.5 and off[interior].mean() < 0.5
    # the beams' planarity is the result's polylines' distance from their planes (its
    # constraints are met to 1e-6); the strips lie in the planes exactly (beams.obj test)
    assert report["beam_planarity_max"] <= 1e-6
    v, groups = _obj_groups(pp90_fabrication / "beams.obj")
    quads = np.array([q for g in groups.values() for q in g])
    strip_area = (
        0.5
        * np.linalg.norm(
            np.cross(v[quads[:, 2]] - v[quads[:, 0]], v[quads[:, 3]] - v[quads[:, 1]]), axis=1
        ).sum()
    )
    assert report["beam_volume"] == pytest.approx(0.04 * strip_area, rel=1e-9)
    assert report["panels"]["area_min"] > 0
    with open(pp90_fabrication / "nodes.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == len(nodes["nodes"])


def test_model_3dm_has_the_named_layers(pp90_result, pp90_fabrication):
    model = rhino3dm.File3dm.Read(str(pp90_fabrication / "model.3dm"))
    assert model is not None
    layers = {layer.Index: layer.FullPath for layer in model.Layers}
    per_layer = {}
    for obj in model.Objects:
        name = layers[obj.Attributes.LayerIndex]
        per_layer[name] = per_layer.get(name, 0) + 1
    report = json.loads((pp90_fabrication / "report.json").read_text())
    beams = sum(n for name, n in per_layer.items() if "Beams" in name)
    curves = sum(n for name, n in per_layer.items() if "olylines" in name)
    assert beams == report["counts"]["beams"]
    assert curves == report["counts"]["beams"]  # every polyline of a PP+90° mesh is planar
    assert any("mesh" in name.lower() for name in per_layer)


def test_units_reach_the_headers(pp90_result, tmp_path):
    out = tmp_path / "mm"
    args = ["fabricate", str(pp90_result), "--beam-height", "300", "--units", "mm"]
    assert main([*args, "--out", str(out)]) == 0
    assert ezdxf.readfile(out / "beams.dxf").header["$INSUNITS"] == 4
    model = rhino3dm.File3dm.Read(str(out / "model.3dm"))
    assert model.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Millimeters


def test_piecewise_planar_polylines_become_one_beam_per_piece(tmp_path):
    # a quad grid on a doubly curved dome, optimised with planar pieces of 3 edges
    x, y = np.meshgrid(np.linspace(-4, 4, 10), np.linspace(-3, 3, 8))
    z = 2.0 - 0.06 * x**2 - 0.08 * y**2
    v = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = np.arange(80).reshape(8, 10)
    quads = np.column_stack(
        [idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()]
    )
    mesh = tmp_path / "dome.obj"
    mesh.write_text(
        "\n".join(
            [f"v {a} {b} {c}" for a, b, c in v]
            + [f"f {' '.join(str(i + 1) for i in q)}" for q in quads]
        )
    )
    res = tmp_path / "opt"
    assert main(["optimize", str(mesh), "--planar", "U", "--pieces", "3", "--out", str(res)]) == 0
    out = tmp_path / "fab"
    assert main(["fabricate", str(res), "--beam-height", "0.2", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    names = [b["name"] for b in report["beams"]]
    assert any("." in n for n in names)  # U3.1: the second piece of U3
    assert report["beam_planarity_max"] < 1e-6
    assert report["counts"]["skipped_polylines"] == 10  # the V lines are not planar


def test_bad_result_folders_are_one_line_errors(pp90_result, tmp_path, capsys):
    cases = []
    cases.append((tmp_path / "missing", "no such result folder"))
    empty = tmp_path / "empty"
    empty.mkdir()
    cases.append((empty, "holds no mesh.obj"))
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "mesh.obj").write_text((pp90_result / "mesh.obj").read_text())
    doc = json.loads((pp90_result / "polylines.json").read_text())
    doc["families"][0]["polylines"][2]["vertices"][1] = 10**6
    (broken / "polylines.json").write_text(json.dumps(doc))
    cases.append((broken, "family U entry 2: a vertex index is outside the mesh"))
    garbled = tmp_path / "garbled"
    garbled.mkdir()
    (garbled / "mesh.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 x\n")
    cases.append((garbled, "mesh.obj: cannot read the file"))
    for folder, message in cases:
        code = main(["fabricate", str(folder), "--beam-height", "1", "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert code == 2 and message in err and err.count("\n") == 1, err
    code = main(["fabricate", str(pp90_result), "--beam-height", "-1", "--out", str(tmp_path)])
    assert code == 2 and "positive" in capsys.readouterr().err


def test_a_funicular_result_brings_its_supports_and_forces_into_the_rhino_model(tmp_path):
    vault = tmp_path / "vault"
    grid = ["--size", "12", "8", "--grid", "12", "8", "--rise", "3"]
    assert main(["formfind", "--kind", "vault", *grid, "--out", str(vault)]) == 0
    res = tmp_path / "pf"
    surface, forces = str(vault / "surface.obj"), str(vault / "forces.json")
    args = ["funicular", surface, "--forces", forces, "--load", "1", "--auto", "6"]
    assert main([*args, "--out", str(res)]) == 0
    out = tmp_path / "fab"
    assert main(["fabricate", str(res), "--beam-height", "0.25", "--out", str(out)]) == 0
    model = rhino3dm.File3dm.Read(str(out / "model.3dm"))
    layers = {layer.Index: layer.FullPath for layer in model.Layers}
    per_layer: dict[str, int] = {}
    for obj in model.Objects:
        name = layers[obj.Attributes.LayerIndex]
        per_layer[name] = per_layer.get(name, 0) + 1
    doc = json.loads((res / "forces.json").read_text())
    supports = [n for name, n in per_layer.items() if "upport" in name]
    force_lines = [n for name, n in per_layer.items() if "orce" in name]
    assert supports == [len(doc["supports"])]
    assert force_lines == [len(doc["edges"])]
    # the design surface named in the report is found and drawn
    assert any("esign" in name for name in per_layer)
    report = json.loads((out / "report.json").read_text())
    assert report["source_command"] == "funicular" and report["counts"]["beams"] > 0
    # P+F: the U lines are planar, the V lines not: one family of beams, no crossings
    assert report["counts"]["beams_by_family"] == {"U": report["counts"]["beams"]}
    assert len(report["notes"]) == 2
    assert "family V are not planar" in report["notes"][0] and "no nodes" in report["notes"][1]
