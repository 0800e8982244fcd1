"""Panel mode states of the layout of app/project/mode_states.py, made without Qt (for the file and
controller tests; the GUI tests take theirs from the panels themselves)."""

from __future__ import annotations

import numpy as np


def grid_quads(ni: int, nj: int) -> np.ndarray:
    idx = np.arange(ni * nj, dtype=np.int64).reshape(ni, nj)
    return np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()],
        axis=1,
    )


def pp90_state(rng, *, fixed=(0, 1, 2)) -> dict:
    """A PP+90° state with awkward floats (-0.0, one ulp above 1, a NaN in the history)."""
    ni, nj = 4, 5
    vertices = rng.normal(size=(ni * nj, 3))
    vertices[0, 0] = -0.0
    vertices[1, 1] = np.nextafter(1.0, 2.0)
    ij = np.stack(np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij"), -1).reshape(-1, 2)
    return {
        "curve": rng.normal(size=(5, 2)),
        "closed": False,
        "origin": [0.0, -6.0],
        "a0": -0.295,
        "a1": 0.1 + 0.2,
        "m": ni,
        "n": nj,
        "horizontal_family": "V",
        "ground_boundary": True,
        "soft_orthogonality": False,
        "iterations": 10,
        "weights": {"pp": 1.0, "orth": 1.0, "fair": 0.03},
        "mesh": {"vertices": vertices, "faces": grid_quads(ni, nj), "grid_ij": ij.astype(np.int64)},
        "fixed": np.array(fixed, dtype=np.int64),
        "handle_indices": np.array([7], dtype=np.int64),
        "handle_targets": rng.normal(size=(1, 3)),
        "report": {"delta_P_max": {"U": 1e-5, "V": 2e-6}, "midline_deviation_mean": 0.01},
        "history": [{"pp": 1.5, "orth": float("nan")}],
    }


def funicular_state(rng, *, design_kind: str = "vault") -> dict:
    """A funicular state with a design, form-found forces and a result."""
    n, t = 12, 10
    design = rng.normal(size=(n, 3))
    out_v = rng.normal(size=(9, 3))
    edges = np.array([[0, 1], [1, 2], [3, 4], [4, 5], [0, 3]], dtype=np.int64)
    return {
        "design_kind": design_kind,
        "nx": 5,
        "ny": 4,
        "lx": 6.0,
        "ly": 4.0,
        "rise": 2.0,
        "area_load": 1.2589254117941673,
        "n_planes": 4,
        "iterations": 4,
        "pq": False,
        "weights": {"pp": 1.0, "static": 5.0, "fair": 0.1},
        "design": {"vertices": design, "faces": rng.integers(0, n, size=(t, 3))},
        "supports": np.array([0, 5, 11], dtype=np.int64),
        "found": {
            "forces": rng.normal(size=17),
            "loads": rng.uniform(size=n),
            "area_load": 1.0,
            "supports": np.array([0, 5, 11], dtype=np.int64),
        },
        "outcome": {
            "vertices": out_v,
            "faces": grid_quads(3, 3),
            "edges": edges,
            "forces": rng.normal(size=5),
            "supports": np.array([0, 8], dtype=np.int64),
            "loads": rng.uniform(size=9),
            "airy": rng.normal(size=(9, 3)),
            "reciprocal_vertices": rng.normal(size=(4, 3)),
            "reciprocal_edges": np.array([[0, 1], [2, 3]], dtype=np.int64),
            "report": {"V": 9, "pq": False, "equilibrium_max_over_mean_load": 3e-7},
            "history": [{"static": 0.5}, {"static": 1e-9}],
        },
    }
