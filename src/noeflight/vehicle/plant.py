"""The plant interface: what the closed loop, the autopilot's set-up and the linearisation
need from a helicopter, and the choice of one by the scenario's ``vehicle.model``.

``Plant`` is a small Protocol (structural: nothing inherits from it), defined with the loop's
other seams in ``noeflight.protocols``. Two implementations:

- ``"generic"``: ``noeflight.vehicle.model.Helicopter``, the project's own 6-DOF model
  (Sec. III.A), whose parameters are the AH-1S data sheet values;
- ``"jsbsim"``: ``noeflight.vehicle.jsbsim_plant.JSBSimPlant``, JSBSim's ``ah1s`` (blade-element
  rotor, engine and governor) behind an adapter; optional (``pip install noeflight[jsbsim]``).

Every plant exchanges the project's named state (``vehicle/state.py``) and the project's stick
``[long, lat, coll, ped]``; ``params`` is the ``HelicopterParams`` the autopilot's inverse
models are built on: the data sheet for the generic model, the model identified from JSBSim
itself for the JSBSim plant (``vehicle/identify.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from noeflight.protocols import Plant
from noeflight.vehicle.params import HelicopterParams, generic_helicopter

PLANT_MODELS = ("generic", "jsbsim")

GroundHeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class PlantStart:
    """A plant ready to fly: the plant in its start state, that state, and the model the
    autopilot is built on."""

    plant: Plant
    x0: np.ndarray
    model: HelicopterParams


def start_plant(
    vehicle,
    speed_mps: float,
    heading_rad: float,
    p_W,
    ground_height: GroundHeightFn,
) -> PlantStart:
    """The scenario's plant (``vehicle``: the scenario's ``[vehicle]`` table) trimmed in
    steady level flight at ``speed_mps`` along ``heading_rad`` at ``p_W`` (hover: speed 0).
    ``ground_height(n, e)``: the true world's ground height (m, up), written into plants that
    have their own ground (JSBSim)."""
    if vehicle.model == "generic":
        from noeflight.vehicle.model import Helicopter
        from noeflight.vehicle.trim import trim

        vparams = generic_helicopter()
        tr = trim(vparams, speed_mps, heading_rad=heading_rad, p_W=p_W)
        helicopter = Helicopter(vparams)
        helicopter.reset(tr.x)
        return PlantStart(plant=helicopter, x0=tr.x.copy(), model=vparams)
    if vehicle.model == "jsbsim":
        from noeflight.vehicle import identify
        from noeflight.vehicle.jsbsim_plant import JSBSimOptions

        options = JSBSimOptions(scas=vehicle.jsbsim_scas)
        plant = identify.jsbsim_plant(options, ground_height=ground_height)
        x0 = identify.start(plant, speed_mps, heading_rad, p_W)
        return PlantStart(plant=plant, x0=x0, model=plant.params)
    raise ValueError(f"unknown vehicle.model {vehicle.model!r} (one of {PLANT_MODELS})")


__all__ = ["PLANT_MODELS", "Plant", "PlantStart", "start_plant"]
