"""The funicular structures' pyvista data: force tubes by sign and size, the Airy display."""

import numpy as np
import pytest

from app.scene.structures import airy_display, edge_force_style


def test_edge_force_style_separates_signs():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, 0, 1.0]])
    e = np.array([[0, 1], [1, 2], [0, 3]])
    w = np.array([2.0, -1.0, 0.0])
    out = edge_force_style(v, e, w, diagonal=100.0)
    assert out["compression"][0].shape == (1, 2, 3) and out["tension"][0].shape == (1, 2, 3)
    # axial forces |w| * length: 2 * 1 and 1 * 2 are equal, so the radii are equal
    assert out["compression"][1][0] == pytest.approx(out["tension"][1][0])
    assert out["compression"][1][0] == pytest.approx(100.0 * 0.008)


# ------------------------------------------------------------------------------- PP+90°


def test_airy_display_scales_phi_uniformly():
    rng = np.random.default_rng(3)
    p = np.column_stack([rng.uniform(0, 10, 30), rng.uniform(0, 5, 30), rng.uniform(-4e3, 2e3, 30)])
    d = airy_display(p)
    assert np.array_equal(d[:, :2], p[:, :2])
    assert np.ptp(d[:, 2]) == pytest.approx(0.4 * np.ptp(p[:, 0]))
    # one vertical factor: the order and the ratios of height differences are kept
    ratio = (d[:, 2] - d[0, 2])[1:] / (p[:, 2] - p[0, 2])[1:]
    assert np.allclose(ratio, ratio[0])


# ------------------------------------------------------- the modes in the project (undo, files)


def test_load_arrows_of_a_fine_mesh_are_an_even_sample():
    """3,600 free vertices: at most MAX_LOAD_ARROWS arrows, spread over the whole plan, their
    lengths still ∝ the loads and at most two sample cells long."""
    from app.scene.structures import MAX_LOAD_ARROWS, load_arrows

    x, y = np.meshgrid(np.linspace(0, 30, 62), np.linspace(0, 20, 62))
    v = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    edge = np.flatnonzero(
        (x.ravel() == 0) | (x.ravel() == 30) | (y.ravel() == 0) | (y.ravel() == 20)
    )
    loads = 1.0 + v[:, 0] / 30.0  # heavier to the east
    arrows = load_arrows(v, edge, loads, diagonal=float(np.hypot(30, 20)))
    assert 0.5 * MAX_LOAD_ARROWS < arrows.shape[0] <= MAX_LOAD_ARROWS
    base = arrows[:, 1]
    assert np.ptp(base[:, 0]) > 0.9 * 30 and np.ptp(base[:, 1]) > 0.9 * 20
    # each arrow's base is a free vertex and its length is ∝ that vertex's load
    index = {tuple(p): k for k, p in enumerate(v)}
    ids = np.array([index[tuple(p)] for p in base])
    assert not np.isin(ids, edge).any()
    length = arrows[:, 0, 2] - arrows[:, 1, 2]
    assert np.allclose(length / loads[ids], length[0] / loads[ids[0]])
    cell = np.sqrt(30 * 20 / MAX_LOAD_ARROWS)
    assert length.max() <= 2.0 * cell + 1e-9
