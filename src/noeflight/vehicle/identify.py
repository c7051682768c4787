"""Identification of a plant: trim, stability and control derivatives, the autopilot's model.

The autopilot inverts a model of the helicopter (``HelicopterParams``: control-moment matrix,
thrust slope, stability-derivative table, rigging, lags). For the generic model that is its
own data sheet; for JSBSim's AH-1S it is identified here from the JSBSim model itself, never
typed in:

1. actuator lags: a step of each blade-angle command, the time constant from the fraction
   still to go after ``LAG_PROBE_FRAMES`` JSBSim steps;
2. trim: Newton's method on JSBSim's own accelerations at a frozen state (unknowns: the four
   sticks and roll and pitch; equations: the six accelerations of steady straight flight),
   the Jacobian by central differences. ``FGFDMExec::DoTrim`` cannot trim this model (the
   throttle only feeds the governor, the collective is no trim control: the data sheet), and
   a Newton solve on the model's accelerations converges to 1e-9 m/s^2 where flying into
   trim closed loop stops at the loop's tolerance. The hover trim sets the references of the
   stick rigging (``Rigging``): the project's hover stick is zero cyclic and pedal;
3. derivatives: ``linearize.linearize_body`` on the plant (central differences, steps
   ``FD_STEPS``) around the trims at ``SPEEDS_KT`` = 0, 20, 40 kt: force rows per unit mass,
   moment rows per unit inertia (angular accelerations), as the data sheet tabulates them,
   and Lu, Nu, Yu (not on the data sheet; without them the model's trim at 40 kt missed
   JSBSim's lateral cyclic by 0.08 and its pedal by 0.2 of travel, and the open-air demo's
   straight-leg cross-track RMS was 0.81 m instead of 0.06 m); the control derivatives at
   hover are the columns of the actuator states; the hover trim's attitude gives the
   constant force offsets x0, y0;
4. the autopilot's model: the generic ``HelicopterParams`` with every identified number put
   in (mass and inertia from JSBSim's mass balance, rigging, lags, control derivatives,
   derivative tables); FGRotor's flapping is closed form, so the flapping lag is zero.

Results are cached as JSON under ``~/.cache/noeflight/plants/`` keyed by a hash of the
JSBSim version, the model's files and this identification's settings (``cache_key``): a
new model version is identified again, the same one is read back.

Named simplifications:
- The identified model keeps the generic model's structure (``vehicle/model.py``): control
  moments linear in (a1, b1, dth0, dth_tr) with the couplings the data sheet lists (no
  L_long, M_lat, N_long; thrust along the disc normal, tail-rotor side force), fuselage drag
  as in ``params.py`` (the JSBSim ah1s.xml areas), the thrust lag of the generic model (the
  autopilot does not use it).
- The hover trim's attitude (JSBSim: phi -2.8 deg, theta -0.37 deg at zero cyclic) enters
  as constant body forces x0, y0 (params.py), not as a tilt of the thrust with speed.
- Controls are identified at hover only (the data sheet's control-derivative table); the
  stability derivatives at 0, 20 and 40 kt.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from noeflight.frames import euler_to_quat
from noeflight.units import FT_TO_M, KT_TO_MPS
from noeflight.vehicle import jsbsim_plant as jp
from noeflight.vehicle.linearize import BODY_NAMES, RIGID_BODY, linearize_body
from noeflight.vehicle.params import DERIVATIVE_NAMES, HelicopterParams, generic_helicopter
from noeflight.vehicle.state import COLL, I_ACT, LAT, LONG, N_STICK, PED, SL_OMEGA, SL_V, make_state
from noeflight.vehicle.trim import newton

IDENT_VERSION = 1  # bump when the procedure below changes: the cache is keyed on it
SPEEDS_KT = (0.0, 20.0, 40.0)  # the (and the data sheet's) trim speeds
# Data sheet conditions: 100 ft above the ground, sea level.
IDENT_HEIGHT_M = 100.0 * FT_TO_M
TRIM_TOL = 1e-7  # m/s^2 and rad/s^2: Newton stops below this residual
TRIM_MAX_ITER = 30
TRIM_JACOBIAN_STEP = 1e-4  # stick units and rad
# Central-difference steps of the linearisation (BODY_NAMES, then the stick): small enough to
# stay linear, large against the noise of FGRotor's iterated inflow (a few 1e-9 m/s^2):
# 0.05 m/s, 0.005 rad/s, 0.005 rad, 0.1 m (position: neutral), 0.005 stick.
FD_STEPS = np.array(
    [0.05, 0.05, 0.05, 0.005, 0.005, 0.005, 0.005, 0.005, 0.005, 0.1, 0.1, 0.1]
    + [0.01, 0.005, 0.005, 0.005, 0.005, 0.005, 0.005]
    + [0.005] * N_STICK
)
LAG_PROBE_STEP = 0.05  # stick units
LAG_PROBE_FRAMES = 10  # JSBSim steps (0.05 s) before the fraction is read


class IdentificationError(RuntimeError):
    """The plant could not be trimmed or identified."""


@dataclass(frozen=True)
class TrimPoint:
    speed_kt: float
    stick: tuple[float, float, float, float]  # project stick [long, lat, coll, ped]
    phi_rad: float
    theta_rad: float
    residual: float  # max |acceleration| left, m/s^2 or rad/s^2
    blade_angles_rad: tuple[float, float, float, float]  # [th0, B, A, T] (JSBSim's)
    jsbsim_commands: tuple[float, float, float, float]  # [c, e, a, r] normalised


@dataclass(frozen=True)
class Trim:
    x: np.ndarray
    stick: np.ndarray
    phi_rad: float
    theta_rad: float
    residual: float


@dataclass(frozen=True)
class Identification:
    model_name: str
    jsbsim_version: str
    key: str
    rigging: jp.Rigging
    actuator_lag_s: tuple[float, float, float, float]
    mass_kg: float
    inertia_kg_m2: tuple[float, float, float, float]  # Ixx, Iyy, Izz, Ixz
    trims: tuple[TrimPoint, ...]  # at SPEEDS_KT
    # stability derivatives per DERIVATIVE_NAMES, one value per speed
    derivatives: dict
    # hover control derivatives: rows X Y Z L M N (m/s^2, rad/s^2), columns per unit of the
    # project's stick [long, lat, coll, ped]
    control: tuple[tuple[float, ...], ...]
    rigid_body_A: tuple  # per speed, the 8x8 block [u v w p q r phi theta]
    hover_eigenvalues: tuple[tuple[float, float], ...]  # (re, im), sorted by real part

    @property
    def hover(self) -> TrimPoint:
        return self.trims[0]


# ---------------------------------------------------------------------------------------------
# Trim on the plant
# ---------------------------------------------------------------------------------------------
def _trim_state(z, v_W, psi, p_W) -> np.ndarray:
    return make_state(p_W=p_W, v_W=v_W, q_WB=euler_to_quat(z[4], z[5], psi), actuators=z[:4])


def _residual(plant, z, v_W, psi, p_W) -> np.ndarray:
    x = _trim_state(z, v_W, psi, p_W)
    xd = plant.derivatives(x, z[:4])
    return np.concatenate((xd[SL_V], xd[SL_OMEGA]))


def trim(plant, speed_mps: float, heading_rad: float, p_W, z0=None) -> Trim:
    """Steady straight level flight of ``plant`` at ``speed_mps`` along ``heading_rad`` (the
    nose along the track) at ``p_W``: Newton's method on the plant's accelerations."""
    v_W = speed_mps * np.array([math.cos(heading_rad), math.sin(heading_rad), 0.0])
    p_W = np.asarray(p_W, dtype=float)
    if z0 is None:
        hover = getattr(getattr(plant, "identification", None), "hover", None)
        if hover is not None:
            z0 = np.array([*hover.stick, hover.phi_rad, hover.theta_rad])
        else:
            z0 = np.array([0.0, 0.0, 0.55, 0.0, 0.0, 0.0])
    z, res, converged = newton(
        lambda z: _residual(plant, z, v_W, heading_rad, p_W),
        z0,
        TRIM_TOL,
        TRIM_MAX_ITER,
        TRIM_JACOBIAN_STEP,
    )
    if not converged:
        raise IdentificationError(
            f"JSBSim trim at {speed_mps:.2f} m/s did not converge "
            f"(residual {np.max(np.abs(res)):.2e})"
        )
    return Trim(
        x=_trim_state(z, v_W, heading_rad, p_W),
        stick=z[:4].copy(),
        phi_rad=float(z[4]),
        theta_rad=float(z[5]),
        residual=float(np.max(np.abs(res))),
    )


# ---------------------------------------------------------------------------------------------
# The identification
# ---------------------------------------------------------------------------------------------
def _model_files(model_name: str) -> list[Path]:
    root = Path(jp._require().get_default_root_dir())
    files = sorted((root / "aircraft" / model_name).rglob("*.xml"))
    files += [root / "systems" / "afcs.xml", root / "systems" / "rpm_governor.xml"]
    files += sorted((root / "engine").glob("*.xml")) if (root / "engine").is_dir() else []
    return [p for p in files if p.is_file()]


def cache_key(model_name: str = jp.MODEL_NAME) -> str:
    """A hash of what the identification depends on: JSBSim's version, the model's files,
    this procedure's version, settings and source (identify.py, jsbsim_plant.py, and
    params.py, where the derivative table's rows are named)."""
    jsb = jp._require()
    h = hashlib.sha256()
    h.update(f"{jsb.__version__}|{model_name}|{IDENT_VERSION}|{SPEEDS_KT}|".encode())
    h.update(f"{jp.JSBSIM_DT_S}|{jp.SPINUP_S}|{jp.SETTLE_RUN_IC}|{IDENT_HEIGHT_M}|".encode())
    h.update(FD_STEPS.tobytes())
    here = Path(__file__).resolve().parent
    for name in ("identify.py", "jsbsim_plant.py", "params.py"):  # the procedure, its table
        h.update((here / name).read_bytes())
    root = Path(jsb.get_default_root_dir())
    for p in _model_files(model_name):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:20]


