"""P+90° rationalisation (Sec. 6.3, Table 3): the orthogonal field and the pipeline with
E_PP, E_orth and closeness, on an analytic cylinder, designer-style roofs and the lilium roof
that has no family of planes for P+PQ."""

from __future__ import annotations

import numpy as np
import pytest

from resources import example_path
from resources.designs import designs
from solver.core.angles import midline_angles
from solver.core.errors import InputError
from solver.core.surface import TriangleSurface
from solver.pq.field import orthogonal_field, plane_parameter
from solver.pq.pipeline import (
    DEFAULT_WEIGHTS,
    ORTHOGONAL_WEIGHTS,
    PlaneSpec,
    RationalizeOptions,
    rationalize,
)
from tests.solver.surfaces import grid_surface


def _p90(surface, planes: PlaneSpec, **kw):
    return rationalize(
        surface,
        RationalizeOptions(planes=planes, weights=ORTHOGONAL_WEIGHTS, faces="orthogonal", **kw),
    )


def _check_targets(report):
    mid = report["midline_deviation_deg"]
    assert report["faces"] == "orthogonal"
    assert mid["mean"] <= 0.5 and mid["max"] <= 2.0, mid
    assert report["delta_P_constrained_max"] <= 1e-3
    assert report["distance_mean_over_diagonal"] <= 5e-3
    assert report["quads"] > 100
    assert report["meets_tolerances"]
    assert report["flipped_faces"] == 0 and report["degenerate_faces"] == 0
    assert sum(mid["histogram"]["counts"]) == report["quads"]


def test_orthogonal_field_crosses_the_plane_sections_at_right_angles():
    surface = grid_surface(lambda x, y: 0.3 * np.sin(x) + 0.2 * y * y, 31)
    xs = np.linspace(-1.8, 1.8, 10)
    phi = plane_parameter(surface, np.tile([1.0, 0.0, 0.0], (10, 1)), xs)
    field = orthogonal_field(surface, phi)
    n = surface.face_normals
    assert np.abs(field.t1[:, 0]).max() < 1e-12  # along the sections x = const
    np.testing.assert_allclose(np.linalg.norm(field.t2, axis=1), 1.0, atol=1e-12)
    assert np.abs((field.t1 * field.t2).sum(1)).max() < 1e-12
    assert np.abs((field.t2 * n).sum(1)).max() < 1e-12
    assert np.all((np.cross(field.t1, field.t2) * n).sum(1) > 0)
    assert np.all((field.t2 * field.phi_gradient).sum(1) > 0)  # towards increasing phi
    np.testing.assert_allclose(field.alpha, np.pi / 2)


def test_p90_on_a_cylinder_follows_its_rulings():
    """Planes across a cylinder's axis cut circles; their orthogonal trajectories are the
    rulings, straight lines along the axis (a grid of them would have flat faces)."""
    r = 6.0
    s = grid_surface(lambda x, y: np.sqrt(r * r - y * y), 41, half=4.0, jitter=0.25)
    offsets = np.linspace(-3.6, 3.6, 13)
    res = _p90(s, PlaneSpec(normals=np.tile([1.0, 0.0, 0.0], (13, 1)), offsets=offsets))
    _check_targets(res.report)
    v = res.optimized.vertices
    # every V polyline runs along the axis: its points keep their y (and so their height)
    spread = [np.ptp(v[pl.vertices, 1]) for pl in res.optimized.mesh.families[1].polylines]
    h = res.report["edge_length_target"]
    assert max(spread) < 0.02 * h, (max(spread), h)
    # near a principal net the quads are nearly flat too (a saddle's P+90° quads: δ_f 4e-2)
    assert res.report["delta_f_max"] < 3e-3


@pytest.mark.parametrize("name", ["l_plan", "courtyard", "dome_noise"])
def test_p90_on_designer_roofs_meets_the_targets(name):
    surface = designs()[name]
    res = _p90(surface, PlaneSpec(auto=12))
    _check_targets(res.report)
    b = res.report["boundary"]
    assert b["trimmed"] and abs(b["area_ratio"] - 1) <= 0.02
    # the grid follows the orthogonal field before any optimisation: the right angles are
    # the remesh's, the optimiser only makes them exact
    rm = res.remeshed.mesh
    assert (90.0 - midline_angles(rm.vertices, rm.faces)).max() < 2.0


def test_p90_works_where_p_pq_has_no_family_and_differs_from_it():
    """The lilium roof has no family of vertical planes for planar quads (asymptotic
    directions everywhere); P+90° needs no conjugate directions.  On the saddle the same
    planes give P+PQ quads whose midlines are far from 90°, and P+90° quads far from flat."""
    from app.io.surfaces import load_surface

    lilium = load_surface(example_path("lilium"))
    with pytest.raises(InputError, match="asymptotic"):
        rationalize(lilium, RationalizeOptions(planes=PlaneSpec(auto=12), sector_fallback=False))
    _check_targets(_p90(lilium, PlaneSpec(auto=12)).report)

    saddle = load_surface(example_path("saddle"))
    p90 = _p90(saddle, PlaneSpec(auto=10))
    planes = p90.family
    pq = rationalize(
        saddle,
        RationalizeOptions(planes=PlaneSpec(normals=planes.normals, offsets=planes.offsets)),
    )
    assert p90.report["delta_f_max"] > 1e-2
    assert pq.report["delta_f_max"] < 1e-3
    m = pq.optimized.mesh
    assert (90.0 - midline_angles(pq.optimized.vertices, m.faces)).mean() > 5.0


def test_orthogonal_options_are_checked():
    with pytest.raises(InputError, match="orth"):
        RationalizeOptions(planes=PlaneSpec(auto=8), faces="orthogonal", weights=DEFAULT_WEIGHTS)
    with pytest.raises(InputError, match="planar"):
        RationalizeOptions(planes=PlaneSpec(auto=8), faces="twisted")


def test_soft_planar_faces_with_p90():
    """A planar-face weight given with P+90° stays a penalty: the right angles are exact."""
    surface = designs()["ellipse"]
    w = ORTHOGONAL_WEIGHTS.as_dict() | {"pq": 1.0}
    from solver.core.problem import Weights

    res = rationalize(
        surface,
        RationalizeOptions(
            planes=PlaneSpec(auto=10), weights=Weights(**w), faces="orthogonal", iterations=60
        ),
    )
    assert res.report["midline_deviation_deg"]["max"] < 1e-3
    assert isinstance(res.surface, TriangleSurface)
