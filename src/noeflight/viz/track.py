"""Small pure helpers on a flight's log and terrain, shared by the pictures (numpy only: the
3D view, drawn with neither matplotlib nor plotly.py, uses them too)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .params import VizParams
    from .scene import Scene

# Arrow's fixed-width number types that column() reads straight from their buffers
_ARROW_NUMBERS = {
    "double": np.float64,
    "float": np.float32,
    "int64": np.int64,
    "int32": np.int32,
    "int16": np.int16,
    "int8": np.int8,
}


def column(result, name: str) -> np.ndarray:
    """``result.column(name)``, the log's column as a numpy array, read from the Arrow
    buffers: pyarrow's own conversion to numpy imports pandas (0.5 s, in each worker process
    of write_outputs that draws). Columns with nulls or of other types go through
    ``result.column``."""
    log = getattr(result, "log", None)
    if log is None or not hasattr(log, "column"):
        return np.asarray(result.column(name))
    col = log.column(name)
    dtype = _ARROW_NUMBERS.get(str(col.type))
    if dtype is None or col.null_count:
        return np.asarray(result.column(name))
    parts = []
    for chunk in col.chunks:
        data = np.frombuffer(chunk.buffers()[1], dtype=dtype)
        parts.append(data[chunk.offset : chunk.offset + len(chunk)])
    return np.concatenate(parts) if parts else np.empty(0, dtype=dtype)


def cumulative_distance(n: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Horizontal distance flown up to each sample (m), 0 at the first."""
    d = np.hypot(np.diff(n), np.diff(e))
    return np.concatenate([[0.0], np.cumsum(d)])


def interp_at(t_query, t: np.ndarray, *columns: np.ndarray) -> list[np.ndarray]:
    """Each column linearly interpolated at the times ``t_query`` (held at the ends)."""
    tq = np.atleast_1d(np.asarray(t_query, dtype=float))
    return [np.interp(tq, t, c) for c in columns]


def mode_segments(t: np.ndarray, modes) -> list[tuple[str, float, float]]:
    """Runs of the same guidance mode: (mode, t_start, t_end), t_end the next run's start."""
    modes = [str(m) for m in modes]
    out: list[tuple[str, float, float]] = []
    if not modes:
        return out
    start = 0
    for i in range(1, len(modes) + 1):
        if i == len(modes) or modes[i] != modes[start]:
            t_end = float(t[i]) if i < len(modes) else float(t[-1])
            out.append((modes[start], float(t[start]), t_end))
            start = i
    return out


def map_bounds(
    route_ne: np.ndarray,
    n: np.ndarray,
    e: np.ndarray,
    margin_m: float,
    min_aspect: float,
    objects_ne: np.ndarray | None = None,
    objects_reach_m: float = 0.0,
) -> tuple[float, float, float, float]:
    """(n_min, n_max, e_min, e_max) holding the route and the finite track with a margin,
    widened about its centre so that neither side is below ``min_aspect`` of the other (a
    straight route would otherwise give a sliver of a map). ``objects_ne`` (points of the
    obstacles' outlines) within ``objects_reach_m`` of the route and track's box are held too,
    so that a group of trees the flight went round is not cut at the map's edge."""
    nn = np.concatenate([route_ne[:, 0], n[np.isfinite(n)]])
    ee = np.concatenate([route_ne[:, 1], e[np.isfinite(e)]])
    if objects_ne is not None and len(objects_ne):
        pts = np.asarray(objects_ne, dtype=float).reshape(-1, 2)
        near = (
            (pts[:, 0] >= nn.min() - objects_reach_m)
            & (pts[:, 0] <= nn.max() + objects_reach_m)
            & (pts[:, 1] >= ee.min() - objects_reach_m)
            & (pts[:, 1] <= ee.max() + objects_reach_m)
        )
        nn = np.concatenate([nn, pts[near, 0]])
        ee = np.concatenate([ee, pts[near, 1]])
    n0, n1 = nn.min() - margin_m, nn.max() + margin_m
    e0, e1 = ee.min() - margin_m, ee.max() + margin_m
    side = min_aspect * max(n1 - n0, e1 - e0)
    if n1 - n0 < side:
        c = 0.5 * (n0 + n1)
        n0, n1 = c - 0.5 * side, c + 0.5 * side
    if e1 - e0 < side:
        c = 0.5 * (e0 + e1)
        e0, e1 = c - 0.5 * side, c + 0.5 * side
    return float(n0), float(n1), float(e0), float(e1)


def grid_axis(lo: float, hi: float, cell_m: float, max_cells: int) -> np.ndarray:
    """Sample centres from lo to hi at cell_m, coarsened so that there are at most max_cells."""
    span = hi - lo
    cells = max(2, min(max_cells, int(np.ceil(span / cell_m))))
    step = span / cells
    return lo + step * (np.arange(cells) + 0.5)


def terrain_grid(scene: Scene, bounds, params: VizParams):
    """Terrain altitude on a regular grid: (e_axis, n_axis, H) with H[i, j] = h(n_i, e_j),
    sampled at ``params.terrain_cell_m``, at most ``params.terrain_max_cells`` per side."""
    n_min, n_max, e_min, e_max = bounds
    n_ax = grid_axis(n_min, n_max, params.terrain_cell_m, params.terrain_max_cells)
    e_ax = grid_axis(e_min, e_max, params.terrain_cell_m, params.terrain_max_cells)
    N, E = np.meshgrid(n_ax, e_ax, indexing="ij")
    H = np.asarray(scene.height(N.ravel(), E.ravel()), dtype=float).reshape(N.shape)
    return e_ax, n_ax, H
