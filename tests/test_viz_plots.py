"""Plots are made from the result alone and show the log's numbers."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from noeflight.viz.params import VizParams
from noeflight.viz.plots import (
    PLOTS,
    plot_acceleration,
    plot_altitude,
    plot_decisions,
    snapshot_figure,
    snapshot_name,
    tilt_from_vertical_deg,
)
from noeflight.viz.scene import scene_from_result
from noeflight.viz.track import cumulative_distance, interp_at, mode_segments
from synthetic_flight import synthetic_result


@pytest.fixture(scope="module")
def flight():
    r = synthetic_result()
    return r, scene_from_result(r)


def _line(ax, label):
    for ln in ax.get_lines():
        if ln.get_label() == label:
            return ln
    raise AssertionError(f"no line {label!r}: {[x.get_label() for x in ax.get_lines()]}")


def test_cumulative_distance_by_hand():
    n = np.array([0.0, 3.0, 3.0, 0.0])
    e = np.array([0.0, 4.0, 10.0, 10.0])
    np.testing.assert_allclose(cumulative_distance(n, e), [0.0, 5.0, 11.0, 14.0])


def test_mode_segments_by_hand():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    segs = mode_segments(t, ["direct", "direct", "turn_left", "turn_left", "direct"])
    assert segs == [("direct", 0.0, 2.0), ("turn_left", 2.0, 4.0), ("direct", 4.0, 4.0)]


def test_interp_at_holds_the_ends():
    (v,) = interp_at([-1.0, 0.5, 9.0], np.array([0.0, 1.0]), np.array([10.0, 20.0]))
    np.testing.assert_allclose(v, [10.0, 15.0, 20.0])


def test_tilt_from_vertical_by_hand():
    # hover: straight up (a_z = -g in NED) is 0 deg; equal horizontal and vertical is 45 deg
    a = np.array([[0.0, 3.0, 0.0], [0.0, 0.0, 4.0], [-9.8, -3.0, -4.0]])
    np.testing.assert_allclose(tilt_from_vertical_deg(a), [0.0, 45.0, 45.0])


def test_altitude_plot_shows_the_log(flight):
    result, scene = flight
    fig = plot_altitude(result, scene, VizParams())
    ax = fig.axes[0]
    flown = _line(ax, "flown")
    n, e = result.column("north_m"), result.column("east_m")
    np.testing.assert_allclose(flown.get_ydata(), result.column("h_m"))
    # x is the distance flown: the swerve makes it longer than the straight 300 m route
    x = np.asarray(flown.get_xdata())
    assert x[0] == 0.0
    assert x[-1] == pytest.approx(np.sum(np.hypot(np.diff(n), np.diff(e))))
    assert x[-1] > n[-1] - n[0]
    np.testing.assert_allclose(_line(ax, "commanded").get_ydata(), result.column("h_cmd_m"))
    plt.close(fig)


def test_acceleration_plot_limits_are_the_autopilot_params(flight):
    result, scene = flight
    fig = plot_acceleration(result, scene, VizParams())
    ap = scene.autopilot
    assert _line(fig.axes[0], "A_max").get_ydata()[0] == ap.a_max_mps2
    assert _line(fig.axes[1], "A_min").get_ydata()[0] == ap.a_min_mps2
    assert _line(fig.axes[2], "phi_max").get_ydata()[0] == ap.phi_max_deg
    ac = np.stack([result.column(f"ac_{k}_mps2") for k in "ned"])
    np.testing.assert_allclose(
        _line(fig.axes[0], "||a_c||").get_ydata(), np.linalg.norm(ac, axis=0)
    )
    plt.close(fig)


def test_decision_timeline_bars_match_the_modes(flight):
    result, scene = flight
    fig = plot_decisions(result, scene, VizParams())
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    turn_row = labels.index("turn right")
    # one bar in the turn_right row, from the turn_right event to the next direct event
    t_turn = next(ev.t for ev in result.events if ev.kind == "turn_right")
    t_back = next(ev.t for ev in result.events if ev.kind == "direct" and ev.t > t_turn)

    def row_of(c):
        y = c.get_paths()[0].vertices[:, 1]
        return 0.5 * (y.min() + y.max())

    bars = [c for c in ax.collections if abs(row_of(c) - turn_row) < 0.01]
    assert len(bars) == 1
    xs = bars[0].get_paths()[0].vertices[:, 0]
    dt = 1.0 / 20.0  # one log step
    assert xs.min() == pytest.approx(t_turn, abs=dt)
    assert xs.max() == pytest.approx(t_back, abs=dt)
    plt.close(fig)


def test_every_plot_draws(flight):
    result, scene = flight
    for name, fn in PLOTS.items():
        fig = fn(result, scene, VizParams())
        assert fig.axes, name
        plt.close(fig)


def test_snapshot_figure_marks_seen_cells(flight):
    result, _ = flight
    snap = result.snapshots[0]
    fig = snapshot_figure(snap)
    (db_ax,) = [a for a in fig.axes if a.get_title().startswith("inertial database")]
    assert f"{100 * snap.db_seen.mean():.0f} % seen" in db_ax.get_title()
    heights, overlay = db_ax.get_images()
    np.testing.assert_array_equal(heights.get_array(), snap.db_heights)
    # the wash-out overlay is transparent exactly over the seen cells, [i, j] = [north, east]
    alpha = np.asarray(overlay.get_array())[..., 3]
    np.testing.assert_array_equal(alpha == 0.0, snap.db_seen)
    # and the images sit on the database's ground: SW corner at db_origin_ne, 2 m cells
    n0, e0 = snap.db_origin_ne
    assert heights.get_extent() == [e0, e0 + 700.0, n0, n0 + 700.0]
    plt.close(fig)


def test_snapshot_names_sort_by_time():
    assert snapshot_name(12.5) == "snapshot_012.5s"
    assert snapshot_name(12.96) == "snapshot_013.0s"
    assert sorted([snapshot_name(100.0), snapshot_name(40.0)]) == [
        "snapshot_040.0s",
        "snapshot_100.0s",
    ]


@pytest.mark.parametrize("name", ["altitude", "decisions"])
def test_png_has_the_pixels_savefig_gives(flight, tmp_path, name):
    """save_png (RGB, zlib's run-length strategy) writes the pixels of matplotlib's own PNG."""
    import matplotlib.image as mpimg
    from PIL import Image

    from noeflight.viz.png import save_png

    result, scene = flight
    params = VizParams()
    fig = PLOTS[name](result, scene, params)
    ours, theirs = tmp_path / "ours.png", tmp_path / "theirs.png"
    save_png(fig, ours, params)
    fig.savefig(theirs, dpi=params.dpi)
    plt.close(fig)
    with Image.open(ours) as im:
        assert im.mode == "RGB"  # the figure is opaque: no alpha channel
        assert im.info["dpi"] == pytest.approx((params.dpi, params.dpi), abs=0.05)  # (per metre)
    a, b = mpimg.imread(ours), mpimg.imread(theirs)
    assert a.shape[:2] == b.shape[:2]
    np.testing.assert_array_equal(a, b[..., :3])


def test_png_of_a_transparent_figure_keeps_its_alpha(tmp_path):
    import matplotlib.image as mpimg

    from noeflight.viz.png import save_png

    fig = plt.figure(figsize=(2, 1), dpi=VizParams().dpi)
    fig.patch.set_alpha(0.0)
    fig.add_axes((0.1, 0.1, 0.8, 0.8)).plot([0, 1], [0, 1])
    path = save_png(fig, tmp_path / "clear.png")
    plt.close(fig)
    img = mpimg.imread(path)
    assert img.shape == (VizParams().dpi, 2 * VizParams().dpi, 4)
    assert img[..., 3].min() == 0.0  # the see-through face is still see-through


def test_column_is_the_logs_column(flight):
    """track.column reads what result.column gives, for every column of the log, and for a
    column in several chunks that start inside their buffers."""
    import pyarrow as pa

    from noeflight.viz.track import column

    result, _ = flight
    for name in result.log.column_names:
        if name != "mode":
            ours = column(result, name)
            np.testing.assert_array_equal(ours, result.column(name), err_msg=name)
            assert ours.dtype == result.column(name).dtype, name
    whole = pa.array(np.arange(10.0))
    chunked = pa.chunked_array([whole.slice(2, 3), whole.slice(7)])
    sliced = type(result)(**{**result.__dict__, "log": pa.table({"x": chunked})})
    np.testing.assert_array_equal(column(sliced, "x"), [2.0, 3.0, 4.0, 7.0, 8.0, 9.0])
    with_nulls = type(result)(**{**result.__dict__, "log": pa.table({"x": [1.0, None]})})
    np.testing.assert_array_equal(column(with_nulls, "x"), [1.0, np.nan])


def test_column_does_not_import_pandas():
    """pyarrow's to_numpy imports pandas (0.5 s in each drawing worker); track.column does not.
    The table is built from buffers, as the recorder builds the log, so nothing else does."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import numpy as np, pyarrow as pa\n"
        "from types import SimpleNamespace\n"
        "from noeflight.viz.track import column\n"
        "a = np.arange(4.0)\n"
        "col = pa.Array.from_buffers(pa.float64(), 4, [None, pa.py_buffer(a)])\n"
        "r = SimpleNamespace(log=pa.Table.from_arrays([col], names=['x']))\n"
        "assert column(r, 'x').tolist() == [0.0, 1.0, 2.0, 3.0]\n"
        "print('pandas' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "False", out.stderr[-2000:]
