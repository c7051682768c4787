"""The paper's guidance law as a policy over ``NoeEnv`` (the reference to compare against).

Each cycle it runs the paper's ``Guidance`` (reference point, 2D range map, Fig. 3's path
selection, the safe speed, Fig. 4's altitude profile) on the environment's own database and
state (``NoeEnv.view``: it needs the whole database, not only the observation) and turns its
``PathCommand`` into the environment's action: the selected path's bearing relative to the
reference bearing, its V_d, and no height above the profile. Hover-and-turn is V_d = 0 with
the bearing to turn to, as the action's hover-turn is. The environment's law then rebuilds the
command and the same safety layer and autopilot fly it. docs/gym.md gives how closely the
track matches `noe fly` (the one difference: a turning path's segment ends at the reference
point's distance, not at the turning point, which Eq. (1) sees between guidance cycles).
"""

from __future__ import annotations

import math

import numpy as np

from noeflight.guidance.guidance import Guidance
from noeflight.gym.law import GuidanceCommand


class PaperLawPolicy:
    """``policy(obs) -> action`` for one ``NoeEnv`` (rebuilt at each episode's start)."""

    def __init__(self, env) -> None:
        self.env = env.unwrapped
        self._setup = None
        self.guidance: Guidance | None = None

    def _law(self) -> Guidance:
        setup = self.env.setup
        if setup is not self._setup:  # a new episode: the paper's law, built as `noe fly` does
            sc = setup.scenario
            self.guidance = Guidance(
                sc.guidance_params(),
                setup.body,
                sc.route.waypoints,
                sc.flight.speed_mps,
                sc.flight.clearance_m,
            )
            self._setup = setup
        return self.guidance

    def command(self) -> GuidanceCommand:
        """This cycle's command, with the paper's segment end (``NoeEnv.step_command``)."""
        law = self._law()
        v = self.env.view()
        gout = law.update(v["p_W"].copy(), v["v_W"].copy(), v["psi_rad"], v["database"])
        rel = gout.selection.bearing_rad - v["reference_bearing_rad"]
        rel = (rel + math.pi) % (2.0 * math.pi) - math.pi
        if abs(rel) < 1e-12:
            rel = 0.0  # the reference point itself (the same float the law computed)
        return GuidanceCommand(rel, gout.command.speed_mps, 0.0, gout.command.end_ne)

    def __call__(self, obs=None) -> np.ndarray:
        """This cycle's action (the Box action: bearing, speed, height; no segment end)."""
        c = self.command()
        return np.array([c.bearing_rad, c.speed_mps, c.height_m], dtype=np.float64)