def cache_dir() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "noeflight" / "plants"


def _probe_lags(plant: jp.JSBSimPlant, x_hover: np.ndarray, stick: np.ndarray) -> np.ndarray:
    """Each actuator's first-order time constant: a step of its command from the settled
    hover, ``LAG_PROBE_FRAMES`` JSBSim steps, the fraction of the step still to go. The lag
    filters do not depend on the flight state (JSBSim's AFCS is off here)."""
    taus = np.empty(4)
    for k in range(4):
        plant.settle(x_hover, stick)
        a0 = plant._read_state()[I_ACT + k]
        s = stick.copy()
        s[k] += LAG_PROBE_STEP
        plant._write_commands(s)
        for _ in range(LAG_PROBE_FRAMES):
            plant._fdm.run()
        a1 = plant._read_state()[I_ACT + k]
        remaining = 1.0 - (a1 - a0) / LAG_PROBE_STEP
        taus[k] = -LAG_PROBE_FRAMES * jp.JSBSIM_DT_S / math.log(remaining)
    return taus


def _trim_point(plant, speed_kt, tr: Trim) -> TrimPoint:
    rig = plant.rigging
    return TrimPoint(
        speed_kt=float(speed_kt),
        stick=tuple(float(v) for v in tr.stick),
        phi_rad=tr.phi_rad,
        theta_rad=tr.theta_rad,
        residual=tr.residual,
        blade_angles_rad=tuple(float(v) for v in rig.blade_angles(tr.stick)),
        jsbsim_commands=tuple(float(v) for v in rig.commands(tr.stick)),
    )


