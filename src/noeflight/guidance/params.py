"""Obstacle-avoidance guidance parameters (Sec. II.A). The one place where their defaults live.

The scenario file's ``[guidance]`` table is validated against these fields (same names).
docs/guidance.md gives the reasoning behind each default.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

# The guidance laws built in, by name. "paper" and "contour-only" are built in
# noeflight.guidance.guidance; "vfh" is the baseline of noeflight.guidance.vfh.
KNOWN_LAWS = ("paper", "contour-only", "vfh")
# A user's own law is named by its import path instead: "package.module:ClassName", a class
# that satisfies noeflight.protocols.GuidanceLaw (guidance.make_guidance builds it).
LAW_PATH_RE = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*$", re.ASCII)


def is_law_path(law: str) -> bool:
    """``law`` has the form of an import path ``"package.module:ClassName"``."""
    return LAW_PATH_RE.match(law) is not None


def stopping_distance(v_mps: float, decel_mps2: float, reaction_s: float) -> float:
    """The safe speed's stopping model (Sec. II.B; guidance/safe_speed.py), the one the
    ``stop_*`` fields parameterise: d_stop(v) = v t_r + v^2 / (2 a_dec). Here, with its
    parameters, so that the world's start height (world/build.py, below the guidance) stops
    by the same model as the safety layer."""
    return v_mps * reaction_s + v_mps * v_mps / (2.0 * decel_mps2)


@dataclass(frozen=True)
class GuidanceParams:
    law: str = "paper"  # one of KNOWN_LAWS, or "package.module:ClassName" (a user's law)
    # A user's law's own parameters: an instance of its class's ``Params`` (a frozen
    # dataclass), filled from the scenario's [guidance.params] table and validated against it
    # when the file loads; None for the built-in laws, which take theirs from this table.
    params: Any = None
    rate_hz: float = 10.0  # guidance cycle rate
    # ---- Reference point prediction ----
    # Distance ahead = nominal speed x this ("a few seconds"): 46 m at 15 kt (retuned from 4 s).
    # Fig. 3 searches for turning points only once the direct path to the reference point is
    # blocked, so this sets how early a deviation begins (Sec. IV, Fig. 8: "initiated when the
    # helicopter is still at the bottom of the figure before it gets close to the obstacles").
    # It also sets how hard the reference bearing swings back to the route as the helicopter
    # goes off it round a group (atan(cross-track / this)). Closed loop, 4 s -> 6 s: fig6
    # 15 -> 3 hover-turns, the U dead end gone around without a hover-turn.
    reference_lookahead_s: float = 6.0
    far_off_route_m: float = 25.0  # beyond this the reference point leads back to the route
    # Where the look-ahead distance is measured from. "route" (as built): along the route, from
    # the helicopter's closest point on it. "position" (the paper read literally: "computed on
    # the nominal trajectory at a certain distance away from the helicopter"): the route point
    # that far from the helicopter itself (reference_point.point_at_distance).
    reference_from: str = "route"
    # The helicopter's closest route point is searched this far ahead of the last progress:
    # more than it can advance along the route in a cycle or two after a detour (~1 m per
    # cycle at 15 kt), so that a later leg passing close by (a hairpin) is not taken for it.
    progress_window_m: float = 100.0
    # ---- 2D range map ----
    # Full circle (retuned from 200 deg): the database holds data all round ("the sector ...
    # can be wider than the field of view"), and a path that deviates up to max_deviation_deg
    # from a reference bearing that may lie anywhere needs azimuths up to 90 deg either side
    # of the path for its corridor check. The per-cell scan costs the same for any sector.
    range_map_sector_deg: float = 360.0  # full width of the sector about the heading
    range_map_step_deg: float = 1.0  # azimuth discretisation
    range_map_max_m: float = 150.0  # cells are scanned this far (75 cells of 2 m)
    # "Sufficiently large increase of altitude" (range_map.py, docs/guidance.md): a cell is an
    # obstacle when it stands more than obstacle_rise_m above the lowest ground on the
    # obstacle_rise_window_m of its bearing just before it (towards the helicopter).
    # 3.0 m ~ the paper's 10 ft clearance: a rise smaller than the clearance stays below the
    # skids while the helicopter follows the lower ground, so terrain following absorbs it.
    obstacle_rise_m: float = 3.0
    # 3 m over 10 m is a slope of 0.3, below the 0.39 flight-path slope that max_climb_rate_mps
    # gives at 15 kt: ground the altitude profile cannot climb at nominal speed is an obstacle,
    # smooth hills (the "hills" terrain: slopes ~0.2) are not.
    obstacle_rise_window_m: float = 10.0
    # "Terrain is not an obstacle": a cell is an obstacle only when it also stands more
    # than obstacle_rise_m above the prior terrain (range_map.py). False: the window test alone.
    obstacle_above_prior: bool = True
    # "Unknown is not free": cells never looked at are blocked in the range map from
    # unknown_blind_m on (range_map.py). 22 m: the sensor 4.5 m ahead of the centre of gravity
    # with a 30 deg half field of view spans the corridor half-width (6.7 + 3 m) from
    # 4.5 + 9.7 / tan(30 deg) = 21.3 m on (the corridor's edge there is 23.4 m from the centre
    # of gravity; 26 m adds the cell's half-diagonal and a little); nearer, the safety layer
    # keeps the body in seen space.
    unknown_is_blocked: bool = True
    unknown_blind_m: float = 26.0
    # When no lateral path is clear through seen space but one is on the obstacles alone, take
    # it (path_selection.py; the safety layer paces the turn); False: Fig. 3 goes on to the
    # hover-turn and contour flight.
    unknown_fallback: bool = True
    # At the route's end the reference point is the goal itself and no longer leads. When only
    # cells never looked at block the direct path to it, take the direct path (the safety layer
    # turns the nose to it first and paces the speed to the room seen): a lateral path there
    # circles the goal with the sensor looking along the circle, never at the goal
    # (path_selection.py). False: Fig. 3's lateral search, as everywhere else on the route.
    goal_unknown_direct: bool = True
    # ---- 2D path selection (Fig. 3) ----
    safety_margin_m: float = 3.0  # added to the helicopter's half-width for a "clear path"
    # Search envelope about the reference-point bearing (retuned from 75 deg): a path within a
    # right angle of it still closes on the reference point, one beyond moves away from it
    # ("wandering too far off the nominal trajectory"). Going round a group wider than the
    # look-ahead needs nearly that much, because the reference bearing swings back towards the
    # route as the helicopter leaves it (fig7's lane: 89 deg measured).
    max_deviation_deg: float = 90.0
    # "constrained to an envelope about the vehicle's centerline": a path more than this from
    # the heading would turn the helicopter back on itself (a right angle: anything ahead).
    search_envelope_deg: float = 90.0
    # Turning paths are built to pass the obstacle this much farther than the clear-path
    # half-width (half-width + safety_margin_m) they are then checked against: a hysteresis, so
    # that the path is still clear next cycle after the autopilot has followed it with a
    # tracking error of up to this much (closed-loop flights: ~1 m in turns at 15 kt).
    turning_point_margin_m: float = 2.0
    turning_point_jump_m: float = 15.0  # range discontinuity that makes a turning point
    # A turning point is where "the vehicle has the potential to go around some obstacle": the
    # range beyond its edge exceeds the edge's by at least this many widths of the turning
    # path's corridor (2 x (half-width + safety_margin_m + turning_point_margin_m), 23.6 m for
    # the generic helicopter), so that there is room behind the edge for the helicopter to turn
    # into; a shallower rise (a pocket between crowns that nearly touch, seen past the nearer
    # one) is part of the face the path passes. The effective jump is the larger of the two,
    # for a rise onto an obstacle (path_selection.turning_jumps). 1 (the default) takes the
    # fig8 family round the whole group in 97 % (57 % with 0: turning_point_jump_m alone); it
    # waited for the continuous climb limit below, without which it moved a flat-forest
    # flight into a collision (docs/guidance.md, docs/battery.md).
    turning_point_room_widths: float = 1.0
    hover_turn_tolerance_deg: float = 5.0  # "pointing directly at the reference point"
    # Hover-turns allowed per blockage (until the direct path is clear again); the next dead end
    # switches to contour flight: "prefer contour flight in difficult spots over tenacious
    # search for open paths as in the maze problem" (path_selection.py).
    max_hover_turns: int = 1
    # Interpretation, named (path_selection.py): once in contour flight, stay in it until the
    # direct path to the reference point is clear again. False: the paper's Fig. 3 read
    # literally, every cycle from the top ("If there is still no clear path when the vehicle is
    # pointing directly at the reference point, it simply commands a path directly to the
    # reference point"): a lateral path found while climbing over is taken.
    contour_latch: bool = True
    # The turning point lies this far past the point where the path is tangent to the
    # half-width-plus-margin circle about the obstacle edge: it keeps the segment (and
    # Eq. (1)'s direction) defined as the helicopter reaches the edge; short (about one rotor
    # diameter and a half) so that the corridor checked is mostly the part that passes the edge.
    turning_point_extend_m: float = 10.0
    # A turning point "coincides with the path selected in the previous cycle" when it is
    # within this of the previous cycle's turning point. It stays put while the helicopter
    # follows the path (abeam of the edge + turning_point_extend_m); the left and right turning
    # points of one obstacle are at least 2 x (half-width + margins) ~ 24 m apart.
    turning_point_match_m: float = 10.0
    # Below this ground speed the ground-track angle is taken as the heading (undefined at hover).
    ground_track_min_speed_mps: float = 0.5
    # ---- Safe speed (Sec. II.B, Sec. IV remark 1): v t_r + v^2 / (2 a_dec) <= room - margin ----
    # a_dec well below A_max tan(phi_max) (7.2 m/s^2) and g tan(phi_max) (5.7 m/s^2, the
    # hover-thrust limit of Eq. (12)): leaves authority for the altitude loop. With t_r = 1 s the
    # model stops in 27.6 m from 15 kt, more than the 11.6 m the first-order velocity loop of
    # Eq. (3) (tau_v = 1.5 s) needs; at low speed it is short of that by at most 0.19 m
    # (at 0.75 m/s), which stop_margin_m covers (docs/guidance.md).
    stop_decel_mps2: float = 1.5
    stop_reaction_s: float = 1.0  # guidance cycle + the attitude response to begin braking
    stop_margin_m: float = 5.0  # along-track room kept free at the stop
    # ---- Safety layer (guidance/safety.py), applied to every law ----
    safety_layer: bool = True
    # The commanded direction must lie within the sensor's half field of view less this, or the
    # nose is turned to it first (30 - 10 = 20 deg for the 60 deg sensor).
    nose_margin_deg: float = 10.0
    # A direction outside the nose cone is flown directly when the room seen along it allows
    # the speed flown (at least this much, so that a hover start may move off at it);
    # otherwise through the cone's edge (safety.py, 2).
    nose_free_speed_mps: float = 3.0
    # Steer within what has been seen (safety.py, 2b): when cells never looked at (or looked
    # over too high) cut the room along the commanded direction below the speed flown, and a
    # direction nearer the nose, at most this many tries of equal steps towards it, has the
    # room, the helicopter goes that way at its speed instead of braking. At a cold start the
    # cells beside the body were never in view: a path a few degrees off the nose closes on
    # them, and the room along it blinked between 0.5 m and 34 m each time the helicopter
    # passed a cell, braking and accelerating at full stick every 0.3 s (fig6's first 2 s:
    # the sticks' flips). 0 (the default): off, the command's direction with its speed cut;
    # 4 measured (docs/guidance.md). Off until flown over the whole battery.
    steer_within_seen_steps: int = 0
    # The known-free room (safety.py, 1): a cell looked over (or flown over) blocks only where
    # what may stand under the ray is more than this above the body's lowest point (the body's
    # own footprint, marked at the skids' height, would otherwise block it as soon as it
    # descends a little); and motion that keeps the body's distance to a cell within this of
    # its present distance (passing alongside) is not "nearing" it.
    # Turns on the spot (safety.py, 5): the next yaw_check_deg of a commanded heading change
    # must sweep the tail over known-free cells only; below yaw_check_speed_mps (the
    # autopilot's wind-frame blend) a turn held for unknown space may creep ahead instead.
    yaw_check_speed_mps: float = 4.0
    yaw_check_deg: float = 10.0
    # When the tail's sweep is unknown, creep ahead along the nose at up to this speed, towards
    # a point this far ahead, to see round the helicopter.
    creep_speed_mps: float = 1.5
    creep_distance_m: float = 10.0
    # Look at what blocks (safety.py, 7): nearly stopped with the way ended by unknown cells,
    # the nose turns to look at them.
    look_at_unknown: bool = True
    # Seen obstacles are kept this much farther than the rotor's reach (and than the tail's in
    # a turn on the spot): the safety layer's own lateral margin, under the law's corridor
    # margin (safety_margin_m), for the autopilot's tracking error and the blades' flapping.
    room_obstacle_margin_m: float = 1.0
    # Flying faster than the room's safe speed by more than this, V_d = 0: brake hard (Eq. (3)
    # then asks for the whole speed back within tau_v) instead of easing towards the limit.
    brake_tolerance_mps: float = 0.5
    # Descend only into seen space (safety.py, 6): a commanded descent is held while the room
    # at the commanded height would not stop the present speed.
    descent_room_check: bool = True
    # ... and when not even an emergency stop (this deceleration after this reaction) would
    # end within the room less stop_margin_m: otherwise V_d eases to the limit (Eq. 3).
    # 3 m/s^2: g tan(17.5 deg), what the NOE attitude limit allows at 10 ft.
    emergency_decel_mps2: float = 3.0
    emergency_reaction_s: float = 0.5
    # ... and climb by at most this meanwhile: enough for the NOE attitude limit to grow from
    # 17.5 deg at 10 ft to ~23 deg (braking ~4 m/s^2), little enough to leave the thrust for it
    # (the envelope serves the vertical first). 1 m: the 15 kt start 20 m before a pole collided.
    brake_climb_m: float = 2.5
    room_height_tolerance_m: float = 0.5
    room_distance_tolerance_m: float = 0.1
    # NOE attitude limit: bank and pitch are limited so that the lowest point of the body
    # (the tail boom when the nose pitches up) keeps this from the ground. 1.5 m: the
    # near-miss threshold (sim/metrics.py); at 10 ft the limit is then 17.5 deg nose up (a
    # 20 deg flare brought the tail boom to 1.16 m).
    attitude_clearance_m: float = 1.5
    # ... measured from what stands (or may stand) under the body's reach when that is above
    # the ground (safety.py, 4): the crowns of a wood under a flare or a dive.
    tilt_over_obstacles: bool = True
    # ... never below this: the stopping model's 1.5 m/s^2 deceleration needs 8.7 deg.
    min_tilt_deg: float = 10.0
    # ---- Altitude profile (Fig. 4) ----
    profile_lookahead_s: float = 5.0  # look-ahead distance = speed x this
    max_climb_rate_mps: float = 3.0  # maximum altitude rate (climb), Fig. 4
    max_descent_rate_mps: float = 3.0  # the same limit on the way down (commanded altitude rate)
    # gamma_d (Eq. (2)) is the slope of the commanded profile over this much flight ahead.
    gamma_window_s: float = 1.0
    # Climb-limited speed: the altitude loop of Eq. (4) (k_v = 2/s) needs about this long
    # to reach a commanded climb rate, and an altitude shortfall up to climb_tolerance_m
    # (a third of the 10 ft clearance) is left to that loop instead of slowing down.
    climb_response_s: float = 1.0
    climb_tolerance_m: float = 1.0
    # After the climb-limited speed has cut the speed, it rises again by at most this much
    # per second (a cut is at once). The limit is 0 while the body is more than
    # climb_tolerance_m short over what lies under the disc and the nominal speed once it is
    # not: in contour flight over crowns it toggled between the two every 0.5-1 s, each toggle
    # swinging the pitch from braking to accelerating, and the nose-down swings sank the
    # helicopter onto the next crown (docs/battery.md, the forests' near misses). 0 (the
    # default): no limit; 1 m/s^2 cut the dense forests' near misses but slowed the steep
    # hills into timeouts.
    climb_speed_recovery_mps2: float = 0.0
    # The climb-limited speed continuous in the shortfall (safe_speed.climb_limited_speed):
    # a point counts with its excess over climb_tolerance_m, and one nearer than the response
    # distance as lying at it, so the limit falls smoothly from the nominal speed instead of
    # jumping to 0 at the tolerance (the toggle above). True (the default): over the flat
    # forests (with the room rule and the climb lead) it took the near-miss flights from 40 to
    # 10 of 400 (docs/battery.md). False: the step limit as above.
    climb_limit_continuous: bool = True
    # Fig. 4b's profile led by the climb response (altitude_profile.altitude_command, lead_s):
    # the climb is commanded climb_response_s of flight earlier, as the climb-limited speed
    # already assumes it starts that much later. True (the default): without it the
    # continuous limit's faster flights met a forest hill's rise short of their height once
    # (docs/battery.md). False: the paper's envelope as drawn.
    profile_climb_lead: bool = True
    # Descent-limited speed (safe_speed.descent_limited_speed): ground more than this
    # below the body's required altitude slows the helicopter so that it can follow it down
    # at max_descent_rate_mps; never below descent_min_speed_mps (being high is not unsafe).
    # Clear first what stands within body radius + stop margin ahead (altitude_profile.py,
    # near_clear_m: without it a hover in front of a wood never climbs).
    # Only below this speed (m/s): faster, Fig. 4b's look-ahead climbs in time by itself, and
    # clearing the whole footprint ahead at once would climb over every crown brushed in passing.
    clear_ahead_first: bool = True
    clear_ahead_speed_mps: float = 1.5
    descent_tolerance_m: float = 3.0
    descent_min_speed_mps: float = 2.0


# The pilot's answers to an alert (PilotParams.response).
PILOT_RESPONSES = ("none", "approve", "decline")


@dataclass(frozen=True)
class PilotParams:
    """The pilot the paper mentions (Sec. II.A; the scenario's ``[pilot]`` table; guidance.py,
    ``PilotGate``): "it would be preferable ... to have the automatic system alert the pilot
    during the hover-turn of potential blockage and wait for the pilot's response before
    assuming contour flight", and "a lack of response from the pilot may have to be construed
    as the pilot being incapacitated, in which case fully automatic flight becomes necessary".
    Without a ``[pilot]`` table there is no pilot: Fig. 3 switches to contour flight at once."""

    # "approve": contour flight delay_s after the alert; "decline": the helicopter keeps the
    # hover and searches again with the sector widened to decline_deviation_deg (a path found
    # is taken; none: it waits in the hover); "none": no answer, contour flight timeout_s after
    # the alert (the pilot incapacitated).
    response: str = "none"
    delay_s: float = 5.0
    timeout_s: float = 20.0
    decline_deviation_deg: float = 180.0
