"""The live energy plot: its data, its log scale, and what it draws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.widgets.conftest import grab_array, pixel
from widgets.energy_plot import EnergyPlot, format_energy


@pytest.fixture
def plot(qtbot):
    widget = EnergyPlot(
        labels={"pp": "E_PP", "pq": "E_PQ"}, colors={"pp": "#0072b2", "pq": "#e69f00"}
    )
    qtbot.addWidget(widget)
    widget.resize(520, 280)
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def test_history_pads_terms_that_come_and_go(plot):
    plot.add_iteration({"pp": 1.0, "pq": 0.5})
    plot.add_iteration({"pp": 0.1})
    plot.add_iteration({"pp": 0.01, "fair": 2.0})
    history = plot.history()
    assert history["iteration"].tolist() == [0.0, 1.0, 2.0]
    assert history["pp"].tolist() == [1.0, 0.1, 0.01]
    assert history["pq"][:1].tolist() == [0.5] and np.isnan(history["pq"][1:]).all()
    assert np.isnan(history["fair"][:2]).all() and history["fair"][2] == 2.0
    plot.clear()
    assert plot.iteration_count() == 0 and list(plot.history()) == ["iteration"]


def test_log_scale_places_decades_evenly(plot):
    for k in range(5):
        plot.add_iteration({"pp": 10.0 ** (-k)})
    plot.set_target(None)
    ys = [plot.data_to_pixel(0, 10.0 ** (-k)).y() for k in range(5)]
    gaps = np.diff(ys)
    assert (gaps > 0).all() and gaps == pytest.approx(np.full(4, gaps[0]))
    xs = [plot.data_to_pixel(k, 1.0).x() for k in range(5)]
    assert np.diff(xs) == pytest.approx(np.full(4, np.diff(xs)[0]))


def test_lines_are_drawn_in_their_colours(plot):
    for k in range(10):
        plot.add_iteration({"pp": 3.0 * 0.3**k, "pq": 0.5 * 0.2**k, "zero": 0.0, "bad": math.nan})
    image = grab_array(plot)
    blue, orange = np.array([0, 114, 178]), np.array([230, 159, 0])
    for k in (2, 5, 8):
        assert (
            np.abs(pixel(image, plot.data_to_pixel(k + 0.5, 3.0 * 0.3 ** (k + 0.5))) - blue).max()
            <= 40
        )
        assert (
            np.abs(pixel(image, plot.data_to_pixel(k + 0.5, 0.5 * 0.2 ** (k + 0.5))) - orange).max()
            <= 40
        )
    background = pixel(image, plot.data_to_pixel(8.0, 1.0))
    assert np.abs(background - blue).max() > 60 and np.abs(background - orange).max() > 60


def test_empty_and_all_zero_plots_draw_a_message(plot):
    image = grab_array(plot)
    assert image.std() > 3  # frame and text
    plot.add_iteration({"pp": 0.0})
    with pytest.raises(ValueError):
        plot.data_to_pixel(0, 1.0)
    assert grab_array(plot).std() > 3


def test_format_energy():
    assert format_energy(3.2e-4) == "3.20e\u221204"
    assert format_energy(0.0) == "0" and format_energy(math.nan) == "—"


def test_round_off_energies_do_not_squeeze_the_axis(plot):
    plot.set_target(None)
    plot.add_iteration({"pp": 1e-31, "pq": 1.0})  # a term that starts at round-off
    for k in range(1, 4):
        plot.add_iteration({"pp": 10.0 ** (-2 - k), "pq": 10.0 ** (-k)})
    rect = plot.plot_rect()
    decade = plot.data_to_pixel(0, 1e-3).y() - plot.data_to_pixel(0, 1e-2).y()
    assert decade == pytest.approx(rect.height() / 12)  # at most 12 decades on the axis
    # below the axis: drawn on the bottom edge, not outside the plot
    assert plot.data_to_pixel(0, 1e-31).y() == pytest.approx(rect.bottom())


def test_a_dashed_term_shows_over_an_equal_one(qtbot):
    """Two terms of equal energies: the dashed one is drawn last, so both colours show along
    the line (the solid between the dashes)."""
    widget = EnergyPlot(colors={"prox": "#0072b2", "prox_tan": "#e69f00"}, dashed=("prox_tan",))
    qtbot.addWidget(widget)
    widget.resize(520, 280)
    widget.show()
    qtbot.waitExposed(widget)
    for k in range(4):
        widget.add_iteration({"prox_tan": 2.0 * 0.5**k, "prox": 2.0 * 0.5**k})
    image = grab_array(widget)
    blue, orange = np.array([0, 114, 178]), np.array([230, 159, 0])
    samples = [
        pixel(image, widget.data_to_pixel(x, 2.0 * 0.5**x)) for x in np.linspace(0.3, 2.7, 60)
    ]
    near = lambda c: sum(np.abs(s - c).max() <= 50 for s in samples)  # noqa: E731
    assert near(orange) >= 10 and near(blue) >= 5


def test_the_target_label_stays_readable_where_a_curve_runs_through_it(plot):
    """The dashed target line's label is drawn over the curves on a patch of background: a
    term running along the label's place does not hide it."""
    for k in range(10):
        plot.add_iteration({"pp": 1.4e-3, "pq": 10.0 * 0.3**k})
    box = plot.target_label_rect()
    assert box is not None and plot.plot_rect().contains(box)
    y = plot.data_to_pixel(0.5, 1.4e-3).y()  # the pp line passes through the label's box
    assert box.top() + 2 <= y <= box.bottom() - 2
    image = grab_array(plot)
    region = image[int(box.top()) + 1 : int(box.bottom()), int(box.left()) + 1 : int(box.right())]
    blue = np.array([0, 114, 178])
    assert not (np.abs(region[..., :3].astype(int) - blue).max(axis=-1) <= 40).any()
    assert (region[..., :3].max(axis=-1) < 110).sum() > 10  # the label's dark text
    # outside the box the line is drawn in its colour
    assert np.abs(pixel(image, plot.data_to_pixel(8.0, 1.4e-3)) - blue).max() <= 40


def test_an_empty_plot_says_what_it_was_told_until_the_next_run(plot):
    """A result solved without iterations says so; the next run's clear() forgets it, and
    the drawn plot changes with the text."""
    blank = grab_array(plot)
    plot.set_empty_text("Solved directly as straight arches: no iterations")
    assert plot.empty_text().startswith("Solved directly")
    told = grab_array(plot)
    assert np.any(told != blank)
    plot.clear()
    assert plot.empty_text() == "Energies appear here while the solver runs"
