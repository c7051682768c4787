"""The obstacle-avoidance guidance: the four modules of Fig. 2 run once per guidance cycle.

``Guidance`` (law "paper"): reference point -> 2D range map -> 2D path selection (Fig. 3) ->
safe speed (Sec. II.B) -> altitude profile (Fig. 4) -> ``PathCommand`` for the autopilot.
``ContourOnlyGuidance`` (law "contour-only"): the baseline with no lateral avoidance: always the
straight path to the reference point on the route, climbing over whatever is on it.

Inputs per cycle are plain values: ``p_W`` (3,) NED, ``v_W`` (3,) NED, heading ``psi_rad``, and
the inertial database (``noeflight.sensing.database.InertialDatabase`` or anything with its
``heights``/``origin_ne``/``cell_m``). Route, nominal speed, clearance, body and parameters are
fixed at construction; ``reset()`` forgets the memory (previous selection, route progress,
last altitude command, last mode).

Events: a change of mode emits one event of that mode's kind; entering hover-turn also emits
``pilot_alert`` (Sec. II: the automatic system alerts the pilot "of potential blockage"; the
flight carries on automatically). With a pilot (the scenario's ``[pilot]`` table,
``PilotGate``), the switch to contour flight waits for the pilot's answer: ``pilot_response``
(approve or decline) or ``pilot_timeout`` (no answer).
"""

from __future__ import annotations

import dataclasses
import math

from noeflight.control.command import PathCommand
from noeflight.control.params import AutopilotParams
from noeflight.guidance.base import GuidanceOutput, _GuidanceBase
from noeflight.guidance.modes import TURN_MODES, Mode
from noeflight.guidance.params import GuidanceParams, PilotParams
from noeflight.guidance.path_selection import (
    PathSelector,
    Selection,
    corridor_free_length,
    corridor_is_clear,
    select_path,
)
from noeflight.guidance.plugins import LawError, plugin_law
from noeflight.guidance.range_map import compute_range_map
from noeflight.guidance.safe_speed import safe_speed
from noeflight.guidance.vfh import VfhGuidance
from noeflight.protocols import GuidanceLaw, LawSetup
from noeflight.vehicle.geometry import BodyShape

# The guidance's event kinds: one per mode (a change of mode) and the pilot's.
EVENT_KINDS = (*Mode, "pilot_alert", "pilot_response", "pilot_timeout")
# The reference point is the route's end (point_at clamps to it exactly) within this.
_GOAL_TOL_M = 1e-6


class PilotGate:
    """The pilot of the paper's Sec. II.A (``PilotParams``), headless and scripted.

    "For the case where a pilot is available, it would be preferable ... to have the automatic
    system alert the pilot during the hover-turn of potential blockage and wait for the pilot's
    response before assuming contour flight." The alert is the hover-turn's ``pilot_alert``
    (or, when Fig. 3 switches to contour flight without a hover-turn, the hover the gate then
    commands). The clock is the guidance's own (one cycle per update), so the answer comes at
    the same cycle in every run. Until the answer, the switch to contour flight is replaced by
    a hover pointing at the reference point. "approve": contour flight. "decline": the hover is
    kept and the search repeated with the sector widened (a lateral path found is taken).
    "none": after ``timeout_s`` the pilot is taken to be incapacitated ("a lack of response
    ... construed as the pilot being incapacitated, in which case fully automatic flight
    becomes necessary"): contour flight. The blockage, and with it the answer, ends when the
    direct path is clear again."""

    def __init__(self, params: PilotParams, dt_s: float) -> None:
        self.params = params
        self.dt_s = float(dt_s)
        self.reset()

    def reset(self) -> None:
        self._t = 0.0
        self.alert_t: float | None = None
        self.answer: str | None = None  # "approve" | "decline" | "timeout"

    def _poll(self) -> tuple[tuple[str, str], ...]:
        if self.alert_t is None or self.answer is not None:
            return ()
        waited = self._t - self.alert_t + 1e-9
        P = self.params
        if P.response in ("approve", "decline") and waited >= P.delay_s:
            self.answer = P.response
            return (("pilot_response", f"{P.response} after {P.delay_s:g} s"),)
        if P.response == "none" and waited >= P.timeout_s:
            self.answer = "timeout"
            return (("pilot_timeout", f"no response in {P.timeout_s:g} s: contour flight"),)
        return ()

    def gate(
        self, sel: Selection, p_ne: tuple[float, float], search
    ) -> tuple[Selection, tuple[tuple[str, str], ...]]:
        """This cycle's selection after the pilot, and the pilot's events. ``p_ne``: where
        the helicopter is (a gated switch hovers there); ``search()``: the declined search
        with the widened sector (a ``Selection``)."""
        self._t += self.dt_s
        if sel.mode == Mode.DIRECT:
            self.alert_t, self.answer = None, None
            return sel, ()
        if sel.mode == Mode.HOVER_TURN and self.alert_t is None:
            self.alert_t = self._t
        if sel.mode == Mode.CONTOUR and self.alert_t is None:
            self.alert_t = self._t  # no hover-turn came first: this hover is the alert
        events = self._poll()
        if sel.mode != Mode.CONTOUR or self.answer in ("approve", "timeout"):
            return sel, events
        if self.answer == "decline":
            wide = search()
            if wide.mode in TURN_MODES:
                return wide, events
        return Selection(Mode.HOVER_TURN, (float(p_ne[0]), float(p_ne[1])), sel.bearing_rad), events


