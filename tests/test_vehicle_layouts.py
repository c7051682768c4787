"""The flat arrays the compiled code reads: the packed parameters (vehicle/params.py) and the
state vector (vehicle/state.py). Every entry is found again by its name."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import fields

import numpy as np

from noeflight.units import KT_TO_MPS
from noeflight.vehicle import params as hp
from noeflight.vehicle import state
from noeflight.vehicle.params import (
    DERIVATIVE_NAMES,
    P_TABLE,
    PACKED_LAYOUT,
    PACKED_SLICES,
    HelicopterParams,
    pack,
    table_row_slice,
)


def _distinct_params() -> HelicopterParams:
    """Every number of the airframe different from every other, so that two entries packed at
    each other's index (or on top of each other) cannot both read back right."""
    base = HelicopterParams()
    changes: dict[str, object] = {}
    k = 0
    for f in fields(HelicopterParams):
        v = getattr(base, f.name)
        if f.name == "table_speeds_kt":
            changes[f.name] = (0.0, 17.0, 33.0, 51.0)
        elif f.name in DERIVATIVE_NAMES:
            changes[f.name] = tuple(-0.5 + 0.01 * (4 * DERIVATIVE_NAMES.index(f.name) + j)
                                    for j in range(4))  # fmt: skip
        elif isinstance(v, bool):
            continue
        elif isinstance(v, float):
            k += 1
            changes[f.name] = v + 1e-3 * k  # small: the airframe stays valid
        elif isinstance(v, tuple):
            k += 1
            changes[f.name] = tuple(x + 1e-3 * (k + 0.1 * j) for j, x in enumerate(v))
    changes["scas_phi_ref_rad"] = 0.0123
    changes["scas_theta_ref_rad"] = -0.0456
    return dataclasses.replace(base, **changes)


def test_the_layout_tiles_the_fixed_block_in_order():
    at = 0
    for name, size, _ in PACKED_LAYOUT:
        assert PACKED_SLICES[name] == slice(at, at + size)
        assert getattr(hp, name) == at  # the module's index constant is the layout's
        at += size
    assert P_TABLE == at and len(PACKED_SLICES) == len(PACKED_LAYOUT)


def test_packed_array_round_trips_by_name():
    p = _distinct_params()
    P = pack(p)
    n = len(p.table_speeds_kt)
    assert P.shape == (P_TABLE + n * (1 + len(DERIVATIVE_NAMES)),)
    by_name = {name: P[sl] for name, sl in PACKED_SLICES.items()}
    copied = [(name, src) for name, _, src in PACKED_LAYOUT if isinstance(src, str)]
    for name, attribute in copied:
        want = np.ravel(np.asarray(getattr(p, attribute), dtype=float))
        assert np.array_equal(by_name[name], want), (name, attribute)
    # the converted entries, each worked out here
    inertia = np.array(
        [[p.Ixx_kg_m2, 0.0, -p.Ixz_kg_m2], [0.0, p.Iyy_kg_m2, 0.0],
         [-p.Ixz_kg_m2, 0.0, p.Izz_kg_m2]]
    )  # fmt: skip
    converted = {
        "P_I": inertia.ravel(),
        "P_IINV": np.linalg.inv(inertia).ravel(),
        "P_SCAS_ON": [1.0],
        "P_SCAS_PHI_REF": [0.0123],
        "P_SCAS_THETA_REF": [-0.0456],
        "P_ZU_FADE": [p.zu_fade_kt * KT_TO_MPS],
        "P_NSPD": [n],
    }
    for name, want in converted.items():
        assert np.allclose(by_name[name], want, rtol=1e-14, atol=0.0), name
    assert {name for name, _ in copied} | set(converted) == set(PACKED_SLICES)
    # the table block: the speeds, then each derivative's row by its name
    assert np.array_equal(P[P_TABLE : P_TABLE + n], np.array(p.table_speeds_kt) * KT_TO_MPS)
    for name in DERIVATIVE_NAMES:
        assert np.array_equal(P[table_row_slice(name, n)], getattr(p, name)), name
        assert math.isclose(P[P_TABLE + n * (1 + hp.D_ROW[name])], getattr(p, name)[0])


def test_scas_off_and_default_references_pack_as_named():
    p = dataclasses.replace(HelicopterParams(), scas_enabled=False)
    P = pack(p)
    phi_h, theta_h = p.hover_trim_attitude()
    assert P[hp.P_SCAS_ON] == 0.0
    assert P[hp.P_SCAS_PHI_REF] == phi_h and P[hp.P_SCAS_THETA_REF] == theta_h


def test_derivative_row_constants_follow_the_names():
    for i, name in enumerate(DERIVATIVE_NAMES):
        assert getattr(hp, "D_" + name.upper()) == i == hp.D_ROW[name]


def test_state_indices_name_their_entries():
    x = state.make_state(
        p_W=(1.0, 2.0, 3.0), v_W=(4.0, 5.0, 6.0), q_WB=(0.5, 0.5, 0.5, 0.5),
        omega_B=(7.0, 8.0, 9.0), a_T=10.0, a1=11.0, b1=12.0,
        actuators=(13.0, 14.0, 15.0, 16.0),
    )  # fmt: skip
    by_index = {
        "p_N": (state.I_PN, 1.0), "p_E": (state.I_PE, 2.0), "p_D": (state.I_PD, 3.0),
        "v_N": (state.I_VN, 4.0), "v_E": (state.I_VE, 5.0), "v_D": (state.I_VD, 6.0),
        "q_w": (state.I_QW, 0.5), "q_x": (state.I_QX, 0.5), "q_y": (state.I_QY, 0.5),
        "q_z": (state.I_QZ, 0.5), "p": (state.I_RATE_P, 7.0), "q": (state.I_RATE_Q, 8.0),
        "r": (state.I_RATE_R, 9.0), "a_T": (state.I_AT, 10.0), "a1": (state.I_A1, 11.0),
        "b1": (state.I_B1, 12.0), "act_long": (state.I_ACT_LONG, 13.0),
        "act_lat": (state.I_ACT_LAT, 14.0), "act_coll": (state.I_ACT_COLL, 15.0),
        "act_ped": (state.I_ACT_PED, 16.0),
    }  # fmt: skip
    assert set(by_index) == set(state.STATE_NAMES) and len(x) == state.N_STATE
    for name, (i, value) in by_index.items():
        assert state.STATE_NAMES[i] == name and x[i] == value, name
    # the stick channels index the actuators in stick order
    for c, name in enumerate(state.STICK_NAMES):
        assert x[state.SL_ACT][c] == x[by_index["act_" + name][0]]
    v = state.view(x)
    assert v.h == -3.0 and list(x[state.SL_LAGGED]) == [10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0]
