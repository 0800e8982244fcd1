"""A shell on four corners form-found elsewhere — by compas_fd, the COMPAS force density
solver designers use — handed over as a triangulated surface with its own force densities,
supports and per-vertex loads (``--forces``): ``funicular`` balances it on its planes."""

import json

import numpy as np
import pytest

from app.main import main

compas_fd = pytest.importorskip("compas_fd")  # a test extra (pyproject.toml)


def _found_by_compas(tmp_path, mesh, fixed, density, area, rise, name):
    """Form-find a compas mesh with compas_fd (force density ``density(key_a, key_b)`` per
    edge, loads ``area`` per vertex, scaled to ``rise``),
    turn the hanging model over (a compression shell) and write it the way a designer hands
    it over: a triangulated surface and a forces file with its own force densities, supports
    and loads.  Returns (surface path, forces path)."""
    from compas_fd.solvers import fd_numpy

    index = {k: i for i, k in enumerate(mesh.vertices())}
    xyz = np.array(mesh.vertices_attributes("xyz"), float)
    fixed = [index[k] for k in fixed]
    edges = [(index[a], index[b]) for a, b in mesh.edges()]
    q = [density(a, b) for a, b in mesh.edges()]
    loads = np.zeros((len(index), 3))
    loads[:, 2] = -area
    z = np.asarray(
        fd_numpy(vertices=xyz, fixed=fixed, edges=edges, forcedensities=q, loads=loads).vertices
    )[:, 2]
    scale = rise / np.abs(z).max()
    res = fd_numpy(vertices=xyz, fixed=fixed, edges=edges, forcedensities=q, loads=loads * scale)
    v = np.asarray(res.vertices, float)
    v[:, 2] *= -1.0  # the hanging model turned over: a compression shell
    lines = [f"v {x:.17g} {y:.17g} {zz:.17g}" for x, y, zz in v]
    for f in mesh.faces():
        a, b, c, d = (index[k] + 1 for k in mesh.face_vertices(f))
        lines += [f"f {a} {b} {c}", f"f {a} {c} {d}"]
    surface = tmp_path / f"{name}.obj"
    surface.write_text("\n".join(lines) + "\n")
    doc = {
        "edges": [[a, b, w] for (a, b), w in zip(edges, q, strict=True)],
        "supports": fixed,
        "loads": [[i, area * scale] for i in range(len(index)) if i not in fixed],
    }
    forces = tmp_path / "forces.json"
    forces.write_text(json.dumps(doc))
    return surface, forces, sorted(fixed)


def _compas_shell(tmp_path, n=10, boundary_q=5.0, rise=3.0):
    """A shell on its four corners, the rim edges stiffer (``boundary_q``)."""
    from compas.datastructures import Mesh

    mesh = Mesh.from_meshgrid(dx=10, nx=n)
    rim = {frozenset(e) for e in mesh.edges_on_boundary()}

    def density(a, b):
        return boundary_q if frozenset((a, b)) in rim else 1.0

    corners = list(mesh.vertices_where(vertex_degree=2))
    return _found_by_compas(tmp_path, mesh, corners, density, 100.0 / (n * n), rise, "shell")