class Guidance(_GuidanceBase):
    """Law "paper": Sec. II.A's four modules and the safe speed of Sec. II.B."""

    pilot: PilotParams | None = None  # the scenario's [pilot] (make_guidance); None: no pilot

    def reset(self) -> None:
        super().reset()
        if not hasattr(self, "_selector"):
            self._selector = PathSelector(self.params, self.half_width_m)
        self._selector.reset()
        self._pilot = None if self.pilot is None else PilotGate(self.pilot, self.dt_s)
        # the declined search's parameters: the sector widened to the pilot's
        self._declined = (
            None
            if self.pilot is None
            else dataclasses.replace(
                self.params,
                max_deviation_deg=self.pilot.decline_deviation_deg,
                search_envelope_deg=180.0,
            )
        )

    def update(self, p_W, v_W, psi_rad: float, database) -> GuidanceOutput:
        P = self.params
        # 1. Reference point prediction (in the situation every law starts from)
        p_ne, h_cg, chi, speed_h, ref = self._situation(p_W, v_W, psi_rad)
        # 2. 2D range map
        rmap = compute_range_map(database, p_ne, psi_rad, P)
        # 3. 2D path selection (Fig. 3)
        goal = self.route[-1]
        at_goal = math.hypot(ref.point_ne[0] - goal[0], ref.point_ne[1] - goal[1]) < _GOAL_TOL_M
        sel = self._selector.update(rmap, p_ne, ref.point_ne, psi_rad, chi, ref_is_goal=at_goal)
        pilot_events: tuple[tuple[str, str], ...] = ()
        if self._pilot is not None:

            def search() -> Selection:  # called only once the pilot has declined
                return select_path(rmap, p_ne, ref.point_ne, psi_rad, chi, None,
                                   self.half_width_m, self._declined,
                                   hover_turn_allowed=False)  # fmt: skip

            alerted = self._pilot.alert_t is not None  # this blockage's alert already given
            sel, pilot_events = self._pilot.gate(sel, p_ne, search)
        w = self.half_width_m + P.safety_margin_m
        # Safe speed (Sec. II.B): the room ahead along the path, beyond its end.
        if sel.mode == Mode.HOVER_TURN:
            limit = 0.0
        elif sel.mode == Mode.CONTOUR:
            limit = self.speed_mps  # climbing over: the climb-limited speed governs
        else:
            room = corridor_free_length(rmap, sel.bearing_rad, w)
            limit = safe_speed(
                room, self.speed_mps, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m
            )
        # 4. Altitude profile (Fig. 4) along the selected path (hover-turn: along the ground
        # track, where the helicopter still goes while it stops).
        bearing = chi if sel.mode == Mode.HOVER_TURN else sel.bearing_rad
        v_d, alt = self._profile(database, p_ne, h_cg, bearing, limit, speed_h)
        if sel.mode == Mode.HOVER_TURN:
            v_d = 0.0
            cmd = PathCommand(p_ne, 0.0, 0.0, alt.r_zd_m, heading_rad=sel.bearing_rad)
        else:
            cmd = PathCommand(sel.end_ne, v_d, alt.gamma_rad, alt.r_zd_m)
        ref_bearing = math.atan2(ref.point_ne[1] - p_ne[1], ref.point_ne[0] - p_ne[0])
        detail = (
            f"ref bearing {math.degrees(ref_bearing):.1f} deg, path bearing "
            f"{math.degrees(sel.bearing_rad):.1f} deg, "
            f"end ({sel.end_ne[0]:.1f}, {sel.end_ne[1]:.1f})"
        )
        events = self._mode_events(sel.mode, detail)
        if self._pilot is not None:
            # the pilot hears of a blockage once (a hover-turn left and re-entered, or the
            # gate's hover, is the same blockage), and answers before the mode it allows
            if alerted:
                events = tuple(e for e in events if e[0] != "pilot_alert")
            events = pilot_events + events
        return GuidanceOutput(
            command=cmd,
            mode=sel.mode,
            reference_ne=ref.point_ne,
            path_end_ne=sel.end_ne,
            safe_speed_mps=v_d,
            h_cmd_m=alt.h_cg_cmd_m,
            events=events,
            range_map=rmap,
            selection=sel,
            reference=ref,
        )


