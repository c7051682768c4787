"""A flight's output files: topview.png, the plots, the snapshots, report.html (and the movie).

``write_outputs(result, out_dir)`` makes them all from the flight's result object alone;
``report_from_dir(dir)`` makes them again from a saved flight folder (``noe report DIR``).

report.html is one self-contained page that opens with no network: the one inline copy of
plotly.min.js (from the installed plotly package), the interactive 3D view, and the PNGs
(top view, plots, snapshots) embedded as base64 data, so that the page shows exactly the
same pictures as the files beside it. Then the events, the summary and the scenario text.
"""

from __future__ import annotations

import base64
import html
import json
import multiprocessing as mp
from pathlib import Path

# matplotlib is imported when the pictures are drawn (write_outputs), not with this module:
# a flight that draws nothing does not pay for it. plotly.py is not imported at all (the page
# reads plotly.min.js from its package data; view3d writes the figure's JSON itself).
from .params import DECISION_COLOURS, PLOT_NAMES, VIEW3D_DIV_ID, VizParams
from .scene import Scene, scene_from_result

DIV_ID = VIEW3D_DIV_ID

REPORT_FILE = "report.html"
TOPVIEW_FILE = "topview.png"
MOVIE_FILE = "flythrough.mp4"

# Collects JavaScript errors from the very start of the page (first script in <head>) into
# the element #noe-errors, so that a reader (or a headless browser test) sees them.
_ERROR_HOOK = """<script>
window.noeErrors = [];
function noeShowErrors() {
  var el = document.getElementById("noe-errors");
  if (el) { el.textContent = window.noeErrors.join("\\n"); el.hidden = !window.noeErrors.length; }
}
window.addEventListener("error", function (ev) {
  window.noeErrors.push("error: " + (ev.message || ev.type)); noeShowErrors();
});
window.addEventListener("unhandledrejection", function (ev) {
  window.noeErrors.push("unhandled rejection: " + String(ev.reason)); noeShowErrors();
});
</script>"""

# Marks the 3D view as drawn (data-noe-rendered="1" on its div) once plotly has made its
# WebGL canvas: a status for readers of the DOM.
_RENDER_WATCH = """<script>
(function () {
  var tries = 0;
  var timer = setInterval(function () {
    var gd = document.getElementById("%s");
    tries += 1;
    if (gd && gd.querySelector(".gl-container canvas")) {
      gd.setAttribute("data-noe-rendered", "1"); clearInterval(timer);
    } else if (tries > 200) { clearInterval(timer); }
    noeShowErrors();
  }, 50);
})();
</script>"""

_STYLE = """<style>
body { font-family: sans-serif; margin: 0 1.5em 2em 1.5em; color: #222; }
h1 { font-size: 1.4em; margin: 0.6em 0 0.3em 0; }
h2 { font-size: 1.15em; border-bottom: 1px solid #ccc; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.9em; display: block; max-width: 100%;
        overflow-x: auto; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: left;
         overflow-wrap: anywhere; }
img, video { max-width: 100%; height: auto; }
pre { background: #f4f4f4; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
#noe-errors { color: #b00; white-space: pre-wrap; overflow-wrap: anywhere; }
.chip { display: inline-block; width: 0.8em; height: 0.8em; margin-right: 0.4em; }
nav a { margin-right: 1em; }
</style>"""


