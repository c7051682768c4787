"""The optional flythrough movie (``--movie``): flythrough.mp4 through ffmpeg.

A follow camera over the top view: a window ``movie_window_m`` high of the map centred on the
helicopter (terrain, obstacles, route, the track flown so far, the rotor disc), with the
altitude profile below it and the decision in force in the title. Frames are matplotlib
renderings piped to ffmpeg as raw RGBA (Debian's ffmpeg, libx264 when present, else mpeg4).

Simplification (named): a 2D follow camera, not the 3D chase camera, to stay cheap (the map
is drawn once; each frame only moves the window and the helicopter).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from .params import VizParams  # noqa: E402
from .scene import Scene  # noqa: E402
from .topview import DECISION_MARKERS_ZORDER, ROTOR_RINGS_ZORDER, draw_topview  # noqa: E402
from .track import column, cumulative_distance  # noqa: E402

FFMPEG = "ffmpeg"
MOVIE_DPI = 100  # pixels = inches x this: 640 x 480 at 6.4 x 4.8 in


class MovieError(RuntimeError):
    """ffmpeg is absent or failed."""


def _encoder() -> str:
    out = subprocess.run([FFMPEG, "-hide_banner", "-encoders"], capture_output=True, text=True)
    return "libx264" if "libx264" in out.stdout else "mpeg4"


def write_movie(result, scene: Scene, path, params: VizParams | None = None) -> Path:
    params = params or VizParams()
    if shutil.which(FFMPEG) is None:
        raise MovieError("ffmpeg is not installed (Debian package ffmpeg)")
    t = np.asarray(column(result, "t_s"), dtype=float)
    n = np.asarray(column(result, "north_m"), dtype=float)
    e = np.asarray(column(result, "east_m"), dtype=float)
    h = np.asarray(column(result, "h_m"), dtype=float)
    ht = np.asarray(column(result, "h_terrain_m"), dtype=float)
    ok = np.isfinite(n) & np.isfinite(e) & np.isfinite(h)
    t, n, e, h, ht = t[ok], n[ok], e[ok], h[ok], ht[ok]
    modes = np.asarray(result.log.column("mode").to_pylist(), dtype=object)[ok]
    if t.size == 0:
        raise MovieError("the log holds no finite position")
    d = cumulative_distance(n, e)
    w_px, h_px = params.movie_size_px
    count = min(params.movie_max_frames, t.size)
    frames = np.unique(np.round(np.linspace(0, t.size - 1, count)).astype(int))

    # The map: the top view's drawing, re-hosted in a movie-sized figure
    fig, ax = draw_topview(result, scene, params)
    fig.set_size_inches(w_px / MOVIE_DPI, h_px / MOVIE_DPI)
    fig.set_dpi(MOVIE_DPI)
    map_box = (0.1, 0.38, 0.88, 0.56)  # figure fractions: the map above the profile
    ax.set_position(map_box)
    ax.get_legend().remove()
    # The movie shows the flight so far, not its future: the whole flown track, the rotor
    # rings along it and the decision markers of the top view are replaced by a track that
    # grows frame by frame (the decision in force is in the title).
    track = next(ln for ln in ax.get_lines() if ln.get_label() == "flown track")
    track.set_data([], [])
    for artist in list(ax.collections):
        if artist.get_zorder() == ROTOR_RINGS_ZORDER:
            artist.remove()
    for ln in list(ax.get_lines()):
        if ln.get_zorder() == DECISION_MARKERS_ZORDER:
            ln.remove()
    ax.set_xlabel("east (m)", fontsize=8, labelpad=1)
    ax.set_ylabel("north (m)", fontsize=8, labelpad=1)
    ax.tick_params(labelsize=7)
    ax.set_aspect("auto")  # the window below keeps one scale: its sides follow the box
    half_n = 0.5 * params.movie_window_m
    half_e = half_n * (map_box[2] * w_px) / (map_box[3] * h_px)
    prof = fig.add_axes((0.1, 0.08, 0.88, 0.2))
    prof.fill_between(d, np.nanmin(ht) - 1.0, ht, color="#8b6b3d", alpha=0.5, lw=0)
    prof.plot(d, h, color="#1f77b4", lw=1.0)
    prof.set_xlabel("distance (m)", fontsize=7)
    prof.set_ylabel("alt (m)", fontsize=7)
    prof.tick_params(labelsize=7)
    (dot,) = prof.plot([], [], "o", color="red", ms=4)
    rotor_r = scene.rotor_radius_m or params.rotor_radius_m
    disc = Circle((e[0], n[0]), rotor_r, fill=False, edgecolor="red", lw=1.5, zorder=9)
    ax.add_patch(disc)
    (nose,) = ax.plot([], [], color="red", lw=1.5, zorder=9)
    psi = np.radians(np.nan_to_num(np.asarray(column(result, "psi_deg"), dtype=float)[ok]))

    cmd = [
        FFMPEG, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba",
        "-s", f"{w_px}x{h_px}", "-r", str(params.movie_fps), "-i", "-",
        "-c:v", _encoder(), "-pix_fmt", "yuv420p", str(path),
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        for i in frames:
            ax.set_xlim(e[i] - half_e, e[i] + half_e)
            ax.set_ylim(n[i] - half_n, n[i] + half_n)
            disc.center = (e[i], n[i])
            nose.set_data(
                [e[i], e[i] + 2 * rotor_r * np.sin(psi[i])],
                [n[i], n[i] + 2 * rotor_r * np.cos(psi[i])],
            )
            dot.set_data([d[i]], [h[i]])
            track.set_data(e[: i + 1], n[: i + 1])
            ax.set_title(f"t = {t[i]:6.1f} s   {str(modes[i]).replace('_', ' ')}", fontsize=9)
            fig.canvas.draw()
            buf = np.asarray(fig.canvas.buffer_rgba())
            if buf.shape[:2] != (h_px, w_px):
                raise MovieError(f"frame is {buf.shape[1]}x{buf.shape[0]}, not {w_px}x{h_px}")
            proc.stdin.write(buf.tobytes())
        proc.stdin.close()
        err = proc.stderr.read().decode(errors="replace")
        if proc.wait() != 0:
            raise MovieError(f"ffmpeg failed: {err.strip()}")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        plt.close(fig)
    return Path(path)
