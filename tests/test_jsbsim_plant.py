"""JSBSim's AH-1S behind the Plant interface: frames, rigging, identification, flight.

Reference numbers: docs/reference/helicopter-data.md (the data sheet), obtained there
independently by central differences on JSBSim 1.3.3's ah1s.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from noeflight.control.command import PathCommand
from noeflight.frames import euler_to_quat, quat_to_euler
from noeflight.sim.openair import fly_demo, fly_open_air
from noeflight.vehicle import identify
from noeflight.vehicle.describe import REFERENCE_HOVER_EIGENVALUES
from noeflight.vehicle.jsbsim_plant import JSBSimOptions
from noeflight.vehicle.model import Helicopter
from noeflight.vehicle.plant import Plant, start_plant
from noeflight.vehicle.state import COLL, LAT, LONG, PED, SL_OMEGA, SL_P, SL_Q, SL_V, make_state


@pytest.fixture(scope="module")
def ident():
    return identify.identification()


def _flat(n, e):
    return np.zeros_like(np.asarray(n, dtype=float))


def test_both_plants_satisfy_the_protocol(ident):
    assert isinstance(Helicopter(), Plant)
    assert isinstance(identify.jsbsim_plant(ident=ident), Plant)


def test_state_written_is_the_state_read_back(ident):
    """The one conversion place: a state written as JSBSim's initial condition reads back
    (position, velocity in W, attitude, body rates) to rounding."""
    plant = identify.jsbsim_plant(ident=ident, ground_height=_flat)
    q = euler_to_quat(0.1, -0.05, 2.0)
    x = make_state(
        p_W=(120.0, -340.0, -35.0),
        v_W=(5.0, -3.0, 0.5),
        q_WB=q,
        omega_B=(0.02, -0.01, 0.03),
        actuators=(0.1, -0.2, 0.55, 0.05),
    )
    plant.reset(x)
    y = plant.x
    np.testing.assert_allclose(y[SL_P], x[SL_P], atol=1e-6)
    np.testing.assert_allclose(y[SL_V], x[SL_V], atol=1e-9)
    np.testing.assert_allclose(quat_to_euler(y[SL_Q]), quat_to_euler(x[SL_Q]), atol=1e-9)
    np.testing.assert_allclose(y[SL_OMEGA], x[SL_OMEGA], atol=1e-6)
    # the actuators settled on the written positions (JSBSim's lag filters)
    np.testing.assert_allclose(y[16:20], x[16:20], atol=1e-6)


def test_rigging_gives_the_blade_angles_jsbsims_controls_compute(ident):
    """Sticks mapped through the rigging: JSBSim's own rotor_control.xml turns the commands
    into the blade angles the project's stick means (collective mixing taken out)."""
    plant = identify.jsbsim_plant(ident=ident, ground_height=_flat)
    x = make_state(p_W=(0.0, 0.0, -30.0))
    rig = plant.rigging
    for stick in ([0.3, -0.4, 0.6, 0.2], [-0.5, 0.5, 0.45, -0.3]):
        plant.settle(x, np.array(stick))
        got = (
            plant.property("propulsion/engine/collective-ctrl-rad"),
            plant.property("propulsion/engine/longitudinal-ctrl-rad"),
            plant.property("propulsion/engine/lateral-ctrl-rad"),
            plant.property("propulsion/engine[1]/antitorque-ctrl-rad"),
        )
        np.testing.assert_allclose(got, rig.blade_angles(stick), atol=1e-7)
    # by hand, from the data sheet's affine maps: collective 0.22 c + 0.14
    assert rig.blade_angles([0, 0, 0.5, 0])[0] == pytest.approx(0.25)