def run_identification(model_name: str = jp.MODEL_NAME) -> Identification:
    """Identify JSBSim's model from scratch (seconds; ``identification`` caches it)."""
    jsb = jp._require()
    options = jp.JSBSimOptions(scas=False, model_name=model_name)
    plant = jp.JSBSimPlant.bare(options)
    p_W = np.array([0.0, 0.0, -IDENT_HEIGHT_M])
    g = plant._fdm.get_property_value
    # 1. rigging from the model's properties; hover trim with zero references first
    plant.rigging = jp.Rigging.from_fdm(plant._fdm)
    plant.act_tau_s = np.full(4, 0.05)  # only the actuator rows use it; replaced below
    tr0 = trim(plant, 0.0, 0.0, p_W)
    th0, B, A, T = plant.rigging.blade_angles(tr0.stick)
    plant.rigging = plant.rigging.with_references(B, A, T)
    hover = trim(plant, 0.0, 0.0, p_W)
    plant.act_tau_s = _probe_lags(plant, hover.x, hover.stick)
    mass = g("inertia/mass-slugs") * jp.SLUG_TO_KG
    inertia = tuple(
        g(f"inertia/{n}-slugs_ft2") * (jp.SLUG_TO_KG * FT_TO_M * FT_TO_M)
        for n in ("ixx", "iyy", "izz", "ixz")
    )
    # 2.-3. trims and derivatives at each speed
    trims: list[TrimPoint] = []
    tables = {name: [] for name in DERIVATIVE_NAMES}
    blocks = []
    control = None
    iu, iv, iw, ip, iq, ir = (BODY_NAMES.index(n) for n in ("u", "v", "w", "p", "q", "r"))
    rows = {"X": iu, "Y": iv, "Z": iw, "L": ip, "M": iq, "N": ir}
    cols = {"u": iu, "v": iv, "w": iw, "p": ip, "q": iq, "r": ir}
    for spd in SPEEDS_KT:
        tr = hover if spd == 0.0 else trim(plant, spd * KT_TO_MPS, 0.0, p_W)
        trims.append(_trim_point(plant, spd, tr))
        Ab, _ = linearize_body(plant, tr.x, tr.stick, eps=FD_STEPS)
        blocks.append(Ab[RIGID_BODY, RIGID_BODY].tolist())
        for name in DERIVATIVE_NAMES:
            tables[name].append(float(Ab[rows[name[0]], cols[name[1]]]))
        if spd == 0.0:
            act0 = BODY_NAMES.index("act_long")
            control = tuple(
                tuple(float(Ab[r, act0 + j]) for j in range(N_STICK))
                for r in (iu, iv, iw, ip, iq, ir)
            )
    ev = np.linalg.eigvals(np.asarray(blocks[0]))
    ev = ev[np.lexsort((ev.imag, ev.real))]
    return Identification(
        model_name=model_name,
        jsbsim_version=jsb.__version__,
        key=cache_key(model_name),
        rigging=plant.rigging,
        actuator_lag_s=tuple(float(t) for t in plant.act_tau_s),
        mass_kg=float(mass),
        inertia_kg_m2=tuple(float(v) for v in inertia),
        trims=tuple(trims),
        derivatives={k: tuple(v) for k, v in tables.items()},
        control=control,
        rigid_body_A=tuple(blocks),
        hover_eigenvalues=tuple((float(e.real), float(e.imag)) for e in ev),
    )


