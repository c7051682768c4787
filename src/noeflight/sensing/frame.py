"""One frame of a suite sensor (sensing/suite.py): what it returned and how sure it is."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorFrame:
    """The returns of one sensor at one capture (W frame, north-east-down).

    name, kind: the sensor's (``[[sensor]]``). t_s: capture time. origin_W: (3,) the sensor
    origin. points_W: (M, 3) the measured points. sigma_m: (M,) 1-sigma range error of each
    return (0 for a noise-free one). dirs_W: (M, 3) unit rays of the returns (the points are
    ``origin_W + r dirs_W``). image: (P, P) float32 measured range per pixel, ``inf`` where
    there is no return. emitted: an active sensor emitted in this frame (covertness).
    aim_W: (3,) the point a steered sensor was aimed at, or None. boresight_W: (3,) unit
    boresight of the frame.
    """

    name: str
    kind: str
    t_s: float
    origin_W: np.ndarray
    points_W: np.ndarray
    sigma_m: np.ndarray
    dirs_W: np.ndarray
    image: np.ndarray
    emitted: bool = False
    aim_W: np.ndarray | None = None
    boresight_W: np.ndarray | None = None

    @property
    def ranges_m(self) -> np.ndarray:
        """(M,) measured ranges of the returns."""
        d = self.points_W - self.origin_W[None, :]
        return np.sqrt(np.einsum("ij,ij->i", d, d))
