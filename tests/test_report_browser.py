"""report.html in a headless Chromium, offline from file://: the WebGL 3D view is drawn
(not blank) and no JavaScript error is reported."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from noeflight.viz.report import plotly_js, write_outputs
from noeflight.viz.view3d import DIV_ID
from synthetic_flight import synthetic_result

CHROMIUM = Path("/usr/bin/chromium")
WINDOW = (1200, 1000)  # px; the 3D view sits in the first screen of the page
VIRTUAL_TIME_MS = 8000  # page time chromium lets pass before dumping (virtual, not wall)
TIMEOUT_S = 90
# A blank (white or flat) area has a pixel standard deviation near 0 on [0, 1]; the drawn
# scene (terrain, trees, lines, axes) is far above this.
MIN_STD = 0.05
MIN_COLOURS = 50  # distinct colours in the 3D area (a flat fill or a message has few)

pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(), reason="/usr/bin/chromium is absent (Debian package chromium)"
)

# Appended to a copy of the page: after the page has run, write the JS errors collected by
# the report's own hook, the 3D div's box and whether plotly made its WebGL canvas into the
# title, which --dump-dom prints.
PROBE = """<script>
setTimeout(function () {
  var gd = document.getElementById("%s");
  var r = gd.getBoundingClientRect();
  var c = gd.querySelector(".gl-container canvas");
  document.title = "NOEPROBE" + JSON.stringify({
    errors: window.noeErrors || ["no error hook"],
    rendered: gd.getAttribute("data-noe-rendered"),
    canvas: !!c,
    frames: (gd._transitionData && gd._transitionData._frames || []).length,
    box: [r.left, r.top, r.width, r.height]
  }) + "NOEPROBE";
}, 3000);
</script>"""


def _chromium(args: list[str], user_dir: Path) -> subprocess.CompletedProcess:
    base = [
        str(CHROMIUM),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",  # WebGL through SwiftShader, software
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        f"--user-data-dir={user_dir}",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        f"--virtual-time-budget={VIRTUAL_TIME_MS}",
    ]
    return subprocess.run(base + args, capture_output=True, text=True, timeout=TIMEOUT_S)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    files = write_outputs(synthetic_result(), out)
    probed = out / "probed.html"
    text = files["report"].read_text(encoding="utf-8")
    probed.write_text(text.replace("</body>", PROBE % DIV_ID + "</body>"), encoding="utf-8")
    return out, files["report"], probed


def test_page_is_self_contained(page):
    _, report, _ = page
    text = report.read_text(encoding="utf-8")
    bundle = plotly_js()
    assert text.count(bundle) == 1  # plotly.js inlined exactly once
    ours = text.replace(bundle, "")  # (the bundle holds link texts of its own, never fetched)
    assert "plotly.js v" not in ours  # and no second copy, of any version
    assert not re.search(r"<script[^>]+src=", ours)  # no external scripts
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", ours)  # nothing fetched
    assert ours.count("Plotly.newPlot") == 1


@pytest.mark.slow  # ~10 s: two chromium runs with SwiftShader WebGL
def test_chromium_renders_the_3d_view_without_errors(page, tmp_path):
    out, _, probed = page
    url = probed.resolve().as_uri()
    dom = _chromium(["--dump-dom", url], tmp_path / "ud1")
    m = re.search(r"NOEPROBE(.*?)NOEPROBE", dom.stdout, re.S)
    assert m, f"no probe in the DOM; stderr: {dom.stderr[-2000:]}"
    probe = json.loads(m.group(1).replace("&quot;", '"'))
    assert probe["errors"] == [], probe["errors"]
    assert probe["canvas"] and probe["rendered"] == "1", probe
    assert probe["frames"] > 10  # the animation frames are there
    shot = tmp_path / "shot.png"
    r = _chromium([f"--screenshot={shot}", url], tmp_path / "ud2")
    assert shot.exists(), r.stderr[-2000:]
    img = mpimg.imread(shot)[..., :3]
    left, top, width, height = (int(round(v)) for v in probe["box"])
    assert top + height // 2 < img.shape[0], "the 3D view is not in the first screen"
    area = img[top : min(top + height, img.shape[0]), left : left + width]
    assert area.std() > MIN_STD
    colours = np.unique((area * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > MIN_COLOURS


def test_a_blank_page_fails_the_same_check(tmp_path):
    """The variance check is not vacuous: a page whose 3D div is empty is flat there."""
    blank = tmp_path / "blank.html"
    blank.write_text(
        f'<html><body style="margin:0"><div id="{DIV_ID}" style="height:640px"></div></body></html>'
    )
    shot = tmp_path / "blank.png"
    _chromium([f"--screenshot={shot}", blank.resolve().as_uri()], tmp_path / "ud3")
    img = mpimg.imread(shot)[..., :3]
    assert img[:640].std() < MIN_STD


def test_report_size_is_reasonable(page):
    _, report, _ = page
    assert report.stat().st_size < 15e6


# Appended to a copy of the page: the document's scroll width against the window's, and every
# element whose right edge passes the window, but for those inside a box that scrolls or clips
# sideways itself (the tables and the scenario's pre box scroll within the page).
WIDTH_PROBE = """<script>
setTimeout(function () {
  var W = document.documentElement.clientWidth, wide = [];
  function insideScroller(el) {
    for (var p = el.parentElement; p && p !== document.body; p = p.parentElement) {
      if (getComputedStyle(p).overflowX !== "visible") return true;
    }
    return false;
  }
  document.querySelectorAll("body *").forEach(function (el) {
    var r = el.getBoundingClientRect();
    if (r.width > 0 && r.right > W + 1 && !insideScroller(el)) {
      wide.push(el.tagName + (el.id ? "#" + el.id : "") + " " + Math.round(r.right));
    }
  });
  document.title = "NOEPROBE" + JSON.stringify({
    sw: document.documentElement.scrollWidth, cw: W, wide: wide.slice(0, 20),
    clip: getComputedStyle(document.documentElement).overflowX +
      "/" + getComputedStyle(document.body).overflowX
  }) + "NOEPROBE";
}, 3000);
</script>"""


@pytest.fixture(scope="module")
def page_with_movie(tmp_path_factory):
    out = tmp_path_factory.mktemp("report_movie")
    return write_outputs(synthetic_result(), out, movie=True)["report"]


def _width_probe(page_text: str, path: Path, user_dir: Path, width_px: int) -> dict:
    path.write_text(page_text.replace("</body>", WIDTH_PROBE + "</body>"), encoding="utf-8")
    r = subprocess.run(
        [
            str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
            "--enable-unsafe-swiftshader", "--no-first-run", "--disable-background-networking",
            f"--user-data-dir={user_dir}", f"--window-size={width_px},900",
            f"--virtual-time-budget={VIRTUAL_TIME_MS}", "--dump-dom", path.resolve().as_uri(),
        ],
        capture_output=True, text=True, timeout=TIMEOUT_S,
    )  # fmt: skip
    m = re.search(r"NOEPROBE(\{.*?\})NOEPROBE", r.stdout, re.S)
    assert m, r.stderr[-2000:]
    return json.loads(m.group(1).replace("&quot;", '"'))


@pytest.mark.slow  # ~10 s: the movie, one chromium run
def test_a_600_px_window_does_not_scroll_sideways(page_with_movie, tmp_path):
    # The whole page of a flight with its movie (a 640 px video: what scrolled sideways at
    # 600 px), a long event detail and a wide summary value, at 600 px: nothing
    # passes the window's right edge, and the page does not hide overflow to pass (clipped
    # content is no better than a sideways scroll).
    text = page_with_movie.read_text(encoding="utf-8")
    text = text.replace("</body>", "<table><tr><td>" + "x" * 400 + "</td></tr></table></body>")
    probe = _width_probe(text, tmp_path / "narrow.html", tmp_path / "ud", 600)
    assert probe["clip"] == "visible/visible", probe
    assert probe["sw"] <= probe["cw"] and probe["wide"] == [], probe


@pytest.mark.slow
def test_the_width_probe_sees_a_page_that_scrolls_sideways(page_with_movie, tmp_path):
    """Not vacuous: the same page with the video at its own 640 px (the page before the fix)
    is caught at 600 px."""
    text = page_with_movie.read_text(encoding="utf-8").replace(
        "img, video { max-width: 100%; height: auto; }", "img { max-width: 100%; }"
    )
    probe = _width_probe(text, tmp_path / "wide.html", tmp_path / "ud", 600)
    assert probe["sw"] > probe["cw"] and any(w.startswith("VIDEO") for w in probe["wide"]), probe
