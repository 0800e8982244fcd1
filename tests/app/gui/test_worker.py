"""The window's job runner: generations, restarts, rate limits, Stop, failures, shutdown."""

from __future__ import annotations

import threading
import time

import pytest

from app.gui.worker import Runner

TIMEOUT = 60_000


def slow_job(n, *, delay=0.01, started=None, closed=None, result="done"):
    def job():
        if started is not None:
            started.set()
        try:
            for k in range(n):
                time.sleep(delay)
                yield k
        except GeneratorExit:
            if closed is not None:
                closed.set()
            raise
        return result

    return job


def test_runner_limits_progress_rate_and_sends_the_last_item(qtbot):
    runner = Runner(max_rate=30.0, throttled=(int,))
    got = []
    runner.progress.connect(lambda kind, item: got.append(item))
    t0 = time.monotonic()
    with qtbot.waitSignal(runner.done, timeout=TIMEOUT) as done:
        runner.start("count", slow_job(300, delay=0.001))
    elapsed = time.monotonic() - t0
    assert done.args == ["count", "done"]
    assert got[-1] == 299  # the held-back last item is sent before the result
    assert got == sorted(got)
    assert len(got) <= 30.0 * elapsed + 2 < 300
    assert runner.wait(5)


def test_runner_restart_cancels_the_old_job_and_drops_its_signals(qtbot):
    runner = Runner(throttled=())
    items, done = [], []
    runner.item.connect(lambda kind, item: items.append((kind, item)))
    runner.done.connect(lambda kind, result: done.append((kind, result)))
    started, closed = threading.Event(), threading.Event()
    first = runner.start("a", slow_job(10_000, started=started, closed=closed, result="old"))
    assert started.wait(10)
    second = runner.start("b", slow_job(3, result="new"))
    assert second == first + 1 and runner.generation == second
    qtbot.waitUntil(lambda: bool(done), timeout=TIMEOUT)
    assert closed.is_set(), "the old generator was not closed"
    assert done == [("b", "new")]
    assert ("b", 2) in items
    late = [item for kind, item in items if kind == "a" and item > 50]
    assert not late  # nothing of the old job after the restart
    qtbot.waitUntil(lambda: not runner.is_busy(), timeout=TIMEOUT)


def test_runner_stop_closes_the_generator_between_items(qtbot):
    runner = Runner(throttled=())
    started, closed = threading.Event(), threading.Event()
    runner.start("slow", slow_job(100_000, delay=0.005, started=started, closed=closed))
    assert started.wait(10)
    t0 = time.monotonic()
    with qtbot.waitSignal(runner.stopped, timeout=TIMEOUT) as stopped:
        assert runner.cancel()
    assert stopped.args == ["slow"]
    assert closed.is_set() and time.monotonic() - t0 < 2.0
    qtbot.waitUntil(lambda: not runner.is_busy(), timeout=TIMEOUT)


def test_runner_reports_a_failure_with_its_traceback(qtbot):
    def job():
        yield 1
        raise ValueError("broken on purpose")

    runner = Runner(throttled=())
    with qtbot.waitSignal(runner.error, timeout=TIMEOUT) as error:
        runner.start("bad", job)
    kind, failure = error.args
    assert kind == "bad" and isinstance(failure.error, ValueError)
    assert "broken on purpose" in failure.traceback
    qtbot.waitUntil(lambda: not runner.is_busy(), timeout=TIMEOUT)


def test_runner_shutdown_interrupts_and_waits(qtbot):
    runner = Runner(throttled=())
    started, closed = threading.Event(), threading.Event()
    runner.start("slow", slow_job(100_000, started=started, closed=closed))
    assert started.wait(10)
    assert runner.shutdown(timeout=10)
    assert closed.is_set() and not runner.is_busy()
    with pytest.raises(RuntimeError):
        runner.start("late", slow_job(1))
