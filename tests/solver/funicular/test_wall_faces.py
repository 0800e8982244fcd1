"""The wall panels of a P+PQ+F mesh cut to its walls made triangles (solver.funicular.walls)."""

import numpy as np

from solver.core.mesh import Polyline, PolylineFamily, QuadMesh
from solver.funicular.walls import split_wall_faces


def _strip():
    """Two quads and a pentagon in a row, the top row of points on a wall (y = 1) but for
    the pentagon's corner cut: vertices 0-3 at y = 0, 4-6 on the wall, 7 and 8 where a
    slanted wall cuts the last cell."""
    v = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [2, 0, 0],
            [3, 0, 0],
            [0, 1, 0],
            [1, 1, 0],
            [2, 1, 0],
            [3, 0.6, 0],
            [2.6, 1, 0],
        ],
        float,
    )
    quads = [[0, 1, 5, 4], [1, 2, 6, 5]]
    pentagon = [2, 3, 7, 8, 6]
    wall = np.zeros(len(v), bool)
    wall[[4, 5, 6, 7, 8]] = True
    lines = lambda name, runs: PolylineFamily(  # noqa: E731
        name, tuple(Polyline(np.array(r), index=k) for k, r in enumerate(runs))
    )
    families = (lines("U", [[0, 1, 2, 3, 7], [4, 5, 6, 8]]), lines("V", [[0, 4], [1, 5], [2, 6]]))
    return QuadMesh(v, quads, polygons=[pentagon], families=families), wall


def test_every_face_at_the_walls_becomes_triangles_of_its_own_area():
    mesh, wall = _strip()
    out, struts = split_wall_faces(mesh, wall)
    assert out.n_faces == 0 and all(len(p) == 3 for p in out.polygons)
    # two triangles per quad, three for the pentagon; one new edge per extra triangle
    assert len(out.polygons) == 7 and struts.size == 4
    assert np.allclose(out.vertices, mesh.vertices)
    for new_family, old_family in zip(out.families, mesh.families, strict=True):
        assert [list(p.vertices) for p in new_family.polylines] == [
            list(p.vertices) for p in old_family.polylines
        ]
    xy = out.vertices[:, :2]

    def area(face):
        p = xy[face]
        return 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])

    areas = np.array([area(p) for p in out.polygons])
    assert (areas > 0).all()  # turning as the faces did
    assert np.isclose(areas.sum(), sum(area(f) for f in mesh.face_lists()))
    # every new edge runs from the wall into the mesh, and is new
    new = out.edges[struts]
    assert (wall[new].sum(axis=1) == 1).all()
    old = {tuple(e) for e in np.sort(mesh.edges, axis=1)}
    assert not any(tuple(e) in old for e in np.sort(new, axis=1))
    # no triangle has two wall points and a wall-to-wall edge it did not have before
    for tri in out.polygons:
        for a, b in zip(tri, np.roll(tri, -1), strict=True):
            if wall[a] and wall[b]:
                assert tuple(sorted((int(a), int(b)))) in old


def test_faces_off_the_walls_are_kept():
    mesh, _ = _strip()
    out, struts = split_wall_faces(mesh, np.zeros(mesh.n_vertices, bool))
    assert out is mesh and struts.size == 0