def test_identified_hover_matches_the_data_sheet(ident):
    hover = ident.hover
    assert hover.residual < 1e-6
    # the hover trim is the project stick's zero cyclic and pedal (the rigging's references)
    assert max(abs(hover.stick[LONG]), abs(hover.stick[LAT]), abs(hover.stick[PED])) < 1e-6
    # data sheet: hover trim collective cmd ~0.575 (15.2 deg), theta ~-0.4 deg, phi ~-2.8 deg,
    # tail rotor 0.144 rad; trim sticks elevator -0.156 (nonlinear sticks there), rudder 0.39
    assert hover.stick[COLL] == pytest.approx(0.575, abs=0.01)
    assert math.degrees(hover.theta_rad) == pytest.approx(-0.4, abs=0.3)
    assert math.degrees(hover.phi_rad) == pytest.approx(-2.8, abs=0.3)
    assert hover.blade_angles_rad[3] == pytest.approx(0.144, abs=0.003)
    assert hover.jsbsim_commands[3] == pytest.approx(0.39, abs=0.01)


def test_identified_eigenvalues_and_derivatives_match_the_data_sheet(ident):
    ev = np.array([complex(*e) for e in ident.hover_eigenvalues])
    ref = np.array(REFERENCE_HOVER_EIGENVALUES)
    for r in ref:  # each reference eigenvalue has an identified one near it
        assert np.min(np.abs(ev - r)) < 0.1 + 0.02 * abs(r), (r, ev)
    d = ident.derivatives
    # data sheet columns hover / 20 / 40 kt
    np.testing.assert_allclose(d["Lp"], (-12.31, -12.06, -12.25), rtol=0.03)
    np.testing.assert_allclose(d["Mq"], (-2.227, -2.304, -2.432), rtol=0.03)
    np.testing.assert_allclose(d["Zw"], (-0.321, -0.439, -0.664), rtol=0.05)
    np.testing.assert_allclose(d["Nr"], (-0.308, -0.428, -0.638), rtol=0.05)
    np.testing.assert_allclose(d["Zu"][1:], (-0.203, -0.155), rtol=0.05)
    m = identify.autopilot_model(ident)
    # hover control derivatives per rad of blade angle (data sheet table)
    assert m.Z_coll == pytest.approx(-98.2, rel=0.03)
    assert m.L_lat == pytest.approx(145.8, rel=0.03)
    assert m.M_long == pytest.approx(-26.5, rel=0.03)
    assert m.N_tr == pytest.approx(-9.89, rel=0.05)
    assert m.N_coll == pytest.approx(11.3, rel=0.05)
    # actuator lags (rotor_control.xml: c1 = 10 / 20 per s -> 0.1 s / 0.05 s)
    np.testing.assert_allclose(m.actuator_lag_s, (0.05, 0.05, 0.1, 0.05), rtol=0.1)


def test_identification_is_cached_and_read_back(ident):
    again = identify._from_json(identify._to_json(ident))
    assert again == ident
    path = identify.cache_dir() / f"jsbsim-{ident.model_name}-{ident.key}.json"
    assert path.is_file()


def _hold(t, x):
    """Hover over the origin at 15 m as the path feeder ends a route: the speed towards the
    point is its distance / 4 s (PathFeederParams.stop_time_s)."""
    d = math.hypot(x[0], x[1])
    return PathCommand(end_ne=(0.0, 0.0), speed_mps=d / 4.0, gamma_rad=0.0, r_zd_m=-15.0)


def test_hover_and_a_short_leg_on_jsbsim_in_under_a_minute():
    """CI: 30 s of hover, then a 20 s leg north at 15 kt (towards a point 1 km away), with
    the same autopilot as the generic model flies, on the JSBSim plant identified above."""
    wall0 = time.perf_counter()
    start = start_plant(_Vehicle(), 0.0, 0.0, (0.0, 0.0, -15.0), _flat)
    log = fly_open_air(start.x0, _hold, 30.0, plant=start.plant)
    drift = np.hypot(log["north_m"], log["east_m"])
    assert drift.max() < 0.5
    assert np.max(np.abs(log["h_m"] - 15.0)) < 0.5
    assert np.max(np.abs(log["phi_deg"])) < 6.0
    x_end = start.plant.x
    leg = PathCommand(end_ne=(1000.0, 0.0), speed_mps=7.7, gamma_rad=0.0, r_zd_m=-15.0)
    log2 = fly_open_air(x_end, lambda t, x: leg, 20.0, plant=start.plant)
    assert log2["north_m"][-1] > 110.0  # 20 s at up to 7.7 m/s from hover
    assert log2["speed_mps"][-1] == pytest.approx(7.7, abs=0.3)
    assert np.max(np.abs(log2["east_m"])) < 1.0  # the track stays on the line
    assert np.max(np.abs(log2["h_m"] - 15.0)) < 1.0
    assert time.perf_counter() - wall0 < 60.0


