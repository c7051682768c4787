"""Pictures of a [[sensor]] suite (sensing/suite.py): where the lasers looked and how much
they emitted over the flight, from the result's sensor log (``sensors.parquet``), and the
snapshot panels of every sensor's image."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .params import VizParams  # noqa: E402
from .png import save_png  # noqa: E402

SENSORS_FILE = "sensors.png"


def _columns(table) -> dict[str, np.ndarray]:
    return {name: np.asarray(table.column(name).to_pylist()) for name in table.column_names}


def plot_sensors(result, params: VizParams | None = None):
    """Each laser's boresight (azimuth from the nose, elevation above the horizon) at every
    frame, its emitting frames marked, and its duty so far (emitting frames over frames)
    against its ``max_duty``; each passive sensor's returns per frame."""
    params = params or VizParams()
    c = _columns(result.sensor_log)
    w, h = params.plot_size_in
    fig, axes = plt.subplots(3, 1, figsize=(w, h * 1.6), dpi=params.dpi, sharex=True)
    a_az, a_el, a_duty = axes
    duty_of = _max_duties(result)
    for name in dict.fromkeys(c["sensor"].tolist()):
        sel = c["sensor"] == name
        t = c["t_s"][sel].astype(float)
        kind = str(c["kind"][sel][0])
        emitted = c["emitted"][sel].astype(bool)
        if kind == "laser":
            az = c["bore_az_deg"][sel].astype(float)
            el = c["bore_el_deg"][sel].astype(float)
            (line,) = a_az.plot(t, az, lw=0.6, alpha=0.5, label=f"{name} (aim)")
            a_az.plot(t[emitted], az[emitted], "o", ms=3, color=line.get_color(),
                      label=f"{name} emitting")  # fmt: skip
            a_el.plot(t, el, lw=0.6, alpha=0.5, color=line.get_color())
            a_el.plot(t[emitted], el[emitted], "o", ms=3, color=line.get_color())
            duty = np.cumsum(emitted) / np.arange(1, len(t) + 1)
            a_duty.plot(t, duty, color=line.get_color(), label=f"{name} duty so far")
            if name in duty_of:
                a_duty.axhline(duty_of[name], color=line.get_color(), ls="--", lw=0.8,
                               label=f"{name} max_duty")  # fmt: skip
        elif kind == "passive":
            returns = c["returns"][sel].astype(float)
            ax2 = a_duty.twinx()
            ax2.plot(t, returns, color="#7f7f7f", lw=0.6, label=f"{name} returns")
            ax2.set_ylabel("passive returns / frame", color="#7f7f7f")
    a_az.set_ylabel("azimuth from nose (deg)")
    a_el.set_ylabel("elevation (deg)")
    a_duty.set_ylabel("emitting fraction")
    a_duty.set_ylim(0.0, max(0.2, 1.5 * max(duty_of.values(), default=0.1)))
    a_duty.set_xlabel("t (s)")
    frac = result.summary.get("emission_frac")
    title = "Laser pointing and duty"
    if frac is not None:
        title += f" (emission fraction of the flight: {float(frac):.3f})"
    a_az.set_title(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    return fig


def _max_duties(result) -> dict[str, float]:
    """{laser name: max_duty} from the flight's scenario (empty when it cannot be read)."""
    from noeflight.scenario.errors import ScenarioError
    from noeflight.scenario.load import loads_scenario

    try:
        suite = loads_scenario(result.scenario_toml).sensor_list() or ()
    except ScenarioError:  # a folder from another version: the plot goes without the limits
        return {}
    return {p.name: p.max_duty for p in suite if p.kind == "laser"}


def save_sensors(result, out_path, params: VizParams | None = None):
    fig = plot_sensors(result, params)
    save_png(fig, out_path, params or VizParams())
    plt.close(fig)
    return out_path


def draw_sensor_images(fig, axes, snap) -> None:
    """One panel per sensor's latest image of the snapshot (range; grey: no return)."""
    cmap = plt.get_cmap("viridis_r").with_extremes(bad="#bbbbbb")
    for ax, (name, img) in zip(axes, snap.sensor_images.items(), strict=False):
        img = np.asarray(img, dtype=float)
        masked = np.ma.masked_invalid(np.where(np.isfinite(img), img, np.nan))
        im = ax.imshow(masked, cmap=cmap, origin="upper", interpolation="nearest")
        fig.colorbar(im, ax=ax, label="range (m)", shrink=0.8)
        n = int(np.isfinite(img).sum())
        ax.set_title(f"{name}: {n} returns (its last frame)", fontsize=10)
        ax.set_xlabel("column")
        ax.set_ylabel("row")