@pytest.mark.parametrize(("planes", "boundary_q"), [(8, 5.0), (12, 5.0), (20, 2.0)])
def test_a_corner_shell_from_compas_fd_is_balanced(tmp_path, planes, boundary_q):
    surface, forces, corners = _compas_shell(
        tmp_path, n=10 if planes < 20 else 16, boundary_q=boundary_q
    )
    out = tmp_path / "pf"
    argv = ["funicular", str(surface), "--forces", str(forces), "--load", "1"]
    assert main([*argv, "--auto", str(planes), "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["design"]["forces"] == "given" and report["design"]["supports"] == 4
    assert report["design"]["equilibrium_max_over_mean_load"] < 1e-9  # compas_fd's own balance
    # recomputed from forces.json: the free vertices balance within 1e-3 of the mean load
    doc = json.loads((out / "forces.json").read_text())
    mesh_v = np.array(
        [
            [float(t) for t in line.split()[1:]]
            for line in (out / "mesh.obj").read_text().splitlines()
            if line.startswith("v ")
        ]
    )
    e = np.array([[a, b] for a, b, _ in doc["edges"]], np.int64)
    w = np.array([x for _, _, x in doc["edges"]])
    supports = np.array(doc["supports"], np.int64)
    p = np.zeros(len(mesh_v))
    for i, load in doc["loads"]:
        p[int(i)] = load
    f = w[:, None] * (mesh_v[e[:, 0]] - mesh_v[e[:, 1]])
    acc = np.zeros_like(mesh_v)
    np.add.at(acc, e[:, 0], f)
    np.add.at(acc, e[:, 1], -f)
    acc[:, 2] -= p
    free = np.setdiff1d(np.arange(len(mesh_v)), supports)
    assert np.linalg.norm(acc[free], axis=1).max() <= 1e-3 * np.abs(p[free]).mean()
    assert supports.size == 4 and (w > 0).all()
    assert report["delta_P_max"] <= 1e-3
    # the supports are the shell's corners
    src = np.array(
        [
            [float(t) for t in line.split()[1:]]
            for line in surface.read_text().splitlines()
            if line.startswith("v ")
        ]
    )
    d = np.linalg.norm(mesh_v[supports][:, None, :2] - src[corners][None, :, :2], axis=2)
    assert d.min(axis=1).max() <= 1e-6


def _compas_vault(tmp_path, n=16):
    """A vault on its whole boundary, form-found by compas_fd with force densities graded
    across the plan (1 to 3): no self-Airy surface, handed over with its own forces."""
    from compas.datastructures import Mesh

    mesh = Mesh.from_meshgrid(dx=10, nx=n, dy=8, ny=n)

    def density(a, b):
        x = 0.5 * (mesh.vertex_attribute(a, "x") + mesh.vertex_attribute(b, "x"))
        return 1.0 + 2.0 * x / 10.0

    walls = list(mesh.vertices_on_boundary())
    area = 80.0 / (n * n)
    surface, forces, _ = _found_by_compas(tmp_path, mesh, walls, density, area, 3.0, "vault")
    return surface, forces


def test_a_graded_vault_from_compas_fd_gets_a_p_pq_f_mesh(tmp_path):
    """P+PQ+F on a vault that is not self-Airy, form-found elsewhere: planar
    faces, planar polylines and equilibrium all within 1e-3, within 2 % of the design, and cut
    to its walls (the curved common net's whole quads covered too little of it; parallel
    vertical planes cut to the walls meet the targets, though not the 1e-6 tolerance)."""
    surface, forces = _compas_vault(tmp_path)
    out = tmp_path / "pqf"
    argv = ["funicular", str(surface), "--forces", str(forces), "--load", "1", "--auto", "12"]
    assert main([*argv, "--pq", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["design"]["forces"] == "given"
    assert report["targets_met"], report["message"]
    b = report["boundary"]
    assert b["trimmed"] and abs(b["area_ratio"] - 1.0) <= 0.02
    assert report["equilibrium_max_over_mean_load"] <= 1e-3
    assert max(report["delta_f_max"], report["delta_f_polygons_max"]) <= 1e-3
    assert report["delta_P_max"] <= 1e-3
    assert report["distance_mean_over_diagonal"] <= 0.02
    assert report["tension_edges"] == 0


def test_a_graded_vault_from_compas_fd_gets_an_exact_pp_f_mesh(tmp_path):
    """PP+F of the same vault at 24 planes: both families in vertical planes, solved directly
    as straight arches, balanced and all in compression, recomputed from the written files."""
    surface, forces = _compas_vault(tmp_path)
    out = tmp_path / "ppf"
    argv = ["funicular", str(surface), "--forces", str(forces), "--load", "1", "--auto", "24"]
    assert main([*argv, "--pp", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["targets_met"] and report["pp"]["route"] == "straight arches"
    assert report["tension_edges_active"] == 0 and report["zero_edges_active"] == 0
    # recomputed from the written files: the balance of every free vertex under the written
    # loads, and every polyline piece in its vertical plane
    from app.io.results import read_quad_mesh

    v = read_quad_mesh(out / "mesh.obj").vertices
    doc = json.loads((out / "forces.json").read_text())
    e = np.array([[a, b] for a, b, _ in doc["edges"]], np.int64)
    w = np.array([x for *_, x in doc["edges"]])
    loads = dict((int(i), p) for i, p in doc["loads"])
    free = np.setdiff1d(np.arange(len(v)), doc["supports"])
    acc = np.zeros_like(v)
    np.add.at(acc, e[:, 0], w[:, None] * (v[e[:, 0]] - v[e[:, 1]]))
    np.add.at(acc, e[:, 1], -w[:, None] * (v[e[:, 0]] - v[e[:, 1]]))
    p = np.array([loads.get(int(i), 0.0) for i in free])
    acc = acc[free]
    acc[:, 2] -= p
    assert np.linalg.norm(acc, axis=1).max() < 1e-6 * p.mean()
    fams = json.loads((out / "polylines.json").read_text())["families"]
    pieces = [pl for fam in fams for pl in fam["polylines"] if "plane" in pl]
    assert len(pieces) > 30
    for pl in pieces:
        n, o = np.array(pl["plane"]["normal"]), pl["plane"]["offset"]
        assert abs(n[2]) < 1e-9 and np.abs(v[pl["vertices"]] @ n - o).max() < 1e-6
