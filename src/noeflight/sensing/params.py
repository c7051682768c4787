"""Range-sensor and inertial-database parameters (Sec. III.B, III.C).

The one place where their defaults live. The scenario file's ``[sensor]`` table is validated
against ``SensorParams`` (same names).
"""

from __future__ import annotations

from dataclasses import dataclass

# The ray casters of the range image (SensorParams.ray_caster; noeflight.world.World):
# "packet" casts in Embree packets of 16 from a compiled loop (noeflight.world.embree_packets);
# "embreex" calls the embreex wheel, one rtcIntersect1 per ray: the reference, and the
# fallback (logged once) when the packet caster cannot load. Both give the same distances.
RAY_CASTERS = ("packet", "embreex")


@dataclass(frozen=True)
class SensorParams:
    pixels: int = 128  # the range image is pixels x pixels (paper: 128 x 128)
    fov_deg: float = 60.0  # in azimuth and in elevation (paper: 60 deg)
    rate_hz: float = 10.0
    max_range_m: float = 250.0
    noise_m: float = 0.0  # 1-sigma Gaussian range noise
    # Mount at the nose, fixed to the body (B frame, metres from the centre of gravity)
    mount_forward_m: float = 4.5
    mount_right_m: float = 0.0
    mount_down_m: float = 0.3
    # Boresight tilt below the body x axis. 10 deg for NOE flight (docs/sensing.md): with the
    # 60 deg vertical field of view the image spans 20 deg above to 40 deg below the body
    # x axis; at 10 ft clearance (sensor ~3-4 m above the ground) the ground is seen from
    # ~4 m ahead of the nose, and 20 deg above the horizon still holds a 15 m tree whole from
    # ~32 m on (4 s ahead at 15 kt; the guidance's reference point is 46 m ahead, within the
    # 250 m range). See rangefinder.py for the geometry.
    look_down_deg: float = 10.0
    # How the rays are cast (RAY_CASTERS above): the same Embree, the same triangles.
    ray_caster: str = "packet"


@dataclass(frozen=True)
class DatabaseParams:
    """The inertial database's geometry (Sec. III.C: 700 x 700 m, 7 x 7 subgrids, 2 m cells)."""

    subgrids: int = 7  # subgrids per side (paper: 7 x 7), odd so that one is the centre
    subgrid_m: float = 100.0  # side of a subgrid (paper: 100 m); also the shift step
    cell_m: float = 2.0  # cell side (paper: 2 x 2 m)
    # How the first sensor value of a cell meets the prior it was initialised with.
    # True: the first return replaces the prior, then the paper's max rule holds between sensor
    # values. False: the literal max rule against the prior too (a prior that overestimates a
    # valley is then never corrected). See database.py, "Fusion".
    sensor_replaces_prior: bool = True
    # Free-space carving (database.py, "Carving"; issue 9): each return's ray is followed back
    # this far (horizontal metres) towards the sensor. 40 m covers the gaps between image rows
    # on flat ground out to ~60 m at 10 ft (rows 0.47 deg apart land 4 m apart at 50 m) and the
    # ground under the field of view's lower edge (~6 m ahead of the nose). 0 turns it off.
    carve_back_m: float = 40.0
    # Every carve_stride-th return is carved (adjacent pixels are 0.47 deg apart: at 40 m
    # the rays of every second pixel are still 0.66 m apart, a third of a cell).
    carve_stride: int = 2
