"""Long work off the GUI thread: a generator job run by a worker on a ``QThread``.

A *job* is a zero-argument callable returning a generator (STYLE.md: long work is a
generator).  The generator yields items — stage markers, intermediate results, optimiser
``Progress`` — and returns its result.  :class:`Runner` runs one job at a time:

* each :meth:`Runner.start` bumps a *generation* counter; every signal a worker sends carries
  the generation it was started with, and the runner drops signals of older generations, so a
  restarted run (a slider drag, a handle drag) never shows stale results;
* a start while a job runs cancels that job and queues the new one, which starts as soon as
  the old thread has finished: at most one worker thread exists at a time, however fast the
  restarts come, and a queued job replaces any job queued before it (latest wins);
* :meth:`Runner.cancel` (Stop) asks the worker to close the generator; the worker checks
  between items, so a run stops after the iteration in progress;
* progress items (by default ``solver.core.problem.Progress``) are forwarded at most
  ``max_rate`` times a second, through a one-item mailbox: when the GUI thread is slower
  than that, it gets the newest item and skips the rest, so no backlog builds up; the last
  item held back is delivered before the result;
* the runner keeps the Python references of each worker and thread until the thread has
  finished, and :meth:`Runner.shutdown` (on close) requests interruption and waits;
* with ``isolation="process"`` the generator runs in a child process and the worker thread
  relays what it yields: the GUI thread then never waits for the solver's GIL (measured:
  thread isolation stalled the event loop for 230 ms per iteration and 2 s per remesh of a
  6,000-vertex problem; process isolation keeps it responsive), and Stop ends even an
  uninterruptible stage (the child is terminated after a grace period).

Signals are connected to slots of the runner, a GUI-thread object, never to bare lambdas,
so they are delivered as queued calls in the GUI thread.
"""

from __future__ import annotations

import threading
import time
import traceback
from dataclasses import dataclass

from PySide6.QtCore import QObject, QThread, Signal, Slot

from app.jobs.child import Job, process_context, run_in_child
from solver.core.problem import Progress

__all__ = ["Failure", "Job", "Runner"]


@dataclass(frozen=True)
class Failure:
    """An exception raised by a job, with its traceback as text (for the log)."""

    error: BaseException
    traceback: str


class _Worker(QObject):
    """Runs one job's generator for its thread; every signal carries the generation.

    ``isolation="thread"`` iterates the generator in the worker's QThread;
    ``isolation="process"`` runs it in a child process (the job must pickle) and the thread
    only relays its messages, so the solver's long C calls that hold the GIL cannot stall the
    GUI thread, and Stop can end even a stage that cannot be interrupted (after a grace
    period the child is terminated).
    """

    itemReady = Signal(int, object)
    progressed = Signal(int)  # "a progress item is waiting": fetch it with take()
    finished = Signal(int, object)
    failed = Signal(int, object)
    cancelled = Signal(int)

    POLL_S = 0.02
    GRACE_S = 1.0  # after a Stop, how long a child process may take to stop by itself

    def __init__(
        self,
        generation: int,
        job: Job,
        *,
        min_interval: float,
        throttled: tuple,
        isolation: str = "thread",
    ):
        super().__init__()
        self.generation = generation
        self._job = job
        self._min_interval = float(min_interval)
        self._throttled = throttled
        self._isolation = isolation
        self._cancel = threading.Event()
        self._lock = threading.Lock()
        self._latest = None
        self._posted = False
        self._pending = None
        self._last_sent = -1.0

    def _post(self, generation: int, item) -> None:
        """Leave ``item`` in the mailbox; notify only when the last notice was taken.

        However slowly the GUI thread draws, at most one progress notice waits in its queue,
        so a Stop or a result is never stuck behind a backlog of stale progress.
        """
        with self._lock:
            self._latest = item
            if self._posted:
                return
            self._posted = True
        self.progressed.emit(generation)

    def take(self):
        """The newest progress item (None when there is none); called from the GUI thread."""
        with self._lock:
            item, self._latest = self._latest, None
            self._posted = False
        return item

    def cancel(self) -> None:
        """Ask the job to stop (thread-safe); it stops before its next item."""
        self._cancel.set()

    def _cancel_requested(self) -> bool:
        thread = QThread.currentThread()
        return self._cancel.is_set() or bool(thread and thread.isInterruptionRequested())

    def _deliver(self, item) -> None:
        g = self.generation
        if isinstance(item, self._throttled):
            now = time.monotonic()
            if now - self._last_sent >= self._min_interval:
                self._post(g, item)
                self._last_sent, self._pending = now, None
            else:
                self._pending = item
        else:
            self._flush()  # keep the order: progress before what follows it
            self.itemReady.emit(g, item)

    def _flush(self) -> None:
        if self._pending is not None:
            self._post(self.generation, self._pending)
            self._pending = None

    @Slot()
    def run(self) -> None:
        try:
            if self._isolation == "process":
                self._run_process()
            else:
                self._run_thread()
        except Exception as exc:  # reported to the GUI thread, which shows a dialog
            self.failed.emit(self.generation, Failure(exc, traceback.format_exc()))
        finally:
            self._job = None  # drop the job's closure (surfaces, meshes) with the thread
            # The thread ends itself: its ``finished`` reaches the runner after the last signal
            # above (both are queued to the runner, in order), and ``QThread.wait`` on close
            # cannot deadlock waiting for a ``quit`` from the blocked GUI thread.
            QThread.currentThread().quit()

    def _run_thread(self) -> None:
        g = self.generation
        gen = self._job()
        while True:
            if self._cancel_requested():
                gen.close()  # GeneratorExit inside the job: it releases what it holds
                self.cancelled.emit(g)
                return
            try:
                item = next(gen)
            except StopIteration as stop:
                self._flush()
                self.finished.emit(g, stop.value)
                return
            self._deliver(item)

    def _run_process(self) -> None:
        g = self.generation
        ctx = process_context()
        receiver, sender = ctx.Pipe(duplex=False)
        stop = ctx.Event()
        child = ctx.Process(
            target=run_in_child, args=(self._job, sender, stop), name=f"planarlines-job-{g}"
        )
        child.daemon = True
        child.start()
        sender.close()
        stop_asked: float | None = None
        try:
            while True:
                if stop_asked is None and self._cancel_requested():
                    stop.set()
                    stop_asked = time.monotonic()
                if stop_asked is not None and time.monotonic() - stop_asked > self.GRACE_S:
                    child.terminate()  # a long stage that cannot stop between items
                    self.cancelled.emit(g)
                    return
                try:
                    ready = receiver.poll(self.POLL_S)
                    message = receiver.recv() if ready else None
                except EOFError:
                    message = ("lost", None)
                if message is None:
                    if not child.is_alive() and not receiver.poll(0):
                        message = ("lost", None)
                    else:
                        continue
                kind, payload = message
                if kind == "item":
                    if stop_asked is None:
                        self._deliver(payload)
                elif kind == "done":
                    self._flush()
                    self.finished.emit(g, payload)
                    return
                elif kind == "cancelled":
                    self.cancelled.emit(g)
                    return
                elif kind == "error":
                    error, text = payload
                    self.failed.emit(g, Failure(error, text))
                    return
                else:  # the child died without a word (killed, out of memory, a crash)
                    if stop_asked is not None:
                        self.cancelled.emit(g)
                        return
                    child.join(1.0)
                    raise RuntimeError(
                        f"the solver process ended unexpectedly (exit code {child.exitcode})"
                    )
        finally:
            receiver.close()
            child.join(2.0)
            if child.is_alive():
                child.kill()
                child.join(1.0)


