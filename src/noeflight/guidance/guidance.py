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
import importlib
import math
from dataclasses import dataclass

import numpy as np

from noeflight.control.command import PathCommand
from noeflight.control.params import AutopilotParams
from noeflight.guidance.altitude_profile import (
    AltitudeCommand,
    altitude_command,
    terrain_along_path,
)
from noeflight.guidance.modes import TURN_MODES, Mode
from noeflight.guidance.params import KNOWN_LAWS, GuidanceParams, PilotParams, is_law_path
from noeflight.guidance.path_selection import (
    PathSelector,
    Selection,
    corridor_free_length,
    corridor_is_clear,
    select_path,
)
from noeflight.guidance.range_map import RangeMap, compute_range_map
from noeflight.guidance.reference_point import PreparedRoute, ReferencePoint, reference_point
from noeflight.guidance.safe_speed import climb_limited_speed, descent_limited_speed, safe_speed
from noeflight.protocols import GuidanceLaw, LawSetup
from noeflight.vehicle.geometry import BodyShape

# The guidance's event kinds: one per mode (a change of mode) and the pilot's.
EVENT_KINDS = (*Mode, "pilot_alert", "pilot_response", "pilot_timeout")


@dataclass(frozen=True)
class GuidanceOutput:
    command: PathCommand
    mode: Mode
    reference_ne: tuple[float, float]
    path_end_ne: tuple[float, float]
    safe_speed_mps: float  # the speed limit in force (V_d = min(nominal, this))
    h_cmd_m: float  # commanded centre-of-gravity altitude, up (= -command.r_zd_m)
    events: tuple[tuple[str, str], ...]  # (kind, detail) of this cycle
    range_map: RangeMap | None = None  # for logs and plots
    selection: Selection | None = None
    reference: ReferencePoint | None = None


class _PriorView:
    """The database's prior as a height grid (for footprint_heights)."""

    def __init__(self, database) -> None:
        self.heights = database.prior
        self.origin_ne = database.origin_ne
        self.cell_m = database.cell_m


def _prior_along(database, p_ne, bearing: float, s: np.ndarray, radius: float) -> np.ndarray:
    """The prior terrain under the footprint along the path (as ``terrain_along_path``); the
    database's heights where it has no prior (a synthetic database)."""
    if getattr(database, "prior", None) is None:
        return terrain_along_path(database, p_ne, bearing, float(s[-1]), radius)[1]
    return terrain_along_path(_PriorView(database), p_ne, bearing, float(s[-1]), radius)[1]


class _GuidanceBase:
    def __init__(
        self,
        params: GuidanceParams,
        body: BodyShape,
        route,
        speed_mps: float,
        clearance_m: float,
    ) -> None:
        if len(route) < 1:
            raise ValueError("the route needs at least one waypoint")
        self.params = params
        self.body = body
        self.route = [(float(n), float(e)) for n, e in route]
        self.speed_mps = float(speed_mps)
        self.clearance_m = float(clearance_m)
        self.half_width_m = float(body.half_width_m)
        self.dt_s = 1.0 / params.rate_hz
        self.reset()

    def reset(self) -> None:
        self._progress_m = 0.0
        self._h_low_prev: float | None = None
        self._mode: Mode | None = None

    # ---- shared pieces ----
    def _prepared_route(self) -> PreparedRoute:
        """``self.route``'s arrays, rebuilt only when the route has changed."""
        key = tuple(self.route)
        if getattr(self, "_route_key", None) != key:
            self._route_key = key
            self._route_arrays = PreparedRoute.of(key)
        return self._route_arrays

    def _reference(self, p_ne) -> ReferencePoint:
        ref = reference_point(
            self._prepared_route(),
            p_ne,
            self.speed_mps * self.params.reference_lookahead_s,
            self.params.far_off_route_m,
            s_min=self._progress_m,
            window_m=self.params.progress_window_m,
            from_position=self.params.reference_from == "position",
        )
        self._progress_m = max(self._progress_m, ref.progress_m)
        return ref

    def _situation(self, p_W, v_W, psi_rad: float):
        """What every law starts its cycle from: the horizontal position, the centre of
        gravity's altitude (up), the ground track and horizontal speed, and the reference
        point (module 1 of Fig. 2)."""
        p_ne = (float(p_W[0]), float(p_W[1]))
        chi, speed_h = self._ground_track(v_W, psi_rad)
        return p_ne, -float(p_W[2]), chi, speed_h, self._reference(p_ne)

    @staticmethod
    def _range_and_bearing(p_ne, point_ne) -> tuple[float, float | None]:
        """Distance to a point and its bearing from north (None when it is right here)."""
        d = np.asarray(point_ne) - np.asarray(p_ne)
        dist = float(np.hypot(*d))
        return dist, (math.atan2(d[1], d[0]) if dist > 0.0 else None)

    def _ground_track(self, v_W, psi_rad: float) -> tuple[float, float]:
        vn, ve = float(v_W[0]), float(v_W[1])
        speed_h = math.hypot(vn, ve)
        if speed_h >= self.params.ground_track_min_speed_mps:
            return math.atan2(ve, vn), speed_h
        return psi_rad, speed_h

    def _profile(
        self, database, p_ne, h_cg: float, bearing: float, speed_limit: float, speed_h: float
    ) -> tuple[float, AltitudeCommand]:
        """Climb-limited V_d and the altitude command along ``bearing`` (Fig. 4)."""
        P = self.params
        skid = self.body.skid_below_cg_m
        reach = max(self.speed_mps, speed_h) * P.profile_lookahead_s
        s, h_ter = terrain_along_path(database, p_ne, bearing, reach, self.half_width_m)
        v_climb = climb_limited_speed(
            s,
            h_ter + self.clearance_m,
            h_cg - skid,
            self.speed_mps,
            P.max_climb_rate_mps,
            P.climb_response_s,
            P.climb_tolerance_m,
        )
        # the descent limit follows the bare terrain (the prior under the footprint), not the
        # obstacles the footprint brushes: passing a tree is not a descent
        # ... and measures the fall from the terrain-following altitude here (not from where the
        # helicopter is: high over a wood in contour flight it is not sailing off a crest)
        h_req_prior = _prior_along(database, p_ne, bearing, s, self.half_width_m) + self.clearance_m
        v_descent = descent_limited_speed(
            s,
            h_req_prior,
            min(h_cg - skid, float(h_req_prior[0])),
            self.speed_mps,
            P.max_descent_rate_mps,
            P.climb_response_s,
            P.descent_tolerance_m,
        )
        # (a floor: the descent limit never stops the helicopter, being high is safe)
        v_d = min(speed_limit, v_climb, max(v_descent, P.descent_min_speed_mps))
        alt = altitude_command(
            s,
            h_ter,
            max(v_d, speed_h),  # the speed the helicopter may actually fly at meanwhile
            self.clearance_m,
            skid,
            P.max_climb_rate_mps,
            P.max_descent_rate_mps,
            P.profile_lookahead_s,
            P.gamma_window_s,
            self._h_low_prev,
            self.dt_s,
            near_clear_m=(
                # beyond where the safety layer's room stops the body (reach + its margin +
                # the stop margin) by a cell and a half, so what stops it is cleared
                (self.half_width_m + P.room_obstacle_margin_m + P.stop_margin_m + 3.0)
                if P.clear_ahead_first and speed_h < P.clear_ahead_speed_mps
                else 0.0
            ),
        )
        self._h_low_prev = alt.h_low_cmd_m
        return v_d, alt

    def _mode_events(self, mode: Mode, detail: str) -> tuple[tuple[str, str], ...]:
        events: list[tuple[str, str]] = []
        if mode != self._mode:
            events.append((mode, detail))
            if mode == Mode.HOVER_TURN:
                events.append(("pilot_alert", "no clear path: hover-and-turn " + detail))
        self._mode = mode
        return tuple(events)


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
        sel = self._selector.update(rmap, p_ne, ref.point_ne, psi_rad, chi)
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