class ContourOnlyGuidance(_GuidanceBase):
    """Law "contour-only": straight to the reference point on the route, no lateral avoidance;
    the altitude profile climbs over everything. ``Mode.DIRECT`` while the straight corridor is
    clear, ``Mode.CONTOUR`` while an obstacle is on it (it is being climbed over)."""

    def update(self, p_W, v_W, psi_rad: float, database) -> GuidanceOutput:
        P = self.params
        p_ne, h_cg, chi, speed_h, ref = self._situation(p_W, v_W, psi_rad)
        dist, bearing = self._range_and_bearing(p_ne, ref.point_ne)
        bearing = psi_rad if bearing is None else bearing
        rmap = compute_range_map(database, p_ne, psi_rad, P)
        clear = corridor_is_clear(rmap, bearing, dist, self.half_width_m + P.safety_margin_m)
        mode = Mode.DIRECT if clear else Mode.CONTOUR
        v_d, alt = self._profile(database, p_ne, h_cg, bearing, self.speed_mps, speed_h)
        cmd = PathCommand(ref.point_ne, v_d, alt.gamma_rad, alt.r_zd_m)
        sel = Selection(mode, ref.point_ne, bearing)
        detail = f"ref bearing {math.degrees(bearing):.1f} deg"
        return GuidanceOutput(
            command=cmd,
            mode=mode,
            reference_ne=ref.point_ne,
            path_end_ne=ref.point_ne,
            safe_speed_mps=v_d,
            h_cmd_m=alt.h_cg_cmd_m,
            events=self._mode_events(mode, detail),
            range_map=rmap,
            selection=sel,
            reference=ref,
        )


def make_guidance(
    params: GuidanceParams,
    body: BodyShape,
    route,
    speed_mps: float,
    clearance_m: float,
    pilot: PilotParams | None = None,
    *,
    autopilot: AutopilotParams,
) -> GuidanceLaw:
    """The guidance for ``params.law``: "paper" -> ``Guidance``, "contour-only" ->
    ``ContourOnlyGuidance``, "vfh" -> ``noeflight.guidance.vfh.VfhGuidance`` (the baseline);
    an import path "package.module:ClassName" -> ``ClassName(LawSetup(...))`` with
    ``params.params`` (the law's own parameters; its ``Params()`` defaults when None).
    ``autopilot``: the scenario's autopilot parameters (required: VFH+'s turning circles and a
    user's law read its envelope, and a silent default would hide the scenario's). The
    one place a law is built; every law's output then goes through the same safety layer
    (``guidance.safety``, applied by the closed loop)."""
    if params.law == "paper":
        g = Guidance(params, body, route, speed_mps, clearance_m)
        if pilot is not None:  # the pilot answers the paper law's alerts (PilotGate)
            g.pilot = pilot
            g.reset()
        return g
    if params.law == "contour-only":
        return ContourOnlyGuidance(params, body, route, speed_mps, clearance_m)
    if params.law == "vfh":
        # the VFH+ baseline (docs/campaigns.md), with the scenario's autopilot: the
        # envelope's bank limit sets VFH+'s turn radius
        return VfhGuidance(params, body, route, speed_mps, clearance_m, autopilot=autopilot)
    cls = plugin_law(params.law)
    own = params.params
    if own is None and getattr(cls, "Params", None) is not None:
        own = cls.Params()
    setup = LawSetup(
        params=own,
        guidance=params,
        body=body,
        route=tuple((float(n), float(e)) for n, e in route),
        speed_mps=float(speed_mps),
        clearance_m=float(clearance_m),
        autopilot=autopilot,
        pilot=pilot,
    )
    law = cls(setup)
    if not isinstance(law, GuidanceLaw):
        raise LawError(f"{params.law!r} built an object without reset() and update()")
    return law
