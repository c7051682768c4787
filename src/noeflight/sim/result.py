"""The one object a flight returns: time history, events, summary (and snapshots).

Everything that is drawn or reported later is made from this object alone, and it can be
saved to a flight folder and loaded back (``noe report DIR``).
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

SUMMARY_FILE = "summary.json"
LOG_FILE = "log.parquet"
SCENARIO_FILE = "scenario.toml"
SNAPSHOT_FILE = "snapshots.npz"
# log.parquet columns that cli.md promises (and the pictures draw)
REQUIRED_LOG_COLUMNS = ("t_s", "north_m", "east_m", "h_m", "h_agl_m", "speed_mps", "mode")


@dataclass(frozen=True)
class Event:
    t: float
    kind: str
    detail: str = ""

    def to_dict(self) -> dict:
        return {"t": round(self.t, 6), "kind": self.kind, "detail": self.detail}


@dataclass
class Snapshot:
    """The range image and the inertial database at one moment (``--snapshots``)."""

    t: float
    range_image: np.ndarray  # pixels x pixels, np.inf = no return
    db_heights: np.ndarray  # 350 x 350 altitudes up
    db_seen: np.ndarray  # 350 x 350 bool
    db_origin_ne: tuple[float, float]
    p_W: np.ndarray  # helicopter position at the snapshot


@dataclass
class FlightResult:
    scenario_name: str
    scenario_toml: str
    log: pa.Table
    events: list[Event]
    summary: dict
    snapshots: list[Snapshot] = field(default_factory=list)
    # The true world flown (not saved; None for a loaded folder): the pictures draw it
    # instead of building it again from the scenario.
    world: object | None = field(default=None, repr=False, compare=False)

    def column(self, name: str) -> np.ndarray:
        return self.log.column(name).to_numpy()

    def to_pandas(self):
        """The log as a ``pandas.DataFrame``: one row per log tick, the columns of
        log.parquet (docs/outputs.md), ``mode`` as a categorical."""
        try:
            import pandas  # noqa: F401  (pyarrow's to_pandas needs it)
        except ImportError:
            raise ImportError(
                "FlightResult.to_pandas needs pandas, a dependency of noeflight: "
                "pip install noeflight (or pip install pandas)"
            ) from None
        return self.log.to_pandas()

    def to_dataframe(self):
        """The same as ``to_pandas``."""
        return self.to_pandas()

    def plot(self, params=None):
        """The flight on one matplotlib ``Figure``: the top view (in the manner of the paper's
        Figs. 6-9) above the altitude profile (true and database terrain, commanded and flown
        altitude, the clearance band). Drawn off screen (no display or pyplot state needed):
        ``fig.savefig("flight.png")``, or shown by a notebook. ``params``: a
        ``noeflight.viz.params.VizParams`` (sizes, colours). A loaded flight folder builds
        its world again from its scenario for the terrain and the objects."""
        from matplotlib.figure import Figure

        from noeflight.viz.params import VizParams
        from noeflight.viz.plots import plot_altitude
        from noeflight.viz.scene import scene_from_result
        from noeflight.viz.topview import draw_topview

        params = params or VizParams()
        scene = scene_from_result(self, world=self.world)
        fig = Figure(dpi=params.dpi)
        top, bottom = fig.subplots(2, 1)
        draw_topview(self, scene, params, ax=top)
        plot_altitude(self, scene, params, ax=bottom)
        # Layout (inches): the map at one scale in both directions, as wide as the figure
        # less the legend beside it, as tall as that gives (within the top view's limit);
        # the altitude profile below at the width of the figure.
        width, plot_h = params.plot_size_in
        left, right, legend, margin, gap, head = 0.8, 0.3, 2.4, 0.6, 0.9, 0.45
        (x0, x1), (y0, y1) = top.get_xlim(), top.get_ylim()
        aspect = (y1 - y0) / (x1 - x0)
        map_w = width - left - legend
        map_h = min(map_w * aspect, params.topview_max_height_in)
        map_w = map_h / aspect
        alt_h = plot_h - margin
        height = margin + alt_h + gap + map_h + head
        fig.set_size_inches(width, height)
        top.set_position((left / width, (margin + alt_h + gap) / height, map_w / width,
                          map_h / height))  # fmt: skip
        bottom.set_position((left / width, margin / height, (width - left - right) / width,
                             alt_h / height))  # fmt: skip
        return fig

    # -- persistence -------------------------------------------------------------------------
    def save(self, out_dir: Path) -> Path:
        """Write the flight folder. Each file is written to a temporary name and renamed, so a
        crash never leaves a half-written file in place of a good one."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(out_dir / SCENARIO_FILE, self.scenario_toml)
        tmp = out_dir / (LOG_FILE + ".tmp")
        pq.write_table(self.log, tmp)
        os.replace(tmp, out_dir / LOG_FILE)
        if self.snapshots:
            arrays = {}
            for i, s in enumerate(self.snapshots):
                arrays[f"t_{i}"] = np.array(s.t)
                arrays[f"range_{i}"] = s.range_image
                arrays[f"dbh_{i}"] = s.db_heights
                arrays[f"dbs_{i}"] = s.db_seen
                arrays[f"dbo_{i}"] = np.array(s.db_origin_ne)
                arrays[f"p_{i}"] = np.asarray(s.p_W)
            tmpz = out_dir / (SNAPSHOT_FILE + ".tmp.npz")
            np.savez_compressed(tmpz, n=np.array(len(self.snapshots)), **arrays)
            os.replace(tmpz, out_dir / SNAPSHOT_FILE)
        _atomic_write_text(out_dir / SUMMARY_FILE, json.dumps(self.summary, indent=2) + "\n")
        return out_dir

    @classmethod
    def load(cls, out_dir: Path) -> FlightResult:
        """The flight saved in ``out_dir``. A folder that is not a whole flight folder (a file
        missing, unreadable or damaged) raises ``ScenarioError`` naming the file."""
        out_dir = Path(out_dir)
        summary = _read_summary(out_dir / SUMMARY_FILE)
        log = _read_log(out_dir / LOG_FILE)
        scenario_toml = _read_text(out_dir / SCENARIO_FILE)
        events = [Event(e["t"], e["kind"], e.get("detail", "")) for e in summary["events"]]
        snapshots = []
        snap_path = out_dir / SNAPSHOT_FILE
        if snap_path.exists():
            snapshots = _read_snapshots(snap_path)
        return cls(
            scenario_name=summary["scenario"],
            scenario_toml=scenario_toml,
            log=log,
            events=events,
            summary=summary,
            snapshots=snapshots,
        )


