"""The output files of a flight, made from its result alone, and made again from its folder."""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest

from noeflight.viz.params import VizParams
from noeflight.viz.report import plotly_js, report_from_dir, write_outputs
from noeflight.viz.scene import Tree, scene_from_result
from noeflight.viz.view3d import (
    GLYPH_HUB_ABOVE_CG_M,
    GLYPH_NOSE_M,
    GLYPH_RING_POINTS,
    figure_3d,
    figure_3d_dict,
    glyph_points,
    plotly_template,
    to_json,
    tree_proxy,
)
from synthetic_flight import synthetic_result

EXPECTED = {
    "topview.png",
    "altitude.png",
    "speed.png",
    "attitude.png",
    "acceleration.png",
    "sticks.png",
    "decisions.png",
    "report.html",
}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("flight")
    result = synthetic_result(n_snapshots=2)
    files = write_outputs(result, out)
    return result, out, files


def test_every_file_is_written(written):
    result, out, files = written
    names = {p.name for p in out.iterdir()}
    snaps = {f"snapshot_{s.t:05.1f}s.png" for s in result.snapshots}
    assert names == EXPECTED | snaps
    assert {p.name for p in files.values()} == names


def test_report_holds_events_summary_and_scenario(written):
    result, out, _ = written
    text = (out / "report.html").read_text(encoding="utf-8")
    for ev in result.events:
        assert f"<td>{ev.t:.2f}</td>" in text
    assert "<th>outcome</th><td>reached</td>" in text
    assert "[[tree]]" in text and "crown_radius_m = 2.5" in text
    ours = text.replace(plotly_js(), "")  # (the bundle has a data URL of its own)
    assert ours.count("data:image/png;base64,") == 7 + len(result.snapshots)


def test_saved_folder_gives_the_same_report(written, tmp_path):
    """noe report DIR: FlightResult.save, then report_from_dir, gives byte-identical files."""
    result, out, _ = written
    saved = tmp_path / "saved"
    result.save(saved)
    again = report_from_dir(saved, tmp_path / "again")
    assert {p.name for p in again.values()} == {p.name for p in out.iterdir()}
    for path in again.values():
        assert path.read_bytes() == (out / path.name).read_bytes(), path.name


def test_glyph_level_heading_east_by_hand():
    """Level, heading 90 deg (east): the nose points east, the disc is level at the hub."""
    r = 5.0
    pts = glyph_points((100.0, 20.0, 3.0), 0.0, 0.0, math.pi / 2, r)  # rows (east, north, up)
    rim, fus = pts[:GLYPH_RING_POINTS], pts[GLYPH_RING_POINTS + 1 :]
    assert np.all(np.isnan(pts[GLYPH_RING_POINTS]))
    np.testing.assert_allclose(rim[:, 2], 3.0 + GLYPH_HUB_ABOVE_CG_M)
    np.testing.assert_allclose(np.hypot(rim[:, 0] - 20.0, rim[:, 1] - 100.0), r)
    np.testing.assert_allclose(fus[0], [20.0 + GLYPH_NOSE_M, 100.0, 3.0], atol=1e-12)


def test_glyph_banked_right_tilts_the_disc():
    """Bank right 30 deg, heading north: the disc's right (east) edge goes down by r sin 30."""
    r = 6.0
    pts = glyph_points((0.0, 0.0, 0.0), math.radians(30.0), 0.0, 0.0, r)
    rim = pts[:GLYPH_RING_POINTS]
    east_edge = rim[np.argmax(rim[:, 0])]
    hub_up = GLYPH_HUB_ABOVE_CG_M * math.cos(math.radians(30.0))
    assert east_edge[2] == pytest.approx(hub_up - r * 0.5, abs=0.05)


def test_tree_proxy_spans_ground_to_top():
    v, f = tree_proxy(Tree(10.0, 5.0, 2.0, 12.0, 3.0))
    assert v[:, 2].min() == pytest.approx(2.0)
    assert v[:, 2].max() == pytest.approx(14.0)
    crown = v[v[:, 2] == pytest.approx(11.0)]  # the crown's widest ring: top - radius
    np.testing.assert_allclose(np.hypot(crown[:, 0] - 10.0, crown[:, 1] - 5.0), 3.0)
    assert f.min() == 0 and f.max() == len(v) - 1