def test_same_start_same_flight_bit_for_bit():
    runs = []
    for _ in range(2):
        start = start_plant(_Vehicle(), 5.0, 0.3, (10.0, 20.0, -12.0), _flat)
        cmd = PathCommand(end_ne=(80.0, 50.0), speed_mps=5.0, gamma_rad=0.0, r_zd_m=-12.0)
        log = fly_open_air(start.x0, lambda t, x, c=cmd: c, 4.0, plant=start.plant)
        runs.append(np.column_stack([log[c] for c in ("north_m", "east_m", "h_m", "phi_deg")]))
    assert np.array_equal(runs[0], runs[1])


def test_ground_height_is_written_every_step(ident):
    """The world's ground under the aircraft becomes JSBSim's terrain elevation."""

    def slope(n, e):
        return 0.05 * np.asarray(n, dtype=float) + 2.0

    plant = identify.jsbsim_plant(ident=ident, ground_height=slope)
    x = identify.start(plant, 10.0, 0.0, (0.0, 0.0, -30.0))
    stick = x[16:20].copy()
    for _ in range(50):
        x = plant.step(stick, 0.01)
    terrain_m = plant.property("position/terrain-elevation-asl-ft") * 0.3048
    # written before the last JSBSim step, from the position then (<= 0.06 m earlier)
    assert terrain_m == pytest.approx(slope(x[0], 0.0), abs=0.01)
    agl_m = plant.property("position/h-agl-ft") * 0.3048
    assert agl_m == pytest.approx(-x[2] - terrain_m, abs=0.01)


def test_jsbsim_scas_key_flies_the_hover():
    start = start_plant(_Vehicle(jsbsim_scas=True), 0.0, 0.0, (0.0, 0.0, -15.0), _flat)
    assert start.model.scas_enabled
    assert start.plant.property("ap/afcs/pitch-channel-active-norm") == 1.0
    log = fly_open_air(start.x0, _hold, 15.0, plant=start.plant)
    # measured 1.0 m (east): the AFCS clips each term, the model's SCAS their sum
    assert np.max(np.hypot(log["north_m"], log["east_m"])) < 1.5
    assert np.max(np.abs(log["h_m"] - 15.0)) < 0.5


@pytest.mark.slow
def test_open_air_demo_on_jsbsim(tmp_path):
    """``noe openair --plant jsbsim --figures``: the generic model's demo thresholds
    (tests/test_openair.py) hold on JSBSim too (measured: cross-track RMS 0.06 m on the
    straight legs, altitude error 0.44 m at most, hover end 0.01 m, hover-turn 0.02 deg)."""
    import json

    from typer.testing import CliRunner

    from noeflight.cli import app

    r = CliRunner().invoke(
        app, ["openair", "--plant", "jsbsim", "--figures", "--out", str(tmp_path)]
    )
    assert r.exit_code == 0, r.output
    f = json.loads(r.output[r.output.index("{") :])
    assert f["plant"] == "jsbsim"
    assert f["cross_track_rms_straight_m"] < 1.0
    assert f["alt_err_max_m"] < 0.5
    assert f["max_bank_deg"] <= 30.0
    assert f["end_hover_error_m"] < 1.0
    assert f["hover_turn_heading_error_deg"] < 3.0
    assert f["hover_turn_drift_m"] < 2.0
    assert f["hover_turn_alt_err_max_m"] < 0.3
    log, _ = fly_demo(model="jsbsim")
    assert (tmp_path / "openair.parquet").is_file()
    assert log["h_m"].max() - log["h_m"].min() > 9.5  # the climb was flown


