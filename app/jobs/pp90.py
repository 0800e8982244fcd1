"""The window's PP+90° job (paper Section 4.2): an edit of a PP+90° mesh in a child process.

:class:`PP90Job` holds the arguments of :func:`solver.pp90.edit.iter_edit_pp90`; called, it
runs the edit as a generator, so the window sees a :class:`~solver.core.problem.Progress` per
iteration (its energies and vertices) and Stop ends it between iterations.  It returns a
:class:`PP90Outcome`.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver.core.mesh import QuadMesh

__all__ = ["PP90Job", "PP90Outcome", "pp90_job"]


@dataclass(frozen=True, eq=False)
class PP90Outcome:
    """An edited mesh: its vertices, the report (``PP90Report.as_dict()``), energies."""

    vertices: np.ndarray
    report: dict
    history: tuple[dict, ...]
    warnings: tuple[str, ...]


@dataclass(frozen=True, kw_only=True, eq=False)
class PP90Job:
    """An edit of a PP+90° mesh (the arguments of :func:`solver.pp90.edit.iter_edit_pp90`)."""

    mesh: QuadMesh
    fixed: np.ndarray
    handles: dict = field(default_factory=dict)
    horizontal_family: str | None = None
    ground_boundary: bool = False
    soft_orthogonality: bool = False
    weights: dict = field(default_factory=dict)
    iterations: int = 100
    tolerance: float = 1e-6  # looser while a handle is dragged (the window's live edits)

    def __call__(self) -> Generator[Any, None, PP90Outcome]:
        return pp90_job(self)


def pp90_job(job: PP90Job) -> Generator[Any, None, PP90Outcome]:
    """Edit under PP + E_orth + fairness (Section 4.2), yielding the edit's stage and progress."""
    from solver.core.problem import SolveOptions
    from solver.pp90.edit import iter_edit_pp90

    res = yield from iter_edit_pp90(
        job.mesh,
        fixed=np.asarray(job.fixed, np.int64),
        handles=job.handles or None,
        horizontal_family=job.horizontal_family,
        ground_boundary=job.ground_boundary,
        soft_orthogonality=job.soft_orthogonality,
        weights=job.weights or None,
        iterations=int(job.iterations),
        options=SolveOptions(tolerance=float(job.tolerance)),
    )
    return PP90Outcome(
        vertices=np.asarray(res.vertices, np.float64).copy(),
        report={**res.report.as_dict(), **res.solve.summary()},
        history=tuple(dict(h) for h in res.solve.history),
        warnings=tuple(res.warnings),
    )
