"""The common shape of an energy term (paper Section 5.1).

A term owns a fixed Jacobian sparsity pattern (``rows``, ``cols``, built once from index arrays)
and, given the variable vector, returns its residual vector ``r`` and the values of its Jacobian
entries in the same order as the pattern.  Its energy is ``r · r``; the optimiser multiplies ``r``
and the Jacobian by ``sqrt(λ)`` (Eq. 16).  Duplicate ``(row, col)`` entries are summed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Layout", "Term", "xyz_cols"]


@dataclass(frozen=True)
class Layout:
    """Where each kind of variable lives in the variable vector.

    ``x = [vertices (3n) | face normals (3m_pq) | plane normals (3p) | plane offsets (p) |
    force variables (E_w)]``.
    """

    n_vertices: int
    n_face_normals: int = 0
    n_planes: int = 0
    n_force: int = 0

    @property
    def off_face_normals(self) -> int:
        return 3 * self.n_vertices

    @property
    def off_plane_normals(self) -> int:
        return self.off_face_normals + 3 * self.n_face_normals

    @property
    def off_plane_offsets(self) -> int:
        return self.off_plane_normals + 3 * self.n_planes

    @property
    def off_force(self) -> int:
        return self.off_plane_offsets + self.n_planes

    @property
    def size(self) -> int:
        return self.off_force + self.n_force

    def vertices(self, x: np.ndarray) -> np.ndarray:
        return x[: 3 * self.n_vertices].reshape(-1, 3)

    def face_normals(self, x: np.ndarray) -> np.ndarray:
        return x[self.off_face_normals : self.off_plane_normals].reshape(-1, 3)

    def plane_normals(self, x: np.ndarray) -> np.ndarray:
        return x[self.off_plane_normals : self.off_plane_offsets].reshape(-1, 3)

    def plane_offsets(self, x: np.ndarray) -> np.ndarray:
        return x[self.off_plane_offsets : self.off_force]

    def force(self, x: np.ndarray) -> np.ndarray:
        return x[self.off_force : self.size]


def xyz_cols(base: int, index: np.ndarray) -> np.ndarray:
    """Columns of the x, y, z components of 3-vectors ``index`` starting at ``base``: (k, 3)."""
    return base + 3 * np.asarray(index, np.int64)[:, None] + np.arange(3)


@dataclass
class Term:
    """An energy term with a fixed Jacobian pattern.

    Subclasses set ``name``, ``n_residuals``, ``rows`` and ``cols`` in ``__init__`` and implement
    :meth:`evaluate`.  ``context`` is refreshed by :meth:`update` once per iteration (closest
    points, lagged loads) and held fixed during the step.
    """

    name: str = "term"
    n_residuals: int = 0
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    cols: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    constraint: bool = True  # a hard constraint (met to the tolerance by the constraint phase)
    # how a hard constraint is measured against the tolerance (:meth:`violation`): the figure
    # ("delta_f", "delta_P", "equilibrium", "diagonals") and what it is measured on
    # ("face", "plane", "vertex")
    measure: str = ""
    element: str = ""

    def update(self, x: np.ndarray) -> None:
        """Refresh per-iteration data from the current variables (default: nothing)."""

    def violation(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the scale-free violation per element, the elements' ids); hard constraints only."""
        raise NotImplementedError(f"the term {self.name!r} has no violation measure")

    def always_zero(self, x0: np.ndarray, fixed: np.ndarray) -> np.ndarray | None:
        """Entries of the pattern whose value stays 0 with the ``fixed`` variables at their
        ``x0`` (left out of the normal equations, whose factor they would only fill), or None."""
        return None

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError
