"""The window's benchmark case (``planarlines bench --case gui6k``) runs as the bench runs it,
on a smaller problem: it drives the window through the controller's and session's API, which
a rename would break without a test."""

from app.gui.bench import run_gui_case


def test_the_gui_bench_case_measures_a_run(qtbot):
    row = run_gui_case(runs=1, divisor=30.0, n_planes=10)
    assert "error" not in row, row
    (run,) = row["runs"]
    assert row["V"] == run["V"] > 50
    assert run["ticks"] > 0 and run["seconds"] > 0
    assert row["worst_ms"] >= row["p99_ms"] >= -10.0  # ms late beyond the 10 ms interval
