"""The interactive 3D view of a flight (plotly): terrain, obstacles, route, track, and the
helicopter animated along the flight with a play button and a time slider.

Sizes are kept in check for a self-contained page (cli.md: report.html): the terrain is
sampled at no finer than ``mesh_min_cell_m`` and no more than ``mesh_max_cells`` per side,
the objects are one Mesh3d trace per kind (their own meshes, or low-poly proxies when those
exceed ``max_triangles_per_kind``), the animation has at most ``animation_max_frames``
frames, and each frame carries only the helicopter's small glyph. Arrays are float32 (and mesh
indices the narrowest unsigned integers that hold them), written as plotly.js's base64 typed
arrays.

The figure is built as plain dicts and lists (``figure_3d_dict``), the JSON that plotly.js
takes, and written with ``json`` (``figure_3d_html``): plotly.py's ``graph_objects`` validate
every property on assignment, which took ~10x the time of everything else here (0.9 s for
fig6). ``figure_3d`` gives the same figure as a ``plotly.graph_objects.Figure`` for whoever
wants one (a notebook); building it validates the dict.

Plot axes: x east, y north, z altitude up (metres). Heights are exaggerated by
``vertical_exaggeration`` in the display (NOE heights over a kilometre look flat at 1:1).
"""

from __future__ import annotations

import base64
import importlib.util
import json
import math
import pkgutil
from pathlib import Path

import numpy as np

from noeflight.guidance.modes import Mode
from noeflight.units import DEG_TO_RAD

from .params import DECISION_COLOURS, VIEW3D_DIV_ID, VizParams
from .scene import Mesh, Scene, merge_meshes
from .track import column, interp_at, map_bounds, terrain_grid

DIV_ID = VIEW3D_DIV_ID
PROXY_SIDES = 8  # low-poly crowns: an octagonal double cone
POLE_MIN_DRAWN_RADIUS_M = 0.3  # real poles (0.15 m) would be invisible at map scale
# The helicopter's glyph in B (forward-right-down, metres from the centre of gravity): nose
# and tail of the fuselage, and the hub above the centre of gravity. Round figures for the
# AH-1S size class (16 m long with the rotor turning, helicopter-data.md); display only.
GLYPH_NOSE_M = 6.0
GLYPH_TAIL_M = 9.0
GLYPH_HUB_ABOVE_CG_M = 1.5
GLYPH_RING_POINTS = 25  # rotor disc rim (closed polygon)
PLAYBACK_FRAME_MS = 80  # frame duration of the Play button
LEGEND_BGCOLOR = "rgba(200,200,200,0.85)"
# Altitude ticks per unit of the z axis' aspect ratio (the longest horizontal side is 1): a
# z axis of ratio 0.1 is about 50 px high in the 640 px view, room for 2 labels of 12 px.
ALTITUDE_TICKS_PER_RATIO = 12.0


def altitude_ticks(z_ratio: float) -> int:
    """How many altitude ticks fit on a z axis of aspect ratio ``z_ratio`` (2 .. 8)."""
    return int(min(8, max(2, round(ALTITUDE_TICKS_PER_RATIO * z_ratio))))


ROUTE_SAMPLE_M = 5.0  # the route is drawn on the terrain at clearance height, sampled this often

TRACK_HOVER = "t %{customdata:.1f} s<br>N %{y:.1f} E %{x:.1f} h %{z:.1f}<extra></extra>"
KIND_COLOURS = {"tree": "#2e6b2e", "house": "#9c5a45", "pole": "#555555", "wire": "#111111"}


def _f32(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32)


def _index(a) -> np.ndarray:
    """Mesh vertex indices in the narrowest unsigned type that holds them (plotly.py narrows
    its int64 the same way): fig6's trees have 40 k vertices, half the bytes of int32."""
    a = np.asarray(a)
    top = int(a.max()) if a.size else 0
    return a.astype(np.uint16 if top <= np.iinfo(np.uint16).max else np.uint32)


