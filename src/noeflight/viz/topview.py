"""The top view (topview.png), in the manner of the paper's Figs. 6-9.

Figs. 6-9 show the scene from above: the obstacles (trees) to scale, the nominal trajectory
as a white piecewise-linear line, and "the retrace of the helicopter positions" (the
helicopter drawn at intervals along its flight). Ours adds shaded terrain, the flown track
as a line, markers where the guidance decision changed (Fig. 3's branches: direct, turn
left / right, hover-turn, contour), a legend, a scale bar and a north arrow.

Map axes: x is east, y is north (north up), both in metres from the scenario origin.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only: never needs a display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.colors import LightSource, LinearSegmentedColormap  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar  # noqa: E402

from noeflight.guidance.modes import Mode  # noqa: E402

from .params import DECISION_COLOURS, DECISION_MARKERS, VizParams  # noqa: E402
from .png import save_png  # noqa: E402
from .scene import Scene  # noqa: E402
from .track import column, interp_at, map_bounds, terrain_grid  # noqa: E402

# Terrain colours: low green to high tan, muted so that the obstacles and lines stand out.
TERRAIN_CMAP = LinearSegmentedColormap.from_list(
    "noe_terrain", ["#6b8f5e", "#a9b98a", "#cdbf94", "#a58f6a"]
)
TREE_FACE = "#1d4d1d"  # crowns, dark green like the paper's trees seen from above
HOUSE_FACE = "#8c4a3b"
POLE_FACE = "#3a3a3a"
WIRE_COLOUR = "#202020"
ROTOR_COLOUR = "#ffd400"  # the helicopter's rotor disc at intervals
LEGEND_FACE = "#c8c8c8"
SCALE_BAR_STEPS_M = (5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000)
SCALE_BAR_FRACTION = 0.2  # the scale bar is about this fraction of the map's larger side
SCALE_BAR_MAX_WIDTH = 0.4  # ... but never wider than this fraction of its width


def nice_scale_length(width_m: float, height_m: float) -> float:
    """The largest round length not above SCALE_BAR_FRACTION of the map's larger side (and
    within SCALE_BAR_MAX_WIDTH of its width)."""
    target = min(SCALE_BAR_FRACTION * max(width_m, height_m), SCALE_BAR_MAX_WIDTH * width_m)
    fits = [s for s in SCALE_BAR_STEPS_M if s <= target]
    return float(fits[-1] if fits else SCALE_BAR_STEPS_M[0])


# Figure layout (inches): room left and below for the axis labels, right for the legend.
_LEFT_IN, _RIGHT_IN, _BOTTOM_IN, _TOP_IN = 0.8, 2.4, 0.6, 0.45


def _map_figure(width_m: float, height_m: float, params: VizParams):
    """A figure whose axes hold the map at one scale in both directions (no box adjustment,
    so ax.transData is known before drawing and the PNG keeps it)."""
    max_w = params.topview_width_in - _LEFT_IN - _RIGHT_IN
    max_h = params.topview_max_height_in - _BOTTOM_IN - _TOP_IN
    scale = min(max_w / width_m, max_h / height_m)  # inches per metre
    ax_w, ax_h = width_m * scale, height_m * scale
    fig_w = ax_w + _LEFT_IN + _RIGHT_IN
    fig_h = max(ax_h + _BOTTOM_IN + _TOP_IN, params.topview_min_height_in)
    # whole pixels, so that the PNG is exactly the canvas ax.transData maps to
    fig_w, fig_h = round(fig_w * params.dpi) / params.dpi, round(fig_h * params.dpi) / params.dpi
    fig = plt.figure(figsize=(fig_w, fig_h), dpi=params.dpi)
    ax = fig.add_axes((_LEFT_IN / fig_w, _BOTTOM_IN / fig_h, ax_w / fig_w, ax_h / fig_h))
    return fig, ax


def objects_outline_ne(scene: Scene) -> np.ndarray:
    """Points [n, e] on the outline of every tree crown, house and pole of the scene (the four
    extreme points of a circle, the corners of a footprint)."""
    pts = []
    for tr in scene.trees:
        r = tr.crown_radius_m
        pts += [(tr.n - r, tr.e), (tr.n + r, tr.e), (tr.n, tr.e - r), (tr.n, tr.e + r)]
    for h in scene.houses:
        pts += [tuple(c) for c in h.footprint_ne()]
    pts += [(p.n, p.e) for p in scene.poles]
    return np.asarray(pts, dtype=float).reshape(-1, 2)


# Layers the movie takes out of the top view (it draws the flight so far instead)
ROTOR_RINGS_ZORDER = 4
DECISION_MARKERS_ZORDER = 7


def draw_topview(result, scene: Scene, params: VizParams | None = None, ax=None):
    """The top view of one flight: returns (fig, ax). Draws from the result and scene only;
    into ``ax`` when given (one scale in both directions; its figure's layout is the
    caller's), else into a figure of its own sized to the map."""
    params = params or VizParams()
    t = column(result, "t_s")
    n = column(result, "north_m")
    e = column(result, "east_m")
    ok = np.isfinite(n) & np.isfinite(e)
    bounds = map_bounds(
        scene.route_ne,
        n,
        e,
        params.margin_m,
        params.map_min_aspect,
        objects_outline_ne(scene),
        params.map_objects_reach_m,
    )
    n_min, n_max, e_min, e_max = bounds
    if ax is None:
        fig, ax = _map_figure(e_max - e_min, n_max - n_min, params)
    else:
        fig = ax.figure
        ax.set_aspect("equal", adjustable="box")

    # Terrain shading (hillshade over altitude colours)
    e_ax, n_ax, H = terrain_grid(scene, bounds, params)
    ls = LightSource(azdeg=params.hillshade_azimuth_deg, altdeg=params.hillshade_altitude_deg)
    span = float(np.ptp(H))
    norm_H = (H - H.min()) / span if span > 0 else np.full_like(H, 0.5)
    rgb = ls.shade_rgb(
        TERRAIN_CMAP(norm_H)[..., :3],
        H,
        vert_exag=params.hillshade_exaggeration,
        dx=float(e_ax[1] - e_ax[0]),
        dy=float(n_ax[1] - n_ax[0]),
        blend_mode="soft",
    )
    # float32 RGBA: matplotlib would add the alpha itself and resample in float64, a third
    # slower for no visible difference (at most 1 of 255 in a channel)
    rgba = np.empty(rgb.shape[:2] + (4,), dtype=np.float32)
    rgba[..., :3] = rgb
    rgba[..., 3] = 1.0
    ax.imshow(
        rgba,
        origin="lower",
        extent=(e_min, e_max, n_min, n_max),
        interpolation="bilinear",
        zorder=0,
    )

    # Obstacles to scale
    crowns = [Circle((tr.e, tr.n), tr.crown_radius_m) for tr in scene.trees]
    if crowns:
        ax.add_collection(
            PatchCollection(
                crowns, facecolor=TREE_FACE, edgecolor="#0b2a0b", linewidth=0.4, zorder=2
            )
        )
    houses = [Polygon(h.footprint_ne()[:, ::-1], closed=True) for h in scene.houses]
    if houses:
        ax.add_collection(
            PatchCollection(
                houses, facecolor=HOUSE_FACE, edgecolor="black", linewidth=0.5, zorder=2
            )
        )
    if scene.poles:
        poles = [Circle((p.e, p.n), max(p.radius_m, 0.5)) for p in scene.poles]
        ax.add_collection(PatchCollection(poles, facecolor=POLE_FACE, zorder=2))
    if scene.wires:
        segs = [[(w.a_neh[1], w.a_neh[0]), (w.b_neh[1], w.b_neh[0])] for w in scene.wires]
        ax.add_collection(
            LineCollection(segs, colors=WIRE_COLOUR, linewidths=1.0, linestyles="--", zorder=2)
        )

    # Nominal route (Fig. 6: the white line) and the goal circle
    r = scene.route_ne
    ax.plot(r[:, 1], r[:, 0], color=params.route_colour, lw=1.8, zorder=3, label="nominal route")
    ax.add_patch(
        Circle(
            (r[-1, 1], r[-1, 0]),
            scene.goal_radius_m,
            fill=False,
            edgecolor=params.route_colour,
            linestyle=":",
            zorder=3,
        )
    )

    # The helicopter's rotor disc at intervals (Figs. 6-9: the retrace of its positions)
    rotor_r = scene.rotor_radius_m or params.rotor_radius_m
    if ok.any():
        tt = t[ok]
        times = np.arange(tt[0], tt[-1] + 1e-9, params.rotor_disc_interval_s)
        dn, de = interp_at(times, tt, n[ok], e[ok])
        discs = [Circle((x, y), rotor_r) for x, y in zip(de, dn, strict=True)]
        ax.add_collection(
            PatchCollection(
                discs,
                facecolor="none",
                edgecolor=ROTOR_COLOUR,
                linewidth=0.7,
                zorder=ROTOR_RINGS_ZORDER,
            )
        )
        # Flown track
        ax.plot(
            e[ok],
            n[ok],
            color=params.track_colour,
            lw=params.track_width_pt,
            zorder=5,
            solid_capstyle="butt",
            label="flown track",
        )
        ax.plot(e[ok][0], n[ok][0], "o", color="white", mec="black", ms=6, zorder=6)

    # Where the guidance decision changed
    handles = [
        Line2D([], [], color=params.route_colour, lw=1.8, label="nominal route"),
        Line2D([], [], color=params.track_colour, lw=params.track_width_pt, label="flown track"),
        Line2D(
            [],
            [],
            ls="none",
            marker="o",
            mfc="none",
            mec=ROTOR_COLOUR,
            ms=9,
            label=f"rotor disc every {params.rotor_disc_interval_s:g} s",
        ),
    ]
    if scene.trees:
        handles.append(Line2D([], [], ls="none", marker="o", color=TREE_FACE, ms=8, label="tree"))
    if scene.houses:
        handles.append(Line2D([], [], ls="none", marker="s", color=HOUSE_FACE, ms=8, label="house"))
    if scene.poles:
        handles.append(Line2D([], [], ls="none", marker=".", color=POLE_FACE, label="pole"))
    if scene.wires:
        handles.append(Line2D([], [], ls="--", color=WIRE_COLOUR, label="wire"))
    if ok.any():
        tt = t[ok]
        for kind in Mode:
            ts = [ev.t for ev in result.events if ev.kind == kind]
            if not ts:
                continue
            en, ee = interp_at(ts, tt, n[ok], e[ok])
            style = dict(
                ls="none",
                marker=DECISION_MARKERS[kind],
                mfc=DECISION_COLOURS[kind],
                mec="black",
                mew=0.6,
                ms=7,
            )
            ax.plot(ee, en, zorder=DECISION_MARKERS_ZORDER, **style)
            handles.append(Line2D([], [], label=f"{kind.replace('_', ' ')} ({len(ts)})", **style))

    ax.set_xlim(e_min, e_max)
    ax.set_ylim(n_min, n_max)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    outcome = result.summary.get("outcome", "")
    ax.set_title(f"{result.scenario_name}: top view" + (f" ({outcome})" if outcome else ""))
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        fontsize=8,
        facecolor=LEGEND_FACE,  # grey, so that the white route line shows in it
        framealpha=1.0,
        borderaxespad=0.0,
    )

    # Scale bar and north arrow
    length = nice_scale_length(e_max - e_min, n_max - n_min)
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData,
            length,
            f"{length:g} m",
            "lower right",
            pad=0.5,
            color="black",
            frameon=True,
            size_vertical=(n_max - n_min) * 0.004,
        )
    )
    ax.annotate(
        "N",
        xy=(0.06, 0.97),
        xytext=(0.06, 0.86),
        xycoords="axes fraction",
        ha="center",
        va="center",
        fontsize=12,
        fontweight="bold",
        arrowprops=dict(facecolor="black", width=3, headwidth=10, headlength=10),
        zorder=8,
    )
    return fig, ax


def save_topview(result, scene: Scene, path, params: VizParams | None = None):
    """Write topview.png. Saved at the figure's own dpi and box, so that pixel positions
    follow ``ax.transData`` exactly (no tight bounding box)."""
    params = params or VizParams()
    fig, _ = draw_topview(result, scene, params)
    save_png(fig, path, params)
    plt.close(fig)
    return path