class _Vehicle:
    model = "jsbsim"

    def __init__(self, jsbsim_scas: bool = False):
        self.jsbsim_scas = jsbsim_scas


def test_options_default_off():
    assert JSBSimOptions().scas is False


def test_scenario_keys_choose_the_plant_and_refuse_nonsense():
    from noeflight.scenario import ScenarioError
    from noeflight.scenario.load import load_scenario

    sc = load_scenario("fig6", ["vehicle.model=jsbsim", "vehicle.jsbsim_scas=true"])
    assert sc.vehicle.model == "jsbsim" and sc.vehicle.jsbsim_scas
    assert load_scenario("fig6").vehicle.model == "generic"  # the default keeps its name
    with pytest.raises(ScenarioError) as info:
        load_scenario("fig6", ["vehicle.model=xplane"])
    assert "vehicle.model" in str(info.value)
    with pytest.raises(ScenarioError) as info:
        load_scenario("fig6", ["vehicle.jsbsim_scas=true"])
    assert "jsbsim_scas" in str(info.value)


@pytest.mark.parametrize("speed_kt", [0.0, 20.0, 40.0])
def test_the_frozen_trim_holds_when_flown(ident, speed_kt):
    """The trim found on JSBSim's frozen accelerations is a trim of the flying JSBSim: held
    open loop for 1 s (the hover is unstable, its slowest divergence ~0.04/s), the velocity
    and attitude hardly move, and the rotor stays at governed rpm. Vertically the rotor's
    rpm sags after the airborne start (the governor's integral gain is 0.0012 per rpm s:
    ~322 -> 320 rpm, 1 % of thrust; measured 0.098 m/s of sink in the hover's 1 s)."""
    plant = identify.jsbsim_plant(ident=ident, ground_height=_flat)
    x0 = identify.start(plant, speed_kt * 0.514444, 0.0, (0.0, 0.0, -30.48))
    stick = x0[16:20].copy()
    for _ in range(100):
        x = plant.step(stick, 0.01)
    assert np.max(np.abs(x[SL_V][:2] - x0[SL_V][:2])) < 0.05
    assert abs(x[SL_V][2] - x0[SL_V][2]) < 0.15
    att = np.degrees(quat_to_euler(x[SL_Q]) - quat_to_euler(x0[SL_Q]))
    assert np.max(np.abs(att)) < 0.3
    assert plant.rotor_rpm == pytest.approx(324.0, abs=5.0)  # measured 320.1 rpm at hover


def test_the_identified_model_trims_where_jsbsim_does(ident):
    """The autopilot's model, trimmed by the generic trim routine, sits near JSBSim's own
    trims at 20 and 40 kt (collective, cyclic, pedal within a few hundredths of travel;
    attitude within 0.2 deg): the derivative tables, Lu, Nu and Yu included, carry the trim
    changes with speed; at hover the force offsets x0, y0 give JSBSim's attitude exactly.
    (A finite Lock number: the generic trim integrates the flapping.)"""
    from dataclasses import replace

    from noeflight.vehicle.trim import trim

    m = replace(identify.autopilot_model(ident), lock_number=1e6)
    for tp in ident.trims:
        tr = trim(m, tp.speed_kt * 0.514444)
        np.testing.assert_allclose(tr.actuators, tp.stick, atol=0.06)
        assert math.degrees(abs(tr.phi_rad - tp.phi_rad)) < 0.2
        assert math.degrees(abs(tr.theta_rad - tp.theta_rad)) < 0.2


def test_closed_loop_on_jsbsim_same_seed_same_flight():
    """The whole loop (sensor, database, guidance, autopilot, JSBSim) twice: the same log."""
    from noeflight.scenario.load import load_scenario
    from noeflight.sim.loop import fly

    sc = load_scenario("fig7", ["vehicle.model=jsbsim", "flight.max_time_s=12"])
    a, b = fly(sc), fly(sc)
    assert a.summary["outcome"] == "timeout"
    for c in ("north_m", "east_m", "h_m", "phi_deg", "stick_long"):
        assert np.array_equal(a.column(c), b.column(c)), c
