"""The envelope procedure, Eqs. (6)-(16) and Steps 1-4, case by case as Fig. 5 a-g draws it.

Hand-computation set-up shared by the cases (unless a test says otherwise):
tau_v = 1 s, a_zd = -10 m/s^2 (inside [A_min, A_max], so Step 1 keeps a_zc = -10),
v_Hd = (10, 0) m/s, so ||v_Hd||^2 = 100.
Two limit sets that both give the Eq. (12) horizontal limit 5 m/s^2, so V_Hmax = 5 m/s
(Eq. 13, tau_v = 1):
  PHI: A_max = 12.5, phi_max = atan(0.5): min(sqrt(12.5^2 - 10^2) = 7.5, 10 * 0.5 = 5) = 5
       (the bank limit binds);
  MAG: A_max = sqrt(125), phi_max = 60 deg: min(sqrt(125 - 100) = 5, 10 tan 60 = 17.3) = 5
       (the magnitude limit binds).
Eq. (15)-(16): k = (dot +- Delta) / 100, Delta^2 = dot^2 - 100 (||v_H||^2 - 25).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from noeflight.control.envelope import EnvelopeCase, limit_acceleration

PHI = dict(tau_v_s=1.0, a_min_mps2=2.0, a_max_mps2=12.5, phi_max_rad=math.atan(0.5))
MAG = dict(tau_v_s=1.0, a_min_mps2=2.0, a_max_mps2=math.sqrt(125.0), phi_max_rad=math.radians(60))
V_HD = np.array([10.0, 0.0])


def run(v_H, limits, v_Hd=V_HD, a_zd=-10.0):
    return limit_acceleration(a_zd, np.asarray(v_Hd, float), np.asarray(v_H, float), **limits)


def test_fig5a_case1_part1_decelerate_along_track():
    # v_H = (-6, 8): dot = -60 < 0 (Case 1), ||v_H|| = 10 > V_Hmax = 5 (part 1).
    # No k >= 0 works; k = 0: a_Hc = -v_H / 1 = (6, -8), norm 10; Step 4 scales it to 5:
    # (3, -4). a_zc untouched at -10.
    r = run([-6.0, 8.0], PHI)
    assert r.case == EnvelopeCase.CASE1_PART1
    assert r.k == 0.0
    np.testing.assert_allclose(r.a_c_W, [3.0, -4.0, -10.0], atol=1e-12)
    assert r.v_H_max_mps == pytest.approx(5.0)


def test_fig5b_case1_part2_k1():
    # v_H = (-2, -3): dot = -20 < 0, ||v_H||^2 = 13 <= 25 (part 2).
    # Delta^2 = 400 - 100 (13 - 25) = 1600, Delta = 40; k_1 = (-20 + 40)/100 = 0.2,
    # k_2 = -0.6, so k_2 <= 0 <= k_1 < 1 and k = 0.2.
    # a_Hc = 0.2 (10, 0) - (-2, -3) = (4, 3), norm 5 = the limit (Eq. 14 as equality).
    r = run([-2.0, -3.0], MAG)
    assert r.case == EnvelopeCase.CASE1_PART2
    assert r.k == pytest.approx(0.2)
    np.testing.assert_allclose(r.a_c_W, [4.0, 3.0, -10.0], atol=1e-12)


def test_fig5c_case2_part1_projection_then_limit():
    # v_H = (3, 8): dot = 30 >= 0 (Case 2); Delta^2 = 900 - 100 (73 - 25) = -3900 < 0.
    # k = dot / ||v_Hd||^2 = 0.3; a_Hc = (3 - 3, -8) = (0, -8), norm 8 > 5: Step 4 -> (0, -5).
    r = run([3.0, 8.0], PHI)
    assert r.case == EnvelopeCase.CASE2_PART1
    assert r.k == pytest.approx(0.3)
    np.testing.assert_allclose(r.a_c_W, [0.0, -5.0, -10.0], atol=1e-12)


def test_fig5d_case2_part2_origin_inside_circle():
    # v_H = (1, 3): dot = 10, ||v_H||^2 = 10 < 25 (k = 0 is feasible, k_2 < 0).
    # Delta^2 = 100 - 100 (10 - 25) = 1600, Delta = 40: k_1 = 0.5, k_2 = -0.3; k_1 < 1 -> 0.5.
    # k = 1 would give a_Hd = (9, -3), norm 9.49 > 5 (outside). a_Hc = (5 - 1, -3) = (4, -3).
    r = run([1.0, 3.0], MAG)
    assert r.case == EnvelopeCase.CASE2_PART2_K1
    assert r.k == pytest.approx(0.5)
    np.testing.assert_allclose(r.a_c_W, [4.0, -3.0, -10.0], atol=1e-12)


def test_fig5e_case2_part2_two_positive_roots_below_one():
    # v_H = (5, 4): dot = 50, ||v_H||^2 = 41 > 25; Delta^2 = 2500 - 100 * 16 = 900, Delta = 30:
    # k_1 = 0.8, k_2 = 0.2 (0 < k_2 < k_1 < 1): k = k_1 = 0.8, the root closest to 1.
    # k = 1: a_Hd = (5, -4), norm 6.4 > 5 (outside). a_Hc = (8 - 5, -4) = (3, -4).
    r = run([5.0, 4.0], PHI)
    assert r.case == EnvelopeCase.CASE2_PART2_K1
    assert r.k == pytest.approx(0.8)
    np.testing.assert_allclose(r.a_c_W, [3.0, -4.0, -10.0], atol=1e-12)


def test_fig5f_case2_part2_k2_above_one():
    # v_H = (15, 4): dot = 150, ||v_H||^2 = 241; Delta^2 = 22500 - 100 * 216 = 900, Delta = 30:
    # k_1 = 1.8, k_2 = 1.2 > 1: k = 1.2 (keep more speed than desired while turning).
    # k = 1: a_Hd = (-5, -4), norm 6.4 > 5. a_Hc = (12 - 15, -4) = (-3, -4).
    r = run([15.0, 4.0], MAG)
    assert r.case == EnvelopeCase.CASE2_PART2_K2
    assert r.k == pytest.approx(1.2)
    np.testing.assert_allclose(r.a_c_W, [-3.0, -4.0, -10.0], atol=1e-12)


def test_fig5g_inside_untouched():
    # v_H = (8, 3): a_Hd = (2, -3), norm 3.61 <= 5. Step 2: ||a_c|| = sqrt(4 + 9 + 100) = 10.63
    # <= 12.5 and phi_c = atan(3.61 / 10) = 19.8 deg <= 26.6 deg: stop, k = 1.
    # (Roots: dot = 80, Delta^2 = 6400 - 100 * 48 = 1600: k_1 = 1.2, k_2 = 0.4, so
    # k_2 <= 1 <= k_1, the Fig. 5g configuration.)
    r = run([8.0, 3.0], PHI)
    assert r.case == EnvelopeCase.INSIDE
    assert r.k == 1.0
    np.testing.assert_array_equal(r.a_c_W, [2.0, -3.0, -10.0])


def test_step1_clips_vertical_first():
    # a_zd = -15 asks more than A_max = 12.5: a_zc = -12.5, so Eq. (12) leaves
    # min(sqrt(12.5^2 - 12.5^2) = 0, 12.5 * 0.5) = 0 for the horizontal: V_Hmax = 0.
    # v_H = 0, dot = 0 (Case 2), Delta = 0: k_1 = k_2 = 0 -> a_Hc = 0.
    r = run([0.0, 0.0], PHI, a_zd=-15.0)
    np.testing.assert_allclose(r.a_c_W, [0.0, 0.0, -12.5], atol=1e-12)
    assert r.k == 0.0
    # a_zd = +3 (more than free fall down) -> -a_zc = A_min = 2: limit min(12.34, 2 * 0.5) = 1.
    # v_H = 0, v_Hd = (10, 0): a_Hd = (10, 0) outside; Case 2 part 2 with V_Hmax = 1:
    # Delta^2 = 0 + 100 * 1 = 100, k_1 = 0.1: a_Hc = (1, 0).
    r = run([0.0, 0.0], PHI, a_zd=3.0)
    assert r.case == EnvelopeCase.CASE2_PART2_K1
    np.testing.assert_allclose(r.a_c_W, [1.0, 0.0, -2.0], atol=1e-12)


def test_hover_degenerate_v_hd_zero():
    # v_Hd = 0, v_H = (6, 8): a_Hd = (-6, -8), norm 10 > 5. k is irrelevant in Eq. (9):
    # a_Hc = -v_H, then the Step 4 hard limit -> (-3, -4), k reported 0.
    r = run([6.0, 8.0], PHI, v_Hd=[0.0, 0.0])
    assert r.case == EnvelopeCase.HOVER
    assert r.k == 0.0
    np.testing.assert_allclose(r.a_c_W, [-3.0, -4.0, -10.0], atol=1e-12)
    # Inside: v_H = (1, 0) -> a_Hd = (-1, 0), untouched.
    r = run([1.0, 0.0], PHI, v_Hd=[0.0, 0.0])
    assert r.case == EnvelopeCase.INSIDE
    np.testing.assert_array_equal(r.a_c_W, [-1.0, 0.0, -10.0])


def test_realistic_reversal_decelerates_first():
    # 15 kt north (7.72 m/s), desired 7.72 m/s south, tau_v 2.5 s, a_zd = -g, A_max 12.5,
    # phi_max 30 deg: limit min(sqrt(12.5^2 - 9.80665^2) = 7.751, 9.80665 tan 30 = 5.662)
    # = 5.662, V_Hmax = 14.155 m/s > ||v_H||: Case 1 part 2. dot = -59.6, n2 = 59.6:
    # k_1 = (-59.6 + sqrt(59.6^2 - 59.6 (59.6 - 200.4))) / 59.6 = -1 + sqrt(1 + 140.8/59.6)
    # = -1 + 1.8338 = 0.8338. The command points backward: all authority slows down first.
    v = 15 * 1852 / 3600
    r = limit_acceleration(
        -9.80665,
        np.array([-v, 0.0]),
        np.array([v, 0.0]),
        tau_v_s=2.5,
        a_min_mps2=2.0,
        a_max_mps2=12.5,
        phi_max_rad=math.radians(30),
    )
    lim = min(math.sqrt(12.5**2 - 9.80665**2), 9.80665 * math.tan(math.radians(30)))
    vmax = 2.5 * lim
    k1 = -1 + math.sqrt(1 + (vmax**2 - v**2) / v**2)
    assert r.case == EnvelopeCase.CASE1_PART2
    assert r.k == pytest.approx(k1, rel=1e-12)
    assert k1 == pytest.approx(0.8338, abs=1e-3)
    np.testing.assert_allclose(r.a_c_W, [-lim, 0.0, -9.80665], rtol=1e-12, atol=1e-12)


def test_bad_limits_refused():
    with pytest.raises(ValueError):
        run([0, 0], dict(PHI, a_min_mps2=13.0))
    with pytest.raises(ValueError):
        run([0, 0], dict(PHI, phi_max_rad=math.pi / 2))


speeds = st.floats(-40.0, 40.0, allow_nan=False)


@settings(max_examples=400, deadline=None)
@given(
    vd=st.tuples(speeds, speeds),
    vh=st.tuples(speeds, speeds),
    zero_vd=st.booleans(),
    a_zd=st.floats(-30.0, 10.0),
    tau=st.floats(0.3, 6.0),
    a_min=st.floats(0.0, 5.0),
    a_span=st.floats(0.0, 25.0),
    phi_max_deg=st.floats(0.0, 85.0),
)
def test_property_inside_after_and_untouched_if_inside(
    vd, vh, zero_vd, a_zd, tau, a_min, a_span, phi_max_deg
):
    v_Hd = np.zeros(2) if zero_vd else np.array(vd)
    v_H = np.array(vh)
    a_max = a_min + a_span
    phi_max = math.radians(phi_max_deg)
    r = limit_acceleration(
        a_zd, v_Hd, v_H, tau_v_s=tau, a_min_mps2=a_min, a_max_mps2=a_max, phi_max_rad=phi_max
    )
    a_zc = r.a_c_W[2]
    tol = 1e-9 * (1.0 + abs(a_zd) + a_max)
    # Step 1 / Eqs. (10)-(11): the vertical is the clip of a_zd, inside [A_min, A_max].
    assert a_min - tol <= -a_zc <= a_max + tol
    assert a_zc == pytest.approx(-min(max(-a_zd, a_min), a_max))
    # Eq. (12)
    lim = min(math.sqrt(max(a_max**2 - a_zc**2, 0.0)), -a_zc * math.tan(phi_max))
    a_H = math.hypot(r.a_c_W[0], r.a_c_W[1])
    # "To rounding": at -a_zc = A_max the square root of Eq. (12) turns a rounding of
    # eps * A_max^2 in ||a_c|| (Step 2's test) into sqrt(eps) * A_max of horizontal
    # acceleration, so the bound carries that term (found by hypothesis: A_min = A_max = 1,
    # |v_H| = 7e-9 m/s passes Step 2 with ||a_c|| = 1.0 exactly in floating point).
    sqrt_eps_tol = 2.0 * math.sqrt(np.finfo(float).eps) * a_max
    assert a_H <= lim + tol + sqrt_eps_tol
    assert math.hypot(a_H, a_zc) <= a_max + tol  # Eq. (6) itself holds to plain rounding
    assert r.k >= 0.0
    a_Hd = (v_Hd - v_H) / tau  # Eq. (3)
    if math.hypot(*a_Hd) <= lim - tol:
        # Already inside: untouched.
        assert r.case == EnvelopeCase.INSIDE
        assert r.k == 1.0
        np.testing.assert_array_equal(r.a_c_W[:2], a_Hd)
    elif r.case in (
        EnvelopeCase.CASE1_PART2,
        EnvelopeCase.CASE2_PART2_K1,
        EnvelopeCase.CASE2_PART2_K2,
    ):
        # A root of Eq. (14): the horizontal command sits on the limit, and a_Hc is Eq. (9).
        assert a_H == pytest.approx(lim, rel=1e-7, abs=tol * 10)
        # (to rounding, which a near-double root of Eq. 15 amplifies to ~sqrt(eps) |v|)
        atol = 1e-6 * (1.0 + np.linalg.norm(v_Hd) + np.linalg.norm(v_H)) / tau
        np.testing.assert_allclose(r.a_c_W[:2], (r.k * v_Hd - v_H) / tau, rtol=0, atol=atol)
        # "the k closest to 1": no k between it and 1 satisfies Eq. (13).
        vmax = tau * lim
        for kk in np.linspace(r.k, 1.0, 12)[1:]:
            assert np.hypot(*(kk * v_Hd - v_H)) >= vmax * (1 - 1e-9) - 1e-9


def test_braking_reserve_keeps_horizontal_authority_when_the_climb_saturates():
    # A climb demand beyond A_max (a_zd = -20) while Eq. (3) asks to stop from 10 m/s north
    # (v_Hd = 0): the paper's Step 1 gives the vertical all of A_max, Eq. (12) then leaves
    # nothing horizontal, and there is no braking at all. With a 3 m/s^2 reserve the vertical
    # gets sqrt(A_max^2 - 9) and the horizontal brakes at 3 m/s^2 (Step 4), ||a_c|| = A_max.
    lim = dict(tau_v_s=1.5, a_min_mps2=2.0, a_max_mps2=12.5, phi_max_rad=math.radians(30))
    paper = run([10.0, 0.0], lim, v_Hd=[0.0, 0.0], a_zd=-20.0)
    assert paper.a_c_W[2] == pytest.approx(-12.5)
    assert np.hypot(*paper.a_c_W[:2]) == pytest.approx(0.0, abs=1e-12)
    r = run([10.0, 0.0], dict(lim, brake_reserve_mps2=3.0), v_Hd=[0.0, 0.0], a_zd=-20.0)
    assert r.a_c_W[2] == pytest.approx(-math.sqrt(12.5**2 - 9.0))
    np.testing.assert_allclose(r.a_c_W[:2], [-3.0, 0.0], atol=1e-9)
    assert np.linalg.norm(r.a_c_W) == pytest.approx(12.5)
    # a gentle slow-down asks for less than the reserve: only that much is kept
    r = run([10.0, 0.0], dict(lim, brake_reserve_mps2=3.0), v_Hd=[9.0, 0.0], a_zd=-20.0)
    a_brk = 1.0 / 1.5
    assert r.a_c_W[2] == pytest.approx(-math.sqrt(12.5**2 - a_brk**2))
    # speeding up (or turning without slowing) keeps the paper's vertical priority exactly
    for v_Hd in ([12.0, 0.0], [10.0, 3.0]):
        a = run([10.0, 0.0], lim, v_Hd=v_Hd, a_zd=-20.0)
        b = run([10.0, 0.0], dict(lim, brake_reserve_mps2=3.0), v_Hd=v_Hd, a_zd=-20.0)
        np.testing.assert_array_equal(a.a_c_W, b.a_c_W)