def test_3d_view_frames_and_size_for_a_fig6_sized_flight():
    """~1 km, 300 trees: frames capped, and the figure small enough that the page (plotly.js
    4.8 MB + PNGs ~1 MB + this figure) stays under the 15 MB asked for fig6."""
    result = synthetic_result(n_trees=300, length_m=1000.0)
    scene = scene_from_result(result)
    params = VizParams(animation_max_frames=120)
    fig = figure_3d(result, scene, params)
    assert len(fig.frames) == 120
    heli = len(fig.data) - 1
    assert all(fr.traces == (heli,) for fr in fig.frames)
    assert fig.data[heli].name == "helicopter"
    # the last frame puts the helicopter at the end of the track
    last = fig.frames[-1].data[0]
    n_end = result.column("north_m")[-1]
    assert np.nanmean(np.asarray(last.y, dtype=float)) == pytest.approx(n_end, abs=1.0)
    assert len(fig.to_json()) < 8e6


def _page_figure(text: str) -> tuple[list, dict, list]:
    """The data, layout and frames that report.html hands to plotly.js, as JSON values."""
    dec = json.JSONDecoder()
    j = text.index("Plotly.newPlot(") + len("Plotly.newPlot(")
    j = text.index(",", j) + 1  # past the div id
    data, j = dec.raw_decode(text, text.index("[", j))
    layout, j = dec.raw_decode(text, text.index("{", j))
    j = text.index("Plotly.addFrames(", j)
    frames, _ = dec.raw_decode(text, text.index("[", j))
    return data, layout, frames


_DTYPES = {"f4": "<f4", "u2": "<u2", "u4": "<u4"}


def _decoded(spec) -> np.ndarray:
    return np.frombuffer(base64.b64decode(spec["bdata"]), dtype=_DTYPES[spec["dtype"]])


def test_the_page_holds_the_3d_figure(written):
    """The plain-dict figure goes into the page whole: the same traces in the same order, the
    track and the trees' mesh as typed arrays that decode to the log's and the scene's
    numbers, the helicopter's frames, and the look of plotly.py's default template."""
    result, out, _ = written
    fig = figure_3d_dict(result, scene_from_result(result))
    data, layout, frames = _page_figure((out / "report.html").read_text(encoding="utf-8"))
    names = [(t["type"], t["name"]) for t in fig["data"]]
    assert [(t["type"], t["name"]) for t in data] == names
    assert names[:4] == [
        ("surface", "terrain"),
        ("mesh3d", "trees"),
        ("scatter3d", "nominal route"),
        ("scatter3d", "flown track"),
    ]
    assert names[-1] == ("scatter3d", "helicopter")
    track = data[3]
    np.testing.assert_array_equal(_decoded(track["x"]), np.float32(result.column("east_m")))
    np.testing.assert_array_equal(_decoded(track["customdata"]), np.float32(result.column("t_s")))
    assert track["hovertemplate"] == fig["data"][3]["hovertemplate"]
    trees = data[1]
    assert trees["i"]["dtype"] == "u2"  # a small mesh's indices in 2 bytes
    np.testing.assert_array_equal(_decoded(trees["k"]), fig["data"][1]["k"])
    assert len(frames) == len(fig["frames"]) == 300
    assert all(f["traces"] == [len(data) - 1] for f in frames)
    assert layout["template"] == plotly_template("plotly")
    assert layout["scene"]["xaxis"]["title"] == {"text": "east (m)"}


def test_the_dict_figure_is_a_valid_plotly_figure():
    """plotly.py's own validation takes the dict (it raises on any unknown property or bad
    value), and gives the layout template that graph_objects.Figure puts in by default."""
    import plotly.graph_objects as go

    result = synthetic_result()
    fig = figure_3d(result, scene_from_result(result))  # go.Figure(figure_3d_dict(...))
    assert isinstance(fig, go.Figure)
    assert [t.type for t in fig.data][:2] == ["surface", "mesh3d"]
    assert fig.layout.template == go.Figure().layout.template
    assert fig.layout.scene.zaxis.title.text == "altitude (m)"


def test_page_json_cannot_close_its_script():
    text = to_json({"title": "</script><!-- x"})
    assert "<" not in text and ">" not in text
    assert json.loads(text) == {"title": "</script><!-- x"}


def test_the_3d_view_and_the_page_need_neither_matplotlib_nor_plotly_py():
    """The page's plotly.js and the 3D view's template are read from plotly's package data, and
    the 3D view's module imports numpy helpers only: the view3d job and the page cost no
    import of matplotlib (0.3 s) or plotly.py (50 ms)."""
    import subprocess
    import sys

    from plotly.offline import get_plotlyjs

    code = (
        "import sys\n"
        "from noeflight.viz.report import plotly_js\n"
        "from noeflight.viz.view3d import figure_3d_dict, plotly_template\n"
        "print(len(plotly_js()), len(plotly_template('plotly')))\n"
        "print(sorted({'matplotlib', 'plotly'} & set(sys.modules)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    sizes, imported = out.stdout.strip().splitlines()
    assert imported == "[]"
    assert int(sizes.split()[0]) == len(get_plotlyjs())
