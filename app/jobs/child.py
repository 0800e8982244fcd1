"""The child process that runs a window's job (a generator) away from the GUI process.

The window's :class:`~app.gui.worker.Runner` starts :func:`run_in_child` in a process of
:func:`process_context` and relays what it sends.  Nothing here imports Qt: the child loads
only the solver and the job modules of :mod:`app.jobs`, never the window.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Generator
from typing import Any

__all__ = ["CHILD_NICENESS", "JOB_MODULES", "Job", "process_context", "run_in_child"]

Job = Callable[[], Generator[Any, None, Any]]
# the modules a fork server imports once, so each job's child starts in milliseconds
JOB_MODULES = ("app.jobs.pq", "app.jobs.funicular", "app.jobs.pp90")


def run_in_child(job: Job, conn, cancel) -> None:
    """Run ``job`` in a child process, sending ``(kind, payload)`` messages back over ``conn``.

    ``cancel`` (a multiprocessing Event) is checked between items, like the thread worker.
    The child runs at a lower priority than the window, which renders on the same cores.
    """
    try:
        if hasattr(os, "nice"):
            os.nice(CHILD_NICENESS)
        gen = job()
        while True:
            if cancel.is_set():
                gen.close()
                conn.send(("cancelled", None))
                return
            try:
                item = next(gen)
            except StopIteration as stop:
                conn.send(("done", stop.value))
                return
            conn.send(("item", item))
    except Exception as exc:  # sent to the parent, which shows a dialog
        text = traceback.format_exc()
        try:
            conn.send(("error", (exc, text)))
        except Exception:  # the exception itself does not pickle: send its text
            conn.send(("error", (RuntimeError(f"{type(exc).__name__}: {exc}"), text)))
    finally:
        conn.close()


_CONTEXT = None
# the lowest priority: the window's renders and compositions win the cores whenever they run
# (gui6k on 24 December 2026: the worst gap 30-40 ms at 19 against 45-49 ms at 10); a solve
# alone is not slowed, the priority only counts while the two compete
CHILD_NICENESS = 19


def process_context():
    """The multiprocessing context of the solver processes (forkserver where there is one).

    A fork server starts once from a fresh interpreter that has imported the solver, then
    forks a child per job in milliseconds, without copying the GUI process (whose Qt and GL
    state must not be forked).
    """
    global _CONTEXT
    if _CONTEXT is None:
        import multiprocessing as mp

        methods = mp.get_all_start_methods()
        _CONTEXT = mp.get_context("forkserver" if "forkserver" in methods else "spawn")
        if "forkserver" in methods:
            _CONTEXT.set_forkserver_preload(["numpy", "scipy.sparse", *JOB_MODULES])
    return _CONTEXT
