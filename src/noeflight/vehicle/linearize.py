"""Finite-difference linearisation of the plant about a state and stick.

Two coordinate sets:
- ``linearize``: the raw state layout (state.py), A 20x20 and B 20x4. The quaternion's four
  components are perturbed independently (off the unit sphere), so A has one spurious mode
  along the quaternion's norm; use it for control design, not for eigenvalues.
- ``linearize_body``: the flight-mechanics coordinates
  ``[u v w p q r phi theta psi n e d | a_T a1 b1 act_long act_lat act_coll act_ped]``
  (body velocity, body rates, 3-2-1 Euler angles, position in W, then the rotor and actuator
  states), A 19x19 and B 19x4. Its first 8 rows and columns are the classical rigid-body
  block [u v w p q r phi theta] whose entries compare directly with the data sheet's
  stability derivatives (psi and position are neutral).
Central differences with step ``eps`` in every coordinate (a scalar, or one step per
coordinate).

Any ``Plant`` (``vehicle/plant.py``) can be linearised: the functions take either the generic
model's ``HelicopterParams`` (its compiled derivative function, as before) or a plant object,
whose ``derivatives(x, stick)`` is differenced (JSBSim's AH-1S: ``vehicle/identify.py``).
"""

from __future__ import annotations

import math

import numpy as np

from noeflight.frames import euler_to_quat, quat_to_dcm, quat_to_euler
from noeflight.vehicle import params as hp
from noeflight.vehicle.model import derivatives_compiled
from noeflight.vehicle.params import HelicopterParams
from noeflight.vehicle.state import (
    I_AT,
    N_STATE,
    N_STICK,
    SL_LAGGED,
    SL_OMEGA,
    SL_P,
    SL_Q,
    SL_V,
)

FD_STEP = 1e-5  # central-difference step (m/s, rad/s, rad, m, stick units)

BODY_NAMES = (
    ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "n", "e", "d")
    + ("a_T", "a1", "b1", "act_long", "act_lat", "act_coll", "act_ped")
)  # fmt: skip
N_BODY = len(BODY_NAMES)
RIGID_BODY = slice(0, 8)  # u v w p q r phi theta: the 8 rigid-body modes
_N_EXTRA = N_STATE - I_AT  # rotor and actuator states after the rigid body


def derivative_function(plant):
    """f(x, stick) -> dx/dt of a plant: the generic model's compiled function for its
    ``HelicopterParams``, otherwise the plant's own ``derivatives``."""
    if isinstance(plant, HelicopterParams):
        P = hp.pack(plant)
        return lambda x, u: derivatives_compiled(x, u, P)
    return plant.derivatives


def _steps(eps, n: int) -> np.ndarray:
    e = np.broadcast_to(np.asarray(eps, dtype=float), (n,))
    return np.array(e)


