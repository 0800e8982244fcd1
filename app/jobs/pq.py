"""The window's P+PQ jobs: the one P+PQ pipeline (:mod:`solver.pq.pipeline`) in a child process.

A job is a picklable zero-argument callable that returns a generator (what the window's
:class:`~app.gui.worker.Runner` runs): :class:`PQJob` analyses a surface, or runs
:func:`~solver.pq.pipeline.iter_rationalize` from what the window kept (the analysis, the
family, the mesh, its plane constraints, fixed vertices and handles).  A run returns a lean
:class:`Solved`: the optimiser's result, its plane constraints and the report; the analysis,
the chosen family and the remeshed grid reach the window as the pipeline yields them.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass
from typing import Any

from solver.core.problem import PlaneConstraint, Result
from solver.core.surface import TriangleSurface
from solver.pq.pipeline import Analysis, Given, RationalizeOptions, analyse, iter_rationalize

__all__ = ["PQJob", "Solved"]


@dataclass(frozen=True, eq=False)
class Solved:
    """An optimisation ended: its result, its plane constraints and the report (Sec. 5.2)."""

    result: Result
    planes: tuple[PlaneConstraint, ...]
    report: dict


@dataclass(frozen=True, kw_only=True, eq=False)
class PQJob:
    """A P+PQ job: ``analyse_only`` for the analysis of a surface, else a run.

    ``surface`` is a lean copy (no caches) of the project's surface; everything the job
    needs is copied out of the project, so it never sees the live state.
    """

    surface: TriangleSurface
    options: RationalizeOptions
    given: Given | None = None
    analyse_only: bool = False

    def __call__(self) -> Generator[Any, None, Analysis | Solved]:
        return self._run()

    def _run(self) -> Generator[Any, None, Analysis | Solved]:
        if self.analyse_only:
            return (yield from analyse(self.surface, self.options))
        res = yield from iter_rationalize(self.surface, self.options, self.given)
        return Solved(result=res.optimized, planes=res.planes, report=res.report)
