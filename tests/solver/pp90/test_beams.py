"""The supporting structure of a PP+90° mesh: every beam lies in its polyline's plane."""

import numpy as np

from solver.pp90.beams import beam_strips, vertex_normals
from solver.pp90.wunderlich import wunderlich_mesh


def test_beam_strips_lie_in_the_polyline_planes():
    w = wunderlich_mesh(
        np.array([[-10.0, 0], [-5, 4], [0, 5], [5, 3.5], [10, 0]]), (0.0, -6.0), -0.3, 1.0, 8, 15
    )
    m = w.mesh
    normals = vertex_normals(m.vertices, m.faces)
    for fam in m.families:
        for pl in fam.polylines:
            pts, quads = beam_strips(m.vertices, [pl.vertices], normals, depth=0.5)
            centred = pts - pts.mean(axis=0)
            s = np.linalg.svd(centred, compute_uv=False)
            assert s[-1] < 1e-6 * s[0]  # the beam is planar (the polyline is)
            k = len(pl.vertices)
            assert np.allclose(np.linalg.norm(pts[k:] - pts[:k], axis=1), 0.5)
            assert quads.shape == (k - 1, 4)