def linearize(plant, x0, stick0, eps=FD_STEP) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) = d(dx/dt)/d(x, stick) in the raw state layout, by central differences.
    ``plant``: HelicopterParams (the generic model) or any Plant; ``eps``: a scalar, or the
    N_STATE state steps followed by the N_STICK stick steps."""
    f = derivative_function(plant)
    x0 = np.asarray(x0, dtype=float)
    u0 = np.asarray(stick0, dtype=float)
    h = _steps(eps, N_STATE + N_STICK)
    A = np.empty((N_STATE, N_STATE))
    B = np.empty((N_STATE, N_STICK))
    for j in range(N_STATE):
        d = np.zeros(N_STATE)
        d[j] = h[j]
        A[:, j] = (f(x0 + d, u0) - f(x0 - d, u0)) / (2.0 * h[j])
    for j in range(N_STICK):
        d = np.zeros(N_STICK)
        d[j] = h[N_STATE + j]
        B[:, j] = (f(x0, u0 + d) - f(x0, u0 - d)) / (2.0 * h[N_STATE + j])
    return A, B


def to_body(x) -> np.ndarray:
    """Raw state -> flight-mechanics coordinates (see module docstring)."""
    x = np.asarray(x, dtype=float)
    q = np.ascontiguousarray(x[SL_Q])
    R = quat_to_dcm(q)
    y = np.empty(N_BODY)
    y[0:3] = R.T @ x[SL_V]
    y[3:6] = x[SL_OMEGA]
    y[6:9] = quat_to_euler(q)
    y[9:12] = x[SL_P]
    y[12:] = x[SL_LAGGED]
    return y


def from_body(y) -> np.ndarray:
    """Flight-mechanics coordinates -> raw state."""
    y = np.asarray(y, dtype=float)
    q = euler_to_quat(y[6], y[7], y[8])
    R = quat_to_dcm(q)
    x = np.empty(N_STATE)
    x[SL_P] = y[9:12]
    x[SL_V] = R @ y[0:3]
    x[SL_Q] = q
    x[SL_OMEGA] = y[3:6]
    x[SL_LAGGED] = y[12:]
    return x


def body_derivatives(f, y, stick) -> np.ndarray:
    """dy/dt in flight-mechanics coordinates, from the plant's own derivative function
    ``f(x, stick)`` (``derivative_function``)."""
    x = from_body(y)
    xd = f(x, stick)
    R = quat_to_dcm(np.ascontiguousarray(x[SL_Q]))
    v_B = y[0:3]
    om = y[3:6]
    phi, theta = y[6], y[7]
    yd = np.empty(N_BODY)
    # d/dt (R^T v_W) = R^T v_W_dot - omega x v_B
    yd[0:3] = R.T @ xd[SL_V] - np.cross(om, v_B)
    yd[3:6] = xd[SL_OMEGA]
    # 3-2-1 Euler kinematics
    sf, cf = math.sin(phi), math.cos(phi)
    tt, ct = math.tan(theta), math.cos(theta)
    qs = om[1] * sf + om[2] * cf
    yd[6] = om[0] + qs * tt
    yd[7] = om[1] * cf - om[2] * sf
    yd[8] = qs / ct
    yd[9:12] = xd[SL_P]
    yd[12:] = xd[SL_LAGGED]
    return yd


def linearize_body(plant, x0, stick0, eps=FD_STEP) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) in flight-mechanics coordinates (BODY_NAMES), by central differences.
    ``plant``: HelicopterParams (the generic model) or any Plant; ``eps``: a scalar, or the
    N_BODY coordinate steps followed by the N_STICK stick steps."""
    f = derivative_function(plant)
    y0 = to_body(x0)
    u0 = np.asarray(stick0, dtype=float)
    h = _steps(eps, N_BODY + N_STICK)
    A = np.empty((N_BODY, N_BODY))
    B = np.empty((N_BODY, N_STICK))
    for j in range(N_BODY):
        d = np.zeros(N_BODY)
        d[j] = h[j]
        A[:, j] = (body_derivatives(f, y0 + d, u0) - body_derivatives(f, y0 - d, u0)) / (2.0 * h[j])
    for j in range(N_STICK):
        d = np.zeros(N_STICK)
        d[j] = h[N_BODY + j]
        B[:, j] = (body_derivatives(f, y0, u0 + d) - body_derivatives(f, y0, u0 - d)) / (
            2.0 * h[N_BODY + j]
        )
    return A, B


def rigid_body_eigenvalues(params, x0, stick0) -> np.ndarray:
    """Eigenvalues of the 8x8 rigid-body block [u v w p q r phi theta] (sorted by real part).

    Without SCAS the rotor and actuator states do not feed back on the rigid body's
    coordinates, so these are the rigid-body modes of the whole linearisation.
    """
    A, _ = linearize_body(params, x0, stick0)
    ev = np.linalg.eigvals(A[RIGID_BODY, RIGID_BODY])
    return ev[np.argsort(ev.real)]
