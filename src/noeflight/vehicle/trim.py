"""Trim: stick and attitude for steady straight flight at a given airspeed, heading and
flight-path angle (hover included).

Unknowns: the actuator positions [long, lat, coll, ped] and the attitude (phi, theta); the
rotor states sit at their steady values (a_T = thrust_steady(coll), a1 = 0.17 long,
b1 = 0.14 lat), the rates are zero. Equations: the translational and rotational
accelerations vanish (6 x 6), solved by Newton's method with a central-difference Jacobian
of the plant's own derivative function. The pilot's stick is then the actuator position minus
the SCAS output at the trim state (zero rates, so only the attitude-hold term).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight.frames import euler_to_quat
from noeflight.vehicle import params as hp
from noeflight.vehicle.model import derivatives_compiled, scas_compiled, thrust_steady
from noeflight.vehicle.params import HelicopterParams
from noeflight.vehicle.state import (
    COLL,
    I_A1,
    I_AT,
    I_B1,
    LAT,
    LONG,
    N_STATE,
    PED,
    SL_ACT,
    SL_OMEGA,
    SL_P,
    SL_Q,
    SL_V,
)

TRIM_TOL = 1e-10  # Newton stops when max |acceleration residual| is below this
TRIM_MAX_ITER = 50
JACOBIAN_STEP = 1e-6  # central differences on actuator positions and angles (rad)


def newton(residual, z0, tol: float, max_iter: int, step: float):
    """Newton's method on ``residual(z)`` (n equations in n unknowns) with a central-difference
    Jacobian of ``step``: ``(z, residual(z), converged)``, converged when max |residual| < tol
    within ``max_iter`` steps. The trims of both plants use it."""
    z = np.array(z0, dtype=float)
    n = len(z)
    res = residual(z)
    for _ in range(max_iter):
        if np.max(np.abs(res)) < tol:
            return z, res, True
        J = np.empty((len(res), n))
        for j in range(n):
            dz = np.zeros(n)
            dz[j] = step
            J[:, j] = (residual(z + dz) - residual(z - dz)) / (2.0 * step)
        z = z - np.linalg.solve(J, res)
        res = residual(z)
    return z, res, bool(np.max(np.abs(res)) < tol)


class TrimError(ValueError):
    """No trim found, or the trim needs more than the actuators' travel."""


@dataclass(frozen=True)
class TrimResult:
    x: np.ndarray  # the trimmed state vector (layout: state.py), at p_W
    stick: np.ndarray  # the pilot's stick [long, lat, coll, ped] that holds it
    actuators: np.ndarray  # actuator positions (stick + SCAS)
    phi_rad: float
    theta_rad: float
    psi_rad: float
    residual: float  # max |dx/dt| over every state but position


def _state(P, z, v_W, psi, p_W) -> np.ndarray:
    act = z[:4]
    x = np.zeros(N_STATE)
    x[SL_P] = p_W
    x[SL_V] = v_W
    x[SL_Q] = euler_to_quat(z[4], z[5], psi)
    x[SL_OMEGA] = 0.0
    x[SL_ACT] = act
    x[I_AT] = thrust_steady(P, act[COLL])
    x[I_A1] = P[hp.P_LONG_GAIN] * act[LONG]
    x[I_B1] = P[hp.P_LAT_GAIN] * act[LAT]
    return x


def _residual(P_scas_off, z, v_W, psi, p_W) -> np.ndarray:
    x = _state(P_scas_off, z, v_W, psi, p_W)
    xd = derivatives_compiled(x, x[SL_ACT].copy(), P_scas_off)
    return np.concatenate((xd[SL_V], xd[SL_OMEGA]))


def trim(
    params: HelicopterParams,
    speed_mps: float,
    heading_rad: float = 0.0,
    gamma_rad: float = 0.0,
    p_W=(0.0, 0.0, 0.0),
) -> TrimResult:
    """Steady straight flight at airspeed ``speed_mps`` along ``heading_rad`` (the track and
    the nose: zero sideslip is not imposed, the nose points along the track), climbing at
    flight-path angle ``gamma_rad`` (positive up). Hover: speed 0."""
    P = hp.pack(params)
    # The acceleration residual does not depend on the SCAS (its output only moves the
    # actuator derivatives): solve with it off and the actuators held where they are.
    P_off = P.copy()
    P_off[hp.P_SCAS_ON] = 0.0
    P_off.setflags(write=False)
    cg, sg = math.cos(gamma_rad), math.sin(gamma_rad)
    v_W = speed_mps * np.array([math.cos(heading_rad) * cg, math.sin(heading_rad) * cg, -sg])
    p_W = np.asarray(p_W, dtype=float)
    # Initial guess: the hover rigging and attitude
    phi0, theta0 = params.hover_trim_attitude()
    coll0 = (params.theta0_ref_rad - params.coll_bias_rad) / params.coll_gain_rad
    ped0 = (params.tr_bias_rad - params.theta_tr_ref_rad) / params.ped_gain_rad
    z0 = np.array([0.0, 0.0, coll0, ped0, phi0, theta0])
    z, res, converged = newton(
        lambda z: _residual(P_off, z, v_W, heading_rad, p_W),
        z0,
        TRIM_TOL,
        TRIM_MAX_ITER,
        JACOBIAN_STEP,
    )
    if not converged:
        raise TrimError(
            f"trim at {speed_mps:.2f} m/s did not converge (residual {np.max(np.abs(res)):.2e})"
        )
    act = z[:4]
    lo = np.asarray(params.actuator_min)
    hi = np.asarray(params.actuator_max)
    if np.any(act < lo) or np.any(act > hi):
        raise TrimError(f"trim at {speed_mps:.2f} m/s needs actuators {act} beyond the travel")
    x = _state(P, z, v_W, heading_rad, p_W)
    scas = scas_compiled(P, x)
    stick = act - np.array([scas.d_long, scas.d_lat, 0.0, scas.d_ped])
    if np.any(stick < lo) or np.any(stick > hi):
        raise TrimError(f"trim at {speed_mps:.2f} m/s needs stick {stick} beyond the travel")
    xd = derivatives_compiled(x, stick, P)
    mask = np.ones(N_STATE, dtype=bool)
    mask[SL_P] = False
    residual = float(np.max(np.abs(xd[mask])))
    return TrimResult(
        x=x,
        stick=stick,
        actuators=act.copy(),
        phi_rad=float(z[4]),
        theta_rad=float(z[5]),
        psi_rad=float(heading_rad),
        residual=residual,
    )


__all__ = ["TrimError", "TrimResult", "trim", "LONG", "LAT", "COLL", "PED"]
