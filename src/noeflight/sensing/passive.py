"""Passive ranging by motion stereo from an imaging sensor (Fig. 1's "passive imaging
sensors"; Sec. III.B's "range information ... available only sparsely"). docs/sensing.md,
"Passive ranging", states the model and its sources.

Model, per frame
----------------
1. The imager's geometry is the range sensor's (``rangefinder.RangeSensor``: a pinhole of
   ``pixels`` x ``pixels`` over ``fov_deg``, at its mount, tilted ``look_down_deg``); its rays
   give the true range at every pixel.
2. **Features.** A pixel carries a tracked feature with probability ``feature_density`` on a
   textured surface (trees, houses, poles), ``feature_density * max(0, 1 - r /
   ground_feature_range_m)`` on terrain (ground texture fades at grazing range: flat ground
   far away is featureless) and ``feature_density * wire_feature_frac`` on a wire. One uniform
   draw per pixel per frame from the sensor's own generator (so the subset is seeded).
3. **Triangulation error.** Two views ``b = |v| baseline_s`` apart see a point at range r and
   angle theta from the direction of travel (the focus of expansion) with a parallax of
   ``b sin(theta) / r``; a disparity error ``sigma_a`` (``disparity_sigma_px`` pixels) gives,
   to first order, ``sigma_r = r^2 sigma_a / (b sin theta)``: growing with the square of the
   range and without bound at the focus of expansion. ``noise_m`` adds in quadrature.
4. **What the tracker keeps.** No baseline (``b < min_baseline_m``: a hover, a turn on the
   spot): no range at all. An estimate with ``sigma_r > max_rel_sigma * r`` is dropped.
5. **Measured range** ``r + sigma_r N(0, 1)`` (clipped at 0), one normal draw per kept
   feature, in pixel order. Each return carries its ``sigma_r`` for the fusion.

The surface class of a pixel (terrain, wire, other) is read from the true world, as the mock
sensor of the paper reads its depth buffer: terrain within ``TERRAIN_CLASS_TOL_M`` of the true
ground height, wire within ``WIRE_CLASS_TOL_M`` of a wire's axis beyond its radius.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from noeflight.sensing.frame import SensorFrame
from noeflight.sensing.params import PassiveSensorParams, SensorParams
from noeflight.sensing.rangefinder import RangeSensor

# Surface classes of a return (classify_surface)
OTHER, TERRAIN, WIRE = 0, 1, 2
TERRAIN_CLASS_TOL_M = 0.25  # a return this close to the true ground height is on the ground
WIRE_CLASS_TOL_M = 0.05  # ... this close to a wire's surface, on the wire (ray-cast round-off)

SurfaceClassifier = Callable[[np.ndarray], np.ndarray]


def world_classifier(world) -> SurfaceClassifier:
    """The surface class (OTHER, TERRAIN, WIRE) of W points on ``world``'s surfaces: terrain by
    ``world.ground_height``, wires by the distance to each wire's axis (``world.objects``)."""
    wires = []
    for o in getattr(world, "objects", ()):
        if type(o.spec).__name__ == "Wire":
            row = o.prims[0]
            a, b = np.asarray(row[1:4], dtype=float), np.asarray(row[4:7], dtype=float)
            wires.append((a, b, float(row[7])))
    ground = getattr(world, "ground_height", None)

    def classify(points_W: np.ndarray) -> np.ndarray:
        cls = np.full(len(points_W), OTHER, dtype=np.int8)
        if len(points_W) == 0:
            return cls
        if ground is not None:
            g = np.asarray(ground(points_W[:, 0], points_W[:, 1]), dtype=float)
            cls[np.abs(-points_W[:, 2] - g) <= TERRAIN_CLASS_TOL_M] = TERRAIN
        for a, b, radius in wires:
            ab = b - a
            t = np.clip((points_W - a) @ ab / float(ab @ ab), 0.0, 1.0)
            d = np.linalg.norm(points_W - (a + t[:, None] * ab), axis=1)
            cls[d <= radius + WIRE_CLASS_TOL_M] = WIRE
        return cls

    return classify