def _to_json(ident: Identification) -> dict:
    d = asdict(ident)
    d["rigging"] = asdict(ident.rigging)
    return d


def _from_json(d: dict) -> Identification:
    d = dict(d)
    d["rigging"] = jp.Rigging(**d["rigging"])
    d["trims"] = tuple(
        TrimPoint(**{k: tuple(v) if isinstance(v, list) else v for k, v in t.items()})
        for t in d["trims"]
    )
    d["actuator_lag_s"] = tuple(d["actuator_lag_s"])
    d["inertia_kg_m2"] = tuple(d["inertia_kg_m2"])
    d["derivatives"] = {k: tuple(v) for k, v in d["derivatives"].items()}
    d["control"] = tuple(tuple(r) for r in d["control"])
    d["rigid_body_A"] = tuple(d["rigid_body_A"])
    d["hover_eigenvalues"] = tuple(tuple(e) for e in d["hover_eigenvalues"])
    return Identification(**d)


@lru_cache(maxsize=4)
def identification(model_name: str = jp.MODEL_NAME) -> Identification:
    """The identified model: read from the cache, or identified and cached."""
    key = cache_key(model_name)
    path = cache_dir() / f"jsbsim-{model_name}-{key}.json"
    if path.is_file():
        try:
            return _from_json(json.loads(path.read_text()))
        except (ValueError, TypeError, KeyError):
            pass  # an unreadable cache file is identified again
    ident = run_identification(model_name)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(_to_json(ident), indent=1))
    os.replace(tmp, path)
    return ident