# -- object proxies -----------------------------------------------------------------------
def tree_proxy(tree) -> tuple[np.ndarray, np.ndarray]:
    """An octagonal double cone for the crown (top at height_m, radius crown_radius_m at
    height_m - crown radius) on a triangular trunk; vertices (n, e, h)."""
    g, top, r = tree.ground_h, tree.ground_h + tree.height_m, tree.crown_radius_m
    mid = top - r
    bottom = max(g, top - 2.0 * r)
    ang = 2.0 * math.pi * np.arange(PROXY_SIDES) / PROXY_SIDES
    ring = np.stack([tree.n + r * np.cos(ang), tree.e + r * np.sin(ang), np.full(ang.size, mid)])
    verts = [ring.T, [[tree.n, tree.e, top]], [[tree.n, tree.e, bottom]]]
    faces = []
    k_top, k_bot = PROXY_SIDES, PROXY_SIDES + 1
    for i in range(PROXY_SIDES):
        j = (i + 1) % PROXY_SIDES
        faces += [(i, j, k_top), (j, i, k_bot)]
    rt = max(tree.trunk_radius_m, 0.1)
    a3 = 2.0 * math.pi * np.arange(3) / 3
    base = k_bot + 1
    for hh in (g, bottom):
        verts.append(np.stack([tree.n + rt * np.cos(a3), tree.e + rt * np.sin(a3), [hh] * 3]).T)
    for i in range(3):
        j = (i + 1) % 3
        faces += [(base + i, base + j, base + 3 + j), (base + i, base + 3 + j, base + 3 + i)]
    return np.concatenate([np.asarray(v, dtype=float) for v in verts]), np.array(faces)


def house_proxy(house) -> tuple[np.ndarray, np.ndarray]:
    """A box to the eaves with a ridge roof along the length axis."""
    c = house.footprint_ne()  # corners 0-1 along the length on one side, 2-3 on the other
    g = house.ground_h
    eave = g + house.eave_height_m
    ridge = g + house.height_m
    ridge_ends = [(c[0] + c[3]) / 2.0, (c[1] + c[2]) / 2.0]
    v = np.array(
        [[*p, g] for p in c] + [[*p, eave] for p in c] + [[*p, ridge] for p in ridge_ends],
        dtype=float,
    )
    walls = []
    for i in range(4):
        j = (i + 1) % 4
        walls += [(i, j, 4 + j), (i, 4 + j, 4 + i)]
    roof = [(4, 5, 9), (4, 9, 8), (6, 7, 8), (6, 8, 9), (7, 4, 8), (5, 6, 9)]
    return v, np.array(walls + roof)


def pole_proxy(pole) -> tuple[np.ndarray, np.ndarray]:
    r = max(pole.radius_m, POLE_MIN_DRAWN_RADIUS_M)
    a = 2.0 * math.pi * np.arange(4) / 4
    ring = np.stack([pole.n + r * np.cos(a), pole.e + r * np.sin(a)]).T
    g, top = pole.ground_h, pole.ground_h + pole.height_m
    v = np.array([[*p, g] for p in ring] + [[*p, top] for p in ring], dtype=float)
    f = []
    for i in range(4):
        j = (i + 1) % 4
        f += [(i, j, 4 + j), (i, 4 + j, 4 + i)]
    return v, np.array(f + [(4, 5, 6), (4, 6, 7)])


def object_meshes(scene: Scene, params: VizParams) -> dict[str, Mesh]:
    """One mesh per kind: the world's own when small enough, else low-poly proxies."""
    proxies = {
        "tree": [tree_proxy(t) for t in scene.trees],
        "house": [house_proxy(h) for h in scene.houses],
        "pole": [pole_proxy(p) for p in scene.poles],
    }
    out = {}
    for kind, parts in proxies.items():
        own = scene.meshes.get(kind)
        if own is not None and len(own.faces) <= params.max_triangles_per_kind:
            out[kind] = own
        elif parts:
            out[kind] = merge_meshes(parts)
    return out


