"""The helicopter (Sec. III.A): trim, linearisation against the data sheet, SCAS, response
signs, actuators, rigid-body kinematics.

Reference numbers come from docs/reference/helicopter-data.md (the data sheet) and
from matrices written out by hand in these tests.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from noeflight.frames import quat_to_euler
from noeflight.units import G0, KT_TO_MPS
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.linearize import (
    BODY_NAMES,
    RIGID_BODY,
    linearize,
    linearize_body,
    rigid_body_eigenvalues,
)
from noeflight.vehicle.model import (
    Helicopter,
    aero_force_moment_B,
    collective_for_thrust,
    control_moment_matrix,
    cyclic_for_disc_tilt,
    derivatives,
    disc_tilt_steady,
    rk4_step,
    scas_output,
    steady_specific_force_B,
    steady_specific_force_W,
    thrust_per_mass,
)
from noeflight.vehicle.params import DERIVATIVE_NAMES, HelicopterParams, generic_helicopter
from noeflight.vehicle.state import (
    COLL,
    LAT,
    LONG,
    N_STATE,
    PED,
    make_state,
    view,
)
from noeflight.vehicle.trim import TrimError, trim

GEN = generic_helicopter()
NO_SCAS = dataclasses.replace(GEN, scas_enabled=False)
DT = 0.01

# Data sheet, AH-1S hover eigenvalues
DATA_SHEET_HOVER_EIGS = np.array(
    [-11.9, -2.69, -0.29, -0.32, -0.027 + 0.358j, -0.027 - 0.358j, 0.044 + 0.401j, 0.044 - 0.401j]
)


def _zero_table(p: HelicopterParams) -> HelicopterParams:
    """The same airframe with every stability derivative and the fuselage drag removed."""
    zeros = {name: tuple(0.0 for _ in p.table_speeds_kt) for name in DERIVATIVE_NAMES}
    return dataclasses.replace(p, f_x_m2=0.0, f_y_m2=0.0, f_z_m2=0.0, **zeros)


def _fly(p, x0, stick, seconds):
    h = Helicopter(p)
    h.reset(x0)
    for _ in range(round(seconds / DT)):
        h.step(stick, DT)
    return h.x


# ---------------------------------------------------------------------------------- trim


@pytest.mark.parametrize("speed_kt", [0.0, 15.0, 40.0])
@pytest.mark.parametrize("p", [GEN, NO_SCAS], ids=["scas", "no_scas"])
def test_trim_residual_below_1e6(p, speed_kt):
    tr = trim(p, speed_kt * KT_TO_MPS)
    xd = derivatives(p, tr.x, tr.stick)
    assert np.max(np.abs(xd[3:])) < 1e-6
    assert tr.residual < 1e-6
    np.testing.assert_allclose(view(tr.x).v_W, [speed_kt * KT_TO_MPS, 0.0, 0.0], atol=1e-12)


def test_hover_trim_matches_data_sheet_rigging():
    tr = trim(GEN, 0.0)
    # theta0 = 0.22 coll + 0.14 at the data sheet's 15.2 deg; theta_tr 0.144 rad = -0.37 ped
    assert tr.actuators[COLL] == pytest.approx((math.radians(15.2) - 0.14) / 0.22, abs=1e-9)
    assert tr.actuators[PED] == pytest.approx(-0.144 / 0.37, abs=1e-9)
    # Bank balances the tail-rotor side force 5.20 * 0.144: g sin(phi) = -0.749 m/s^2
    assert tr.phi_rad == pytest.approx(math.asin(-5.20 * 0.144 / G0), abs=1e-9)
    assert tr.theta_rad == pytest.approx(0.0, abs=1e-9)
    # Thrust per mass then balances the rest of gravity
    assert view(tr.x).a_T == pytest.approx(math.sqrt(G0**2 - (5.20 * 0.144) ** 2), rel=1e-9)


def test_trim_with_heading_and_climb():
    psi, gamma, V = math.radians(120.0), math.radians(5.0), 15.0 * KT_TO_MPS
    tr = trim(GEN, V, heading_rad=psi, gamma_rad=gamma)
    assert tr.residual < 1e-6
    v = view(tr.x).v_W
    np.testing.assert_allclose(
        v, V * np.array([math.cos(psi) * math.cos(gamma), math.sin(psi) * math.cos(gamma),
                         -math.sin(gamma)]), atol=1e-12)  # fmt: skip
    assert quat_to_euler(view(tr.x).q_WB)[2] == pytest.approx(psi, abs=1e-12)
    # climbing needs more collective than level flight at the same speed
    assert tr.actuators[COLL] > trim(GEN, V, heading_rad=psi).actuators[COLL]


def test_trim_holds_in_flight():
    """Flying the 40 kt trim stick for 10 s stays on the steady flight (SCAS on: stable)."""
    tr = trim(GEN, 40.0 * KT_TO_MPS)
    x = _fly(GEN, tr.x, tr.stick, 10.0)
    np.testing.assert_allclose(view(x).v_W, view(tr.x).v_W, atol=1e-6)
    assert view(x).p_W[0] == pytest.approx(10.0 * 40.0 * KT_TO_MPS, abs=1e-4)


def test_trim_beyond_travel_is_refused():
    weak = dataclasses.replace(GEN, coll_gain_rad=0.05)  # not enough collective to hover
    with pytest.raises(TrimError):
        trim(weak, 0.0)


# ----------------------------------------------------------------- linearisation vs table

_ROW_OF = {"X": "u", "Y": "v", "Z": "w", "L": "p", "M": "q", "N": "r"}


@pytest.mark.parametrize("k, speed_kt", [(0, 0.0), (1, 20.0), (2, 40.0)])
def test_linearisation_reproduces_the_table(k, speed_kt):
    tr = trim(NO_SCAS, speed_kt * KT_TO_MPS)
    A, _ = linearize_body(NO_SCAS, tr.x, tr.stick)
    ix = {n: i for i, n in enumerate(BODY_NAMES)}
    for name in DERIVATIVE_NAMES:
        row = ix[_ROW_OF[name[0]]]
        col = ix[name[1]]
        table = getattr(NO_SCAS, name)[k]
        # within 1 % (the trim's small angle of attack moves u slightly off the table speed),
        # with a floor for the near-zero entries
        assert A[row, col] == pytest.approx(table, rel=0.01, abs=2e-4), name


def test_hover_rigid_body_block_equals_hand_matrix():
    """The plant's FD linearisation at hover against the 8x8 written out by hand: the table's
    derivatives, gravity at the trim bank phi0, and the 3-2-1 kinematics."""
    tr = trim(NO_SCAS, 0.0)
    A, _ = linearize_body(NO_SCAS, tr.x, tr.stick)
    p = NO_SCAS
    g, f0 = G0, tr.phi_rad
    c = {name: getattr(p, name)[0] for name in DERIVATIVE_NAMES}
    # columns: u v w p q r phi theta
    H = np.array(
        [
            [c["Xu"], 0, c["Xw"], 0, 0, 0, 0, -g],
            [0, c["Yv"], 0, 0, 0, 0, g * math.cos(f0), 0],
            [c["Zu"], 0, c["Zw"], 0, 0, 0, -g * math.sin(f0), 0],
            [0, c["Lv"], 0, c["Lp"], c["Lq"], 0, 0, 0],
            [c["Mu"], 0, c["Mw"], c["Mp"], c["Mq"], 0, 0, 0],
            [0, c["Nv"], 0, c["Np"], 0, c["Nr"], 0, 0],
            [0, 0, 0, 1, 0, 0, 0, 0],
            [0, 0, 0, 0, math.cos(f0), -math.sin(f0), 0, 0],
        ]
    )
    np.testing.assert_allclose(A[RIGID_BODY, RIGID_BODY], H, atol=1e-6)


def test_hover_eigenvalues_match_data_sheet_within_20_percent():
    ev = rigid_body_eigenvalues(NO_SCAS, *_hover_no_scas())
    assert len(ev) == 8
    used = set()
    for lam in ev:
        k = min(
            (j for j in range(8) if j not in used),
            key=lambda j: abs(lam - DATA_SHEET_HOVER_EIGS[j]),
        )
        used.add(k)
        ref = DATA_SHEET_HOVER_EIGS[k]
        assert abs(lam - ref) / abs(ref) < 0.20, (lam, ref)


def _hover_no_scas():
    tr = trim(NO_SCAS, 0.0)
    return tr.x, tr.stick


def test_unstable_pitch_oscillation_without_scas():
    """The classic hover instability: an oscillatory pair with positive real part, mostly in
    u, q and theta (the pitch-surge phugoid)."""
    x0, u0 = _hover_no_scas()
    A, _ = linearize_body(NO_SCAS, x0, u0)
    Arb = A[RIGID_BODY, RIGID_BODY]
    ev, vec = np.linalg.eig(Arb)
    k = int(np.argmax(ev.real))
    assert ev[k].real > 0.0 and abs(ev[k].imag) > 0.2
    # eigenvector scaled by state: theta (rad) and u (per 10 m/s) dominate over phi and v
    m = np.abs(vec[:, k])
    assert m[7] > m[6] and m[0] > m[1]
    # the whole linearisation has the same unstable pair (rotor/actuators do not feed back)
    full = np.linalg.eigvals(A)
    assert np.max(full.real) == pytest.approx(ev[k].real, abs=1e-9)


def test_unstable_without_scas_bounded_with_scas_in_flight():
    """A pitch-rate kick at hover: hands off, SCAS off diverges, SCAS on settles."""
    tr_off = trim(NO_SCAS, 0.0)
    tr_on = trim(GEN, 0.0)
    kick = np.zeros(N_STATE)
    kick[11] = 0.05  # q, rad/s
    x_on = _fly(GEN, tr_on.x + kick, tr_on.stick, 20.0)
    e_on = quat_to_euler(view(x_on).q_WB)
    assert abs(e_on[1] - tr_on.theta_rad) < math.radians(1.0)
    assert np.max(np.abs(view(x_on).omega_B)) < 0.01
    assert np.linalg.norm(view(x_on).v_W) < 1.0
    x_off = _fly(NO_SCAS, tr_off.x + kick, tr_off.stick, 40.0)
    assert np.linalg.norm(view(x_off).v_W) > 5.0 * np.linalg.norm(view(x_on).v_W)


@pytest.mark.parametrize("speed_kt", [0.0, 20.0, 40.0])
def test_scas_on_is_stable(speed_kt):
    tr = trim(GEN, speed_kt * KT_TO_MPS)
    A, _ = linearize_body(GEN, tr.x, tr.stick)
    ev = np.linalg.eigvals(A)
    # psi and the three positions are neutral (exact zeros); everything else is stable
    ev = ev[np.argsort(-ev.real)]
    np.testing.assert_allclose(ev[:4], 0.0, atol=1e-9)
    assert np.all(ev[4:].real < -0.05)


# --------------------------------------------------------------------------- SCAS


def test_scas_output_signs_and_authority():
    tr = trim(GEN, 0.0)
    x = tr.x.copy()
    x[10:13] = [0.1, 0.1, 0.1]  # p, q, r
    d = scas_output(GEN, x)
    # q > 0 (nose up) -> forward stick; p > 0 -> left stick; r > 0 -> left pedal
    assert d[LONG] == pytest.approx(0.727 * 0.1, rel=1e-9)
    assert d[LAT] == pytest.approx(-0.096 * 0.1, rel=1e-9)
    assert d[PED] == pytest.approx(-0.33 * 0.1, rel=1e-9)
    assert d[COLL] == 0.0
    x[10:13] = [5.0, -5.0, 5.0]
    np.testing.assert_allclose(scas_output(GEN, x), [-0.2, -0.2, 0.0, -0.2])
    np.testing.assert_array_equal(scas_output(NO_SCAS, x), np.zeros(4))


# ---------------------------------------------------------------------- response signs


@pytest.mark.parametrize("p", [GEN, NO_SCAS], ids=["scas", "no_scas"])
def test_response_signs(p):
    tr = trim(p, 0.0)  # heading north
    e0 = np.array([tr.phi_rad, tr.theta_rad, 0.0])

    def after(channel, delta, seconds):
        stick = tr.stick.copy()
        stick[channel] += delta
        x = _fly(p, tr.x, stick, seconds)
        return view(x), quat_to_euler(view(x).q_WB) - e0

    s, e = after(LONG, 0.1, 1.0)
    assert e[1] < -math.radians(1.0)  # forward stick: nose down
    s, e = after(LONG, 0.1, 3.0)
    assert s.v_W[0] > 0.5  # ... and accelerates north
    s, _ = after(COLL, 0.05, 1.0)
    assert s.v_W[2] < -0.3  # more collective: climbs (v_D < 0)
    s, e = after(PED, 0.05, 0.5)
    assert s.omega_B[2] > 0.0 and e[2] > 0.0  # right pedal: yaw right
    s, e = after(LAT, 0.05, 0.3)
    assert s.omega_B[0] > 0.0 and e[0] > 0.0  # right stick: roll right


# ----------------------------------------------------------------------- actuators


def test_actuator_lags_and_travel_limits():
    tr = trim(NO_SCAS, 0.0)
    stick = tr.stick.copy()
    stick[LONG] = 0.5
    stick[COLL] = 0.9
    x = _fly(NO_SCAS, tr.x, stick, 0.05)
    act = view(x).actuators

    # one time constant: 63.2 % of the step (cyclic 0.05 s); collective 0.1 s: 39.3 %. RK4 on
    # a first-order lag multiplies the error by 1 - z + z^2/2 - z^3/6 + z^4/24 per step, z = dt/tau
    def rk4_factor(z):
        return 1.0 - z + z**2 / 2.0 - z**3 / 6.0 + z**4 / 24.0

    assert act[LONG] == pytest.approx(0.5 * (1.0 - math.exp(-1.0)), abs=1e-5)
    assert act[LONG] == pytest.approx(0.5 * (1.0 - rk4_factor(0.2) ** 5), abs=1e-12)
    c0 = tr.actuators[COLL]
    assert act[COLL] == pytest.approx(c0 + (0.9 - c0) * (1.0 - math.exp(-0.5)), abs=1e-5)
    assert act[COLL] == pytest.approx(c0 + (0.9 - c0) * (1.0 - rk4_factor(0.1) ** 5), abs=1e-12)
    # beyond the travel: the actuator approaches the stop and never passes it
    stick = tr.stick.copy()
    stick[LAT] = 7.0
    stick[PED] = -7.0
    h = Helicopter(NO_SCAS)
    h.reset(tr.x)
    peak_lat, low_ped = 0.0, 0.0
    for _ in range(100):
        a = view(h.step(stick, DT)).actuators
        peak_lat, low_ped = max(peak_lat, a[LAT]), min(low_ped, a[PED])
    assert peak_lat <= 1.0 and low_ped >= -1.0
    assert peak_lat == pytest.approx(1.0, abs=1e-6) and low_ped == pytest.approx(-1.0, abs=1e-6)


def test_flapping_and_thrust_lags():
    tr = trim(NO_SCAS, 0.0)
    tau_f = NO_SCAS.flapping_lag_s
    assert tau_f == pytest.approx(16.0 / (5.2 * 324.0 * 2.0 * math.pi / 60.0))
    x = tr.x.copy()
    x[16] = 0.4  # actuator long at 0.4 (held: stick 0.4)
    stick = tr.stick.copy()
    stick[LONG] = 0.4
    xd = derivatives(NO_SCAS, x, stick)
    assert xd[14] == pytest.approx(0.17 * 0.4 / tau_f, rel=1e-12)  # a1 towards 0.17 * long
    x = tr.x.copy()
    x[13] = 0.0  # a_T collapsed: recovers at 1 / tau_T towards the steady thrust
    xd = derivatives(NO_SCAS, x, tr.stick)
    assert xd[13] == pytest.approx(view(tr.x).a_T / 0.136, rel=1e-12)


# ---------------------------------------------------------------- rigid body, kinematics


def test_free_fall_with_zero_thrust_accelerates_at_g():
    p = _zero_table(NO_SCAS)
    coll0 = collective_for_thrust(p, 0.0)
    assert thrust_per_mass(p, coll0) == pytest.approx(0.0, abs=1e-12)
    stick = np.array([0.0, 0.0, coll0, 0.0])  # ped 0: tail-rotor pitch 0, no side force
    x0 = make_state(p_W=(0, 0, -100.0), a_T=0.0, actuators=stick)
    xd = derivatives(p, x0, stick)
    np.testing.assert_allclose(xd[3:6], [0.0, 0.0, G0], atol=1e-12)
    x = _fly(p, x0, stick, 2.0)
    assert view(x).v_W[2] == pytest.approx(2.0 * G0, rel=1e-12)
    assert view(x).p_W[2] == pytest.approx(-100.0 + 0.5 * G0 * 4.0, rel=1e-12)
    # with the stability derivatives on, vertical damping Zw = -0.321 slows the fall
    x = _fly(NO_SCAS, x0, stick, 2.0)
    assert 0.0 < view(x).v_W[2] < 2.0 * G0


def _rigged_rest_state(p, omega):
    """At rest with the hover rigging (control moments zero), a_T = 0, given body rates."""
    _, ref = control_moment_matrix(p)
    return make_state(omega_B=omega, a_T=0.0, actuators=ref), ref


def test_euler_equations_gyroscopic_term():
    p = _zero_table(NO_SCAS)
    omega = np.array([0.3, -0.2, 0.1])
    x, ref = _rigged_rest_state(p, omega)
    xd = derivatives(p, x, ref)
    Ixx, Iyy, Izz = p.Ixx_kg_m2, p.Iyy_kg_m2, p.Izz_kg_m2
    expected = [
        (Iyy - Izz) / Ixx * omega[1] * omega[2],
        (Izz - Ixx) / Iyy * omega[2] * omega[0],
        (Ixx - Iyy) / Izz * omega[0] * omega[1],
    ]
    np.testing.assert_allclose(xd[10:13], expected, rtol=1e-12, atol=1e-15)


def test_constant_yaw_rate_turns_the_heading_and_keeps_unit_quaternion():
    p = _zero_table(NO_SCAS)
    x, ref = _rigged_rest_state(p, [0.0, 0.0, 0.5])
    x = _fly(p, x, ref, 2.0)
    assert quat_to_euler(view(x).q_WB)[2] == pytest.approx(1.0, abs=1e-10)
    assert np.linalg.norm(view(x).q_WB) == pytest.approx(1.0, abs=1e-14)


def test_quaternion_norm_stays_one_in_a_tumble():
    x, ref = _rigged_rest_state(NO_SCAS, [2.0, -1.5, 1.0])
    x[13] = G0
    rng = np.random.default_rng(1)
    for _ in range(300):
        stick = ref + rng.uniform(-0.5, 0.5, 4)
        x = rk4_step(NO_SCAS, x, stick, DT)
        assert abs(np.linalg.norm(view(x).q_WB) - 1.0) < 1e-14


# -------------------------------------------------------------------- helpers for the autopilot

KT20 = 20.0 * KT_TO_MPS  # 10.2889 m/s, the table's second speed


def test_aero_u_integrals_by_hand():
    """The u-parts are closed-form integrals of the piecewise-linear table (trapezoids)."""
    # X at 20 kt: the rotor part's drag compensation cancels the fuselage drag, so the total
    # is the integral of the table's Xu: (-0.0056 - 0.0129) / 2 * 10.2889
    f, m = aero_force_moment_B(GEN, (KT20, 0.0, 0.0))
    assert f[0] == pytest.approx(-0.00925 * KT20, rel=1e-12)
    assert m[1] == pytest.approx(0.040 * KT20, rel=1e-12)  # Mu: (0.039 + 0.041) / 2
    assert f[2] == pytest.approx(-0.10325 * KT20, rel=1e-12)  # Zu: (-0.0035 - 0.203) / 2
    # Beyond 40 kt: Zu fades to zero over 20 kt, so Z saturates at
    # -0.10325 s - 0.179 s - 0.155 s / 2 (s = 10.2889 m/s) for every speed past 60 kt
    z_sat = (-0.10325 - 0.179 - 0.0775) * KT20
    for kt in (60.0, 100.0):
        f, _ = aero_force_moment_B(GEN, (kt * KT_TO_MPS, 0.0, 0.0))
        assert f[2] == pytest.approx(z_sat, rel=1e-12)
    # ... and the fuselage drag grows quadratically past the table: at 60 kt,
    # int Xu + k (s2^2 / 2 + s2 (U - s2)) - k U^2 / 2 with k = rho f_x / m, s2 = 40 kt
    U, s2 = 60.0 * KT_TO_MPS, 2.0 * KT20
    k = GEN.rho_kg_m3 * GEN.f_x_m2 / GEN.mass_kg
    int_xu = (-0.00925 - 0.0156) * KT20 + (-0.0183) * (U - s2)
    expected = int_xu + k * (0.5 * s2**2 + s2 * (U - s2)) - 0.5 * k * U**2
    f, _ = aero_force_moment_B(GEN, (U, 0.0, 0.0))
    assert f[0] == pytest.approx(expected, rel=1e-12)
    assert f[0] < int_xu  # more drag than the held derivative alone
    # Rearward flight: X and M odd, Z mirrored with a slope continuous through hover
    fb, mb = aero_force_moment_B(GEN, (-KT20, 0.0, 0.0))
    assert fb[0] == pytest.approx(0.00925 * KT20, rel=1e-12)
    assert mb[1] == pytest.approx(-0.040 * KT20, rel=1e-12)
    assert fb[2] == pytest.approx(-0.10325 * KT20 - 2.0 * (-0.0035) * KT20, rel=1e-12)


def test_aero_rate_and_cross_terms_by_hand():
    """Coefficients at the airspeed |V| times their variable; fuselage drag on v and w."""
    v, w, p, q, r = 1.0, -0.5, 0.1, -0.2, 0.3
    u = KT20  # airspeed slightly above 20 kt: interpolate at |V|
    V = math.sqrt(u * u + v * v + w * w)
    t = (V - KT20) / KT20  # weight towards the 40 kt column

    def c(name):
        col = getattr(GEN, name)
        return col[1] * (1 - t) + col[2] * t

    f, m = aero_force_moment_B(GEN, (u, v, w), (p, q, r))
    half_rho_m = 0.5 * GEN.rho_kg_m3 / GEN.mass_kg
    assert f[1] == pytest.approx(c("Yv") * v - half_rho_m * GEN.f_y_m2 * v * abs(v), rel=1e-12)
    assert m[0] == pytest.approx(c("Lv") * v + c("Lp") * p + c("Lq") * q, rel=1e-12)
    assert m[2] == pytest.approx(c("Nv") * v + c("Np") * p + c("Nr") * r, rel=1e-12)
    f0, m0 = aero_force_moment_B(GEN, (u, 0.0, 0.0))
    assert m[1] - m0[1] == pytest.approx(c("Mw") * w + c("Mq") * q + c("Mp") * p, rel=1e-9)
    assert f[2] - f0[2] == pytest.approx(
        c("Zw") * w - half_rho_m * GEN.f_z_m2 * w * abs(w), rel=1e-9
    )


def test_control_moment_matrix_matches_the_plant():
    p = _zero_table(NO_SCAS)
    G, ref = control_moment_matrix(p)
    # the rigging reference: theta0 15.2 deg, theta_tr 0.144 rad
    assert 0.22 * ref[COLL] + 0.14 == pytest.approx(math.radians(15.2))
    assert -0.37 * ref[PED] == pytest.approx(0.144)
    rng = np.random.default_rng(3)
    for _ in range(5):
        act = ref + rng.uniform(-0.2, 0.2, 4)
        x = make_state(a_T=0.0, a1=0.17 * act[LONG], b1=0.14 * act[LAT], actuators=act)
        xd = derivatives(p, x, act)
        np.testing.assert_allclose(xd[10:13], G @ (act - ref), rtol=1e-9, atol=1e-12)
    # hand values per unit stick: M_long 0.17 * -26.5; L_lat 0.14 * 145.8; N_ped -0.37 * -9.89
    assert G[1, LONG] == pytest.approx(-4.505)
    assert G[0, LAT] == pytest.approx(20.412)
    assert G[2, PED] == pytest.approx(3.6593)


def test_steady_specific_force_balances_gravity_at_trim():
    for kt in (0.0, 20.0, 40.0):
        tr = trim(GEN, kt * KT_TO_MPS)
        s = view(tr.x)
        a = tr.actuators
        f_W = steady_specific_force_W(
            GEN, s.v_W, s.q_WB, a[COLL], 0.17 * a[LONG], 0.14 * a[LAT], a[PED]
        )
        np.testing.assert_allclose(f_W, [0.0, 0.0, -G0], atol=1e-9)
        a1, b1 = disc_tilt_steady(GEN, a[LONG], a[LAT])
        assert (s.a1, s.b1) == pytest.approx((a1, b1), abs=1e-15)
        assert cyclic_for_disc_tilt(GEN, a1, b1) == pytest.approx((a[LONG], a[LAT]), abs=1e-15)
        f_B = steady_specific_force_B(GEN, s.v_B, a[COLL], a1, b1, a[PED])
        np.testing.assert_allclose(s.R_WB @ f_B, f_W, atol=1e-12)


def test_raw_linearisation_b_matrix():
    tr = trim(NO_SCAS, 0.0)
    _, B = linearize(NO_SCAS, tr.x, tr.stick)
    # stick -> actuator rate 1/tau; nothing else moves instantaneously
    np.testing.assert_allclose(B[16:20], np.diag([20.0, 20.0, 10.0, 20.0]), rtol=1e-6)
    np.testing.assert_allclose(B[:16], 0.0, atol=1e-9)


# ---------------------------------------------------------------------- state and shape


def test_state_layout_round_trip():
    x = make_state(p_W=(1, 2, -3), v_W=(4, 5, 6), q_WB=(2, 0, 0, 0), omega_B=(0.1, 0.2, 0.3),
                   a_T=9.0, a1=0.01, b1=-0.02, actuators=(0.1, -0.2, 0.6, 0.3))  # fmt: skip
    s = view(x)
    np.testing.assert_array_equal(s.p_W, [1, 2, -3])
    np.testing.assert_array_equal(s.v_W, [4, 5, 6])
    np.testing.assert_array_equal(s.q_WB, [1, 0, 0, 0])
    np.testing.assert_array_equal(s.omega_B, [0.1, 0.2, 0.3])
    assert (s.a_T, s.a1, s.b1, s.h) == (9.0, 0.01, -0.02, 3.0)
    np.testing.assert_array_equal(s.actuators, [0.1, -0.2, 0.6, 0.3])
    with pytest.raises(ValueError):
        Helicopter(GEN).reset(np.zeros(5))


def test_body_shape_dimensions():
    b = body_shape(GEN)
    assert b.rotor_radius_m == pytest.approx(6.7056)  # 44 ft diameter
    fus_len = b.fuselage_a_B[0] - b.fuselage_b_B[0] + 2.0 * b.fuselage_radius_m
    assert fus_len == pytest.approx(13.59, abs=0.01)  # 44 ft 7 in
    height = -b.rotor_center_B[2] + b.skid_below_cg_m
    assert height == pytest.approx(4.1, abs=0.15)  # 13 ft 5 in to the rotor head
    assert b.half_width_m == pytest.approx(6.7056 + 0.1016, abs=1e-3)


def test_same_input_same_result_bit_for_bit():
    tr = trim(GEN, 15.0 * KT_TO_MPS)
    stick = tr.stick + np.array([0.05, -0.03, 0.02, 0.01])
    a = _fly(GEN, tr.x, stick, 3.0)
    b = _fly(GEN, tr.x, stick, 3.0)
    np.testing.assert_array_equal(a, b)