def autopilot_model(ident: Identification, scas: bool = False) -> HelicopterParams:
    """The ``HelicopterParams`` the autopilot inverts for this JSBSim plant: the generic
    model's structure with the identified numbers (see the module docstring)."""
    rig = ident.rigging
    hover = ident.hover
    G = np.asarray(ident.control)  # rows X Y Z L M N, columns long lat coll ped (stick)
    cg, lg, ag, pg = rig.coll_gain, rig.long_gain, rig.lat_gain, -rig.ped_gain
    lo, hi = rig.stick_limits(hover.stick[COLL])
    lo = np.maximum(lo, generic_helicopter().actuator_min)
    hi = np.minimum(hi, generic_helicopter().actuator_max)
    ixx, iyy, izz, ixz = ident.inertia_kg_m2
    x0, y0 = _hover_force_offsets(ident, G[1, PED] / pg)
    fields = dict(
        mass_kg=ident.mass_kg,
        Ixx_kg_m2=ixx,
        Iyy_kg_m2=iyy,
        Izz_kg_m2=izz,
        Ixz_kg_m2=ixz,
        lock_number=math.inf,  # FGRotor: closed-form flapping, no lag
        coll_gain_rad=cg,
        coll_bias_rad=rig.coll_bias,
        long_gain_rad=lg,
        lat_gain_rad=ag,
        ped_gain_rad=rig.ped_gain,
        tr_bias_rad=rig.tr_ref_rad,
        actuator_lag_s=tuple(ident.actuator_lag_s),
        actuator_min=tuple(float(v) for v in lo),
        actuator_max=tuple(float(v) for v in hi),
        Z_coll=G[2, COLL] / cg,
        Y_tr=G[1, PED] / pg,
        x0_mps2=x0,
        y0_mps2=y0,
        L_lat=G[3, LAT] / ag,
        L_tr=G[3, PED] / pg,
        L_coll=G[3, COLL] / cg,
        M_long=G[4, LONG] / lg,
        M_coll=G[4, COLL] / cg,
        M_tr=G[4, PED] / pg,
        N_coll=G[5, COLL] / cg,
        N_tr=G[5, PED] / pg,
        N_lat=G[5, LAT] / ag,
        theta0_ref_rad=hover.blade_angles_rad[0],
        theta_tr_ref_rad=rig.tr_ref_rad,
        table_speeds_kt=tuple(SPEEDS_KT),
        scas_enabled=False,
        **{name: tuple(ident.derivatives[name]) for name in DERIVATIVE_NAMES},
    )
    if scas:
        fields.update(_afcs_as_scas(ident))
    return replace(generic_helicopter(), **fields)


def _hover_force_offsets(ident: Identification, Y_tr: float) -> tuple[float, float]:
    """(x0, y0): the body x and y specific force at JSBSim's hover trim that the model's
    thrust (along the untilted disc normal at zero cyclic) and tail rotor (Y_tr th_tr) do not
    give, from the balance with gravity at the trim attitude (params.hover_trim_attitude):
    x0 = g sin(theta), y0 = -g sin(phi) cos(theta) - Y_tr th_tr."""
    g = generic_helicopter().g_mps2
    phi, theta = ident.hover.phi_rad, ident.hover.theta_rad
    x0 = g * math.sin(theta)
    y0 = -g * math.sin(phi) * math.cos(theta) - Y_tr * ident.rigging.tr_ref_rad
    return x0, y0


