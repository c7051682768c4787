"""A flight as an MCAP file with Foxglove's well-known schemas (protobuf; no ROS needed).

Times: each message's log and publish time is its flight time in nanoseconds from 0 (the
file is the same bytes for the same flight). Frames: ``map`` (east-north-up, what the 3D
panel shows upright) -> ``world_ned`` (W: north-east-down) -> ``helicopter`` (B) ->
``sensor`` (S: boresight, right, down) -> ``sensor_optical`` (the camera convention:
right, down, boresight), all as ``foxglove.FrameTransform`` on ``/tf``.

=========================== ============================= ==================================
topic                       schema                        what
=========================== ============================= ==================================
``/tf``                     foxglove.FrameTransform       the frames above; the
                                                          helicopter's every log row
``/helicopter/pose``        foxglove.PoseInFrame          its pose in ``world_ned``
``/scene/world``            foxglove.SceneUpdate          terrain and objects (triangle
                                                          lists), the route, at t = 0
``/scene/helicopter``       foxglove.SceneUpdate          rotor disc and fuselage, in
                                                          ``helicopter`` (frame-locked)
``/scene/track``            foxglove.SceneUpdate          the track flown so far
``/sensor/range``           foxglove.RawImage             range images, ``32FC1`` z-depth
                                                          (m, 0 = no return)
``/sensor/calibration``     foxglove.CameraCalibration    the sensor's pinhole (K, P)
``/database/height``        foxglove.Grid                 the inertial database: fields
                                                          ``height`` (m, up) and ``known``
``/events``                 foxglove.Log                  every event, ``kind: detail``
=========================== ============================= ==================================
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive
from foxglove_schemas_protobuf.Vector2_pb2 import Vector2
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.duration_pb2 import Duration
from google.protobuf.timestamp_pb2 import Timestamp
from mcap_protobuf.writer import Writer

from noeflight.export.replay import Replay, dcm_to_xyzw
from noeflight.frames import euler_to_quat
from noeflight.sensing.rangefinder import R_BS_of

MAP, NED, HELI, SENSOR, OPTICAL = "map", "world_ned", "helicopter", "sensor", "sensor_optical"
# W (north-east-down) in the east-north-up map: x_W = north = y_map, y_W = east = x_map.
R_MAP_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
# The optical frame's axes (right, down, boresight) in S (boresight, right, down).
R_S_OPTICAL = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
LOG_INFO = 2  # foxglove.Log.Level.INFO


def _ns(t_s: float) -> int:
    return int(round(float(t_s) * 1e9))


def _stamp(t_s: float) -> Timestamp:
    ns = _ns(t_s)
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _quat(xyzw) -> Quaternion:
    return Quaternion(x=xyzw[0], y=xyzw[1], z=xyzw[2], w=xyzw[3])


def _color(rgb, a: float = 1.0) -> Color:
    return Color(r=rgb[0] / 255.0, g=rgb[1] / 255.0, b=rgb[2] / 255.0, a=a)


def _tf(t_s, parent, child, translation, xyzw) -> FrameTransform:
    return FrameTransform(
        timestamp=_stamp(t_s),
        parent_frame_id=parent,
        child_frame_id=child,
        translation=Vector3(x=translation[0], y=translation[1], z=translation[2]),
        rotation=_quat(xyzw),
    )


def _triangles(verts, tris, rgb) -> TriangleListPrimitive:
    used, inverse = np.unique(tris.ravel(), return_inverse=True)
    v = verts[used].astype(float)
    return TriangleListPrimitive(
        pose=Pose(position=Vector3(), orientation=Quaternion(w=1.0)),
        points=[Point3(x=a, y=b, z=c) for a, b, c in v.tolist()],
        color=_color(rgb),
        indices=inverse.astype(np.uint32).tolist(),
    )


def _at(xyz) -> Pose:
    return Pose(
        position=Vector3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
        orientation=Quaternion(w=1.0),
    )


def _line(points, rgb, thickness: float) -> LinePrimitive:
    return LinePrimitive(
        type=LinePrimitive.LINE_STRIP,
        pose=Pose(position=Vector3(), orientation=Quaternion(w=1.0)),
        thickness=thickness,
        scale_invariant=True,
        points=[Point3(x=a, y=b, z=c) for a, b, c in np.asarray(points, float).tolist()],
        color=_color(rgb),
    )


def write_mcap(replay: Replay, path: Path) -> Path:
    """Write the replay to ``path`` (module docstring)."""
    from noeflight.export.rrd import OBJECTS_RGB, TERRAIN_RGB

    path = Path(path)
    res, world, body, sp = replay.result, replay.world, replay.body, replay.sensor_params
    log = res.log
    t = log.column("t_s").to_numpy()
    n, e, h = (log.column(c).to_numpy() for c in ("north_m", "east_m", "h_m"))
    angles = [np.radians(log.column(c).to_numpy()) for c in ("phi_deg", "theta_deg", "psi_deg")]
    msgs: list[tuple[float, int, str, object]] = []

    def put(t_s: float, topic: str, message) -> None:
        msgs.append((float(t_s), len(msgs), topic, message))

    t0 = float(t[0])
    put(t0, "/tf", _tf(t0, MAP, NED, (0.0, 0.0, 0.0), dcm_to_xyzw(R_MAP_NED)))
    mount = (sp.mount_forward_m, sp.mount_right_m, sp.mount_down_m)
    R_BS = R_BS_of(math.radians(sp.look_down_deg))
    put(t0, "/tf", _tf(t0, HELI, SENSOR, mount, dcm_to_xyzw(R_BS)))
    put(t0, "/tf", _tf(t0, SENSOR, OPTICAL, (0.0, 0.0, 0.0), dcm_to_xyzw(R_S_OPTICAL)))
    for i in range(len(t)):
        q = euler_to_quat(float(angles[0][i]), float(angles[1][i]), float(angles[2][i]))
        xyzw = (float(q[1]), float(q[2]), float(q[3]), float(q[0]))
        p = (float(n[i]), float(e[i]), float(-h[i]))
        put(t[i], "/tf", _tf(t[i], NED, HELI, p, xyzw))
        put(
            t[i],
            "/helicopter/pose",
            PoseInFrame(
                timestamp=_stamp(t[i]),
                frame_id=NED,
                pose=Pose(position=Vector3(x=p[0], y=p[1], z=p[2]), orientation=_quat(xyzw)),
            ),
        )
    # the world, once
    verts, tris = world.mesh
    nt = int(world.n_terrain_triangles)
    route = np.asarray(replay.scenario.route.waypoints, dtype=float)
    route3 = np.column_stack([route, -world.ground_height(route[:, 0], route[:, 1])])
    entities = []
    parts = (("terrain", tris[:nt], TERRAIN_RGB), ("objects", tris[nt:], OBJECTS_RGB))
    for name, part, rgb in parts:
        if len(part):
            entities.append(
                SceneEntity(
                    timestamp=_stamp(t0),
                    frame_id=NED,
                    id=name,
                    triangles=[_triangles(verts, part, rgb)],
                )
            )
    entities.append(
        SceneEntity(
            timestamp=_stamp(t0),
            frame_id=NED,
            id="route",
            lines=[_line(route3, (255, 255, 255), 2.0)],
        )
    )
    put(t0, "/scene/world", SceneUpdate(entities=entities))
    rc = body.rotor_center_B
    fa, fb = np.asarray(body.fuselage_a_B, float), np.asarray(body.fuselage_b_B, float)
    mid = 0.5 * (fa + fb)
    d_rotor = 2.0 * body.rotor_radius_m
    heli = SceneEntity(
        timestamp=_stamp(t0),
        frame_id=HELI,
        id="helicopter",
        frame_locked=True,
        cylinders=[
            CylinderPrimitive(
                pose=Pose(
                    position=Vector3(x=rc[0], y=rc[1], z=rc[2]), orientation=Quaternion(w=1.0)
                ),
                size=Vector3(x=d_rotor, y=d_rotor, z=0.1),
                bottom_scale=1.0,
                top_scale=1.0,
                color=_color((255, 220, 0), 0.4),
            )
        ],
        cubes=[
            CubePrimitive(
                pose=Pose(
                    position=Vector3(x=mid[0], y=mid[1], z=mid[2]), orientation=Quaternion(w=1.0)
                ),
                size=Vector3(
                    x=float(np.linalg.norm(fb - fa)) + 2 * body.fuselage_radius_m,
                    y=2 * body.fuselage_radius_m,
                    z=2 * body.fuselage_radius_m,
                ),
                color=_color((200, 200, 200)),
            )
        ],
    )
    put(t0, "/scene/helicopter", SceneUpdate(entities=[heli]))
    track = np.column_stack([n, e, -h])
    for d in replay.databases:
        k = int(np.searchsorted(t, d.t_s, side="right"))
        if k >= 2:
            put(d.t_s, "/scene/track", _track_update(d.t_s, track[:k]))
        N = d.heights_m.shape[0]
        cells = np.empty((N, N, 2), dtype="<f4")  # rows along +y (east), columns along +x
        cells[:, :, 0] = d.heights_m.T
        cells[:, :, 1] = d.seen.T
        put(
            d.t_s,
            "/database/height",
            Grid(
                timestamp=_stamp(d.t_s),
                frame_id=NED,
                pose=Pose(
                    position=Vector3(x=d.origin_ne[0], y=d.origin_ne[1], z=0.0),
                    orientation=Quaternion(w=1.0),
                ),
                column_count=N,
                cell_size=Vector2(x=d.cell_m, y=d.cell_m),
                row_stride=N * 8,
                cell_stride=8,
                fields=[
                    PackedElementField(name="height", offset=0, type=PackedElementField.FLOAT32),
                    PackedElementField(name="known", offset=4, type=PackedElementField.FLOAT32),
                ],
                data=cells.tobytes(),
            ),
        )
    put(float(t[-1]), "/scene/track", _track_update(float(t[-1]), track))
    f = replay.focal_px()
    P = sp.pixels
    c = 0.5 * P
    for img in replay.range_images:
        put(
            img.t_s,
            "/sensor/range",
            RawImage(
                timestamp=_stamp(img.t_s),
                frame_id=OPTICAL,
                width=P,
                height=P,
                encoding="32FC1",
                step=4 * P,
                data=img.depth_m.astype("<f4").tobytes(),
            ),
        )
        put(
            img.t_s,
            "/sensor/calibration",
            CameraCalibration(
                timestamp=_stamp(img.t_s),
                frame_id=OPTICAL,
                width=P,
                height=P,
                distortion_model="plumb_bob",
                D=[0.0] * 5,
                K=[f, 0.0, c, 0.0, f, c, 0.0, 0.0, 1.0],
                R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                P=[f, 0.0, c, 0.0, 0.0, f, c, 0.0, 0.0, 0.0, 1.0, 0.0],
            ),
        )
    for ev in res.events:
        put(
            ev.t,
            "/events",
            Log(
                timestamp=_stamp(ev.t),
                level=LOG_INFO,
                name="noeflight",
                message=f"{ev.kind}: {ev.detail}" if ev.detail else ev.kind,
            ),
        )
    msgs.sort(key=lambda m: (m[0], m[1]))
    seq: dict[str, int] = {}
    with open(path, "wb") as fh:
        writer = Writer(fh)
        for t_s, _, topic, message in msgs:
            ns = _ns(t_s)
            seq[topic] = seq.get(topic, -1) + 1
            writer.write_message(topic, message, log_time=ns, publish_time=ns, sequence=seq[topic])
        writer.finish()
    return path


def _track_update(t_s: float, points) -> SceneUpdate:
    return SceneUpdate(
        entities=[
            SceneEntity(
                timestamp=_stamp(t_s),
                frame_id=NED,
                id="track",
                lifetime=Duration(),
                lines=[_line(points, (0, 220, 255), 2.0)],
            )
        ]
    )
