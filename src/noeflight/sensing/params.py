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
    # Free-space carving (database.py, "Carving"): each return's ray is followed back
    # this far (horizontal metres) towards the sensor. 40 m covers the gaps between image rows
    # on flat ground out to ~60 m at 10 ft (rows 0.47 deg apart land 4 m apart at 50 m) and the
    # ground under the field of view's lower edge (~6 m ahead of the nose). 0 turns it off.
    carve_back_m: float = 40.0
    # Every carve_stride-th return is carved (adjacent pixels are 0.47 deg apart: at 40 m
    # the rays of every second pixel are still 0.66 m apart, a third of a cell).
    carve_stride: int = 2


# ---------------------------------------------------------------------------------------------
# The sensor suite (a scenario's [[sensor]] list; sensing/suite.py, docs/sensing.md "Suite")
# ---------------------------------------------------------------------------------------------
# Fig. 1: "passive imaging sensors, augmented by selective use of low-detectability active
# sensors ... necessitating data fusion". One dataclass per kind, each with every default of
# that kind; a [[sensor]] table is validated against the dataclass its ``kind`` names.
SENSOR_KINDS = ("ideal", "passive", "laser")


@dataclass(frozen=True)
class IdealSensorParams(SensorParams):
    """The paper's sensor (Sec. III.B) as one entry of a suite: range at every pixel."""

    kind: str = "ideal"
    name: str = ""  # shown in the pictures and the sensor log; "" = "<kind><index>"
    # From the moment a frame is taken to the moment it is in the database (Sec. III.C's
    # "asynchronous fusion"); a whole number of base ticks. 0.1 s: the one-frame latency of
    # the single sensor's pipeline (sim.sensor_pipeline).
    latency_s: float = 0.1


@dataclass(frozen=True)
class PassiveSensorParams(IdealSensorParams):
    """Passive ranging by motion stereo from an imaging sensor (docs/sensing.md, "Passive").

    Range only at image features, with the triangulation error of a moving camera:
    sigma_r = r^2 sigma_a / (b sin theta), b = |v| baseline_s the distance flown between the
    two views, theta the angle between the pixel's ray and the direction of travel (the focus
    of expansion), sigma_a the disparity error (disparity_sigma_px pixels)."""

    kind: str = "passive"
    fov_deg: float = 90.0  # a wide-angle imager (the paper: passive sensors' "wide field of view")
    latency_s: float = 0.2  # the feature tracker needs the later view: two frames
    # Features: the fraction of the pixels on textured surfaces (trees, houses, poles, near
    # ground) that carry a tracked feature, drawn afresh each frame from the sensor's stream.
    feature_density: float = 0.15
    # Ground texture fades with range (grazing view, texture below the pixel): the feature
    # fraction on terrain falls linearly from feature_density at 0 m to none at this range.
    ground_feature_range_m: float = 60.0
    # Thin wires carry few trackable features: their fraction is feature_density times this.
    wire_feature_frac: float = 0.1
    # Disparity (feature localisation) error, 1 sigma, in pixels of this sensor.
    disparity_sigma_px: float = 0.5
    # The stereo baseline in time: the two views are this far apart (b = |v| baseline_s).
    baseline_s: float = 1.0
    # Below this baseline there is no triangulation at all (hover: no range).
    min_baseline_m: float = 0.5
    # The tracker drops an estimate whose 1-sigma range error exceeds this fraction of the
    # range (near the focus of expansion the baseline seen from the point vanishes).
    max_rel_sigma: float = 0.1
    max_range_m: float = 200.0


@dataclass(frozen=True)
class LaserSensorParams(IdealSensorParams):
    """A narrow, accurate, long-ranged laser rangefinder, steered by the guidance's output
    (docs/sensing.md, "Laser"). Each frame it emits is a raster of pixels x pixels beams over
    fov_deg around its aim; it emits in at most max_duty of its frames."""

    kind: str = "laser"
    # 64 x 64 beams over 8 deg: 2.2 mrad apart (0.13 m at 60 m: a 2-4 cm wire is hit by one
    # beam column in 3 to 6)
    pixels: int = 64
    fov_deg: float = 8.0
    max_range_m: float = 600.0
    noise_m: float = 0.05
    latency_s: float = 0.0  # time of flight: nothing at these ranges
    # The unsteered boresight: along the body x axis (the "fixed forward laser"), its raster
    # +-4 deg about the flight direction in level flight.
    look_down_deg: float = 0.0
    # True: pointed each frame by the guidance's output (sensing/laser.py, aim_point);
    # False: fixed to the body along look_down_deg (the "fixed forward laser").
    steered: bool = True
    # Emission budget: the fraction of its frames in which it may emit (covertness).
    max_duty: float = 0.1
    # Frames of emission in hand at t = 0. 0: its emitting frames are at most max_duty of its
    # frames at every moment, the first emission 1 / max_duty frames in; 1: it may emit in
    # its first frame, and its duty over a flight of N frames is at most max_duty + 1 / N.
    budget_at_start: float = 0.0
    # Where it is aimed (laser.py): the flight volume this far ahead along the selected path
    # (seconds at the nominal speed: 6 s is 46 m at 15 kt, beyond the stopping distance of
    # ~28 m, and the 8 deg raster spans +-3.2 m about the commanded altitude there), in turn
    # with the nearest unknown ground of the path's corridor within it.
    aim_lookahead_s: float = 6.0


SENSOR_PARAMS_OF_KIND = {
    "ideal": IdealSensorParams,
    "passive": PassiveSensorParams,
    "laser": LaserSensorParams,
}


@dataclass(frozen=True)
class FusionParams:
    """How the suite's returns enter the database (sensing/fusion.py; docs/sensing.md)."""

    # A cell takes a passive height only when this many passive returns reach it: the
    # confirmed height is the confirm_returns-th highest passive return in the cell (the
    # paper's max rule applied to that order statistic); one ideal or laser return suffices.
    confirm_returns: int = 3
    # Each passive height enters the confirmation lowered by this many sigma of its height
    # uncertainty (sigma_r times the ray's vertical component; fusion.py): noise that lifts a
    # ground return above the ground is not taken for a rise.
    height_sigmas: float = 2.0
    # A passive ray carves free space only up to r - carve_sigmas sigma_r (its range is
    # uncertain: the surface may be nearer than measured).
    carve_sigmas: float = 3.0