# JSBSim's AFCS gains (systems/afcs.xml, read from the model at identification time).
_AFCS_PROPS = (
    "ap/afcs/adj/longitudinal-ctrl-gain",
    "ap/afcs/adj/pitch-err-ctrl-gain",
    "ap/afcs/adj/pitch-rate-ctrl-gain",
    "ap/afcs/adj/lateral-ctrl-gain",
    "ap/afcs/adj/roll-err-ctrl-gain",
    "ap/afcs/adj/roll-rate-ctrl-gain",
)


@lru_cache(maxsize=4)
def afcs_gains(model_name: str = jp.MODEL_NAME) -> dict:
    fdm = jp._new_fdm(jp.JSBSimOptions(model_name=model_name))
    return {p.rsplit("/", 1)[1]: float(fdm.get_property_value(p)) for p in _AFCS_PROPS}


def _afcs_as_scas(ident: Identification) -> dict:
    """JSBSim's AFCS pitch and roll channels as the project's SCAS. The AFCS adds blade angle
    (rad) ahead of the lag filters: k_att (att - att_trim) + k_rate rate + k_feed (stick term
    - its trim), so in the project's stick units the cyclic gains grow by (1 + k_feed) and
    the SCAS gains are the AFCS's divided by the grown gain. Named simplification: the AFCS
    clips each term to +-0.2 rad, the project's SCAS their sum (to the pitch channel's
    0.2 rad in stick units)."""
    a = afcs_gains(ident.model_name)
    rig = ident.rigging
    lg = rig.long_gain * (1.0 + a["longitudinal-ctrl-gain"])
    ag = rig.lat_gain * (1.0 + a["lateral-ctrl-gain"])
    return dict(
        scas_enabled=True,
        long_gain_rad=lg,
        lat_gain_rad=ag,
        M_long=ident.control[4][LONG] / lg,
        L_lat=ident.control[3][LAT] / ag,
        N_lat=ident.control[5][LAT] / ag,
        scas_pitch_att=a["pitch-err-ctrl-gain"] / lg,
        scas_pitch_rate=a["pitch-rate-ctrl-gain"] / lg,
        scas_roll_att=a["roll-err-ctrl-gain"] / ag,
        scas_roll_rate=a["roll-rate-ctrl-gain"] / ag,
        scas_yaw_rate=0.0,  # the yaw channel (a heading hold) stays off
        scas_authority=0.2 / lg,
        scas_phi_ref_rad=ident.hover.phi_rad,
        scas_theta_ref_rad=ident.hover.theta_rad,
    )


def jsbsim_plant(
    options: jp.JSBSimOptions | None = None,
    ground_height=None,
    ident: Identification | None = None,
) -> jp.JSBSimPlant:
    """JSBSim's AH-1S ready to fly: with ``ident``, its identification (default: the cached one of
    ``options.model_name``, identified on first use) and the autopilot's model derived from
    it (``autopilot_model``, with or without the SCAS as ``options.scas`` says)."""
    options = options if options is not None else jp.JSBSimOptions()
    if ident is None:
        ident = identification(options.model_name)
    model = autopilot_model(ident, scas=options.scas)
    return jp.JSBSimPlant(options, ground_height, ident, model)


def start(plant: jp.JSBSimPlant, speed_mps: float, heading_rad: float, p_W) -> np.ndarray:
    """Trim ``plant`` in steady level flight at ``speed_mps`` along ``heading_rad`` at ``p_W``
    (``trim`` on this very JSBSim) and reset it there; returns the start state."""
    tr = trim(plant, speed_mps, heading_rad, p_W)
    plant.reset(tr.x)
    return plant.x


__all__ = [
    "IDENT_VERSION",
    "Identification",
    "IdentificationError",
    "SPEEDS_KT",
    "Trim",
    "TrimPoint",
    "autopilot_model",
    "cache_key",
    "identification",
    "jsbsim_plant",
    "run_identification",
    "start",
    "trim",
]