def _damaged(path: Path, why: str) -> Exception:
    from noeflight.scenario.errors import ScenarioError

    return ScenarioError([f"{path}: {why} (not a flight folder written by `noe fly`?)"])


def _read_text(path: Path) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise _damaged(path, "missing") from None
    except OSError as exc:
        raise _damaged(path, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise _damaged(path, f"not UTF-8 text (byte {exc.start})") from None


def _read_summary(path: Path) -> dict:
    try:
        summary = json.loads(_read_text(path))
    except (ValueError, RecursionError) as exc:
        raise _damaged(path, f"not valid JSON: {str(exc)[:80]}") from None
    if not isinstance(summary, dict):
        raise _damaged(path, "not a JSON object")
    if not isinstance(summary.get("scenario"), str):
        raise _damaged(path, "no scenario name (key `scenario`)")
    events = summary.get("events")
    ok = isinstance(events, list) and all(
        isinstance(e, dict)
        and isinstance(e.get("t"), int | float)
        and not isinstance(e.get("t"), bool)
        and isinstance(e.get("kind"), str)
        for e in events
    )
    if not ok:
        raise _damaged(path, "key `events` is not a list of {t, kind, detail}")
    return summary


def _read_log(path: Path) -> pa.Table:
    if not path.is_file():
        raise _damaged(path, "missing")
    try:
        log = pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _damaged(path, f"not a readable Parquet file: {str(exc)[:80]}") from None
    missing = [c for c in REQUIRED_LOG_COLUMNS if c not in log.column_names]
    if missing:
        raise _damaged(path, f"no column {', '.join(missing)}")
    return log


# A folder name from any scenario name: letters, digits, '.', '_' and '-' kept, anything else
# (a path separator, NUL, a space) replaced by '_', no leading dot (no '..', no hidden
# folder), at most FOLDER_NAME_MAX characters (a file name may have 255 bytes).
FOLDER_NAME_MAX = 100
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")


def folder_name(name: str) -> str:
    """The output folder a scenario name gives (``noe fly`` writes ``./noe-out/<this>/``):
    ``"../../escape"`` -> ``"escape"``, ``"/etc"`` -> ``"etc"``; never empty, never a path."""
    text = _UNSAFE.sub("_", name)
    text = re.sub(r"_+", "_", text).strip("._-")[:FOLDER_NAME_MAX].rstrip("._-")
    return text or "scenario"


def _read_snapshots(snap_path: Path) -> list[Snapshot]:
    snapshots = []
    try:
        with np.load(snap_path) as z:
            for i in range(int(z["n"])):
                snapshots.append(
                    Snapshot(
                        t=float(z[f"t_{i}"]),
                        range_image=z[f"range_{i}"],
                        db_heights=z[f"dbh_{i}"],
                        db_seen=z[f"dbs_{i}"],
                        db_origin_ne=tuple(z[f"dbo_{i}"].tolist()),
                        p_W=z[f"p_{i}"],
                    )
                )
    except (OSError, ValueError, KeyError, EOFError) as exc:
        raise _damaged(snap_path, f"not a readable snapshot file: {str(exc)[:80]}") from None
    return snapshots


def _atomic_write_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    # mkstemp makes the file private (0600); give it the mode an ordinary write would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)
