"""Range-sensor parameters (Sec. III.B). The one place where their defaults live.

The scenario file's ``[sensor]`` table is validated against these fields (same names).
"""

from __future__ import annotations

from dataclasses import dataclass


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
    look_down_deg: float = 10.0  # boresight tilt below the body x axis (see rangefinder)
