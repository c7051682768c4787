"""Frames and attitude conventions, in one place.

- W: local north-east-down (the paper's inertial frame, z down). Heights up are ``h = -p_W[2]``.
- B: body forward-right-down, origin at the centre of gravity.
- Attitude is a unit quaternion ``q_WB = [w, x, y, z]`` (scalar first) that rotates B vectors
  into W: ``v_W = R_WB @ v_B``. Euler angles are the aerospace 3-2-1 set (yaw psi, pitch
  theta, roll phi).

Every function is a pure numba-compilable function of floats and small arrays, so the
plant and the autopilot can call them from compiled code.
"""

from __future__ import annotations

import math

import numpy as np

from noeflight._jit import njit


@njit(cache=True)
def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """R_WB (B to W) from the unit quaternion q_WB = [w, x, y, z]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R = np.empty((3, 3))
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - w * z)
    R[0, 2] = 2.0 * (x * z + w * y)
    R[1, 0] = 2.0 * (x * y + w * z)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - w * x)
    R[2, 0] = 2.0 * (x * z - w * y)
    R[2, 1] = 2.0 * (y * z + w * x)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


@njit(cache=True)
def euler_to_quat(phi: float, theta: float, psi: float) -> np.ndarray:
    """q_WB from 3-2-1 Euler angles (roll phi, pitch theta, yaw psi), radians."""
    cf, sf = math.cos(0.5 * phi), math.sin(0.5 * phi)
    ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cp, sp = math.cos(0.5 * psi), math.sin(0.5 * psi)
    q = np.empty(4)
    q[0] = cf * ct * cp + sf * st * sp
    q[1] = sf * ct * cp - cf * st * sp
    q[2] = cf * st * cp + sf * ct * sp
    q[3] = cf * ct * sp - sf * st * cp
    return q


@njit(cache=True)
def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """3-2-1 Euler angles [phi, theta, psi] (radians) from q_WB."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    s = min(1.0, max(-1.0, s))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    out = np.empty(3)
    out[0], out[1], out[2] = phi, theta, psi
    return out


@njit(cache=True)
def quat_derivative(q: np.ndarray, omega_B: np.ndarray) -> np.ndarray:
    """dq/dt for body rates omega_B = [p, q, r]: q_dot = 0.5 q (x) [0, omega_B]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    p, qq, r = omega_B[0], omega_B[1], omega_B[2]
    d = np.empty(4)
    d[0] = 0.5 * (-x * p - y * qq - z * r)
    d[1] = 0.5 * (w * p + y * r - z * qq)
    d[2] = 0.5 * (w * qq + z * p - x * r)
    d[3] = 0.5 * (w * r + x * qq - y * p)
    return d


@njit(cache=True)
def euler_rates_to_body(phi: float, theta: float) -> np.ndarray:
    """E(phi, theta): omega_B = E @ [phi_dot, theta_dot, psi_dot] (3-2-1 kinematics)."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    E = np.zeros((3, 3))
    E[0, 0] = 1.0
    E[0, 2] = -st
    E[1, 1] = cf
    E[1, 2] = sf * ct
    E[2, 1] = -sf
    E[2, 2] = cf * ct
    return E


def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
