"""Long work as generators: the :class:`Stage` marker and :func:`drain`.

Every pipeline of the project (Sections 2, 3 and 4, and the optimiser of Section 5) is a
generator: it yields a :class:`Stage` when a stage starts, the optimiser's
:class:`~solver.core.problem.Progress` once per iteration and, for the window, intermediate
results, and it returns its result.  The caller cancels by closing the generator.
:func:`drain` runs one to its value, for the plain wrappers (``solve``, ``rationalize``, ...).
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["Stage", "drain", "passing"]

T = TypeVar("T")


@dataclass(frozen=True)
class Stage:
    """A stage of a pipeline starts: its ``name`` (``"remesh"``, ``"optimize"``, ...) and a
    sentence for the user."""

    name: str
    message: str


def drain(gen: Generator[Any, Any, T], on_item: Callable[[Any], None] | None = None) -> T:
    """Run a generator to its end and return its value; ``on_item`` sees every item yielded."""
    while True:
        try:
            item = next(gen)
        except StopIteration as stop:
            return stop.value
        if on_item is not None:
            on_item(item)


def passing(gen: Generator[Any, Any, T], *kinds: type) -> Generator[Any, None, T]:
    """Yield only the items of ``gen`` that are instances of ``kinds``; return its value.

    A pipeline run inside another (the Airy surface's P+PQ remeshing inside P+F) passes on
    its stages and progress, not the intermediate results meant for the window.
    """
    while True:
        try:
            item = next(gen)
        except StopIteration as stop:
            return stop.value
        if isinstance(item, kinds):
            yield item