class LawError(ValueError):
    """A ``guidance.law`` import path that names no usable law (one line: what is wrong)."""


def plugin_law(law: str) -> type:
    """The class a user's law ``"package.module:ClassName"`` names, checked: the module
    imports, the class is there, it has the methods of ``noeflight.protocols.GuidanceLaw``,
    and its ``Params`` (when it declares one) is a frozen dataclass. Raises ``LawError``."""
    if not is_law_path(law):
        raise LawError(
            f"must be one of {', '.join(map(repr, KNOWN_LAWS))} or an import path "
            f"'package.module:ClassName' (got {law!r})"
        )
    module_name, _, class_name = law.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (module_name + ".").startswith(exc.name + "."):
            raise LawError(
                f"cannot import {module_name!r} ({exc}): is its folder on PYTHONPATH?"
            ) from None
        raise LawError(f"importing {module_name!r} failed: {type(exc).__name__}: {exc}") from None
    except Exception as exc:  # the user's module is broken: say how, in one line
        why = str(exc).splitlines()[0] if str(exc) else ""
        raise LawError(f"importing {module_name!r} failed: {type(exc).__name__}: {why}") from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise LawError(f"module {module_name!r} has no {class_name!r}")
    if not isinstance(cls, type) or not issubclass(cls, GuidanceLaw):
        raise LawError(
            f"{law!r} is not a guidance law: a class with reset() and "
            "update(p_W, v_W, psi_rad, database) (noeflight.protocols.GuidanceLaw)"
        )
    own = getattr(cls, "Params", None)
    frozen = getattr(getattr(own, "__dataclass_params__", None), "frozen", False)
    if own is not None and not (isinstance(own, type) and dataclasses.is_dataclass(own) and frozen):
        raise LawError(f"{law}.Params must be a frozen dataclass (@dataclass(frozen=True))")
    return cls


def law_params_class(law: str) -> type | None:
    """The parameter dataclass of law ``law`` (the class's ``Params``), None for the built-in
    laws (whose parameters are the [guidance] table) and for a class that declares none."""
    if law in KNOWN_LAWS:
        return None
    return getattr(plugin_law(law), "Params", None)


def make_guidance(
    params: GuidanceParams,
    body: BodyShape,
    route,
    speed_mps: float,
    clearance_m: float,
    pilot: PilotParams | None = None,
    autopilot: AutopilotParams | None = None,
) -> GuidanceLaw:
    """The guidance for ``params.law``: "paper" -> ``Guidance``, "contour-only" ->
    ``ContourOnlyGuidance``, "vfh" -> ``noeflight.guidance.vfh.VfhGuidance`` (the baseline);
    an import path "package.module:ClassName" -> ``ClassName(LawSetup(...))`` with
    ``params.params`` (the law's own parameters; its ``Params()`` defaults when None). The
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
        # The VFH+ baseline (docs/campaigns.md). Imported here: vfh.py imports this module.
        from noeflight.guidance.vfh import VfhGuidance

        # the scenario's autopilot: the envelope's bank limit sets VFH+'s turn radius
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
        autopilot=autopilot if autopilot is not None else AutopilotParams(),
        pilot=pilot,
    )
    law = cls(setup)
    if not isinstance(law, GuidanceLaw):
        raise LawError(f"{params.law!r} built an object without reset() and update()")
    return law
