"""The (d, θ) quality heatmap: coordinates, picking by mouse and keyboard, hover, drawing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt

from tests.widgets.conftest import grab_array, pixel, send_mouse_move
from widgets.heatmap import QualityHeatmap, colormap_table, format_number, nice_ticks

PICK_RGB = np.array([0xFF, 0x5A, 0x1F])  # widgets.heatmap.PICK_COLOR

N_D, N_THETA = 60, 45


def saddle_like_map(rng):
    """A map with known values everywhere: random angles in [0, 90°] and a missed corner."""
    d = np.linspace(-4.0, 5.0, N_D)
    theta = np.linspace(0.0, math.pi, N_THETA, endpoint=False)
    values = rng.uniform(0.0, math.pi / 2, size=(N_THETA, N_D))
    values[: N_THETA // 3, : N_D // 4] = np.nan  # planes that miss the surface
    return d, theta, values


MAP = saddle_like_map(np.random.default_rng(7))


@pytest.fixture
def heatmap(qtbot):
    widget = QualityHeatmap()
    qtbot.addWidget(widget)
    widget.resize(640, 480)
    widget.set_map(*MAP)
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def cell_size(w: QualityHeatmap):
    """Data size of one pixel: (d per px, theta per px)."""
    a = w.pixel_to_data(100, 100)
    b = w.pixel_to_data(101, 101)
    return abs(b[0] - a[0]), abs(b[1] - a[1])


def test_pixel_and_data_coordinates_are_inverse_and_oriented(heatmap):
    rect = heatmap.plot_rect()
    for d, theta in [(-3.5, 0.2), (0.0, 1.5), (4.9, 3.0)]:
        p = heatmap.data_to_pixel(d, theta)
        assert rect.contains(p)
        back = heatmap.pixel_to_data(p)
        assert back == pytest.approx((d, theta), abs=1e-12)
    # d grows to the right, theta upwards
    assert heatmap.data_to_pixel(1.0, 1.0).x() > heatmap.data_to_pixel(0.0, 1.0).x()
    assert heatmap.data_to_pixel(0.0, 2.0).y() < heatmap.data_to_pixel(0.0, 1.0).y()
    # the map's cells are centred on the samples: the extent has half a cell beyond each end
    step = 9.0 / (N_D - 1)
    assert heatmap.pixel_to_data(rect.left(), rect.bottom())[0] == pytest.approx(-4.0 - step / 2)


def test_click_adds_a_pick_at_the_clicked_data_point(heatmap, qtbot):
    target = (1.3, math.radians(70.0))
    point = heatmap.data_to_pixel(*target).toPoint()
    with qtbot.waitSignal(heatmap.picksChanged, timeout=1000) as blocker:
        qtbot.mouseClick(heatmap, Qt.MouseButton.LeftButton, pos=point)
    (picked,) = blocker.args[0]
    assert picked == pytest.approx(heatmap.pixel_to_data(point), abs=1e-12)
    dd, dt = cell_size(heatmap)
    assert abs(picked[0] - target[0]) <= dd and abs(picked[1] - target[1]) <= dt
    assert heatmap.picks() == [picked]
    assert heatmap.selected() == 0


def test_drag_moves_a_pick_and_reports_live_then_once(heatmap, qtbot):
    heatmap.set_picks([(0.0, math.radians(40.0)), (2.0, math.radians(120.0))])
    start = heatmap.data_to_pixel(0.0, math.radians(40.0)).toPoint()
    end = heatmap.data_to_pixel(-2.0, math.radians(100.0)).toPoint()
    changed, editing = [], []
    heatmap.picksChanged.connect(changed.append)
    heatmap.picksEditing.connect(editing.append)

    qtbot.mousePress(heatmap, Qt.MouseButton.LeftButton, pos=start)
    for k in range(1, 6):
        step = QPointF(start) + (QPointF(end) - QPointF(start)) * (k / 5)
        send_mouse_move(heatmap, step, buttons=Qt.MouseButton.LeftButton)
    qtbot.mouseRelease(heatmap, Qt.MouseButton.LeftButton, pos=end)

    assert len(editing) == 5 and changed != []
    assert len(changed) == 1  # pressing on an existing pick adds nothing; the release reports
    moved, other = changed[0]
    assert moved == pytest.approx(heatmap.pixel_to_data(end), abs=1e-12)
    assert other == (2.0, math.radians(120.0))  # untouched, bit for bit


def test_drag_beyond_the_map_is_clamped_to_its_extent(heatmap, qtbot):
    heatmap.set_picks([(0.0, 1.0)])
    start = heatmap.data_to_pixel(0.0, 1.0).toPoint()
    qtbot.mousePress(heatmap, Qt.MouseButton.LeftButton, pos=start)
    send_mouse_move(heatmap, QPointF(heatmap.width() + 50, -50), buttons=Qt.MouseButton.LeftButton)
    qtbot.mouseRelease(heatmap, Qt.MouseButton.LeftButton, pos=QPoint(heatmap.width() - 1, 1))
    ((d, theta),) = heatmap.picks()
    step_d, step_t = 9.0 / (N_D - 1), math.pi / N_THETA
    assert d == pytest.approx(5.0 + step_d / 2) and theta == pytest.approx(math.pi - step_t / 2)


def test_right_click_removes_the_pick_under_the_mouse(heatmap, qtbot):
    picks = [(-1.0, 0.5), (1.0, 2.5)]
    heatmap.set_picks(picks)
    with qtbot.waitSignal(heatmap.picksChanged, timeout=1000) as blocker:
        qtbot.mouseClick(
            heatmap, Qt.MouseButton.RightButton, pos=heatmap.data_to_pixel(*picks[0]).toPoint()
        )
    assert blocker.args[0] == [picks[1]]
    # a right-click on empty map does nothing
    with qtbot.assertNotEmitted(heatmap.picksChanged):
        qtbot.mouseClick(
            heatmap, Qt.MouseButton.RightButton, pos=heatmap.data_to_pixel(-3.0, 3.0).toPoint()
        )


@pytest.mark.parametrize("key", [Qt.Key.Key_Delete, Qt.Key.Key_Backspace])
def test_delete_key_removes_the_selected_pick(heatmap, qtbot, key):
    picks = [(-1.0, 0.5), (1.0, 2.5), (3.0, 1.0)]
    heatmap.set_picks(picks)
    qtbot.mousePress(
        heatmap, Qt.MouseButton.LeftButton, pos=heatmap.data_to_pixel(*picks[1]).toPoint()
    )
    qtbot.mouseRelease(
        heatmap, Qt.MouseButton.LeftButton, pos=heatmap.data_to_pixel(*picks[1]).toPoint()
    )
    assert heatmap.selected() == 1
    with qtbot.waitSignal(heatmap.picksChanged, timeout=1000) as blocker:
        qtbot.keyClick(heatmap, key)
    assert blocker.args[0] == [picks[0], picks[2]]
    assert heatmap.selected() == -1
    with qtbot.assertNotEmitted(heatmap.picksChanged):
        qtbot.keyClick(heatmap, key)  # nothing selected: nothing removed


def test_arrow_keys_nudge_the_selected_pick_by_one_cell(heatmap, qtbot):
    heatmap.set_picks([(0.0, 1.0)])
    heatmap.set_selected(0)
    heatmap.setFocus()
    qtbot.keyClick(heatmap, Qt.Key.Key_Right)
    qtbot.keyClick(heatmap, Qt.Key.Key_Up, Qt.KeyboardModifier.ShiftModifier)
    ((d, theta),) = heatmap.picks()
    assert d == pytest.approx(9.0 / (N_D - 1))  # one sample step
    assert theta == pytest.approx(1.0 + 10 * math.pi / N_THETA)


def test_click_outside_the_map_adds_nothing(heatmap, qtbot):
    rect = heatmap.plot_rect()
    with qtbot.assertNotEmitted(heatmap.picksChanged):
        qtbot.mouseClick(
            heatmap,
            Qt.MouseButton.LeftButton,
            pos=QPoint(int(rect.right()) + 30, int(rect.center().y())),
        )
        qtbot.mouseClick(heatmap, Qt.MouseButton.LeftButton, pos=QPoint(5, 5))
    assert heatmap.picks() == []


def test_hover_reports_the_value_of_the_sample_under_the_mouse(heatmap, qtbot):
    d, theta, values = MAP
    for i, j in [(30, 40), (N_THETA - 1, N_D - 1), (20, 15), (2, 2)]:
        point = heatmap.data_to_pixel(d[j], theta[i])
        with qtbot.waitSignal(heatmap.hovered, timeout=1000) as blocker:
            send_mouse_move(heatmap, point)
        d_h, theta_deg, value_deg = blocker.args
        assert d_h == pytest.approx(d[j], abs=cell_size(heatmap)[0])
        assert theta_deg == pytest.approx(
            math.degrees(theta[i]), abs=math.degrees(cell_size(heatmap)[1])
        )
        if np.isnan(values[i, j]):
            assert math.isnan(value_deg)
            assert "misses the surface" in heatmap.readout_text()
        else:
            assert value_deg == pytest.approx(math.degrees(values[i, j]), rel=1e-12)
            assert f"f(U) = {math.degrees(values[i, j]):.1f}°" in heatmap.readout_text()


def test_grab_shows_the_colormap_the_hatching_and_the_picks(heatmap):
    d, theta, values = MAP
    table = colormap_table("viridis")
    image = grab_array(heatmap)
    for i, j in [(30, 40), (40, 10), (25, 55)]:
        expected = table[int(round(math.degrees(values[i, j]) / 90 * 255))][:3].astype(int)
        got = pixel(image, heatmap.data_to_pixel(d[j], theta[i]))
        assert np.abs(got - expected).max() <= 3, (i, j, got, expected)
    missed = pixel(image, heatmap.data_to_pixel(d[3], theta[3]))
    assert np.abs(missed - missed.mean()).max() <= 2 and 120 <= missed.mean() <= 225  # grey
    heatmap.set_picks([(0.5, 1.2)])
    image = grab_array(heatmap)
    assert np.abs(pixel(image, heatmap.data_to_pixel(0.5, 1.2)) - [255, 90, 31]).max() <= 3
    # tick labels and the colour bar are drawn outside the map
    rect = heatmap.plot_rect()
    left_margin = image[int(rect.top()) : int(rect.bottom()), : int(rect.left()) - 6]
    assert (left_margin.min(axis=2) < 100).any()


def test_family_is_drawn_folded_into_theta_range(heatmap):
    heatmap.set_family([1.0, 2.0], [math.pi - 0.1, math.pi + 0.2])
    d, theta = heatmap.family()
    assert d == pytest.approx([1.0, -2.0]) and theta == pytest.approx([math.pi - 0.1, 0.2])
    heatmap.set_family(None)
    assert heatmap.family() is None


def test_sector_planes_are_drawn_in_one_colour_per_sector(heatmap):
    from PySide6.QtGui import QColor

    from widgets.heatmap import SECTOR_COLORS

    d = [-2.0, 0.0, 2.0, -1.0, 1.0]
    theta = [0.5, 0.5, 0.5, 2.0, math.pi + 2.5]
    heatmap.set_sectors(d, theta, [0, 0, 0, 1, 1])
    got_d, got_theta, groups = heatmap.sectors()
    assert got_theta[-1] == pytest.approx(2.5) and got_d[-1] == pytest.approx(-1.0)
    assert groups.tolist() == [0, 0, 0, 1, 1]
    image = grab_array(heatmap)
    for k, g in [(0, 0), (2, 0), (3, 1), (4, 1)]:
        c = QColor(SECTOR_COLORS[g])
        px = pixel(image, heatmap.data_to_pixel(got_d[k], got_theta[k]))
        assert np.abs(px - [c.red(), c.green(), c.blue()]).max() <= 12, (k, px)
    with pytest.raises(ValueError, match="differ in length"):
        heatmap.set_sectors([0.0], [0.5], [0, 1])
    heatmap.set_sectors(None)
    assert heatmap.sectors() is None


def test_set_picks_and_set_map_do_not_emit(heatmap, qtbot, rng):
    with (
        qtbot.assertNotEmitted(heatmap.picksChanged),
        qtbot.assertNotEmitted(heatmap.selectionChanged),
    ):
        heatmap.set_picks([(0.0, 1.0)])
        heatmap.set_map(*saddle_like_map(rng))
        heatmap.set_selected(0)
    assert heatmap.picks() == [(0.0, 1.0)]


def test_bad_maps_are_refused(heatmap):
    d = np.linspace(0, 1, 5)
    theta = np.linspace(0, 3, 4)
    with pytest.raises(ValueError, match="shape"):
        heatmap.set_map(d, theta, np.zeros((5, 4)))
    with pytest.raises(ValueError, match="evenly spaced"):
        heatmap.set_map(np.array([0.0, 1.0, 3.0]), theta, np.zeros((4, 3)))
    with pytest.raises(ValueError, match="increasing"):
        heatmap.set_map(d[::-1], theta, np.zeros((4, 5)))
    with pytest.raises(ValueError, match="finite"):
        heatmap.set_picks([(math.nan, 0.0)])


def test_without_a_map_picks_wait_for_it_and_a_click_adds_none(qtbot):
    """Before the map is computed (a project reopening) the axes are not known: the picks
    are kept but not drawn on a placeholder axis, and a click adds no plane."""
    widget = QualityHeatmap()
    qtbot.addWidget(widget)
    widget.resize(400, 300)
    widget.show()
    qtbot.waitExposed(widget)
    assert not widget.has_map() and math.isnan(widget.value_at(0.0, 1.0))
    image = grab_array(widget)
    assert image.std() > 5  # the frame, the message and the colour bar
    widget.set_picks([(0.5, 1.0)])
    image = grab_array(widget)
    assert not (np.abs(image[..., :3].astype(int) - PICK_RGB).max(axis=-1) <= 30).any()
    qtbot.mouseClick(
        widget, Qt.MouseButton.LeftButton, pos=widget.data_to_pixel(0.0, 1.0).toPoint()
    )
    assert widget.picks() == [(0.5, 1.0)]
    # the map comes: the pick is drawn where it belongs on its axes
    d = np.linspace(-10.0, 10.0, 41)
    theta = np.linspace(0.0, np.pi, 37)[:-1]
    widget.set_map(d, theta, np.full((theta.size, d.size), 0.5))
    image = grab_array(widget)
    at = pixel(image, widget.data_to_pixel(0.5, 1.0))
    assert np.abs(at - PICK_RGB).max() <= 30


def test_nice_ticks_and_labels():
    ticks, step = nice_ticks(-4.1, 5.2, 5)
    assert step == 2.0 and ticks.tolist() == [-4.0, -2.0, 0.0, 2.0, 4.0]
    ticks, step = nice_ticks(0.0, 1.0, 4)
    assert step == 0.25 and format_number(0.25, step) == "0.25"
    assert format_number(-2.0, 2.0) == "\u22122" and format_number(-0.0, 1.0) == "0"


def symmetric_map():
    """A map over d ∈ [−5, 5] and θ ∈ [0, π) whose rows are known: f = θ/2 + d/40, so a row
    θ + π is the row θ with d reversed only where the map says so."""
    d = np.linspace(-5.0, 5.0, 51)
    theta = np.linspace(0.0, math.pi, 90, endpoint=False)
    values = 0.5 * theta[:, None] + d[None, :] / 40.0 + 0.1
    return d, theta, values


def test_a_family_on_the_edge_of_the_map_re_centres_its_theta_axis(heatmap):
    d, theta, values = symmetric_map()
    heatmap.set_map(d, theta, values)
    assert heatmap.theta_range() == pytest.approx(
        (-0.5 * math.pi / 90, math.pi - 0.5 * math.pi / 90)
    )
    middle = heatmap.theta_range()
    assert not heatmap.centre_on([math.radians(90.0)])  # well inside: the axis stays
    assert heatmap.theta_range() == middle
    # "Automatic planes" at θ = 2.4° and 3°: on the bottom edge; the axis rolls to centre them
    assert heatmap.centre_on([math.radians(2.4), math.radians(3.0)])
    lo, hi = heatmap.theta_range()
    assert hi - lo == pytest.approx(math.pi)
    assert math.degrees(lo) == pytest.approx(2.7 - 90.0, abs=2.0)
    heatmap.set_picks([(1.0, math.radians(2.4)), (3.0, math.radians(178.0))])
    # the second pick is the same plane as (−3, −2°): drawn there, inside the range
    (d0, t0), (d1, t1) = heatmap.picks()
    assert (d0, math.degrees(t0)) == pytest.approx((1.0, 2.4))
    assert (d1, math.degrees(t1)) == pytest.approx((-3.0, -2.0))
    rect = heatmap.plot_rect()
    for dd, tt in heatmap.picks():
        y = heatmap.data_to_pixel(dd, tt).y()
        assert rect.top() + 0.3 * rect.height() < y < rect.bottom() - 0.3 * rect.height()
    # the rolled rows are the map's own: a row below 0° is the row θ + π with d reversed
    for dd, tt in [(2.0, math.radians(-10.0)), (-4.0, math.radians(-45.0)), (1.0, 0.5)]:
        k = int(round((tt % math.pi) / (math.pi / 90))) % 90
        j = int(round((dd * (1 if tt >= 0 else -1) + 5.0) / 0.2))
        assert heatmap.value_at(dd, tt) == pytest.approx(values[k, j])
    # and the image shows them: the colour under a pick at −10° is the map's at (−2, 170°)
    img = grab_array(heatmap)
    p = heatmap.data_to_pixel(2.0, math.radians(-10.0))
    q_expected = heatmap.value_at(-2.0, math.radians(170.0))
    table = colormap_table("viridis")
    want = table[int(round(math.degrees(q_expected) / 90.0 * 255.0))][:3]
    got = pixel(img, p)[:3]
    assert np.abs(np.asarray(got, int) - np.asarray(want, int)).max() <= 6
    # a family crossing 0° is drawn in one piece, inside the range
    heatmap.set_family([0.0, 1.0, 2.0], [math.radians(178.0), math.radians(1.0), math.radians(4.0)])
    fd, ft = heatmap.family()
    assert ((ft >= lo) & (ft < hi)).all() and np.abs(np.diff(ft)).max() < math.radians(10.0)
    assert fd[0] == pytest.approx(-0.0)


def test_a_map_that_is_not_half_a_turn_keeps_its_theta_axis(heatmap):
    assert not heatmap.centre_on([math.radians(1.0)])  # the fixture's d axis is not symmetric
    d, theta, values = symmetric_map()
    heatmap.set_map(d, theta[:60], values[:60])  # two thirds of a half turn
    assert not heatmap.centre_on([math.radians(1.0)])
