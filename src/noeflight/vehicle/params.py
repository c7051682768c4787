"""Helicopter parameters (Sec. III.A: "a generic helicopter ... with a built-in SCAS").

The one place where the vehicle's defaults live. The default airframe is the AH-1S (Bell 209)
as JSBSim's ``aircraft/ah1s`` model has it, with the stability and control derivatives that
docs/reference/helicopter-data.md ("the data sheet") lists for it. Every number below
names its source or the reason it was chosen.

``pack(params)`` turns the frozen dataclass into one flat float64 array that the
numba-compiled plant reads; it is built once per parameter set. Its layout is one ordered list,
``PACKED_LAYOUT``, from which the indices ``P_*`` are made.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import Any

import numpy as np

from noeflight.units import DEG_TO_RAD, FT_TO_M, G0, KT_TO_MPS, LB_TO_KG, SLUG_FT2_TO_KG_M2

FT2_TO_M2 = FT_TO_M * FT_TO_M
IN_TO_M = 0.0254

# The stability-derivative table's rows, in the packed order. Force rows are per unit mass
# (X, Y, Z on u, v, w in 1/s), moment rows per unit inertia (L, M, N on u, v, w in
# rad/s^2 per m/s; rate derivatives in 1/s), as in the data sheet.
DERIVATIVE_NAMES = (
    "Xu", "Xw", "Zu", "Zw", "Mu", "Mw", "Mq", "Mp",
    "Yv", "Lv", "Lp", "Lq", "Nv", "Np", "Nr",
    "Lu", "Nu", "Yu",
)  # fmt: skip


@dataclass(frozen=True)
class HelicopterParams:
    # ---- mass and inertia (data sheet, AH-1S column: JSBSim ah1s.xml mass_balance) ----
    mass_kg: float = 8500.0 * LB_TO_KG  # 8500 lb gross weight (JSBSim trim weight)
    Ixx_kg_m2: float = 2593.0 * SLUG_FT2_TO_KG_M2
    Iyy_kg_m2: float = 14320.0 * SLUG_FT2_TO_KG_M2
    Izz_kg_m2: float = 12330.0 * SLUG_FT2_TO_KG_M2
    Ixz_kg_m2: float = 0.0  # data sheet: 0
    g_mps2: float = G0
    rho_kg_m3: float = 1.225  # ISA sea level (the data sheet's derivatives are at sea level)

    # ---- main rotor (data sheet: R 22 ft, 2 blades, 324 rpm) ----
    rotor_radius_m: float = 22.0 * FT_TO_M
    rotor_speed_rad_s: float = 324.0 * 2.0 * math.pi / 60.0
    # Lock number: not on the data sheet. 5.2 is a typical value for the heavy two-bladed
    # teetering rotors of the UH-1/AH-1 family (chosen, not measured); it sets the flapping
    # time constant 16 / (Lock * Omega) = 0.091 s.
    lock_number: float = 5.2
    # Thrust lag: the Pitt-Peters uniform dynamic-inflow time constant in hover,
    # tau = (8 / 3 pi) / (4 lambda_0 Omega) with lambda_0 = sqrt(C_T / 2) = 0.046 for
    # T = m g, R = 6.71 m, Omega R = 227 m/s at sea level: 0.849 / (4 * 0.046 * 33.9) = 0.136 s.
    thrust_lag_s: float = 0.136

    # ---- rigging: stick (normalised) to blade angles ----
    # Collective: theta0 = 0.22 * coll + 0.14 rad (JSBSim ah1s, data sheet "rotor control").
    coll_gain_rad: float = 0.22
    coll_bias_rad: float = 0.14
    # Cyclic blade angle per unit stick. Chosen: about the Bell 209's cyclic travel
    # (~ +-10 deg longitudinal, ~ +-8 deg lateral); with these the 40 kt trim sits well inside
    # the travel and one stick unit gives -4.5 rad/s^2 pitch and 20 rad/s^2 roll acceleration.
    long_gain_rad: float = 0.17
    lat_gain_rad: float = 0.14
    # Tail-rotor pitch theta_tr = tr_bias - ped_gain * ped. The data sheet's trim (pedal 0.39
    # in JSBSim's sense at theta_tr 0.144 rad) gives 0.144 / 0.39 = 0.37 rad per unit. The minus
    # sign: +ped is right pedal = nose right here, and N_theta_tr < 0 (more tail-rotor pitch
    # yaws the nose left), so the hover trim pedal is -0.39 (left pedal against torque).
    ped_gain_rad: float = 0.37
    tr_bias_rad: float = 0.0

    # ---- actuators (data sheet: JSBSim lags collective 0.1 s, cyclic and pedal 0.05 s) ----
    # Order everywhere [long, lat, coll, ped]. Travel limits in stick units: the stick's range.
    actuator_lag_s: tuple[float, float, float, float] = (0.05, 0.05, 0.1, 0.05)
    actuator_min: tuple[float, float, float, float] = (-1.0, -1.0, 0.0, -1.0)
    actuator_max: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)

    # ---- hover control derivatives (data sheet, AH-1S, per rad of blade angle) ----
    Z_coll: float = -98.2  # m/s^2 per rad: thrust per mass, slope
    Y_tr: float = 5.20  # m/s^2 per rad of tail-rotor pitch (absolute: balances the torque)
    L_lat: float = 145.8  # rad/s^2 per rad of lateral disc tilt b1
    L_tr: float = 6.38
    L_coll: float = -0.94
    M_long: float = -26.5  # rad/s^2 per rad of longitudinal disc tilt a1 (+ forward)
    M_coll: float = -1.67
    M_tr: float = -0.12
    N_coll: float = 11.3  # torque reaction
    N_tr: float = -9.89
    N_lat: float = -0.23
    # The rigging about which the control moments are linear: the data sheet's hover trim,
    # collective 15.2 deg and tail-rotor pitch 0.144 rad.
    theta0_ref_rad: float = 15.2 * DEG_TO_RAD
    theta_tr_ref_rad: float = 0.144

    # ---- stability derivatives (data sheet, AH-1S hover / 20 kt / 40 kt columns: central
    # finite differences on JSBSim 1.3.3's ah1s). Interpolated linearly in airspeed, held
    # constant beyond the last speed. ----
    table_speeds_kt: tuple[float, ...] = (0.0, 20.0, 40.0)
    Xu: tuple[float, ...] = (-0.0056, -0.0129, -0.0183)
    Xw: tuple[float, ...] = (-0.0007, -0.0011, -0.0073)
    Zu: tuple[float, ...] = (-0.0035, -0.203, -0.155)
    Zw: tuple[float, ...] = (-0.321, -0.439, -0.664)
    Mu: tuple[float, ...] = (0.039, 0.041, 0.025)
    Mw: tuple[float, ...] = (-0.006, -0.002, -0.021)
    Mq: tuple[float, ...] = (-2.227, -2.304, -2.432)
    Mp: tuple[float, ...] = (0.825, 0.665, 0.677)
    Yv: tuple[float, ...] = (-0.030, -0.045, -0.077)
    Lv: tuple[float, ...] = (-0.191, -0.180, -0.158)
    Lp: tuple[float, ...] = (-12.31, -12.06, -12.25)
    Lq: tuple[float, ...] = (-4.658, -4.736, -4.746)
    Nv: tuple[float, ...] = (0.034, 0.066, 0.108)
    Np: tuple[float, ...] = (0.050, 0.056, 0.079)
    Nr: tuple[float, ...] = (-0.308, -0.428, -0.638)
    # Roll and yaw moments and side force with forward speed (the trim's lateral cyclic,
    # pedal and bank change with speed): not on the data sheet, so zero for the generic
    # model; identified for JSBSim's AH-1S (vehicle/identify.py). Integrated over u like Mu
    # (odd in u).
    Lu: tuple[float, ...] = (0.0, 0.0, 0.0)
    Nu: tuple[float, ...] = (0.0, 0.0, 0.0)
    Yu: tuple[float, ...] = (0.0, 0.0, 0.0)  # likewise the side force (1/s)
    # Beyond the last speed Zu fades linearly to zero over this span (chosen): held at -0.155
    # it would keep adding lift without bound (the aircraft would float without thrust by
    # ~120 kt); a fade keeps Z smooth (C1) through 40 kt so the linearisation there is clean.
    zu_fade_kt: float = 20.0

    # ---- fuselage drag, D_i = -0.5 rho f_i |V_i| V_i per body axis (JSBSim ah1s.xml, from
    # Heffley's minimum-complexity model: X_fus_uu -30 ft^2 scaled by JSBSim's 0.35,
    # Y_fus_vv -275 ft^2, Z_fus_ww -82 ft^2). The Xu column already holds the drag slope,
    # so the rotor part of X is made to cancel it up to the table's last speed. ----
    # Specific force at zero airspeed and zero disc tilt that is neither thrust nor tail
    # rotor (m/s^2, body x and y): zero for the generic model (the data sheet has none); for
    # JSBSim's AH-1S identified from its hover trim (vehicle/identify.py), so that the model's
    # hover attitude is JSBSim's (its rotor's H-force and flapping at zero cyclic).
    x0_mps2: float = 0.0
    y0_mps2: float = 0.0
    f_x_m2: float = 0.35 * 30.0 * FT2_TO_M2
    f_y_m2: float = 275.0 * FT2_TO_M2
    f_z_m2: float = 82.0 * FT2_TO_M2

    # ---- SCAS (data sheet: JSBSim's AH-1S AFCS, modelled on the CH-54 AFCS, NASA TP-1285) ----
    scas_enabled: bool = True  # on by default, as in the paper (Sec. III.A)
    scas_pitch_att: float = 0.281  # stick per rad of (theta - theta_ref)
    scas_pitch_rate: float = 0.727  # stick per rad/s of q
    scas_roll_att: float = -0.133  # stick per rad of (phi - phi_ref)
    scas_roll_rate: float = -0.096  # stick per rad/s of p
    # Yaw: rate damping only. JSBSim's yaw channel is a heading-hold PI (kp 0.33); a heading
    # hold would fight the autopilot's heading command, so its proportional gain is applied
    # to the yaw rate instead (stick per rad/s of r; minus: nose-right rate -> left pedal).
    scas_yaw_rate: float = -0.33
    scas_authority: float = 0.2  # each channel clipped to +-20 % of stick travel
    # Attitude-hold references. None: the hover trim attitude (hover_trim_attitude()).
    scas_phi_ref_rad: float | None = None
    scas_theta_ref_rad: float | None = None

    # ---- size (for BodyShape; see geometry.body_shape) ----
    fuselage_length_m: float = (44.0 + 7.0 / 12.0) * FT_TO_M  # 44 ft 7 in, Bell AH-1S
    # Height to the rotor head, 13 ft 5 in (Bell AH-1S published figure).
    height_m: float = (13.0 + 5.0 / 12.0) * FT_TO_M
    # JSBSim ah1s.xml: CG at z = 75 in, skid contacts at z = -5 in (structural frame, z up).
    skid_below_cg_m: float = 80.0 * IN_TO_M
    # JSBSim ah1s.xml metrics: rotor hub 6.5 ft above and 0.333 ft forward of the CG.
    hub_above_cg_m: float = 6.5 * FT_TO_M
    hub_forward_of_cg_m: float = 0.3333 * FT_TO_M
    # JSBSim ah1s.xml: CG 175 in aft of the structural origin, taken as the nose.
    nose_forward_of_cg_m: float = 175.0 * IN_TO_M
    # Fuselage cross-section for clearance: the skid track is +-42 in (JSBSim contacts) and
    # the fuselage is ~1 m wide; 1.2 m encloses both about the CG line.
    fuselage_radius_m: float = 1.2
    # JSBSim ah1s.xml: tail-rotor hub at (496.67, 16, 119) in, CG (172, 0, 75) in (x aft, z
    # up): 324.67 in aft, 16 in right, 44 in above -> B (forward, right, down).
    tail_rotor_center_B: tuple[float, float, float] = (
        -324.67 * IN_TO_M,
        16.0 * IN_TO_M,
        -44.0 * IN_TO_M,
    )
    tail_rotor_radius_m: float = 4.25 * FT_TO_M  # ah1s_tail_rotor.xml: diameter 8.5 ft
    # JSBSim ah1s.xml skid contacts: x 115.9 / 235 in, y +-42 in (CG x 172 in).
    skid_front_of_cg_m: float = (172.0 - 115.9) * IN_TO_M
    skid_rear_of_cg_m: float = (235.0 - 172.0) * IN_TO_M
    skid_half_track_m: float = 42.0 * IN_TO_M

    # ---------------- derived quantities ----------------
    @property
    def flapping_lag_s(self) -> float:
        """First-order flapping time constant 16 / (Lock * Omega)."""
        return 16.0 / (self.lock_number * self.rotor_speed_rad_s)

    @property
    def inertia_B(self) -> np.ndarray:
        """The full inertia tensor in B (kg m^2), Ixz in the product-of-inertia sign convention."""
        return np.array(
            [
                [self.Ixx_kg_m2, 0.0, -self.Ixz_kg_m2],
                [0.0, self.Iyy_kg_m2, 0.0],
                [-self.Ixz_kg_m2, 0.0, self.Izz_kg_m2],
            ]
        )

    @property
    def theta0_zero_thrust_rad(self) -> float:
        """Collective at which the steady thrust is zero: theta0_0.

        Chosen so the hover trim is exactly at theta0_ref (15.2 deg): in hover with the
        reference rigging the control moments vanish (a1 = b1 = 0), the tail rotor's side force
        Y_tr * theta_tr_ref is balanced by a bank, and the thrust per mass is
        sqrt(g^2 - (Y_tr theta_tr_ref)^2).
        """
        y = self.Y_tr * self.theta_tr_ref_rad + self.y0_mps2
        a_hover = math.sqrt(self.g_mps2**2 - y * y - self.x0_mps2 * self.x0_mps2)
        return self.theta0_ref_rad - a_hover / (-self.Z_coll)

    def hover_trim_attitude(self) -> tuple[float, float]:
        """(phi, theta) of the hover trim, closed form (see theta0_zero_thrust_rad): the
        body forces [x0, Y_tr th_tr + y0, -a_T] balance gravity g [-sin th, sin phi cos th,
        cos phi cos th]."""
        y = self.Y_tr * self.theta_tr_ref_rad + self.y0_mps2
        theta = math.asin(self.x0_mps2 / self.g_mps2)
        return math.asin(-y / (self.g_mps2 * math.cos(theta))), theta

    def scas_references(self) -> tuple[float, float]:
        phi_h, theta_h = self.hover_trim_attitude()
        phi = phi_h if self.scas_phi_ref_rad is None else self.scas_phi_ref_rad
        theta = theta_h if self.scas_theta_ref_rad is None else self.scas_theta_ref_rad
        return phi, theta

    def __post_init__(self) -> None:
        n = len(self.table_speeds_kt)
        spd = self.table_speeds_kt
        if n < 1 or any(b <= a for a, b in zip(spd, spd[1:], strict=False)):
            raise ValueError("table_speeds_kt must be strictly increasing")
        if self.table_speeds_kt[0] != 0.0:
            raise ValueError("table_speeds_kt must start at hover (0 kt)")
        for name in DERIVATIVE_NAMES:
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name} needs {n} values, one per table speed")
        if self.mass_kg <= 0 or min(self.actuator_lag_s) <= 0:
            raise ValueError("mass and actuator lags must be positive")


def generic_helicopter() -> HelicopterParams:
    """The default vehicle (`vehicle.model = "generic"`): the AH-1S-based model above."""
    return HelicopterParams()


# The airframe each ``vehicle.model`` flies, for its size and mass (geometry.body_shape):
# JSBSim's ah1s is the same AH-1S whose ah1s.xml the generic numbers come from. The plant
# itself is chosen by vehicle/plant.py.
VEHICLE_MODELS = {"generic": generic_helicopter, "jsbsim": generic_helicopter}


# ---------------------------------------------------------------------------------------------
# The packed parameter array read by the compiled plant
# ---------------------------------------------------------------------------------------------
def _inverse_inertia(p: HelicopterParams) -> np.ndarray:
    return np.linalg.inv(p.inertia_B).ravel()


# The array's layout, in order: (index name, entries, value). The value is the name of a
# HelicopterParams attribute (a field or a derived property, copied as it is) or a function of
# the parameters (a conversion). Every ``P_*`` index below is made from this one list, so an
# entry added anywhere shifts the ones after it and cannot be misnumbered; ``pack`` fills the
# array from it. After the last entry comes the variable-length table block, ``P_TABLE``.
PACKED_LAYOUT: tuple[tuple[str, int, str | Callable[[HelicopterParams], Any]], ...] = (
    ("P_MASS", 1, "mass_kg"),
    ("P_G", 1, "g_mps2"),
    ("P_RHO", 1, "rho_kg_m3"),
    ("P_I", 9, lambda p: p.inertia_B.ravel()),  # the inertia tensor, row-major
    ("P_IINV", 9, _inverse_inertia),  # its inverse, row-major
    ("P_TAU_T", 1, "thrust_lag_s"),
    ("P_TAU_F", 1, "flapping_lag_s"),
    ("P_COLL_GAIN", 1, "coll_gain_rad"),
    ("P_COLL_BIAS", 1, "coll_bias_rad"),
    ("P_LONG_GAIN", 1, "long_gain_rad"),
    ("P_LAT_GAIN", 1, "lat_gain_rad"),
    ("P_PED_GAIN", 1, "ped_gain_rad"),
    ("P_TR_BIAS", 1, "tr_bias_rad"),
    ("P_ACT_TAU", 4, "actuator_lag_s"),  # [long, lat, coll, ped]
    ("P_ACT_MIN", 4, "actuator_min"),
    ("P_ACT_MAX", 4, "actuator_max"),
    ("P_Z_COLL", 1, "Z_coll"),
    ("P_Y_TR", 1, "Y_tr"),
    ("P_L_LAT", 1, "L_lat"),
    ("P_L_TR", 1, "L_tr"),
    ("P_L_COLL", 1, "L_coll"),
    ("P_M_LONG", 1, "M_long"),
    ("P_M_COLL", 1, "M_coll"),
    ("P_M_TR", 1, "M_tr"),
    ("P_N_COLL", 1, "N_coll"),
    ("P_N_TR", 1, "N_tr"),
    ("P_N_LAT", 1, "N_lat"),
    ("P_TH0_REF", 1, "theta0_ref_rad"),
    ("P_THTR_REF", 1, "theta_tr_ref_rad"),
    ("P_TH0_ZERO", 1, "theta0_zero_thrust_rad"),
    ("P_FX", 1, "f_x_m2"),
    ("P_FY", 1, "f_y_m2"),
    ("P_FZ", 1, "f_z_m2"),
    ("P_SCAS_ON", 1, lambda p: 1.0 if p.scas_enabled else 0.0),
    ("P_SCAS_PITCH_ATT", 1, "scas_pitch_att"),
    ("P_SCAS_PITCH_RATE", 1, "scas_pitch_rate"),
    ("P_SCAS_ROLL_ATT", 1, "scas_roll_att"),
    ("P_SCAS_ROLL_RATE", 1, "scas_roll_rate"),
    ("P_SCAS_YAW_RATE", 1, "scas_yaw_rate"),
    ("P_SCAS_AUTH", 1, "scas_authority"),
    ("P_SCAS_PHI_REF", 1, lambda p: p.scas_references()[0]),
    ("P_SCAS_THETA_REF", 1, lambda p: p.scas_references()[1]),
    ("P_ZU_FADE", 1, lambda p: p.zu_fade_kt * KT_TO_MPS),  # m/s
    ("P_X0", 1, "x0_mps2"),
    ("P_Y0", 1, "y0_mps2"),
    ("P_NSPD", 1, lambda p: len(p.table_speeds_kt)),  # number of table speeds n
)


def _layout_slices() -> tuple[dict[str, slice], int]:
    slices: dict[str, slice] = {}
    at = 0
    for name, size, _ in PACKED_LAYOUT:
        if name in slices or size < 1:
            raise ValueError(f"PACKED_LAYOUT: {name} repeated or empty")
        slices[name] = slice(at, at + size)
        at += size
    return slices, at


# Each index name's entries in the packed array.
PACKED_SLICES, P_TABLE = _layout_slices()
# The table block at P_TABLE: n speeds (m/s), then for each DERIVATIVE_NAMES row its n values.
N_DERIV = len(DERIVATIVE_NAMES)
# Row indices into the table block (D_XU = 0, ...), for the compiled code: made from
# DERIVATIVE_NAMES as the P_* from PACKED_LAYOUT.
D_ROW = {name: i for i, name in enumerate(DERIVATIVE_NAMES)}

# The start index of each entry, for the compiled code (plain ints: numba folds them in).
P_MASS = PACKED_SLICES["P_MASS"].start
P_G = PACKED_SLICES["P_G"].start
P_RHO = PACKED_SLICES["P_RHO"].start
P_I = PACKED_SLICES["P_I"].start
P_IINV = PACKED_SLICES["P_IINV"].start
P_TAU_T = PACKED_SLICES["P_TAU_T"].start
P_TAU_F = PACKED_SLICES["P_TAU_F"].start
P_COLL_GAIN = PACKED_SLICES["P_COLL_GAIN"].start
P_COLL_BIAS = PACKED_SLICES["P_COLL_BIAS"].start
P_LONG_GAIN = PACKED_SLICES["P_LONG_GAIN"].start
P_LAT_GAIN = PACKED_SLICES["P_LAT_GAIN"].start
P_PED_GAIN = PACKED_SLICES["P_PED_GAIN"].start
P_TR_BIAS = PACKED_SLICES["P_TR_BIAS"].start
P_ACT_TAU = PACKED_SLICES["P_ACT_TAU"].start
P_ACT_MIN = PACKED_SLICES["P_ACT_MIN"].start
P_ACT_MAX = PACKED_SLICES["P_ACT_MAX"].start
P_Z_COLL = PACKED_SLICES["P_Z_COLL"].start
P_Y_TR = PACKED_SLICES["P_Y_TR"].start
P_L_LAT = PACKED_SLICES["P_L_LAT"].start
P_L_TR = PACKED_SLICES["P_L_TR"].start
P_L_COLL = PACKED_SLICES["P_L_COLL"].start
P_M_LONG = PACKED_SLICES["P_M_LONG"].start
P_M_COLL = PACKED_SLICES["P_M_COLL"].start
P_M_TR = PACKED_SLICES["P_M_TR"].start
P_N_COLL = PACKED_SLICES["P_N_COLL"].start
P_N_TR = PACKED_SLICES["P_N_TR"].start
P_N_LAT = PACKED_SLICES["P_N_LAT"].start
P_TH0_REF = PACKED_SLICES["P_TH0_REF"].start
P_THTR_REF = PACKED_SLICES["P_THTR_REF"].start
P_TH0_ZERO = PACKED_SLICES["P_TH0_ZERO"].start
P_FX = PACKED_SLICES["P_FX"].start
P_FY = PACKED_SLICES["P_FY"].start
P_FZ = PACKED_SLICES["P_FZ"].start
P_SCAS_ON = PACKED_SLICES["P_SCAS_ON"].start
P_SCAS_PITCH_ATT = PACKED_SLICES["P_SCAS_PITCH_ATT"].start
P_SCAS_PITCH_RATE = PACKED_SLICES["P_SCAS_PITCH_RATE"].start
P_SCAS_ROLL_ATT = PACKED_SLICES["P_SCAS_ROLL_ATT"].start
P_SCAS_ROLL_RATE = PACKED_SLICES["P_SCAS_ROLL_RATE"].start
P_SCAS_YAW_RATE = PACKED_SLICES["P_SCAS_YAW_RATE"].start
P_SCAS_AUTH = PACKED_SLICES["P_SCAS_AUTH"].start
P_SCAS_PHI_REF = PACKED_SLICES["P_SCAS_PHI_REF"].start
P_SCAS_THETA_REF = PACKED_SLICES["P_SCAS_THETA_REF"].start
P_ZU_FADE = PACKED_SLICES["P_ZU_FADE"].start
P_X0 = PACKED_SLICES["P_X0"].start
P_Y0 = PACKED_SLICES["P_Y0"].start
P_NSPD = PACKED_SLICES["P_NSPD"].start

D_XU = D_ROW["Xu"]
D_XW = D_ROW["Xw"]
D_ZU = D_ROW["Zu"]
D_ZW = D_ROW["Zw"]
D_MU = D_ROW["Mu"]
D_MW = D_ROW["Mw"]
D_MQ = D_ROW["Mq"]
D_MP = D_ROW["Mp"]
D_YV = D_ROW["Yv"]
D_LV = D_ROW["Lv"]
D_LP = D_ROW["Lp"]
D_LQ = D_ROW["Lq"]
D_NV = D_ROW["Nv"]
D_NP = D_ROW["Np"]
D_NR = D_ROW["Nr"]
D_LU = D_ROW["Lu"]
D_NU = D_ROW["Nu"]
D_YU = D_ROW["Yu"]


def table_row_slice(name: str, n_speeds: int) -> slice:
    """Where derivative ``name``'s n values sit in a packed array of ``n_speeds`` speeds."""
    start = P_TABLE + n_speeds * (1 + D_ROW[name])
    return slice(start, start + n_speeds)


@lru_cache(maxsize=64)
def pack(params: HelicopterParams) -> np.ndarray:
    """The flat float64 parameter array of ``params`` (cached; treat it as read-only)."""
    n = len(params.table_speeds_kt)
    P = np.zeros(P_TABLE + n * (1 + N_DERIV))
    for name, _, value in PACKED_LAYOUT:
        P[PACKED_SLICES[name]] = getattr(params, value) if isinstance(value, str) else value(params)
    P[P_TABLE : P_TABLE + n] = np.asarray(params.table_speeds_kt) * KT_TO_MPS
    for name in DERIVATIVE_NAMES:
        P[table_row_slice(name, n)] = getattr(params, name)
    P.setflags(write=False)
    return P


def packed_field_names() -> list[str]:
    """The dataclass's field names (for schema builders that validate `[vehicle]` keys)."""
    return [f.name for f in fields(HelicopterParams)]