# -- the helicopter glyph -----------------------------------------------------------------
def _R_WB(phi: float, theta: float, psi: float) -> np.ndarray:
    """B to W (north-east-down) from 3-2-1 Euler angles (frames.py's convention)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
            [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


def glyph_points(p_neh, phi, theta, psi, rotor_radius_m: float) -> np.ndarray:
    """Rotor rim and fuselage line as (east, north, up) rows, NaN between the two parts."""
    R = _R_WB(phi, theta, psi)
    a = np.linspace(0.0, 2.0 * math.pi, GLYPH_RING_POINTS)
    r = rotor_radius_m
    rim_B = np.stack([r * np.cos(a), r * np.sin(a), np.full(a.size, -GLYPH_HUB_ABOVE_CG_M)])
    fus_B = np.array([[GLYPH_NOSE_M, -GLYPH_TAIL_M], [0.0, 0.0], [0.0, 0.0]])
    pts_B = np.concatenate([rim_B, np.full((3, 1), np.nan), fus_B], axis=1)
    ned = R @ pts_B
    n0, e0, h0 = p_neh
    return np.stack([e0 + ned[1], n0 + ned[0], h0 - ned[2]], axis=1)


def _glyph_trace(pts: np.ndarray) -> dict:
    return dict(
        type="scatter3d",
        x=_f32(pts[:, 0]),
        y=_f32(pts[:, 1]),
        z=_f32(pts[:, 2]),
        mode="lines",
        line=dict(color="#ff2d2d", width=6),
        name="helicopter",
        hoverinfo="skip",
    )


# -- the figure ---------------------------------------------------------------------------
def plotly_package_data(path: str) -> bytes:
    """A file of plotly.py's package_data (plotly.min.js, the templates), read without
    importing plotly (50 ms, most of it narwhals)."""
    spec = importlib.util.find_spec("plotly")
    if spec is not None and spec.submodule_search_locations:
        file = Path(next(iter(spec.submodule_search_locations))) / "package_data" / path
        if file.is_file():
            return file.read_bytes()
    return pkgutil.get_data("plotly", f"package_data/{path}")  # (a zipped install)


def plotly_template(name: str) -> dict:
    """The layout template ``name`` as plotly.py ships it (package_data/templates): what a
    ``graph_objects.Figure`` puts into its layout when none is given."""
    return json.loads(plotly_package_data(f"templates/{name}.json"))


def figure_3d(result, scene: Scene, params: VizParams | None = None):
    """``figure_3d_dict`` as a ``plotly.graph_objects.Figure`` (validated)."""
    import plotly.graph_objects as go

    return go.Figure(figure_3d_dict(result, scene, params))


def figure_3d_dict(result, scene: Scene, params: VizParams | None = None) -> dict:
    """The 3D view as plotly.js takes it: {"data": traces, "layout": ..., "frames": ...},
    plain dicts and lists with numpy arrays for the data."""
    params = params or VizParams()
    t = np.asarray(column(result, "t_s"), dtype=float)
    n = np.asarray(column(result, "north_m"), dtype=float)
    e = np.asarray(column(result, "east_m"), dtype=float)
    h = np.asarray(column(result, "h_m"), dtype=float)
    ok = np.isfinite(n) & np.isfinite(e) & np.isfinite(h)
    t, n, e, h = t[ok], n[ok], e[ok], h[ok]
    ang = {
        c: np.nan_to_num(np.asarray(column(result, c), dtype=float)[ok]) * DEG_TO_RAD
        for c in ("phi_deg", "theta_deg", "psi_deg")
    }
    bounds = map_bounds(scene.route_ne, n, e, params.margin_m, params.map_min_aspect)
    n_min, n_max, e_min, e_max = bounds
    cell = max(params.mesh_min_cell_m, params.terrain_cell_m)
    coarse = VizParams(terrain_cell_m=cell, terrain_max_cells=params.mesh_max_cells)
    e_ax, n_ax, H = terrain_grid(scene, bounds, coarse)
    traces = [
        dict(
            type="surface",
            x=_f32(e_ax),
            y=_f32(n_ax),
            z=_f32(H),
            colorscale=[[0.0, "#6b8f5e"], [0.5, "#a9b98a"], [1.0, "#cdbf94"]],
            showscale=False,
            name="terrain",
            hoverinfo="skip",
            lighting=dict(ambient=0.7, diffuse=0.6),
        )
    ]
    for kind, mesh in object_meshes(scene, params).items():
        v = mesh.vertices_neh
        traces.append(
            dict(
                type="mesh3d",
                x=_f32(v[:, 1]),
                y=_f32(v[:, 0]),
                z=_f32(v[:, 2]),
                i=_index(mesh.faces[:, 0]),
                j=_index(mesh.faces[:, 1]),
                k=_index(mesh.faces[:, 2]),
                color=KIND_COLOURS.get(kind, "#666666"),
                flatshading=True,
                name=f"{kind}s",
                showlegend=True,
                hoverinfo="name",
            )
        )
    if scene.wires:
        xs, ys, zs = [], [], []
        for w in scene.wires:
            xs += [w.a_neh[1], w.b_neh[1], np.nan]
            ys += [w.a_neh[0], w.b_neh[0], np.nan]
            zs += [w.a_neh[2], w.b_neh[2], np.nan]
        traces.append(
            dict(
                type="scatter3d",
                x=_f32(xs),
                y=_f32(ys),
                z=_f32(zs),
                mode="lines",
                name="wires",
                line=dict(color=KIND_COLOURS["wire"], width=3),
            )
        )
    # Route at the nominal clearance above the terrain (the route itself is horizontal)
    rn, re_ = [], []
    for a, b in zip(scene.route_ne[:-1], scene.route_ne[1:], strict=True):
        k = max(2, int(np.ceil(np.hypot(*(b - a)) / ROUTE_SAMPLE_M)) + 1)
        s = np.linspace(0.0, 1.0, k)
        rn.append(a[0] + s * (b[0] - a[0]))
        re_.append(a[1] + s * (b[1] - a[1]))
    rn, re_ = np.concatenate(rn), np.concatenate(re_)
    rh = np.asarray(scene.height(rn, re_), dtype=float) + scene.clearance_m
    traces.append(
        dict(
            type="scatter3d",
            x=_f32(re_),
            y=_f32(rn),
            z=_f32(rh),
            mode="lines",
            name="nominal route",
            line=dict(color="white", width=4),
        )
    )
    traces.append(
        dict(
            type="scatter3d",
            x=_f32(e),
            y=_f32(n),
            z=_f32(h),
            mode="lines",
            name="flown track",
            line=dict(color="#00b8d4", width=5),
            customdata=_f32(t),
            hovertemplate=TRACK_HOVER,
        )
    )
    for kind in Mode:
        ts = [ev.t for ev in result.events if ev.kind == kind]
        if not ts or t.size == 0:
            continue
        en, ee, eh = interp_at(ts, t, n, e, h)
        traces.append(
            dict(
                type="scatter3d",
                x=_f32(ee),
                y=_f32(en),
                z=_f32(eh),
                mode="markers",
                marker=dict(size=4, color=DECISION_COLOURS[kind]),
                name=kind.replace("_", " "),
                text=[f"{x:.1f} s" for x in ts],
                hoverinfo="text+name",
            )
        )

    # The helicopter, animated: frames carry only its glyph (the last trace)
    rotor_r = scene.rotor_radius_m or params.rotor_radius_m
    heli_index = len(traces)
    frames, steps = [], []
    if t.size:
        count = min(params.animation_max_frames, t.size)
        idx = np.unique(np.round(np.linspace(0, t.size - 1, count)).astype(int))
        for i in idx:
            att = (ang["phi_deg"][i], ang["theta_deg"][i], ang["psi_deg"][i])
            pts = glyph_points((n[i], e[i], h[i]), *att, rotor_r)
            name = f"{t[i]:.1f}"
            frames.append(dict(data=[_glyph_trace(pts)], traces=[heli_index], name=name))
            steps.append(
                dict(
                    method="animate",
                    label=name,
                    args=[[name], dict(mode="immediate", frame=dict(duration=0, redraw=True))],
                )
            )
        traces.append(frames[0]["data"][0])
    span_e, span_n = e_max - e_min, n_max - n_min
    h_lo = float(np.nanmin(H))
    h_hi = float(max(np.nanmax(h) if h.size else h_lo, h_lo + 1.0, _objects_top(scene, h_lo)))
    span_h = (h_hi - h_lo) * params.vertical_exaggeration
    big = max(span_e, span_n, 1.0)
    layout = dict(
        # plotly.py's default look, which graph_objects.Figure would have put in
        template=plotly_template(params.view3d_template),
        height=params.view_height_px,
        margin=dict(l=0, r=0, t=30, b=0),
        title=dict(
            text=f"{result.scenario_name}: 3D view (heights x{params.vertical_exaggeration:g})",
            x=0.01,
        ),
        # grey, as the top view's: the white route line must show in its swatch
        legend=dict(x=0.0, y=0.95, bgcolor=LEGEND_BGCOLOR),
        scene=dict(
            xaxis=dict(title=dict(text="east (m)"), range=[e_min, e_max]),
            yaxis=dict(title=dict(text="north (m)"), range=[n_min, n_max]),
            # the altitude axis is short (NOE heights over a km): few ticks, or they overlap
            zaxis=dict(
                title=dict(text="altitude (m)"),
                range=[h_lo, h_hi],
                nticks=altitude_ticks(span_h / big),
            ),
            aspectmode="manual",
            aspectratio=dict(x=span_e / big, y=span_n / big, z=max(span_h / big, 0.05)),
            camera=dict(eye=dict(x=-0.55, y=-0.8, z=0.35)),  # low, behind the start
        ),
    )
    if frames:
        layout.update(
            updatemenus=[
                dict(
                    type="buttons",
                    showactive=False,
                    x=0.0,
                    y=0.0,
                    xanchor="left",
                    yanchor="top",
                    buttons=[
                        dict(
                            label="Play",
                            method="animate",
                            args=[
                                None,
                                dict(
                                    frame=dict(duration=PLAYBACK_FRAME_MS, redraw=True),
                                    fromcurrent=True,
                                    transition=dict(duration=0),
                                ),
                            ],
                        ),
                        dict(
                            label="Pause",
                            method="animate",
                            args=[[None], dict(mode="immediate", frame=dict(duration=0))],
                        ),
                    ],
                )
            ],
            sliders=[
                dict(
                    active=0,
                    x=0.12,
                    len=0.86,
                    y=0.0,
                    currentvalue=dict(prefix="t = ", suffix=" s"),
                    steps=steps,
                )
            ],
        )
    return dict(data=traces, layout=layout, frames=frames)


# -- the page fragment --------------------------------------------------------------------
_TYPED = {"float32": "f4", "float64": "f8", "uint8": "u1", "uint16": "u2", "uint32": "u4"}
_TYPED.update({"int8": "i1", "int16": "i2", "int32": "i4"})


def _json_default(o):
    """numpy arrays as plotly.js typed-array specs (base64 of the little-endian bytes, what
    plotly.py writes too; 4 bytes per float32 is shorter than its decimal text), numpy
    scalars as numbers."""
    if isinstance(o, np.ndarray):
        code = _TYPED.get(o.dtype.name)
        if code is None or o.size == 0:
            return o.tolist()
        data = np.ascontiguousarray(o, dtype=o.dtype.newbyteorder("<"))
        spec = {"dtype": code, "bdata": base64.b64encode(data.tobytes()).decode("ascii")}
        if o.ndim > 1:
            spec["shape"] = ", ".join(str(k) for k in o.shape)
        return spec
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def to_json(obj) -> str:
    """``obj`` as JSON to go inside a <script>: no "<" or ">" (so no "</script>" or "<!--"
    from a scenario's name can end the script early)."""
    text = json.dumps(obj, separators=(",", ":"), default=_json_default)
    return text.replace("<", "\\u003c").replace(">", "\\u003e")


def figure_3d_html(fig: dict, div_id: str, config: dict, height_px: int) -> str:
    """The figure ``fig`` (``figure_3d_dict``) as an HTML fragment drawn by plotly.js (which
    the page loads before it): the div and the script that plots it and adds its frames,
    as plotly.py's ``to_html(full_html=False, include_plotlyjs=False, auto_play=False)``."""
    frames = fig.get("frames")
    then = (
        f".then(function(){{Plotly.addFrames('{div_id}', {to_json(frames)});}})" if frames else ""
    )
    return (
        f'<div style="height:{height_px}px; width:100%;">'
        f'<div id="{div_id}" class="plotly-graph-div" style="height:100%; width:100%;"></div>'
        "<script>window.PLOTLYENV=window.PLOTLYENV || {};"
        f'if (document.getElementById("{div_id}")) {{'
        f'Plotly.newPlot("{div_id}", {to_json(fig["data"])}, {to_json(fig["layout"])}, '
        f"{json.dumps(config)}){then}}};</script></div>"
    )


def _objects_top(scene: Scene, default: float) -> float:
    tops = [tr.ground_h + tr.height_m for tr in scene.trees]
    tops += [hs.ground_h + hs.height_m for hs in scene.houses]
    tops += [p.ground_h + p.height_m for p in scene.poles]
    return max(tops) if tops else default
