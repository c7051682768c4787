"""Time-history plots of one flight (PNG, and embedded in the report).

Each ``plot_*`` takes the flight result (and the scene, for the route and the nominal
settings) and returns a matplotlib Figure; :data:`PLOTS` names them all, and
:func:`save_plots` writes them as ``<name>.png``.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from noeflight.guidance.modes import Mode  # noqa: E402
from noeflight.units import KT_TO_MPS, RAD_TO_DEG  # noqa: E402

from .params import DECISION_COLOURS, PLOT_NAMES, VizParams  # noqa: E402
from .png import save_png  # noqa: E402
from .scene import Scene  # noqa: E402
from .track import column, cumulative_distance, mode_segments  # noqa: E402

TERRAIN_COLOUR = "#8b6b3d"
DB_COLOUR = "#4c4c4c"
CMD_COLOUR = "#d62728"
FLOWN_COLOUR = "#1f77b4"
LIMIT_COLOUR = "#7f7f7f"
BAND_COLOUR = "#f2c14e"


def _col(result, name: str) -> np.ndarray:
    return np.asarray(column(result, name), dtype=float)


def _figure(params: VizParams, rows: int = 1, height_scale: float = 1.0):
    w, h = params.plot_size_in
    fig, axes = plt.subplots(
        rows, 1, figsize=(w, h * height_scale), dpi=params.dpi, sharex=True, squeeze=False
    )
    return fig, axes[:, 0]


def _finish(fig, axes, title: str, xlabel: str, layout: bool = True):
    axes[0].set_title(title)
    axes[-1].set_xlabel(xlabel)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
    if layout:
        fig.tight_layout()
    return fig


def plot_altitude(result, scene: Scene, params: VizParams, ax=None):
    """Altitude against horizontal distance flown: the true terrain, the database's terrain
    under the helicopter, the commanded altitude (Fig. 4's r_zd), the flown altitude, and the
    clearance band (true terrain up to terrain + the nominal clearance). Into ``ax`` when
    given (its figure's layout is then the caller's), else into a figure of its own."""
    n, e = _col(result, "north_m"), _col(result, "east_m")
    ok = np.isfinite(n) & np.isfinite(e)
    d = np.full(n.shape, np.nan)
    d[ok] = cumulative_distance(n[ok], e[ok])
    ht = _col(result, "h_terrain_m")
    own = ax is None
    fig, (ax,) = _figure(params) if own else (ax.figure, (ax,))
    floor = np.nanmin(ht) - 2.0 if np.isfinite(ht).any() else 0.0
    ax.fill_between(d, floor, ht, color=TERRAIN_COLOUR, alpha=0.35, lw=0)
    ax.plot(d, ht, color=TERRAIN_COLOUR, lw=1.2, label="true terrain")
    ax.fill_between(
        d,
        ht,
        ht + scene.clearance_m,
        color=BAND_COLOUR,
        alpha=0.35,
        lw=0,
        label=f"clearance band ({scene.clearance_m:.2f} m)",
    )
    ax.plot(d, _col(result, "h_db_m"), color=DB_COLOUR, lw=1.0, ls="--", label="database")
    ax.plot(d, _col(result, "h_cmd_m"), color=CMD_COLOUR, lw=1.0, label="commanded")
    ax.plot(d, _col(result, "h_m"), color=FLOWN_COLOUR, lw=1.4, label="flown")
    ax.set_ylabel("altitude (m)")
    return _finish(fig, [ax], "Altitude profile", "horizontal distance flown (m)", layout=own)


def plot_speed(result, scene: Scene, params: VizParams):
    """Speed with the safe-speed limit (Sec. II.B, before Eq. 1) and the commanded V_d."""
    t = _col(result, "t_s")
    fig, (ax,) = _figure(params)
    kt = 1.0 / KT_TO_MPS
    ax.plot(t, _col(result, "speed_mps") * kt, color=FLOWN_COLOUR, lw=1.4, label="flown")
    ax.plot(t, _col(result, "speed_cmd_mps") * kt, color=CMD_COLOUR, lw=1.0, label="V_d (Eq. 1)")
    ax.plot(
        t,
        _col(result, "safe_speed_mps") * kt,
        color=LIMIT_COLOUR,
        lw=1.0,
        ls="--",
        label="safe-speed limit",
    )
    ax.axhline(scene.speed_mps * kt, color="black", lw=0.8, ls=":", label="nominal")
    ax.set_ylabel("speed (kt)")
    top = np.nanmax([scene.speed_mps * kt * 1.6, 1.0])
    ax.set_ylim(0.0, top)
    return _finish(fig, [ax], "Speed", "time (s)")


def plot_attitude(result, scene: Scene, params: VizParams):
    t = _col(result, "t_s")
    fig, axes = _figure(params, rows=2, height_scale=1.3)
    axes[0].plot(t, _col(result, "phi_deg"), lw=1.2, label="bank phi")
    axes[0].plot(t, _col(result, "theta_deg"), lw=1.2, label="pitch theta")
    axes[0].set_ylabel("angle (deg)")
    axes[1].plot(t, _col(result, "psi_deg"), lw=1.2, color="black", label="heading psi")
    axes[1].set_ylabel("heading (deg)")
    return _finish(fig, axes, "Attitude", "time (s)")


def plot_acceleration(result, scene: Scene, params: VizParams):
    """Commanded a_c (Eq. 5, after the envelope) against the flown specific force, with the
    envelope's limits: ||a_c|| <= A_max, A_min <= -a_zc <= A_max (Step 1) and the angle of
    a_c from the vertical <= phi_max (Eqs. 6-8)."""
    t = _col(result, "t_s")
    ap = scene.autopilot
    cmd = np.stack([_col(result, f"ac_{k}_mps2") for k in "ned"])
    flown = np.stack([_col(result, f"af_{k}_mps2") for k in "ned"])
    fig, axes = _figure(params, rows=3, height_scale=1.7)
    axes[0].plot(t, np.linalg.norm(cmd, axis=0), color=CMD_COLOUR, lw=1.0, label="||a_c||")
    axes[0].plot(t, np.linalg.norm(flown, axis=0), color=FLOWN_COLOUR, lw=1.0, label="flown")
    axes[0].axhline(ap.a_max_mps2, color=LIMIT_COLOUR, ls="--", label="A_max")
    axes[0].set_ylabel("magnitude (m/s²)")
    axes[1].plot(t, -cmd[2], color=CMD_COLOUR, lw=1.0, label="-a_zc")
    axes[1].plot(t, -flown[2], color=FLOWN_COLOUR, lw=1.0, label="flown")
    axes[1].axhline(ap.a_min_mps2, color=LIMIT_COLOUR, ls=":", label="A_min")
    axes[1].axhline(ap.a_max_mps2, color=LIMIT_COLOUR, ls="--", label="A_max")
    axes[1].set_ylabel("vertical, up (m/s²)")

    axes[2].plot(t, tilt_from_vertical_deg(cmd), color=CMD_COLOUR, lw=1.0, label="a_c")
    axes[2].plot(t, tilt_from_vertical_deg(flown), color=FLOWN_COLOUR, lw=1.0, label="flown")
    axes[2].axhline(ap.phi_max_deg, color=LIMIT_COLOUR, ls="--", label="phi_max")
    axes[2].set_ylabel("from vertical (deg)")
    return _finish(fig, axes, "Commanded and flown acceleration", "time (s)")


def plot_sticks(result, scene: Scene, params: VizParams):
    t = _col(result, "t_s")
    names = [
        ("stick_long", "longitudinal cyclic"),
        ("stick_lat", "lateral cyclic"),
        ("stick_coll", "collective"),
        ("stick_ped", "pedals"),
    ]
    fig, axes = _figure(params, rows=4, height_scale=1.9)
    for ax, (c, label) in zip(axes, names, strict=True):
        ax.plot(t, _col(result, c), lw=1.0, color="black")
        ax.set_ylabel(label, fontsize=8)
    return _finish(fig, axes, "Stick commands", "time (s)")


def plot_decisions(result, scene: Scene, params: VizParams):
    """Timeline of the guidance decision in force (Fig. 3's branches), one row per kind,
    with the other events (pilot alerts, database shifts) as ticks."""
    t = _col(result, "t_s")
    modes = result.log.column("mode").to_pylist()
    segs = mode_segments(t, modes)
    kinds = list(Mode) + sorted({m for m, _, _ in segs} - set(Mode))
    notices = sorted({ev.kind for ev in result.events} - set(kinds))
    rows = kinds + notices
    fig, (ax,) = _figure(params, height_scale=max(0.8, 0.15 * len(rows) + 0.3))
    for m, t0, t1 in segs:
        y = rows.index(m)
        ax.broken_barh(
            [(t0, max(t1 - t0, 1e-9))],
            (y - 0.4, 0.8),
            facecolors=DECISION_COLOURS.get(m, "#bcbd22"),
        )
    for ev in result.events:
        if ev.kind in notices:
            y = rows.index(ev.kind)
            ax.plot([ev.t, ev.t], [y - 0.4, y + 0.4], color=DECISION_COLOURS.get(ev.kind, "k"))
    ax.set_yticks(range(len(rows)), [r.replace("_", " ") for r in rows])
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.invert_yaxis()
    if t.size:
        ax.set_xlim(float(t[0]), float(t[-1]))
    return _finish(fig, [ax], "Guidance decisions", "time (s)")


PLOTS = {
    "altitude": plot_altitude,
    "speed": plot_speed,
    "attitude": plot_attitude,
    "acceleration": plot_acceleration,
    "sticks": plot_sticks,
    "decisions": plot_decisions,
}
assert tuple(PLOTS) == PLOT_NAMES


def save_plot(name: str, result, scene: Scene, out_dir, params: VizParams | None = None):
    """Write the plot ``name`` of PLOTS as ``<out_dir>/<name>.png``; returns the path."""
    from pathlib import Path

    params = params or VizParams()
    fig = PLOTS[name](result, scene, params)
    path = Path(out_dir) / f"{name}.png"
    save_png(fig, path, params)
    plt.close(fig)
    return path


def save_plots(result, scene: Scene, out_dir, params: VizParams | None = None) -> dict:
    """Write every plot as ``<out_dir>/<name>.png``; returns {name: path}."""
    return {name: save_plot(name, result, scene, out_dir, params) for name in PLOTS}


def snapshot_figure(snap, params: VizParams | None = None, cell_m: float = 2.0):
    """The range image and the inertial database at one moment (``--snapshots``).

    Left: the range image as the sensor sees it (row 0 at the top, no return in grey).
    Right: the database's altitudes (Sec. III.C, [i, j] = [north, east] cells of ``cell_m``
    from the SW corner ``db_origin_ne``), cells never seen by the sensor hatched over, and
    the helicopter's position. With a [[sensor]] suite: one panel per sensor's latest image,
    and the points the lasers were aimed at when they emitted marked on the database.
    """
    params = params or VizParams()
    images = getattr(snap, "sensor_images", None) or {}
    if images:
        from .sensors import draw_sensor_images

        k = len(images)
        fig, axes = plt.subplots(1, k + 1, figsize=(5.5 * (k + 1), 5), dpi=params.dpi)
        draw_sensor_images(fig, axes[:-1], snap)
        _database_panel(fig, axes[-1], snap, cell_m)
        aims = getattr(snap, "laser_aims", None)
        if aims is not None and len(aims):
            axes[-1].plot(aims[:, 1], aims[:, 0], "x", color="magenta", ms=4, label="laser aims")
            axes[-1].legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        return fig
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 5), dpi=params.dpi)
    img = np.asarray(snap.range_image, dtype=float)
    masked = np.ma.masked_invalid(np.where(np.isfinite(img), img, np.nan))
    cmap = plt.get_cmap("viridis_r").with_extremes(bad="#bbbbbb")
    im0 = a0.imshow(masked, cmap=cmap, origin="upper", interpolation="nearest")
    fig.colorbar(im0, ax=a0, label="range (m); grey: no return", shrink=0.85)
    a0.set_title(f"range image, t = {snap.t:.1f} s")
    a0.set_xlabel("pixel column (azimuth)")
    a0.set_ylabel("pixel row (elevation)")
    _database_panel(fig, a1, snap, cell_m)
    fig.tight_layout()
    return fig


def _database_panel(fig, a1, snap, cell_m: float) -> None:
    H = np.asarray(snap.db_heights, dtype=float)
    n0, e0 = snap.db_origin_ne
    size_n, size_e = H.shape[0] * cell_m, H.shape[1] * cell_m
    ext = (e0, e0 + size_e, n0, n0 + size_n)
    im1 = a1.imshow(H, origin="lower", extent=ext, cmap="cividis", interpolation="nearest")
    fig.colorbar(im1, ax=a1, label="altitude (m)", shrink=0.85)
    unseen = ~np.asarray(snap.db_seen, dtype=bool)
    overlay = np.zeros(H.shape + (4,))
    overlay[unseen] = (1.0, 1.0, 1.0, 0.55)  # unseen cells washed out
    a1.imshow(overlay, origin="lower", extent=ext, interpolation="nearest")
    if unseen.any() and (~unseen).any():
        a1.contour(
            np.linspace(e0 + 0.5 * cell_m, e0 + size_e - 0.5 * cell_m, H.shape[1]),
            np.linspace(n0 + 0.5 * cell_m, n0 + size_n - 0.5 * cell_m, H.shape[0]),
            (~unseen).astype(float),
            levels=[0.5],
            colors="red",
            linewidths=0.8,
        )
    p = np.asarray(snap.p_W, dtype=float)
    a1.plot(p[1], p[0], marker="^", color="red", mec="black", ms=9)
    a1.set_title(f"inertial database: {_pct(~unseen)} seen (outlined in red)", fontsize=11)
    a1.set_xlabel("east (m)")
    a1.set_ylabel("north (m)")


def _pct(mask: np.ndarray) -> str:
    return f"{100.0 * float(np.mean(mask)):.0f} %"


def snapshot_name(t_s: float) -> str:
    """File stem of a snapshot: ``snapshot_012.5s`` (sortable, no locale)."""
    return f"snapshot_{t_s:05.1f}s"


def tilt_from_vertical_deg(a_ned: np.ndarray) -> np.ndarray:
    """Angle (deg) of acceleration vectors (3, N) from the upward vertical, Eq. (8)."""
    a = np.asarray(a_ned, dtype=float)
    return np.arctan2(np.hypot(a[0], a[1]), -a[2]) * RAD_TO_DEG