class Runner(QObject):
    """Runs generator jobs on a worker thread, one at a time, newest first.

    Parameters
    ----------
    max_rate : float
        Progress items per second at most (30 by default).
    throttled : tuple of types
        Items of these types are rate-limited (``Progress`` by default); others are sent as
        they come.
    isolation : {"thread", "process"}
        Run the generator in the worker thread, or in a child process with the thread
        relaying its items (jobs must then pickle: module-level functions and
        ``functools.partial``, not lambdas).

    Signals
    -------
    item(str, object)
        ``(kind, item)``: an item the current job yielded (a stage, an intermediate result).
    progress(str, object)
        ``(kind, item)``: a rate-limited progress item.
    done(str, object)
        ``(kind, result)``: the job returned.
    error(str, object)
        ``(kind, Failure)``: the job raised.
    stopped(str)
        The job was cancelled by :meth:`cancel` (not by a restart).
    busyChanged(bool)
        A job started, or the last one ended with none queued.
    """

    item = Signal(str, object)
    progress = Signal(str, object)
    done = Signal(str, object)
    error = Signal(str, object)
    stopped = Signal(str)
    busyChanged = Signal(bool)

    def __init__(
        self,
        parent: QObject | None = None,
        *,
        max_rate: float = 30.0,
        throttled: tuple = (Progress,),
        isolation: str = "thread",
    ):
        super().__init__(parent)
        if isolation not in ("thread", "process"):
            raise ValueError(f"isolation must be 'thread' or 'process', got {isolation!r}")
        self.isolation = isolation
        self._min_interval = 1.0 / float(max_rate)
        self._throttled = tuple(throttled)
        self._generation = 0
        self._kind = ""
        self._current: tuple[QThread, _Worker] | None = None
        self._finishing: list[tuple[QThread, _Worker]] = []
        self._queued: tuple[int, str, Job] | None = None
        self._busy = False
        self._shut = False

    # ----------------------------------------------------------------------- API

    @property
    def generation(self) -> int:
        """The generation of the newest job (started or queued)."""
        return self._generation

    @property
    def kind(self) -> str:
        """The kind of the newest job ("" before the first)."""
        return self._kind

    def is_busy(self) -> bool:
        """A job runs or is queued, or a thread is still finishing."""
        return self._busy

    def is_shut_down(self) -> bool:
        """:meth:`shutdown` was called: the runner takes no more jobs."""
        return self._shut

    def has_pending(self) -> bool:
        """A job runs or is queued (threads that are only finishing do not count)."""
        return self._current is not None or self._queued is not None

    def start(self, kind: str, job: Job) -> int:
        """Run ``job`` (cancelling the running one); returns its generation."""
        if self._shut:
            raise RuntimeError("the runner has been shut down")
        self._generation += 1
        self._kind = kind
        if self._current is not None:
            self._current[1].cancel()
            self._queued = (self._generation, kind, job)
        else:
            self._launch(self._generation, kind, job)
        self._set_busy(True)
        return self._generation

    def cancel(self) -> bool:
        """Stop the current job (and drop a queued one); True when there was one."""
        had = self._queued is not None or self._current is not None
        self._queued = None
        if self._current is not None:
            self._current[1].cancel()
        return had

    def invalidate(self) -> None:
        """Cancel whatever runs and ignore everything it still sends (the inputs changed)."""
        self._generation += 1
        self._queued = None
        if self._current is not None:
            self._current[1].cancel()

    def wait(self, timeout: float = 30.0) -> bool:
        """Block until no thread runs (tests, shutdown); True when none is left."""
        deadline = time.monotonic() + timeout
        for thread, _ in [*self._finishing, *([self._current] if self._current else [])]:
            remaining = max(0, int(1000 * (deadline - time.monotonic())))
            if not thread.wait(remaining):
                return False
        return True

    def shutdown(self, timeout: float = 10.0) -> bool:
        """Cancel, request interruption and wait for the thread (on close); True when it ended."""
        self._shut = True
        self.invalidate()
        for thread, worker in [*self._finishing, *([self._current] if self._current else [])]:
            worker.cancel()
            thread.requestInterruption()
        ok = self.wait(timeout)
        for thread, _ in [*self._finishing, *([self._current] if self._current else [])]:
            thread.quit()
            thread.wait(1000)
        self._current = None
        self._finishing.clear()
        self._set_busy(False)
        return ok

    # ---------------------------------------------------------------- internals

    def _launch(self, generation: int, kind: str, job: Job) -> None:
        thread = QThread()
        thread.setObjectName(f"planarlines-{kind}-{generation}")
        worker = _Worker(
            generation,
            job,
            min_interval=self._min_interval,
            throttled=self._throttled,
            isolation=self.isolation,
        )
        worker.moveToThread(thread)
        worker.itemReady.connect(self._on_worker_itemReady)
        worker.progressed.connect(self._on_worker_progressed)
        worker.finished.connect(self._on_worker_finished)
        worker.failed.connect(self._on_worker_failed)
        worker.cancelled.connect(self._on_worker_cancelled)
        thread.started.connect(worker.run)
        thread.finished.connect(self._on_thread_finished)
        self._current = (thread, worker)
        thread.start()

    def _is_current(self, generation: int) -> bool:
        return generation == self._generation

    def _end_of(self, generation: int) -> None:
        """The worker of ``generation`` sent its last signal: let its thread finish."""
        if self._current is not None and self._current[1].generation == generation:
            self._finishing.append(self._current)
            self._current = None

    @Slot(int, object)
    def _on_worker_itemReady(self, generation: int, item) -> None:  # noqa: N802
        if self._is_current(generation):
            self.item.emit(self._kind, item)

    @Slot(int)
    def _on_worker_progressed(self, generation: int) -> None:  # noqa: N802
        worker = self.sender()
        item = worker.take() if isinstance(worker, _Worker) else None
        if item is not None and self._is_current(generation):
            self.progress.emit(self._kind, item)

    @Slot(int, object)
    def _on_worker_finished(self, generation: int, result) -> None:
        self._end_of(generation)
        if self._is_current(generation):
            self.done.emit(self._kind, result)

    @Slot(int, object)
    def _on_worker_failed(self, generation: int, failure) -> None:
        self._end_of(generation)
        if self._is_current(generation):
            self.error.emit(self._kind, failure)

    @Slot(int)
    def _on_worker_cancelled(self, generation: int) -> None:
        self._end_of(generation)
        if self._is_current(generation):
            self.stopped.emit(self._kind)

    @Slot()
    def _on_thread_finished(self) -> None:
        thread = self.sender()
        if self._current is not None and self._current[0] is thread:
            self._finishing.append(self._current)  # ended without a last signal
            self._current = None
        for entry in list(self._finishing):
            if entry[0] is thread:
                self._finishing.remove(entry)
                entry[1].deleteLater()
                entry[0].deleteLater()
        if self._shut:
            return
        if self._current is None and self._queued is not None:
            generation, kind, job = self._queued
            self._queued = None
            if generation == self._generation:
                self._launch(generation, kind, job)
                return
        if self._current is None and self._queued is None:
            self._set_busy(False)

    def _set_busy(self, busy: bool) -> None:
        if busy != self._busy:
            self._busy = busy
            self.busyChanged.emit(busy)
