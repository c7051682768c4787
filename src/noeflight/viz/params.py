"""Drawing parameters: sizes, budgets and colours of the pictures. The one place they live.

Nothing here changes a flight; these only decide how it is shown.
"""

from __future__ import annotations

from dataclasses import dataclass

from noeflight.guidance.modes import Mode

# Colours of the guidance decisions (the modes, Fig. 3's branches) and of the notices among
# the event kinds of docs/spec/cli.md, used alike by the top view's markers, the decision
# timeline and the report. The guidance decisions proper are the members of ``Mode`` (the
# top view, the timeline's rows and the 3D view mark those; a pilot_alert always comes with
# a hover-turn, and database shifts are bookkeeping).
DECISION_COLOURS = {
    Mode.DIRECT: "#1f77b4",
    Mode.TURN_LEFT: "#2ca02c",
    Mode.TURN_RIGHT: "#d62728",
    Mode.HOVER_TURN: "#9467bd",
    Mode.CONTOUR: "#ff7f0e",
    "pilot_alert": "#e377c2",
    "database_shift": "#7f7f7f",
}
# Matplotlib marker of each decision kind in the top view (Figs. 6-9 have none; ours).
DECISION_MARKERS = {
    Mode.DIRECT: "o",
    Mode.TURN_LEFT: "<",
    Mode.TURN_RIGHT: ">",
    Mode.HOVER_TURN: "s",
    Mode.CONTOUR: "^",
    "pilot_alert": "X",
    "database_shift": "d",
}
# The time-history plots (plots.PLOTS draws them, in this order, as <name>.png).
PLOT_NAMES = ("altitude", "speed", "attitude", "acceleration", "sticks", "decisions")
# The 3D view's element id in report.html (view3d.figure_3d draws it).
VIEW3D_DIV_ID = "noe-3d"


@dataclass(frozen=True)
class VizParams:
    # -- matplotlib figures ----------------------------------------------------------------
    # write_outputs draws the PNGs and the 3D view in this many forked processes at once
    # (1: one after the other, here); the pictures are the same either way.
    picture_processes: int = 2
    dpi: int = 120  # PNG resolution (dots per inch); 120 keeps a 10 in figure at 1200 px
    topview_width_in: float = 10.0  # the top view's width; its height follows the map
    topview_max_height_in: float = 12.0
    topview_min_height_in: float = 4.0
    plot_size_in: tuple[float, float] = (10.0, 4.0)  # each time-history plot
    # PNG compression (png.save_png): zlib's run-length strategy (3, Z_RLE) is ~3x faster
    # than its default (0) on these flat fills and lines, and the files are smaller than
    # matplotlib's; the level then hardly matters
    png_zlib_strategy: int = 3
    png_compress_level: int = 6
    margin_m: float = 40.0  # map margin around the route and the track
    # obstacles this close to the route and track's box are on the map whole (fig7's group)
    map_objects_reach_m: float = 100.0
    map_min_aspect: float = 0.4  # the map's shorter side at least this fraction of the longer
    terrain_cell_m: float = 2.0  # top view terrain sampling (the database's cell size)
    terrain_max_cells: int = 600  # per side: coarser cells beyond this
    hillshade_azimuth_deg: float = 315.0  # light from the north-west, the cartographic habit
    hillshade_altitude_deg: float = 45.0
    hillshade_exaggeration: float = 4.0  # low relief (a few metres) needs it to be seen
    rotor_disc_interval_s: float = 5.0  # the helicopter's rotor disc drawn every this often
    track_colour: str = "#00e5ff"  # a colour no other artist of the top view uses
    route_colour: str = "#ffffff"  # Fig. 6: "the piecewise linear white line"
    track_width_pt: float = 2.5
    # Rotor radius for the discs when the scene does not give one: the AH-1S's 22 ft (6.71 m),
    # docs/reference/helicopter-data.md (the vehicle model's BodyShape overrides it).
    rotor_radius_m: float = 6.71
    # -- interactive 3D view (plotly) ------------------------------------------------------
    mesh_max_cells: int = 160  # terrain surface: at most this many samples per side
    mesh_min_cell_m: float = 4.0  # and no finer than this
    max_triangles_per_kind: int = 150_000  # above this, objects are drawn as low-poly proxies
    animation_max_frames: int = 300  # helicopter animation frames (decimated from the log)
    vertical_exaggeration: float = 3.0  # NOE heights (~10 m) over ~1 km are flat at 1:1
    view_height_px: int = 640
    # plotly.py's layout template (its package_data/templates/<name>.json), the look that
    # graph_objects.Figure gives by default
    view3d_template: str = "plotly"
    # -- movie -----------------------------------------------------------------------------
    movie_size_px: tuple[int, int] = (640, 480)
    movie_fps: int = 20
    movie_max_frames: int = 400
    movie_window_m: float = 160.0  # side of the map window that follows the helicopter
    # report.html inlines the movie (base64) up to this size, as it inlines every picture
    movie_inline_max_bytes: int = 50 * 2**20