def _png_tag(path: Path, alt: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _summary_rows(summary: dict) -> str:
    rows = []
    for k, v in summary.items():
        if k == "events":
            continue
        if isinstance(v, float):
            v = f"{v:.4g}"
        elif isinstance(v, dict):
            v = json.dumps(v)
        rows.append(f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>")
    return "\n".join(rows)


def _events_rows(events) -> str:
    rows = []
    for ev in events:
        c = DECISION_COLOURS.get(ev.kind, "#bcbd22")
        chip = f'<span class="chip" style="background:{c}"></span>'
        rows.append(
            f"<tr><td>{ev.t:.2f}</td><td>{chip}{html.escape(ev.kind)}</td>"
            f"<td>{html.escape(str(ev.detail))}</td></tr>"
        )
    return "\n".join(rows)


def plotly_js() -> str:
    """plotly.min.js of the installed plotly package (inlined once in the page): the file
    ``plotly.offline.get_plotlyjs`` reads."""
    from .view3d import plotly_package_data

    return plotly_package_data("plotly.min.js").decode("utf-8")


def view_3d_html(result, scene: Scene, params: VizParams) -> str:
    """The interactive 3D view as an HTML fragment (its data as JSON, no plotly.js)."""
    from .view3d import figure_3d_dict, figure_3d_html

    fig = figure_3d_dict(result, scene, params)
    config = {"responsive": True, "displaylogo": False}
    return figure_3d_html(fig, DIV_ID, config, params.view_height_px)


def build_report_html(
    result,
    scene: Scene,
    pictures: dict[str, Path],
    snapshots: list[tuple[float, Path]],
    params: VizParams,
    movie: Path | None = None,
    view_html: str | None = None,
) -> str:
    """The page (module docstring); ``view_html``: the 3D view's ``view_html`` when it is
    already made (``write_outputs`` draws it beside the PNGs)."""
    view = view_html if view_html is not None else view_3d_html(result, scene, params)
    s = result.summary
    name = html.escape(result.scenario_name)
    headline = (
        f"outcome <b>{html.escape(str(s.get('outcome', '?')))}</b>"
        f" &middot; {float(s.get('flight_time_s', 0.0)):.1f} s flown"
        f" &middot; {float(s.get('distance_m', 0.0)):.0f} m"
        f" &middot; min clearance {float(s.get('min_clearance_m', float('nan'))):.2f} m"
        f" &middot; {len(result.events)} events"
    )
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        _ERROR_HOOK,
        f"<title>noeflight: {name}</title>",
        _STYLE,
        f'<script type="text/javascript">{plotly_js()}</script>',
        "</head><body>",
        f"<h1>noeflight &mdash; {name}</h1>",
        f"<p>{headline}</p>",
        '<div id="noe-errors" hidden></div>',
        '<nav><a href="#view3d">3D view</a><a href="#topview">top view</a>'
        '<a href="#plots">plots</a><a href="#snapshots">snapshots</a>'
        '<a href="#events">events</a><a href="#summary">summary</a>'
        '<a href="#scenario">scenario</a></nav>',
        '<h2 id="view3d">3D view</h2>',
        "<p>Drag to rotate, scroll to zoom; Play or the slider moves the helicopter "
        "(red: rotor disc and fuselage) along its flight.</p>",
        view,
        _RENDER_WATCH % DIV_ID,
        '<h2 id="topview">Top view</h2>',
        _png_tag(pictures["topview"], "top view"),
        '<h2 id="plots">Plots</h2>',
    ]
    for key, path in pictures.items():
        if key != "topview":
            parts.append(f"<h3>{html.escape(key)}</h3>{_png_tag(path, key)}")
    parts.append('<h2 id="snapshots">Snapshots</h2>')
    if snapshots:
        for t, path in snapshots:
            parts.append(f"<h3>t = {t:.1f} s</h3>{_png_tag(path, f'snapshot {t:.1f} s')}")
    else:
        parts.append("<p>None requested (<code>--snapshots T1,T2,...</code>).</p>")
    if movie is not None:
        # inline, as every picture is, so the page stays whole when it is moved or mailed alone
        size = movie.stat().st_size
        if size <= params.movie_inline_max_bytes:
            data = base64.b64encode(movie.read_bytes()).decode("ascii")
            src = f"data:video/mp4;base64,{data}"
            note = ""
        else:
            src = movie.name
            note = f"<p>({size / 2**20:.0f} MB: not inlined; {movie.name} beside this page)</p>"
        parts.append(f'<h2>Flythrough</h2><video src="{src}" controls width="640"></video>{note}')
    parts += [
        '<h2 id="events">Events</h2>',
        "<table><tr><th>t (s)</th><th>kind</th><th>detail</th></tr>",
        _events_rows(result.events),
        "</table>",
        '<h2 id="summary">Summary</h2>',
        f"<table>{_summary_rows(s)}</table>",
    ]
    if scene.notes:
        notes = "".join(f"<li>{html.escape(n)}</li>" for n in scene.notes)
        parts.append(f"<h3>Notes on the pictures</h3><ul>{notes}</ul>")
    parts += [
        '<h2 id="scenario">Scenario</h2>',
        f"<pre>{html.escape(result.scenario_toml)}</pre>",
        "</body></html>",
    ]
    return "\n".join(parts)


# The job order of write_outputs: seconds of each picture for fig6 (3341 log rows, 300 trees),
# one process, matplotlib imported: topview 0.30, a snapshot ~0.3, plots acceleration 0.27,
# sticks 0.21, altitude 0.16, attitude 0.15, decisions 0.11, speed 0.10; view3d 0.05.
_PLOTS_COSTLIEST_FIRST = ("acceleration", "sticks", "altitude", "attitude", "decisions", "speed")
assert sorted(_PLOTS_COSTLIEST_FIRST) == sorted(PLOT_NAMES)

# The pictures of write_outputs, drawn by picture_processes forked workers: the flight's
# result, scene, parameters and folder are read from here by the children (set just before
# the fork, so that nothing large is pickled: a job is its name).
_JOB: tuple | None = None


def _draw(job: tuple):
    """One picture of the flight in _JOB: ("topview",), ("plot", name), ("snapshot", i) or
    ("view3d",). Returns (job, path or HTML fragment)."""
    result, scene, params, out = _JOB
    kind = job[0]
    if kind == "view3d":  # (needs no matplotlib)
        return job, view_3d_html(result, scene, params)
    import matplotlib.pyplot as plt

    from .plots import save_plot, snapshot_figure, snapshot_name
    from .png import save_png
    from .topview import save_topview

    if kind == "topview":
        return job, save_topview(result, scene, out / TOPVIEW_FILE, params)
    if kind == "plot":
        return job, save_plot(job[1], result, scene, out, params)
    if kind == "sensors":  # a [[sensor]] suite's laser pointing and duty (viz/sensors.py)
        from .sensors import SENSORS_FILE, save_sensors

        return job, save_sensors(result, out / SENSORS_FILE, params)
    snap = result.snapshots[job[1]]
    fig = snapshot_figure(snap, params)
    path = out / f"{snapshot_name(snap.t)}.png"
    save_png(fig, path, params)
    plt.close(fig)
    return job, path


def _draw_all(jobs: list[tuple], processes: int) -> dict:
    """{job: result} of every job, on ``processes`` forked workers (here when 1, or where
    fork is not available). The pictures do not depend on where they are drawn."""
    if processes > 1 and len(jobs) > 1 and "fork" in mp.get_all_start_methods():
        # imported once here, before the fork, rather than by each worker: the same wall
        # time on an idle machine (0.3 s either way), one import's CPU less on a shared one
        # (fig6 under load: 2.4 -> 2.1 s), and no import at all on a second call
        import matplotlib.pyplot  # noqa: F401

        with mp.get_context("fork").Pool(min(processes, len(jobs))) as pool:
            return dict(pool.imap_unordered(_draw, jobs))
    return dict(_draw(j) for j in jobs)


def write_outputs(
    result,
    out_dir,
    *,
    movie: bool = False,
    scene: Scene | None = None,
    params: VizParams | None = None,
) -> dict[str, Path]:
    """Every picture of one flight into ``out_dir``; returns {name: path}.

    topview.png, <plot>.png (see params.PLOT_NAMES), snapshot_<t>s.png per snapshot, report.html,
    and flythrough.mp4 when ``movie``. The scene is made from the result's own world when it
    has one (a flight just flown), else rebuilt from its scenario. The pictures and the 3D
    view are drawn by ``params.picture_processes`` processes at once (the page, then, here).
    """
    global _JOB
    params = params or VizParams()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if scene is None:
        scene = scene_from_result(result, world=getattr(result, "world", None))
    # the costliest first (each worker takes the next job when free), so that the workers
    # finish together
    jobs = [("topview",)] + [("snapshot", i) for i in range(len(result.snapshots))]
    jobs += [("plot", name) for name in _PLOTS_COSTLIEST_FIRST[:2]]
    if getattr(result, "sensor_log", None) is not None:
        jobs.append(("sensors",))
    jobs += [("plot", name) for name in _PLOTS_COSTLIEST_FIRST[2:]]
    jobs.append(("view3d",))
    _JOB = (result, scene, params, out)
    try:
        done = _draw_all(jobs, int(params.picture_processes))
    finally:
        _JOB = None
    pictures: dict[str, Path] = {"topview": done[("topview",)]}
    pictures.update({name: done[("plot", name)] for name in PLOT_NAMES})
    if ("sensors",) in done:
        pictures["sensors"] = done[("sensors",)]
    snaps = [(s.t, done[("snapshot", i)]) for i, s in enumerate(result.snapshots)]
    files = dict(pictures)
    files.update({path.stem: path for _, path in snaps})
    movie_path = None
    if movie:
        from .movie import write_movie

        movie_path = write_movie(result, scene, out / MOVIE_FILE, params)
        files["movie"] = movie_path
    page = build_report_html(
        result, scene, pictures, snaps, params, movie_path, view_html=done[("view3d",)]
    )
    (out / REPORT_FILE).write_text(page, encoding="utf-8")
    files["report"] = out / REPORT_FILE
    return files


def report_from_dir(flight_dir, out_dir=None, *, movie: bool = False) -> dict[str, Path]:
    """The pictures and report of a saved flight folder (``FlightResult.save``), written into
    ``out_dir`` (default: the folder itself)."""
    from noeflight.sim.result import FlightResult

    result = FlightResult.load(Path(flight_dir))
    return write_outputs(result, out_dir if out_dir is not None else flight_dir, movie=movie)
