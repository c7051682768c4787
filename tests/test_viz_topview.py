"""The top view draws the track where the log says it is (pixels through ax.transData)."""

from __future__ import annotations

import io

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from noeflight.viz.params import VizParams
from noeflight.viz.scene import scene_from_result
from noeflight.viz.topview import draw_topview, nice_scale_length
from noeflight.viz.track import map_bounds
from synthetic_flight import synthetic_result

COLOUR_TOL = 0.03  # per channel, on [0, 1]: PNG rounding only


@pytest.fixture(scope="module")
def drawn():
    result = synthetic_result()
    scene = scene_from_result(result)
    params = VizParams()
    fig, ax = draw_topview(result, scene, params)
    fig.canvas.draw()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=params.dpi)
    buf.seek(0)
    img = mpimg.imread(buf)[..., :3]
    yield result, scene, params, fig, ax, img
    plt.close(fig)


def _near_colour(img, x, y, rgb, radius=1):
    """Is the colour within COLOUR_TOL at a pixel within `radius` of display point (x, y)?"""
    h = img.shape[0]
    col, row = int(round(x)), int(round(h - y))  # display y is up, PNG rows go down
    patch = img[row - radius : row + radius + 1, col - radius : col + radius + 1]
    return bool(np.any(np.all(np.abs(patch - np.asarray(rgb)) <= COLOUR_TOL, axis=-1)))


def test_png_has_the_figure_size(drawn):
    _, _, params, fig, _, img = drawn
    w, h = fig.get_size_inches() * params.dpi
    assert img.shape[:2] == (round(h), round(w))


def test_track_pixels_where_the_log_says(drawn):
    result, _, params, _, ax, img = drawn
    n, e = result.column("north_m"), result.column("east_m")
    rgb = to_rgb(params.track_colour)
    # Samples away from the event markers, and at the swerve (east ~ 7 m off the route)
    i_swerve = int(np.argmax(e))
    assert e[i_swerve] > 6.0  # the swerve is there to be seen
    for i in (len(n) // 8, len(n) * 3 // 8, i_swerve, len(n) * 7 // 8):
        x, y = ax.transData.transform((e[i], n[i]))
        assert _near_colour(img, x, y, rgb), (i, n[i], e[i])


def test_track_colour_absent_where_the_track_is_not(drawn):
    """The same check fails off the track: on the route beside the swerve, and 30 m east."""
    result, _, params, _, ax, img = drawn
    n, e = result.column("north_m"), result.column("east_m")
    rgb = to_rgb(params.track_colour)
    i = int(np.argmax(e))
    x, y = ax.transData.transform((0.0, n[i]))  # the route, 7 m west of the track here
    assert not _near_colour(img, x, y, rgb)
    x, y = ax.transData.transform((30.0, n[len(n) // 8]))
    assert not _near_colour(img, x, y, rgb)


def test_trees_drawn_to_scale(drawn):
    """Crown centre is tree colour; 1.5 crown radii away is terrain, not crown."""
    _, scene, _, _, ax, img = drawn
    from noeflight.viz.topview import TREE_FACE

    tree = scene.trees[1]  # the one beside the route (nothing else drawn over it)
    x, y = ax.transData.transform((tree.e, tree.n))
    assert _near_colour(img, x, y, to_rgb(TREE_FACE), radius=0)
    x, y = ax.transData.transform((tree.e - 1.5 * tree.crown_radius_m, tree.n))
    assert not _near_colour(img, x, y, to_rgb(TREE_FACE), radius=0)


def test_scale_bar_lengths_by_hand():
    assert nice_scale_length(1000.0, 1000.0) == 200.0  # 0.2 x 1000
    assert nice_scale_length(88.0, 380.0) == 20.0  # 0.2 x 380 = 76, capped at 0.4 x 88 = 35
    assert nice_scale_length(30.0, 30.0) == 5.0


def test_map_bounds_widen_a_straight_route():
    route = np.array([[0.0, 0.0], [1000.0, 0.0]])
    n0, n1, e0, e1 = map_bounds(route, np.array([10.0]), np.array([5.0]), 40.0, 0.4)
    assert (n0, n1) == (-40.0, 1040.0)
    assert e1 - e0 == pytest.approx(0.4 * 1080.0)
    assert 0.5 * (e0 + e1) == pytest.approx(2.5)  # centred on the track's east span


def test_scene_from_toml_reads_hand_placed_objects():
    result = synthetic_result()
    scene = scene_from_result(result)
    assert [(t.n, t.e, t.height_m, t.crown_radius_m) for t in scene.trees] == [
        (100.0, 0.0, 12.0, 3.0),
        (200.0, -15.0, 10.0, 2.5),
    ]
    np.testing.assert_array_equal(scene.route_ne, [[0, 0], [300, 0]])
    assert scene.clearance_m == pytest.approx(3.048)
