"""A stand-in for the range sensor that hands the database the true surface (no ray casting).

For fast training (the gym environment's ``SensorMode.TRUE_MAP``): every database cell not
yet seen gets the true surface (``World.surface_height``: terrain and every object's top)
sampled on a lattice of ``samples`` x ``samples`` points per cell, fused as returns (the
database keeps each cell's highest). The first frame fills the whole window; after a scroll
only the new strip is unseen, so a frame costs nothing until the window moves again.

What it is not: a sensor. Objects thinner than the lattice's spacing (cell / samples: 1 m by
default; wires, thin poles) can fall between the samples and stay unmapped; the closed loop
still judges collisions against the exact world. The frame's ``ranges`` is an empty image.
"""

from __future__ import annotations

import numpy as np

from noeflight.sensing.rangefinder import RangeFrame


class TrueMapSensor:
    """``scan`` / ``scan_start`` as ``RangeSensor`` (the closed loop's use of a sensor)."""

    def __init__(self, world, database, samples: int = 2) -> None:
        if samples < 1:
            raise ValueError("samples must be >= 1")
        self.world = world
        self.database = database
        self.samples = int(samples)
        c = database.cell_m
        self._offsets = (np.arange(samples) + 0.5) / samples * c - 0.5 * c  # about the centre
        self._empty = np.zeros((0, 0), dtype=np.float32)

    def scan(self, p_W: np.ndarray, R_WB: np.ndarray) -> RangeFrame:
        db = self.database
        unseen = ~db.seen
        if unseen.any():
            i, j = np.nonzero(unseen)
            n_c, e_c = db.cell_centers()
            dn, de = np.meshgrid(self._offsets, self._offsets, indexing="ij")
            n = (n_c[i][:, None] + dn.ravel()[None, :]).ravel()
            e = (e_c[j][:, None] + de.ravel()[None, :]).ravel()
            h = self.world.surface_height(n, e)
            points = np.column_stack([n, e, -h])
        else:
            points = np.zeros((0, 3))
        origin = np.asarray(p_W, dtype=float).copy()
        return RangeFrame(
            ranges=self._empty,
            valid=np.zeros((0, 0), dtype=bool),
            points_W=points,
            origin_W=origin,
            R_WB=np.asarray(R_WB, dtype=float),
        )

    def scan_start(self, p_W: np.ndarray, R_WB: np.ndarray) -> _Ready:
        return _Ready(self.scan(p_W, R_WB))

    def settle(self) -> None:
        """Nothing is ever cast in the background."""


class _Ready:
    def __init__(self, frame: RangeFrame) -> None:
        self._frame = frame

    def finish(self) -> RangeFrame:
        return self._frame