def range_sigma_m(
    r_m: np.ndarray, sin_theta: np.ndarray, baseline_m: float, sigma_a_rad: float, noise_m: float
) -> np.ndarray:
    """Motion-stereo range error, 1 sigma (module docstring, step 3):
    ``sqrt(noise_m^2 + (r^2 sigma_a / (b sin theta))^2)``; ``inf`` where ``b sin theta`` is 0."""
    r = np.asarray(r_m, dtype=float)
    den = baseline_m * np.asarray(sin_theta, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        stereo = np.where(den > 0.0, r * r * sigma_a_rad / den, np.inf)
    return np.sqrt(noise_m * noise_m + stereo * stereo)


class PassiveRanger:
    """The passive sensor of a suite. ``scan(p_W, R_WB, v_W)`` gives one ``SensorFrame``."""

    def __init__(
        self,
        params: PassiveSensorParams,
        world,
        rng: np.random.Generator,
        classifier: SurfaceClassifier | None = None,
    ) -> None:
        self.params = params
        self.rng = rng
        geometry = {f.name: getattr(params, f.name) for f in dataclasses.fields(SensorParams)}
        geometry["noise_m"] = 0.0  # the true ranges; the stereo error is added here
        # the imager's rays; its own generator is never drawn from (no noise)
        self.camera = RangeSensor(SensorParams(**geometry), world, np.random.default_rng(0))
        self.classify = classifier if classifier is not None else world_classifier(world)
        # disparity error in radians: disparity_sigma_px pixels of the image's mean pitch
        self.sigma_a_rad = params.disparity_sigma_px * math.radians(params.fov_deg) / params.pixels

    def scan(self, p_W, R_WB, v_W, t_s: float = 0.0) -> SensorFrame:
        P = self.params
        true = self.camera.scan(p_W, R_WB)
        n = P.pixels * P.pixels
        u = self.rng.random(n)  # the feature draw of every pixel (a fixed count per frame)
        v = np.asarray(v_W, dtype=float)
        speed = float(np.linalg.norm(v))
        baseline = speed * P.baseline_s
        image = np.full(n, np.inf, dtype=np.float32)
        valid = true.valid.ravel()
        idx = np.flatnonzero(valid)  # the returns' pixels, in the order of true.points_W
        cand = u[idx] < P.feature_density
        if baseline < P.min_baseline_m or not cand.any():
            return self._frame(true, image, np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), t_s)
        pix = idx[cand]
        pts = true.points_W[cand]
        r = true.ranges.ravel()[pix].astype(float)
        cls = self.classify(pts)
        frac = np.ones(len(pix))
        on_ground = cls == TERRAIN
        frac[on_ground] = np.clip(1.0 - r[on_ground] / P.ground_feature_range_m, 0.0, 1.0)
        frac[cls == WIRE] = P.wire_feature_frac
        dirs = self.camera._dirs_W[pix].astype(float)
        cos_t = np.clip(dirs @ (v / speed), -1.0, 1.0)
        sin_t = np.sqrt(1.0 - cos_t * cos_t)
        sigma = range_sigma_m(r, sin_t, baseline, self.sigma_a_rad, P.noise_m)
        keep = (u[pix] < P.feature_density * frac) & (sigma <= P.max_rel_sigma * r)
        pix, r, sigma, dirs = pix[keep], r[keep], sigma[keep], dirs[keep]
        r_meas = np.maximum(r + sigma * self.rng.standard_normal(len(r)), 0.0)
        image[pix] = r_meas
        points = true.origin_W[None, :] + r_meas[:, None] * dirs
        return self._frame(true, image, points, sigma, dirs, t_s)

    def _frame(self, true, image, points, sigma, dirs, t_s) -> SensorFrame:
        P = self.params.pixels
        bore = np.asarray(true.R_WB, dtype=float) @ self.camera.R_BS[:, 0]
        return SensorFrame(
            name=self.params.name,
            kind="passive",
            t_s=float(t_s),
            origin_W=np.asarray(true.origin_W, dtype=float),
            points_W=points,
            sigma_m=sigma,
            dirs_W=dirs,
            image=image.reshape(P, P),
            boresight_W=bore,
        )
