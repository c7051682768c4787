"""JSBSim's AH-1S as a plant (``vehicle.model = "jsbsim"``), behind the ``Plant`` interface.

JSBSim (``pip install noeflight[jsbsim]``; the ``ah1s`` model ships inside the wheel) flies a
blade-element rotor (FGRotor) with its engine and rpm governor. The adapter hides what is
particular to it (facts from docs/reference/helicopter-data.md, "the data sheet",
checked against JSBSim's sources):

- spin-up: the rotor starts at 1 rpm and no initial condition sets it, so the governor
  (``fcs/rpm-governor-active-norm = 1``) spins it up on the skids for ``SPINUP_S``;
- airborne start: the state is then written as an initial condition and ``run_ic()`` applied;
  ``run_ic`` runs the models once with the integration suspended (dt = 0), so the rotor keeps
  its rpm and the state does not move, while the flight-control lag filters (which keep their
  own dt) advance: ``SETTLE_RUN_IC`` of them bring the actuators onto the commanded blade
  angles at a frozen state. The same frozen evaluation gives ``derivatives(x, stick)``;
- sticks: linear maps (``fcs/adj/collective-profile = 0``, ``fcs/adj/center-sensitivity = 1``),
  then ``Rigging`` turns the project's stick into JSBSim's normalised commands through the
  model's own affine rigging (``Systems/rotor_control.xml``, gains read from its ``fcs/adj``
  properties), the collective mixing into the lateral and pedal channels taken out;
- ground: the true world's ground height under the aircraft is written into
  ``position/terrain-elevation-asl-ft`` before every JSBSim step;
- time: JSBSim runs at ``JSBSIM_DT_S`` = 0.005 s, two steps per 100 Hz tick of the loop (the
  data sheet: rotor rpm collapses at low frame rates, JSBSim issue 1322);
- state: ``_read_state`` / ``_write_state`` are the one place where JSBSim's frames and units
  meet the project's named state (state.py).

Frames (named simplification): W is the local north-east-down plane at the origin, placed at
latitude 0, longitude 0 on JSBSim's WGS84 earth; north = latitude x the meridian radius
there, east = longitude x the equatorial radius. Over the few kilometres of a flight the
round earth departs from the plane by under 1 mrad in direction and ``d^2 / 2 R`` in height
(0.3 m at 2 km); JSBSim's earth rotation (Coriolis, 7.3e-5 rad/s) is left in.

The project's state fields that JSBSim has no counterpart for: FGRotor's flapping and inflow
are solved in closed form every frame (``FGRotor::calc_flapping_angles``), so the disc has no
lag of its own; ``a1``, ``b1`` are reported as the disc tilt the cyclic commands in the
identified model's sense (``long_gain * act_long``, ``lat_gain * act_lat``) and ``a_T`` as the
main rotor's thrust per mass (``propulsion/engine/thrust-lbs``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

import numpy as np

from noeflight.frames import euler_to_quat, quat_derivative, quat_to_dcm, quat_to_euler
from noeflight.units import FT_TO_M, LB_TO_KG
from noeflight.vehicle.params import HelicopterParams
from noeflight.vehicle.state import (
    COLL,
    I_A1,
    I_AT,
    I_B1,
    I_PE,
    I_PN,
    LAT,
    LONG,
    N_STATE,
    PED,
    SL_ACT,
    SL_OMEGA,
    SL_P,
    SL_Q,
    SL_V,
    make_state,
)

# JSBSim prints a banner and model report unless told otherwise (its JSBSIM_DEBUG variable).
os.environ.setdefault("JSBSIM_DEBUG", "0")

try:  # the optional extra
    import jsbsim
except ImportError:  # pragma: no cover - exercised only without the extra
    jsbsim = None

MODEL_NAME = "ah1s"
JSBSIM_DT_S = 0.005  # data sheet: set_dt(0.005) and two JSBSim steps per 100 Hz tick work
# Data sheet: with the governor on, on the skids the rotor reaches ~316 rpm in 3 s and ~324
# in 6 s; 8 s is the spin-up that was seen to work before an airborne start.
SPINUP_S = 8.0
SPINUP_COLLECTIVE = 0.3  # collective command on the skids (light on the skids, not flying)
# run_ic() calls per frozen evaluation: each runs the flight controls at least twice (seen:
# about three times), so 150 of them are >= 300 lag-filter frames, 1.5 s: the collective lag
# (c1 = 10/s) settles to better than exp(-15).
SETTLE_RUN_IC = 150
# WGS84 (JSBSim's default earth): radii of curvature at latitude 0.
WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3
MERIDIAN_RADIUS_M = WGS84_A_M * (1.0 - WGS84_E2)  # M at latitude 0
NORMAL_RADIUS_M = WGS84_A_M  # N at latitude 0
SLUG_TO_KG = 14.593902937206364
LBF_TO_N = LB_TO_KG * 9.80665


def available() -> bool:
    """True when the optional ``jsbsim`` package is installed."""
    return jsbsim is not None


def _require():
    if jsbsim is None:
        raise ImportError(
            'vehicle.model = "jsbsim" needs the optional extra: pip install "noeflight[jsbsim]"'
        )
    return jsbsim


@dataclass(frozen=True)
class JSBSimOptions:
    # JSBSim's own AFCS (systems/afcs.xml, after the CH-54 AFCS of NASA TP-1285) as the SCAS:
    # off by default, the autopilot's fast loop then augments the bare airframe (the data
    # sheet: one's own SCAS or JSBSim's, not both). On: its pitch and roll channels (attitude
    # hold about the hover trim and rate damping); its yaw channel is a heading hold that
    # would fight the autopilot's heading command and stays off.
    scas: bool = False
    model_name: str = MODEL_NAME


@dataclass(frozen=True)
class Rigging:
    """The affine stick-to-blade-angle maps of JSBSim's ``rotor_control.xml`` (read from the
    model's ``fcs/adj/*`` properties, rad per normalised command) and the project's stick.

    JSBSim (linear sticks): collective th0 = cg c + cb, clipped to [0, 0.7];
    longitudinal B = lg e + lb; lateral A = ag a + ab + am th0 + amb; tail rotor
    T = pg r + pb + pm th0 + pmb (th0 the collective before its lag filter).
    The project's stick (state.py: +long forward, +lat right, +ped nose right): coll = c;
    long = (B - long_ref) / lg; lat = (A - lat_ref) / ag; ped = (tr_ref - T) / pg, with the
    references at the hover trim (identify.py), so the hover trim is at zero cyclic and pedal
    and the collective mixing no longer couples the channels.
    """

    coll_gain: float
    coll_bias: float
    long_gain: float
    long_bias: float
    lat_gain: float
    lat_bias: float
    lat_mix_gain: float
    lat_mix_bias: float
    ped_gain: float
    ped_bias: float
    ped_mix_gain: float
    ped_mix_bias: float
    long_ref_rad: float = 0.0
    lat_ref_rad: float = 0.0
    tr_ref_rad: float = 0.0

    @classmethod
    def from_fdm(cls, fdm) -> Rigging:
        g = fdm.get_property_value
        return cls(
            coll_gain=g("fcs/adj/collective-gain"),
            coll_bias=g("fcs/adj/collective-bias"),
            long_gain=g("fcs/adj/longitudinal-gain"),
            long_bias=g("fcs/adj/longitudinal-bias"),
            lat_gain=g("fcs/adj/lateral-gain"),
            lat_bias=g("fcs/adj/lateral-bias"),
            lat_mix_gain=g("fcs/adj/lateral-col-mix-infl") * g("fcs/adj/lateral-col-mix-gain"),
            lat_mix_bias=g("fcs/adj/lateral-col-mix-infl") * g("fcs/adj/lateral-col-mix-bias"),
            ped_gain=g("fcs/adj/pedal-gain"),
            ped_bias=g("fcs/adj/pedal-bias"),
            ped_mix_gain=g("fcs/adj/pedal-col-mix-infl") * g("fcs/adj/pedal-col-mix-gain"),
            ped_mix_bias=g("fcs/adj/pedal-col-mix-infl") * g("fcs/adj/pedal-col-mix-bias"),
        )

    def with_references(self, long_rad: float, lat_rad: float, tr_rad: float) -> Rigging:
        return replace(self, long_ref_rad=long_rad, lat_ref_rad=lat_rad, tr_ref_rad=tr_rad)

    # -- project stick <-> blade angles (rad): [th0, B, A, T]
    def blade_angles(self, stick) -> tuple[float, float, float, float]:
        th0 = self.coll_gain * stick[COLL] + self.coll_bias
        B = self.long_ref_rad + self.long_gain * stick[LONG]
        A = self.lat_ref_rad + self.lat_gain * stick[LAT]
        T = self.tr_ref_rad - self.ped_gain * stick[PED]
        return th0, B, A, T

    def stick_of_blade_angles(self, th0, B, A, T) -> np.ndarray:
        s = np.empty(4)
        s[COLL] = (th0 - self.coll_bias) / self.coll_gain
        s[LONG] = (B - self.long_ref_rad) / self.long_gain
        s[LAT] = (A - self.lat_ref_rad) / self.lat_gain
        s[PED] = (self.tr_ref_rad - T) / self.ped_gain
        return s

    # -- project stick -> JSBSim's normalised commands (c, e, a, r), not clipped
    def commands(self, stick) -> tuple[float, float, float, float]:
        th0, B, A, T = self.blade_angles(stick)
        c = stick[COLL]
        e = (B - self.long_bias) / self.long_gain
        a = (A - self.lat_bias - self.lat_mix_gain * th0 - self.lat_mix_bias) / self.lat_gain
        r = (T - self.ped_bias - self.ped_mix_gain * th0 - self.ped_mix_bias) / self.ped_gain
        return c, e, a, r

    def stick_limits(self, coll: float) -> tuple[np.ndarray, np.ndarray]:
        """The project stick's travel where JSBSim's commands stay within [-1, 1] (the
        collective in [0, 1]), with the mixing taken at collective ``coll``."""
        th0 = self.coll_gain * coll + self.coll_bias
        lo = np.empty(4)
        hi = np.empty(4)
        lo[COLL], hi[COLL] = 0.0, 1.0
        off_e = (self.long_ref_rad - self.long_bias) / self.long_gain
        lo[LONG], hi[LONG] = -1.0 - off_e, 1.0 - off_e
        off_a = (
            self.lat_ref_rad - self.lat_bias - self.lat_mix_gain * th0 - self.lat_mix_bias
        ) / self.lat_gain
        lo[LAT], hi[LAT] = -1.0 - off_a, 1.0 - off_a
        off_r = (
            self.tr_ref_rad - self.ped_bias - self.ped_mix_gain * th0 - self.ped_mix_bias
        ) / self.ped_gain
        lo[PED], hi[PED] = off_r - 1.0, off_r + 1.0
        return lo, hi


def _new_fdm(options: JSBSimOptions):
    jsb = _require()
    fdm = jsb.FGFDMExec(None)
    fdm.set_debug_level(0)
    # Before the model loads: its filters and PIDs compute their coefficients from the step
    # size at load time (loaded first, they would keep JSBSim's default 1/120 s).
    fdm.set_dt(JSBSIM_DT_S)
    if not fdm.load_model(options.model_name):
        raise RuntimeError(f"JSBSim could not load the model {options.model_name!r}")
    return fdm


class JSBSimPlant:
    """JSBSim's AH-1S with the project's state, stick and ground (see the module docstring).

    ``params``: the identified model (``identify.identified_model``) the autopilot inverts;
    ``rigging``: the stick maps with their hover-trim references.
    """

    def __init__(
        self,
        options: JSBSimOptions | None = None,
        ground_height=None,
        identification=None,
        params: HelicopterParams | None = None,
        *,
        _bare: bool = False,
    ) -> None:
        """A plant with its identified model: build it with ``identify.jsbsim_plant``, which
        identifies (or reads the cached identification) and derives the autopilot's model
        from it, so that the plant needs nothing of the identification's code."""
        self.options = options if options is not None else JSBSimOptions()
        self._ground = ground_height
        self._fdm = _new_fdm(self.options)
        self._spun_up = False
        self._stick = np.zeros(4)
        self._x = make_state()
        self._act_scale = np.ones(4)
        self.steps = 0  # JSBSim steps taken since the last reset (for speed figures)
        if _bare:  # for the identification, which sets rigging and act_tau_s itself
            self.identification = None
            self.rigging = None
            self.params = None
            self.act_tau_s = None
            return
        if identification is None or params is None:
            raise ValueError(
                "JSBSimPlant needs its identification and model: build it with "
                "noeflight.vehicle.identify.jsbsim_plant(...)"
            )
        self.identification = identification
        self.rigging = self.identification.rigging
        self.params = params
        self.act_tau_s = np.asarray(self.identification.actuator_lag_s, dtype=float)
        # With JSBSim's AFCS on, its stick-feed terms grow the cyclic gains (identify.py,
        # _afcs_as_scas): the actuator positions are reported in the grown gains' units.
        self._act_scale[LONG] = self.params.long_gain_rad / self.rigging.long_gain
        self._act_scale[LAT] = self.params.lat_gain_rad / self.rigging.lat_gain

    @classmethod
    def bare(cls, options: JSBSimOptions | None = None, ground_height=None) -> JSBSimPlant:
        """A plant with no identified model yet (rigging and lags to be set by the caller)."""
        return cls(options, ground_height, _bare=True)

    # ------------------------------------------------------------------ JSBSim set-up
    def _spin_up(self, n: float, e: float) -> None:
        """The rotor brought to governed rpm on the skids at (n, e) (the data sheet)."""
        f = self._fdm
        ground_m = self._ground_at(n, e)
        f["ic/lat-geod-rad"] = n / MERIDIAN_RADIUS_M
        f["ic/long-gc-rad"] = e / NORMAL_RADIUS_M
        f["ic/terrain-elevation-ft"] = ground_m / FT_TO_M
        f["ic/h-agl-ft"] = 6.3  # reset00.xml: the AH-1S standing on its skids
        f["ic/psi-true-rad"] = 0.0
        f.run_ic()
        f["fcs/adj/collective-profile"] = 0.0  # linear sticks (data sheet)
        f["fcs/adj/center-sensitivity"] = 1.0
        f["fcs/rpm-governor-active-norm"] = 1.0
        f["fcs/collective-cmd-norm"] = SPINUP_COLLECTIVE
        for _ in range(int(round(SPINUP_S / JSBSIM_DT_S))):
            f.run()
        if self.identification is not None:
            self._configure_afcs()
        self._spun_up = True

    def _configure_afcs(self) -> None:
        f = self._fdm
        on = 1.0 if self.options.scas else 0.0
        ident = self.identification
        _, e_h, a_h, _ = self.rigging.commands(ident.hover.stick)
        f["ap/afcs/pitch-channel-active-norm"] = on
        f["ap/afcs/roll-channel-active-norm"] = on
        f["ap/afcs/yaw-channel-active-norm"] = 0.0
        # The attitude hold about the hover trim; the stick-feed terms about its stick.
        f["ap/afcs/theta-trim-rad"] = ident.hover.theta_rad
        f["ap/afcs/phi-trim-rad"] = ident.hover.phi_rad
        f["ap/afcs/longitudinal-trim"] = self.rigging.long_gain * e_h
        f["ap/afcs/lateral-trim"] = self.rigging.lat_gain * a_h

    def _ground_at(self, n: float, e: float) -> float:
        if self._ground is None:
            return 0.0
        return float(self._ground(np.array([n]), np.array([e]))[0])

    def _write_commands(self, stick) -> None:
        c, e, a, r = self.rigging.commands(stick)
        f = self._fdm
        f["fcs/collective-cmd-norm"] = c
        f["fcs/elevator-cmd-norm"] = e
        f["fcs/aileron-cmd-norm"] = a
        f["fcs/rudder-cmd-norm"] = r

    # ------------------------------------------------------------------ frames and units
    def _write_state(self, x) -> None:
        """Write the rigid-body part of the named state as JSBSim's initial condition and apply
        it (frozen: run_ic), the ground under it included."""
        f = self._fdm
        x = np.asarray(x, dtype=float)
        p = x[SL_P]
        q = np.ascontiguousarray(x[SL_Q])
        phi, theta, psi = quat_to_euler(q)
        v_B = quat_to_dcm(q).T @ x[SL_V]
        om = x[SL_OMEGA]
        f["ic/lat-geod-rad"] = p[0] / MERIDIAN_RADIUS_M
        f["ic/long-gc-rad"] = p[1] / NORMAL_RADIUS_M
        f["ic/terrain-elevation-ft"] = self._ground_at(p[0], p[1]) / FT_TO_M
        f["ic/h-sl-ft"] = -p[2] / FT_TO_M
        f["ic/u-fps"] = v_B[0] / FT_TO_M
        f["ic/v-fps"] = v_B[1] / FT_TO_M
        f["ic/w-fps"] = v_B[2] / FT_TO_M
        f["ic/p-rad_sec"] = om[0]
        f["ic/q-rad_sec"] = om[1]
        f["ic/r-rad_sec"] = om[2]
        f["ic/phi-rad"] = phi
        f["ic/theta-rad"] = theta
        f["ic/psi-true-rad"] = psi
        f.run_ic()

    def _read_state(self) -> np.ndarray:
        """JSBSim's state as the project's named state (the one place of the conversion)."""
        f = self._fdm
        g = f.get_property_value
        rig = self.rigging
        act = (
            rig.stick_of_blade_angles(
                g("propulsion/engine/collective-ctrl-rad"),
                g("propulsion/engine/longitudinal-ctrl-rad"),
                g("propulsion/engine/lateral-ctrl-rad"),
                g("propulsion/engine[1]/antitorque-ctrl-rad"),
            )
            / self._act_scale
        )
        mass_kg = g("inertia/mass-slugs") * SLUG_TO_KG
        return make_state(
            p_W=(
                g("position/lat-geod-rad") * MERIDIAN_RADIUS_M,
                g("position/long-gc-rad") * NORMAL_RADIUS_M,
                -g("position/h-sl-ft") * FT_TO_M,
            ),
            v_W=(
                g("velocities/v-north-fps") * FT_TO_M,
                g("velocities/v-east-fps") * FT_TO_M,
                g("velocities/v-down-fps") * FT_TO_M,
            ),
            q_WB=euler_to_quat(
                g("attitude/phi-rad"), g("attitude/theta-rad"), g("attitude/psi-rad")
            ),
            omega_B=(
                g("velocities/p-rad_sec"),
                g("velocities/q-rad_sec"),
                g("velocities/r-rad_sec"),
            ),
            a_T=g("propulsion/engine/thrust-lbs") * LBF_TO_N / mass_kg,
            a1=rig.long_gain * self._act_scale[LONG] * act[LONG],
            b1=rig.lat_gain * self._act_scale[LAT] * act[LAT],
            actuators=act,
        )

    def _body_accelerations(self) -> tuple[np.ndarray, np.ndarray]:
        """(d/dt of the body velocity components, m/s^2; body angular acceleration, rad/s^2)
        as JSBSim computed them for its current state."""
        g = self._fdm.get_property_value
        uvw_dot = np.array(
            [
                g("accelerations/udot-ft_sec2"),
                g("accelerations/vdot-ft_sec2"),
                g("accelerations/wdot-ft_sec2"),
            ]
        )
        pqr_dot = np.array(
            [
                g("accelerations/pdot-rad_sec2"),
                g("accelerations/qdot-rad_sec2"),
                g("accelerations/rdot-rad_sec2"),
            ]
        )
        return uvw_dot * FT_TO_M, pqr_dot

    # ------------------------------------------------------------------ the Plant interface
    def settle(self, x, stick_act) -> None:
        """JSBSim frozen at state x with its actuators settled on ``stick_act``."""
        if not self._spun_up:
            self._spin_up(float(x[I_PN]), float(x[I_PE]))
        self._write_commands(stick_act)
        self._write_state(x)
        for _ in range(SETTLE_RUN_IC - 1):
            self._fdm.run_ic()

    def reset(self, x0) -> None:
        """Start from state x0 (airborne start: spin-up hidden), actuators at x0's."""
        x0 = np.asarray(x0, dtype=float)
        act = x0[SL_ACT].copy()
        self.settle(x0, act)
        self._stick = act
        self._x = self._read_state()
        self.steps = 0

    @property
    def x(self) -> np.ndarray:
        return self._x.copy()

    def step(self, stick, dt: float = 0.01) -> np.ndarray:
        """dt seconds with the stick held: JSBSim steps of JSBSIM_DT_S, the ground written
        before each."""
        n = int(round(dt / JSBSIM_DT_S))
        if n < 1 or abs(n * JSBSIM_DT_S - dt) > 1e-9:
            raise ValueError(f"dt = {dt} s is not a multiple of JSBSim's {JSBSIM_DT_S} s step")
        f = self._fdm
        self._write_commands(stick)
        g = f.get_property_value
        s = f.set_property_value
        for _ in range(n):
            if self._ground is not None:
                nn = g("position/lat-geod-rad") * MERIDIAN_RADIUS_M
                ee = g("position/long-gc-rad") * NORMAL_RADIUS_M
                s("position/terrain-elevation-asl-ft", self._ground_at(nn, ee) / FT_TO_M)
            f.run()
        self.steps += n
        self._stick = np.asarray(stick, dtype=float).copy()
        self._x = self._read_state()
        return self._x

    def derivatives(self, x, stick) -> np.ndarray:
        """dx/dt at state x for stick, from JSBSim frozen at x (actuators settled at x's): the
        rigid body from JSBSim's accelerations; the actuators as first-order lags towards the
        stick (the identified time constants); a1, b1 follow the cyclic actuators (closed-form
        flapping); a_T's rate is not evaluated (0: JSBSim's inflow is solved each frame).
        After a flight has started, the flight state is written back and the actuators
        settled again, but JSBSim's inner states (governor, filters) are not those of an
        undisturbed flight: evaluate derivatives before or after a flight, not within one."""
        x = np.asarray(x, dtype=float)
        saved_x, saved_stick = self._x.copy(), self._stick.copy()
        act = x[SL_ACT]
        self.settle(x, act)
        uvw_dot, pqr_dot = self._body_accelerations()
        q = np.ascontiguousarray(x[SL_Q])
        R = quat_to_dcm(q)
        om = x[SL_OMEGA]
        v_B = R.T @ x[SL_V]
        xd = np.zeros(N_STATE)
        xd[SL_P] = x[SL_V]
        xd[SL_V] = R @ (uvw_dot + np.cross(om, v_B))
        xd[SL_Q] = quat_derivative(q, np.ascontiguousarray(om))
        xd[SL_OMEGA] = pqr_dot
        stick = np.asarray(stick, dtype=float)
        act_dot = (stick - act) / self.act_tau_s
        xd[SL_ACT] = act_dot
        xd[I_A1] = self.rigging.long_gain * self._act_scale[LONG] * act_dot[LONG]
        xd[I_B1] = self.rigging.lat_gain * self._act_scale[LAT] * act_dot[LAT]
        xd[I_AT] = 0.0
        if self._spun_up and self.steps > 0:
            self.reset_to(saved_x, saved_stick)
        return xd

    def reset_to(self, x, stick) -> None:
        """Back to a flight state (after a frozen evaluation)."""
        self.settle(x, x[SL_ACT])
        self._stick = np.asarray(stick, dtype=float).copy()
        self._x = self._read_state()

    @property
    def rotor_rpm(self) -> float:
        return float(self._fdm.get_property_value("propulsion/engine/rotor-rpm"))

    def property(self, name: str) -> float:
        """Any JSBSim property (for logs and tests)."""
        return float(self._fdm.get_property_value(name))


__all__ = [
    "JSBSIM_DT_S",
    "JSBSimOptions",
    "JSBSimPlant",
    "MODEL_NAME",
    "Rigging",
    "available",
]
