"""A flight as a rerun recording (``.rrd``; the optional extra ``noeflight[export]``).

Entities (W is north-east-down; ``world`` is declared RIGHT_HAND_Z_DOWN so the viewer's up is
-z), one timeline ``flight_time`` (seconds of flight) for everything:

- ``world/terrain``, ``world/objects``: the true world's triangles (as Embree casts against
  them), static; ``world/route``: the nominal route at the ground, static;
- ``world/helicopter``: its pose (``Transform3D`` from the log, every row), with the body
  drawn under it (``rotor`` a line circle, ``fuselage`` a capsule);
  ``world/track``: the track flown so far, at each database time and at the end;
- ``world/helicopter/sensor``: the nose sensor's mount and look-down (``Transform3D``) and its
  pinhole (``Pinhole``, the range sensor's focal length, FRD axes); ``.../sensor/range``:
  the range images as ``DepthImage`` (z-depth along the boresight in metres, 0 = no return),
  so the viewer projects them into 3D from the sensor's pinhole;
- ``database/height``: the inertial database as a height map (``DepthImage`` of metres above
  its lowest cell, north up) and ``database/seen`` (``SegmentationImage``: 1 known, 0 never
  looked at) over time; ``database/origin`` names the window's south-west corner;
- ``events``: every event of ``summary.json`` as a ``TextLog`` at its time;
  ``plots/*``: speed, height above ground, clearance as ``Scalars``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import rerun as rr

from noeflight.export.replay import Replay, dcm_to_xyzw
from noeflight.frames import euler_to_quat
from noeflight.sensing.rangefinder import R_BS_of

TIMELINE = "flight_time"
TERRAIN_RGB = (110, 140, 90)
OBJECTS_RGB = (40, 110, 40)


def _xyzw(q_wxyz: np.ndarray) -> list[float]:
    return [float(q_wxyz[1]), float(q_wxyz[2]), float(q_wxyz[3]), float(q_wxyz[0])]


def write_rrd(replay: Replay, path: Path, *, application_id: str = "noeflight") -> Path:
    """Write the replay to ``path`` (module docstring)."""
    path = Path(path)
    rec = rr.RecordingStream(application_id, recording_id=f"{replay.result.scenario_name}")
    rec.save(str(path))
    res = replay.result
    log = res.log
    world = replay.world
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    verts, tris = world.mesh
    nt = int(world.n_terrain_triangles)
    for name, part, rgb in (
        ("terrain", tris[:nt], TERRAIN_RGB),
        ("objects", tris[nt:], OBJECTS_RGB),
    ):
        if len(part):
            used, inverse = np.unique(part.ravel(), return_inverse=True)
            rec.log(
                f"world/{name}",
                rr.Mesh3D(
                    vertex_positions=verts[used],
                    triangle_indices=inverse.reshape(-1, 3).astype(np.uint32),
                    albedo_factor=rgb,
                ),
                static=True,
            )
    route = np.asarray(replay.scenario.route.waypoints, dtype=float)
    ground = world.ground_height(route[:, 0], route[:, 1])
    rec.log(
        "world/route",
        rr.LineStrips3D([np.column_stack([route, -ground])], colors=[(255, 255, 255)]),
        static=True,
    )
    _log_body(rec, replay)
    t = log.column("t_s").to_numpy()
    n, e, h = (log.column(c).to_numpy() for c in ("north_m", "east_m", "h_m"))
    phi, theta, psi = (
        np.radians(log.column(c).to_numpy()) for c in ("phi_deg", "theta_deg", "psi_deg")
    )
    for i in range(len(t)):
        rec.set_time(TIMELINE, duration=float(t[i]))
        q = euler_to_quat(float(phi[i]), float(theta[i]), float(psi[i]))
        rec.log(
            "world/helicopter",
            rr.Transform3D(translation=[n[i], e[i], -h[i]], quaternion=_xyzw(q)),
        )
    rec.send_columns(
        "plots/speed_mps",
        indexes=[rr.TimeColumn(TIMELINE, duration=t)],
        columns=rr.Scalars.columns(scalars=log.column("speed_mps").to_numpy()),
    )
    rec.send_columns(
        "plots/h_agl_m",
        indexes=[rr.TimeColumn(TIMELINE, duration=t)],
        columns=rr.Scalars.columns(scalars=log.column("h_agl_m").to_numpy()),
    )
    clear = log.column("clearance_m").to_numpy() if "clearance_m" in log.column_names else None
    if clear is not None:
        ok = np.isfinite(clear)
        rec.send_columns(
            "plots/clearance_m",
            indexes=[rr.TimeColumn(TIMELINE, duration=t[ok])],
            columns=rr.Scalars.columns(scalars=clear[ok]),
        )
    track = np.column_stack([n, e, -h])
    for d in replay.databases:
        rec.set_time(TIMELINE, duration=d.t_s)
        k = int(np.searchsorted(t, d.t_s, side="right"))
        if k >= 2:
            rec.log("world/track", rr.LineStrips3D([track[:k]], colors=[(0, 220, 255)]))
        lo = float(np.min(d.heights_m))
        rec.log(
            "database/height",
            rr.DepthImage(np.flipud(d.heights_m - lo), meter=1.0, colormap="turbo"),
        )
        rec.log("database/seen", rr.SegmentationImage(np.flipud(d.seen.astype(np.uint8))))
        rec.log(
            "database/origin",
            rr.TextLog(
                f"south-west corner north {d.origin_ne[0]:.0f} m, east {d.origin_ne[1]:.0f} m; "
                f"{d.cell_m:g} m cells; heights from {lo:.1f} m"
            ),
        )
    rec.set_time(TIMELINE, duration=float(t[-1]))
    rec.log("world/track", rr.LineStrips3D([track], colors=[(0, 220, 255)]))
    for img in replay.range_images:
        rec.set_time(TIMELINE, duration=img.t_s)
        rec.log("world/helicopter/sensor/range", rr.DepthImage(img.depth_m, meter=1.0))
    for ev in res.events:
        rec.set_time(TIMELINE, duration=float(ev.t))
        rec.log("events", rr.TextLog(f"{ev.kind}: {ev.detail}" if ev.detail else ev.kind))
    rec.flush()
    rec.disconnect()
    return path


def _log_body(rec: rr.RecordingStream, replay: Replay) -> None:
    body, sp = replay.body, replay.sensor_params
    c = np.asarray(body.rotor_center_B, dtype=float)
    a = np.linspace(0.0, 2.0 * math.pi, 73)
    ring = np.column_stack(
        [
            c[0] + body.rotor_radius_m * np.cos(a),
            c[1] + body.rotor_radius_m * np.sin(a),
            np.full_like(a, c[2]),
        ]
    )
    rec.log("world/helicopter/rotor", rr.LineStrips3D([ring], colors=[(255, 220, 0)]), static=True)
    fa = np.asarray(body.fuselage_a_B, dtype=float)
    fb = np.asarray(body.fuselage_b_B, dtype=float)
    axis = fb - fa
    length = float(np.linalg.norm(axis))
    # a capsule along +z of its own frame: rotate z onto the fuselage's axis (about y, in B's
    # x-z plane: the fuselage lies along x_B)
    ang = math.atan2(axis[0], axis[2])
    rec.log(
        "world/helicopter/fuselage",
        rr.Capsules3D(
            lengths=[length],
            radii=[body.fuselage_radius_m],
            translations=[fa],
            quaternions=[[0.0, math.sin(0.5 * ang), 0.0, math.cos(0.5 * ang)]],
            colors=[(200, 200, 200)],
        ),
        static=True,
    )
    mount = [sp.mount_forward_m, sp.mount_right_m, sp.mount_down_m]
    R_BS = R_BS_of(math.radians(sp.look_down_deg))
    rec.log(
        "world/helicopter/sensor",
        rr.Transform3D(translation=mount, quaternion=dcm_to_xyzw(R_BS)),
        static=True,
    )
    rec.log(
        "world/helicopter/sensor/range",
        rr.Pinhole(
            focal_length=replay.focal_px(),
            width=sp.pixels,
            height=sp.pixels,
            camera_xyz=rr.ViewCoordinates.FRD,
            image_plane_distance=5.0,
        ),
        static=True,
    )
