"""Rough edges users hit, each where a test can see it: `scenarios show` numbers, one wall
time, --snapshots past the end, the movie inlined in report.html and drawing only the flight
so far, and the top view holding the obstacles beside the route."""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from noeflight.cli import app
from noeflight.scenario import builtin_names, load_scenario, loads_scenario
from noeflight.viz import movie as movie_mod
from noeflight.viz.params import VizParams
from noeflight.viz.report import build_report_html
from noeflight.viz.scene import Tree, scene_from_result
from noeflight.viz.topview import draw_topview, objects_outline_ne
from synthetic_flight import synthetic_result

runner = CliRunner()


@pytest.mark.parametrize("name", builtin_names())
def test_scenarios_show_prints_no_rounding_noise_and_loads_back_equal(name):
    res = runner.invoke(app, ["scenarios", "show", name])
    assert res.exit_code == 0
    # 3.5999999999999996 (0.3 x 12): a derived default that follows its rule is left to it
    assert not re.search(r"\d\.\d{12,}", res.output), re.search(r".*\d\.\d{12,}.*", res.output)
    assert loads_scenario(res.output) == load_scenario(name)


def test_a_derived_default_given_otherwise_is_written():
    s = load_scenario("fig7", ["tree[0].crown_base_m=2.5"])
    from noeflight.scenario import dump_scenario

    assert "crown_base_m = 2.5" in dump_scenario(s)


def _fly(tmp_path, *args):
    return runner.invoke(
        app, ["fly", "fig7", "--out", str(tmp_path / "o"), "--set", "flight.max_time_s=0.5", *args]
    )


def test_one_wall_time_and_snapshots_past_the_end_are_named(tmp_path):
    res = _fly(tmp_path, "--snapshots", "0.2,40,90")
    assert res.exit_code == 0, res.output
    assert "--snapshots: 40 s is after the flight's end (0.5 s): no snapshot" in res.output
    assert "--snapshots: 90 s is after the flight's end (0.5 s): no snapshot" in res.output
    line = float(re.search(r"decisions, ([0-9.]+) s wall", res.output).group(1))
    table = float(re.search(r"wall time \(s\)\s*│?\s*([0-9.]+)", res.output).group(1))
    assert line == table
    assert "writing the pictures, report.html ..." in res.output  # not silent meanwhile


def test_report_html_inlines_the_movie(tmp_path):
    result = synthetic_result()
    scene = scene_from_result(result)
    fake = tmp_path / "flythrough.mp4"
    fake.write_bytes(b"\x00\x00\x00\x18ftypmp42 not really a movie")
    png = tmp_path / "t.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n")
    pics = {"topview": png}
    page = build_report_html(result, scene, pics, [], VizParams(), fake)
    assert 'src="data:video/mp4;base64,' in page
    assert 'src="flythrough.mp4"' not in page
    small = VizParams(movie_inline_max_bytes=4)  # too big to inline: linked and said so
    page = build_report_html(result, scene, pics, [], small, fake)
    assert 'src="flythrough.mp4"' in page and "not inlined" in page


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is absent")
def test_the_movie_draws_the_track_flown_so_far(tmp_path, monkeypatch):
    lengths: list[int] = []
    real = movie_mod.draw_topview

    def spy(*a, **k):
        fig, ax = real(*a, **k)

        def on_draw(_event):
            track = next(ln for ln in ax.get_lines() if ln.get_label() == "flown track")
            lengths.append(len(track.get_xdata()))

        fig.canvas.mpl_connect("draw_event", on_draw)
        return fig, ax

    monkeypatch.setattr(movie_mod, "draw_topview", spy)
    result = synthetic_result()
    params = VizParams(movie_max_frames=5, movie_size_px=(320, 240))
    movie_mod.write_movie(result, scene_from_result(result), tmp_path / "m.mp4", params)
    n = result.log.num_rows
    assert lengths[0] == 1 and lengths == sorted(lengths) and lengths[-1] == n


def test_the_top_view_holds_the_obstacles_beside_the_route():
    """A straight 400 m route north: the map is 480 m tall and, at the 0.4 aspect, 192 m wide
    (east -96 .. 96 m). A crown reaching 90 m east is on it with the 40 m margin (east edge
    130 m); one 1 km away, beyond the 100 m reach, does not widen the map."""
    result = synthetic_result(n_trees=0, length_m=400)
    scene = scene_from_result(result)
    scene.trees = [
        Tree(n=200.0, e=70.0, ground_h=0.0, height_m=10.0, crown_radius_m=20.0),
        Tree(n=200.0, e=1000.0, ground_h=0.0, height_m=10.0, crown_radius_m=5.0),
    ]
    fig, ax = draw_topview(result, scene)
    e0, e1 = ax.get_xlim()
    assert 130.0 <= e1 < 200.0  # widened about its centre to the 0.4 aspect: 141 m
    pts = objects_outline_ne(scene)
    assert pts.shape == (8, 2) and np.isclose(pts[:, 1].max(), 1005.0)


def test_the_3d_view_legend_shows_the_white_route_and_altitude_ticks_do_not_crowd():
    from matplotlib.colors import to_rgb

    from noeflight.viz.view3d import altitude_ticks, figure_3d

    result = synthetic_result()
    fig = figure_3d(result, scene_from_result(result), VizParams())
    route = next(t for t in fig.data if t.name == "nominal route")
    bg = fig.layout.legend.bgcolor
    grey = [float(v) / 255 for v in bg[bg.index("(") + 1 : bg.index(")")].split(",")[:3]]
    lum = lambda rgb: 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]  # noqa: E731
    assert lum(to_rgb(route.line.color)) - lum(grey) > 0.15  # the swatch stands out
    z = fig.layout.scene.aspectratio.z
    assert fig.layout.scene.zaxis.nticks == altitude_ticks(z) <= max(2, round(12 * z))
    assert [altitude_ticks(r) for r in (0.01, 0.1, 0.25, 1.0)] == [2, 2, 3, 8]
