"""The P+PQ pipeline end to end: tolerances on shipped and unseen surfaces."""

import numpy as np
import pytest

from app.io.surfaces import load_surface
from resources import example_path
from solver.core.errors import InputError
from solver.core.metrics import face_planarity
from solver.core.stages import Stage
from solver.pq.pipeline import PlaneSpec, RationalizeOptions, iter_rationalize, rationalize
from tests.solver.surfaces import random_roof


def _check_targets(res):
    rep = res.report
    assert rep["delta_f_max"] < 1e-3, rep["delta_f_max"]
    assert rep["delta_P_constrained_max"] < 1e-3
    assert rep["distance_mean_over_diagonal"] < 5e-3
    assert rep["flipped_faces"] == 0 and rep["degenerate_faces"] == 0
    assert rep["meets_tolerances"]
    # the report's figures agree with an independent computation
    v = res.optimized.vertices
    assert np.isclose(face_planarity(v, res.optimized.mesh.faces).max(), rep["delta_f_max"])
    # the planar family stays vertical: each U-line lies in a vertical plane
    assert np.all(np.abs(res.optimized.plane_normals[:, 2]) < 1e-12)
    for pc, n, d in zip(
        res.optimized.planes, res.optimized.plane_normals, res.optimized.plane_offsets, strict=True
    ):
        assert np.abs(v[pc.vertices] @ n - d).max() < 1e-3 * res.surface.bbox_diagonal


@pytest.mark.parametrize("name", ["dome", "saddle", "mixed", "wave"])
def test_shipped_examples_reach_the_targets_with_auto_planes(name):
    surface = load_surface(example_path(name))
    _check_targets(rationalize(surface, RationalizeOptions(planes=PlaneSpec(auto=14))))


@pytest.mark.parametrize("seed", [101, 202, 303])
def test_unseen_random_roofs_reach_the_targets(seed):
    _check_targets(rationalize(random_roof(seed), RationalizeOptions(planes=PlaneSpec(auto=12))))


def test_picked_planes_are_interpolated_and_used():
    surface = load_surface(example_path("saddle"))
    picks = ((-5.0, np.radians(2.0)), (5.0, np.radians(8.0)))
    res = rationalize(surface, RationalizeOptions(planes=PlaneSpec(picks=picks, n_planes=12)))
    assert len(res.family) == 12
    d, th = res.family.d_theta(res.quality.centroid)
    assert np.isclose(d.min(), -5.0) and np.isclose(d.max(), 5.0)
    _check_targets(res)


def test_free_planes_may_tilt():
    surface = random_roof(7)
    res = rationalize(surface, RationalizeOptions(planes=PlaneSpec(auto=10), plane_mode="free"))
    assert res.report["delta_P_constrained_max"] < 1e-3
    assert res.report["delta_f_max"] < 1e-3


def test_stages_are_reported_in_order():
    surface = random_roof(3)
    gen = iter_rationalize(surface, RationalizeOptions(planes=PlaneSpec(auto=8), iterations=2))
    names = []
    try:
        while True:
            item = next(gen)
            if isinstance(item, Stage):
                names.append(item.name)
    except StopIteration as stop:
        opt = stop.value.optimized
        # two weighted iterations (the cap), then the constraint phase
        assert opt.iterations - opt.phase_iterations == 2 and opt.converged
    assert names == ["curvature", "quality", "planes", "extend", "remesh", "trim", "optimize"]


def test_complicated_asymptotic_curves_get_a_clear_message():
    # without the sectors around a singular vertex to fall back on (solver.pq.sectors)
    surface = load_surface(example_path("lilium"))
    with pytest.raises(InputError, match="asymptotic direction"):
        rationalize(surface, RationalizeOptions(planes=PlaneSpec(auto=12), sector_fallback=False))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"planes": PlaneSpec(auto=4), "plane_mode": "tilted"}, "plane mode"),
        ({"planes": PlaneSpec(auto=4), "edge_length": -1.0}, "edge length"),
    ],
)
def test_bad_options(kwargs, message):
    with pytest.raises(InputError, match=message):
        RationalizeOptions(**kwargs)


def test_plane_spec_needs_exactly_one_way():
    with pytest.raises(InputError, match="exactly one way"):
        PlaneSpec(auto=3, picks=((0.0, 0.0),))
    with pytest.raises(InputError, match="no planes"):
        PlaneSpec(picks=())
