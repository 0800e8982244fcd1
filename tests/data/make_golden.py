"""Write the golden project files, one per schema version, into tests/data/.

    .venv/bin/python tests/data/make_golden.py

Only regenerate the file of the *current* schema, and only when its layout is meant to change
together with a new migration: the files of past schemas are frozen records of what older
versions of planarlines wrote, which is what the migration tests read.

``project_v0.plproj``  schema 0 (written by hand here, as schema 0 laid it out)
``project_v1.plproj``  schema 1 (written by :func:`app.project.save_project` of schema 1
                       from :func:`golden_state`; frozen since schema 2)
``project_v2.plproj``  schema 2 (written by :func:`app.project.save_project` from
                       :func:`golden_state_v2`: the golden state with a quad mesh cut to its
                       design's boundary, polygons and all)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from app.project.files import save_project, write_raw  # noqa: E402
from app.project.state import (  # noqa: E402
    Camera,
    Forces,
    Loads,
    MeshArrays,
    Planes,
    ProjectState,
    TrimArrays,
)


def saddle_grid(ni: int, nj: int, *, c: float = 8.0):
    """Grid points of the hyperbolic paraboloid z = (x^2 - y^2) / c over [-3, 3] x [-2, 2]."""
    x, y = np.meshgrid(np.linspace(-3.0, 3.0, ni), np.linspace(-2.0, 2.0, nj), indexing="ij")
    z = (x**2 - y**2) / c
    return np.stack([x, y, z], axis=-1)


def grid_quads(ni: int, nj: int) -> np.ndarray:
    idx = np.arange(ni * nj, dtype=np.int64).reshape(ni, nj)
    return np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()],
        axis=1,
    )


def grid_triangles(ni: int, nj: int) -> np.ndarray:
    quads = grid_quads(ni, nj)
    return np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.int64)


def golden_state() -> ProjectState:
    """The state stored in project_v1.plproj: every field set, values easy to recognise."""
    surface_points = saddle_grid(7, 5).reshape(-1, 3)
    quad_points = saddle_grid(4, 3)
    ij = np.stack(np.meshgrid(np.arange(4), np.arange(3), indexing="ij"), axis=-1).reshape(-1, 2)
    thetas = np.deg2rad([30.0, 45.0, 60.0])
    normals = np.stack([-np.sin(thetas), np.cos(thetas), np.zeros(3)], axis=1)
    return ProjectState(
        name="Golden saddle",
        surface=MeshArrays(surface_points, grid_triangles(7, 5)),
        picks=[(-1.25, float(thetas[0])), (0.5, float(thetas[2]))],
        plane_family=Planes(normals, [-1.25, -0.375, 0.5]),
        general_planes=Planes([[0.0, 0.0, 1.0]], [0.75]),
        weights={
            "pp": 1.0,
            "pq": 5.0,
            "orth": 0.0,
            "static": 0.0,
            "fair": 0.1,
            "prox": 0.1,
            "prox_tan": 0.0,
        },
        options={
            "iterations": 12,
            "damping": 1e-6,
            "plane_mode": "free",
            "edge_length": 0.8,
            "n_planes": 3,
            "mode": "funicular",
        },
        mesh=MeshArrays(quad_points.reshape(-1, 3), grid_quads(4, 3), grid_ij=ij),
        fixed=[0, 3],
        handles={5: [0.0, 0.0, 1.5], 7: [1.0, -0.5, 0.25]},
        supports=[0, 2, 9, 11],
        loads=Loads([4, 7], [1.5, 2.25]),
        forces=Forces([[0, 1], [1, 2], [4, 5]], [0.5, -0.25, 1.0]),
        camera=Camera((10.0, -12.0, 8.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
        history=[{"iterations": 10, "energies": {"pp": 1e-5, "pq": 3.5e-6}, "seconds": 0.42}],
    )


def golden_state_v2() -> ProjectState:
    """The state stored in project_v2.plproj: the golden state, its quad mesh trimmed: the
    corner quad (2, 1) of the 4 x 3 grid becomes a pentagon through a cut point on its
    boundary edge, and the mesh carries its polylines and boundary vertices."""
    import dataclasses

    state = golden_state()
    points = saddle_grid(4, 3).reshape(-1, 3)
    cut = 0.5 * (points[10] + points[11]) + [0.1, 0.0, 0.0]
    vertices = np.vstack([points, cut])
    quads = grid_quads(4, 3)
    corner = quads[-1]  # 7, 10, 11, 8
    polygon = np.array([corner[0], corner[1], 12, corner[2], corner[3]], np.int64)
    lines_u = [np.arange(j, 12, 3) for j in range(3)]
    lines_v = [np.arange(3 * i, 3 * i + 3) for i in range(3)] + [np.array([9, 10, 12, 11])]
    lines = lines_u + lines_v
    trim = TrimArrays(
        polygon_vertices=polygon,
        polygon_offsets=np.array([0, 5], np.int64),
        line_vertices=np.concatenate(lines).astype(np.int64),
        line_offsets=np.concatenate([[0], np.cumsum([len(x) for x in lines])]).astype(np.int64),
        line_family=np.array([0] * 3 + [1] * 4, np.int64),
        line_index=np.array([0, 1, 2, 0, 1, 2, 3], np.int64),
        boundary=np.array([9, 10, 11, 12], np.int64),
        corners=np.array([9], np.int64),
        cuts=np.array([12], np.int64),
    )
    mesh = MeshArrays(vertices, quads[:-1], trim=trim)
    return dataclasses.replace(state, name="Golden trimmed saddle", mesh=mesh)


def v0_document_and_arrays():
    """Schema 0 as it was laid out: degrees, positional lambdas, flat options, short names."""
    document = {
        "format": "planarlines-project",
        "version": 0,
        "name": "Old saddle",
        "planes": [{"d": -1.0, "theta_deg": 20.0}, {"d": 0.75, "theta_deg": 110.0}],
        "lambdas": [1.0, 1.0, 0.0, 0.0, 0.15, 0.0, 0.3],
        "iterations": 8,
        "damping": 1e-5,
        "vertical_planes": False,
        "edge_length": 0.5,
        "n_planes": 9,
        "camera": [[5.0, 5.0, 5.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    }
    quad_points = saddle_grid(3, 3).reshape(-1, 3)
    arrays = {
        "surface_vertices": saddle_grid(5, 4).reshape(-1, 3),
        "surface_faces": grid_triangles(5, 4),
        "quad_vertices": quad_points,
        "quad_faces": grid_quads(3, 3),
        "fixed": np.array([0, 8], dtype=np.int64),
    }
    return document, arrays


def main() -> None:
    document, arrays = v0_document_and_arrays()
    print(write_raw(HERE / "project_v0.plproj", document, arrays))
    # project_v1.plproj is frozen: this version writes schema 2
    print(save_project(HERE / "project_v2.plproj", golden_state_v2()))


if __name__ == "__main__":
    main()
