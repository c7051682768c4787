"""The helicopter's state vector: one flat float64 array with a named layout.

Layout (nobody outside this module writes raw offsets: use the ``I_*`` indices and ``SL_*``
slices below, made from the one ordered list ``STATE_NAMES``):

====================  =====  ==================================================
field                 size   meaning
====================  =====  ==================================================
``p_W``               3      position of the CG in W (north-east-down), m
``v_W``               3      velocity of the CG in W, m/s
``q_WB``              4      attitude, unit quaternion [w, x, y, z] (frames.py)
``omega_B``           3      body rates [p, q, r], rad/s
``a_T``               1      main-rotor thrust per unit mass, m/s^2 (lagged)
``a1``                1      longitudinal disc tilt, rad, + forward (lagged)
``b1``                1      lateral disc tilt, rad, + right (lagged)
``actuators``         4      actuator positions [long, lat, coll, ped], stick units
====================  =====  ==================================================

Stick vectors everywhere are ordered ``[long, lat, coll, ped]``: long, lat, ped in [-1, 1],
coll in [0, 1]; +long = forward stick (nose down), +lat = right (roll right), +ped = right
pedal (nose right), +coll = more thrust.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from noeflight.frames import quat_to_dcm, quat_to_euler
from noeflight.units import G0

# The layout, one scalar name per entry in order: every index below is made from this list.
STATE_NAMES = (
    ("p_N", "p_E", "p_D", "v_N", "v_E", "v_D", "q_w", "q_x", "q_y", "q_z", "p", "q", "r")
    + ("a_T", "a1", "b1", "act_long", "act_lat", "act_coll", "act_ped")
)  # fmt: skip
_AT = {name: i for i, name in enumerate(STATE_NAMES)}
N_STATE = len(STATE_NAMES)

# One index per entry (plain ints: numba folds them into the compiled code). Read and write the
# state vector through these or the slices below, never through raw offsets.
I_PN = _AT["p_N"]  # position, north-east-down, m
I_PE = _AT["p_E"]
I_PD = _AT["p_D"]
I_VN = _AT["v_N"]  # velocity in W, m/s
I_VE = _AT["v_E"]
I_VD = _AT["v_D"]
I_QW = _AT["q_w"]  # attitude quaternion [w, x, y, z]
I_QX = _AT["q_x"]
I_QY = _AT["q_y"]
I_QZ = _AT["q_z"]
I_RATE_P = _AT["p"]  # body rates [p, q, r], rad/s
I_RATE_Q = _AT["q"]
I_RATE_R = _AT["r"]
I_AT = _AT["a_T"]
I_A1 = _AT["a1"]
I_B1 = _AT["b1"]
I_ACT_LONG = _AT["act_long"]  # actuators, stick units
I_ACT_LAT = _AT["act_lat"]
I_ACT_COLL = _AT["act_coll"]
I_ACT_PED = _AT["act_ped"]

# The start of each field of the table above
I_P = I_PN
I_V = I_VN
I_Q = I_QW
I_OMEGA = I_RATE_P
I_ACT = I_ACT_LONG

SL_P = slice(I_P, I_P + 3)
SL_V = slice(I_V, I_V + 3)
SL_Q = slice(I_Q, I_Q + 4)
SL_OMEGA = slice(I_OMEGA, I_OMEGA + 3)
SL_ACT = slice(I_ACT, I_ACT + 4)
# The lagged states after the rigid body: rotor (a_T, a1, b1) and actuators
SL_LAGGED = slice(I_AT, N_STATE)

# Stick / actuator channels, in the order of every stick vector; the indices made from it
STICK_NAMES = ("long", "lat", "coll", "ped")
LONG = STICK_NAMES.index("long")
LAT = STICK_NAMES.index("lat")
COLL = STICK_NAMES.index("coll")
PED = STICK_NAMES.index("ped")
N_STICK = len(STICK_NAMES)


def _check_layout() -> None:
    """The fields of the table above are contiguous in STATE_NAMES, the actuators in stick order."""
    groups = ((I_P, ("p_N", "p_E", "p_D")), (I_V, ("v_N", "v_E", "v_D")),
              (I_Q, ("q_w", "q_x", "q_y", "q_z")), (I_OMEGA, ("p", "q", "r")),
              (I_ACT, tuple("act_" + c for c in STICK_NAMES)))  # fmt: skip
    for start, names in groups:
        if STATE_NAMES[start : start + len(names)] != names:
            raise ValueError(f"state layout: {names} not contiguous from {start}")


_check_layout()


def make_state(
    p_W=(0.0, 0.0, 0.0),
    v_W=(0.0, 0.0, 0.0),
    q_WB=(1.0, 0.0, 0.0, 0.0),
    omega_B=(0.0, 0.0, 0.0),
    a_T: float = G0,
    a1: float = 0.0,
    b1: float = 0.0,
    actuators=(0.0, 0.0, 0.5, 0.0),
) -> np.ndarray:
    """A state vector from named fields (the quaternion is normalised).

    The defaults are not a trim: use ``noeflight.vehicle.trim.trim`` for a consistent state.
    """
    x = np.zeros(N_STATE)
    x[SL_P] = p_W
    x[SL_V] = v_W
    q = np.asarray(q_WB, dtype=float)
    x[SL_Q] = q / np.linalg.norm(q)
    x[SL_OMEGA] = omega_B
    x[I_AT] = a_T
    x[I_A1] = a1
    x[I_B1] = b1
    x[SL_ACT] = actuators
    return x


@dataclass(frozen=True)
class StateView:
    """Read-only named access to a state vector (views into ``x``, no copies)."""

    x: np.ndarray

    @property
    def p_W(self) -> np.ndarray:
        return self.x[SL_P]

    @property
    def v_W(self) -> np.ndarray:
        return self.x[SL_V]

    @property
    def q_WB(self) -> np.ndarray:
        return self.x[SL_Q]

    @property
    def omega_B(self) -> np.ndarray:
        return self.x[SL_OMEGA]

    @property
    def a_T(self) -> float:
        return float(self.x[I_AT])

    @property
    def a1(self) -> float:
        return float(self.x[I_A1])

    @property
    def b1(self) -> float:
        return float(self.x[I_B1])

    @property
    def actuators(self) -> np.ndarray:
        return self.x[SL_ACT]

    @property
    def R_WB(self) -> np.ndarray:
        return quat_to_dcm(np.ascontiguousarray(self.q_WB))

    @property
    def euler(self) -> np.ndarray:
        """[phi, theta, psi] (3-2-1), rad."""
        return quat_to_euler(np.ascontiguousarray(self.q_WB))

    @property
    def v_B(self) -> np.ndarray:
        return self.R_WB.T @ self.v_W

    @property
    def h(self) -> float:
        """Height up, m (-p_D)."""
        return float(-self.x[I_PD])


def view(x: np.ndarray) -> StateView:
    return StateView(x)
