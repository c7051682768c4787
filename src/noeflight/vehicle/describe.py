"""What ``noe plant NAME`` prints: a plant's trim, derivatives and hover eigenvalues, found
the same way for every plant so that the two can be compared.

For both plants: trims at ``identify.SPEEDS_KT`` (the generic model: ``trim.trim``; JSBSim:
``identify.trim`` on JSBSim), ``linearize.linearize_body`` around each (the generic model's
compiled derivatives; JSBSim's frozen accelerations, cached by ``identify``), the data sheet's
stability derivatives read off its rows and columns, the hover control derivatives off the
actuator columns, and the eigenvalues of the 8x8 rigid-body block [u v w p q r phi theta] of
the bare airframe. With ``scas``: also the eigenvalues with the SCAS of the autopilot's model
closed around that block (the SCAS as a state feedback onto quasi-steady actuators:
``A + G K``, G the actuator columns, K the SCAS gains), the model's SCAS being the
generic one, or JSBSim's AFCS as ``identify._afcs_as_scas`` translates it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from noeflight.units import KT_TO_MPS, RAD_TO_DEG
from noeflight.vehicle.linearize import BODY_NAMES, RIGID_BODY, linearize_body
from noeflight.vehicle.params import DERIVATIVE_NAMES, HelicopterParams, generic_helicopter
from noeflight.vehicle.state import LAT, LONG, N_STICK, PED, STICK_NAMES

SPEEDS_KT = (0.0, 20.0, 40.0)
CONTROL_ROWS = ("X", "Y", "Z", "L", "M", "N")
# The data sheet's AH-1S hover eigenvalues (helicopter-data.md, "a check")
REFERENCE_HOVER_EIGENVALUES = (
    -11.9,
    -2.69,
    complex(0.044, 0.401),
    complex(0.044, -0.401),
    complex(-0.027, 0.358),
    complex(-0.027, -0.358),
    -0.29,
    -0.32,
)


@dataclass(frozen=True)
class PlantDescription:
    name: str
    scas: bool
    trims: tuple[dict, ...]  # speed_kt, stick [long lat coll ped], phi_deg, theta_deg
    derivatives: dict  # DERIVATIVE_NAMES -> one value per speed
    control_per_stick: tuple[tuple[float, ...], ...]  # rows X..N, columns long lat coll ped
    control_per_rad: dict  # the autopilot model's per-blade-angle control derivatives
    eigenvalues: tuple[complex, ...]  # bare airframe, hover
    eigenvalues_scas: tuple[complex, ...] | None  # with the model's SCAS, hover
    reference_eigenvalues: tuple[complex, ...] = REFERENCE_HOVER_EIGENVALUES


def _sorted(ev) -> tuple[complex, ...]:
    ev = np.asarray(ev, dtype=complex)
    ev = ev[np.lexsort((ev.imag, ev.real))]
    return tuple(complex(e) for e in ev)


def _scas_gain(model: HelicopterParams) -> np.ndarray:
    """K (4 x 8): actuator increment (stick units) per unit of [u v w p q r phi theta]."""
    K = np.zeros((N_STICK, 8))
    iq, ip, ir = BODY_NAMES.index("q"), BODY_NAMES.index("p"), BODY_NAMES.index("r")
    iphi, ith = BODY_NAMES.index("phi"), BODY_NAMES.index("theta")
    K[LONG, ith] = model.scas_pitch_att
    K[LONG, iq] = model.scas_pitch_rate
    K[LAT, iphi] = model.scas_roll_att
    K[LAT, ip] = model.scas_roll_rate
    K[PED, ir] = model.scas_yaw_rate
    return K


def _per_rad(model: HelicopterParams) -> dict:
    names = ("Z_coll", "Y_tr", "L_lat", "L_tr", "L_coll", "M_long", "M_coll", "M_tr")
    names += ("N_coll", "N_tr", "N_lat")
    return {n: float(getattr(model, n)) for n in names}


def _closed(A_rb: np.ndarray, G: np.ndarray, model: HelicopterParams) -> tuple[complex, ...]:
    return _sorted(np.linalg.eigvals(A_rb + G @ _scas_gain(model)))


def describe(name: str, scas: bool = False) -> PlantDescription:
    """The description of plant ``name`` ("generic" or "jsbsim")."""
    if name == "generic":
        return _describe_generic(scas)
    if name == "jsbsim":
        return _describe_jsbsim(scas)
    raise ValueError(f"unknown plant {name!r} (generic or jsbsim)")


def _describe_generic(scas: bool) -> PlantDescription:
    from noeflight.vehicle.trim import trim

    model = generic_helicopter()
    bare = replace(model, scas_enabled=False)
    trims, tables, A0 = [], {n: [] for n in DERIVATIVE_NAMES}, None
    rows = {c: BODY_NAMES.index(v) for c, v in zip("XYZLMN", "uvwpqr", strict=True)}
    cols = {v: BODY_NAMES.index(v) for v in "uvwpqr"}
    for spd in SPEEDS_KT:
        tr = trim(bare, spd * KT_TO_MPS)
        trims.append(
            dict(
                speed_kt=spd,
                stick=tuple(float(v) for v in tr.stick),
                phi_deg=tr.phi_rad * RAD_TO_DEG,
                theta_deg=tr.theta_rad * RAD_TO_DEG,
            )
        )
        A, _ = linearize_body(bare, tr.x, tr.stick)
        for n in DERIVATIVE_NAMES:
            tables[n].append(float(A[rows[n[0]], cols[n[1]]]))
        if spd == 0.0:
            A0 = A[RIGID_BODY, RIGID_BODY]
    # In this model the actuators act through the lagged flapping and thrust: their
    # quasi-steady effect (rotor states at their steady values) is the comparable one.
    G = _quasi_steady_control(bare)
    control = tuple(tuple(float(v) for v in G[r]) for r in range(6))
    ev = _sorted(np.linalg.eigvals(A0))
    ev_scas = _closed(A0, _rigid_rows(G), model) if scas else None
    return PlantDescription(
        name="generic",
        scas=scas,
        trims=tuple(trims),
        derivatives={k: tuple(v) for k, v in tables.items()},
        control_per_stick=control,
        control_per_rad=_per_rad(model),
        eigenvalues=ev,
        eigenvalues_scas=ev_scas,
    )


def _quasi_steady_control(params: HelicopterParams) -> np.ndarray:
    """d[X Y Z L M N]/d(stick) of the generic model at its hover trim with the rotor states
    at their steady values (central differences of the derivative function)."""
    from noeflight.frames import quat_to_dcm
    from noeflight.vehicle import model as m
    from noeflight.vehicle import params as hp
    from noeflight.vehicle.state import (
        COLL,
        I_A1,
        I_ACT,
        I_AT,
        I_B1,
        LAT,
        LONG,
        SL_ACT,
        SL_OMEGA,
        SL_Q,
        SL_V,
    )
    from noeflight.vehicle.trim import trim

    tr = trim(params, 0.0)
    P = hp.pack(params)
    h = 1e-5
    G = np.empty((6, N_STICK))
    R = quat_to_dcm(np.ascontiguousarray(tr.x[SL_Q]))
    for j in range(N_STICK):
        out = []
        for s in (h, -h):
            x = tr.x.copy()
            x[I_ACT + j] += s
            act = x[SL_ACT]
            x[I_AT] = m.thrust_steady(P, act[COLL])
            x[I_A1] = params.long_gain_rad * act[LONG]
            x[I_B1] = params.lat_gain_rad * act[LAT]
            xd = m.derivatives_compiled(x, act.copy(), P)
            out.append(np.concatenate((R.T @ xd[SL_V], xd[SL_OMEGA])))
        G[:, j] = (out[0] - out[1]) / (2.0 * h)
    return G


def _rigid_rows(G6: np.ndarray) -> np.ndarray:
    """The 8 x 4 input matrix onto [u v w p q r phi theta] (no direct effect on the angles)."""
    out = np.zeros((8, N_STICK))
    out[:6] = G6
    return out


def _describe_jsbsim(scas: bool) -> PlantDescription:
    from noeflight.vehicle import identify

    ident = identify.identification()
    model = identify.autopilot_model(ident, scas=scas)
    trims = tuple(
        dict(
            speed_kt=t.speed_kt,
            stick=tuple(t.stick),
            phi_deg=t.phi_rad * RAD_TO_DEG,
            theta_deg=t.theta_rad * RAD_TO_DEG,
            jsbsim_commands=tuple(t.jsbsim_commands),
        )
        for t in ident.trims
    )
    A0 = np.asarray(ident.rigid_body_A[0])
    G = np.asarray(ident.control)
    ev = _sorted([complex(*e) for e in ident.hover_eigenvalues])
    ev_scas = None
    if scas:
        # the stick-feed terms grow the cyclic's effect: G in the model's stick units
        Gm = G.copy()
        Gm[:, LONG] *= model.long_gain_rad / ident.rigging.long_gain
        Gm[:, LAT] *= model.lat_gain_rad / ident.rigging.lat_gain
        ev_scas = _closed(A0, _rigid_rows(Gm), model)
    return PlantDescription(
        name="jsbsim",
        scas=scas,
        trims=trims,
        derivatives={k: tuple(v) for k, v in ident.derivatives.items()},
        control_per_stick=tuple(tuple(float(v) for v in r) for r in G),
        control_per_rad=_per_rad(model),
        eigenvalues=ev,
        eigenvalues_scas=ev_scas,
    )


def _fmt_ev(e: complex) -> str:
    if abs(e.imag) < 1e-9:
        return f"{e.real:.3f}"
    return f"{e.real:.3f}{'+' if e.imag >= 0 else '-'}{abs(e.imag):.3f}i"


def render(d: PlantDescription) -> str:
    """The description as plain text (what ``noe plant`` prints)."""
    lines = [f"plant {d.name} (SCAS {'on' if d.scas else 'off'}; derivatives of the bare airframe)"]
    lines.append("")
    lines.append("trim, level flight   long     lat      coll     ped      phi_deg  theta_deg")
    for t in d.trims:
        s = t["stick"]
        lines.append(
            f"  {t['speed_kt']:5.1f} kt         "
            + " ".join(f"{v:8.4f}" for v in s)
            + f" {t['phi_deg']:8.3f} {t['theta_deg']:9.3f}"
        )
    lines.append("")
    lines.append("stability derivatives (SI; force rows per mass, moment rows per inertia)")
    lines.append("  name     " + "".join(f"{s:>10.0f} kt" for s in SPEEDS_KT))
    for n in DERIVATIVE_NAMES:
        lines.append(f"  {n:<8} " + "".join(f"{v:13.4f}" for v in d.derivatives[n]))
    lines.append("")
    lines.append("hover control derivatives per unit stick (m/s^2, rad/s^2)")
    lines.append("         " + "".join(f"{n:>10}" for n in STICK_NAMES))
    for r, row in zip(CONTROL_ROWS, d.control_per_stick, strict=True):
        lines.append(f"  {r:<6} " + "".join(f"{v:10.3f}" for v in row))
    lines.append(
        "the autopilot model's, per rad of blade angle: "
        + ", ".join(f"{k} {v:.3f}" for k, v in d.control_per_rad.items())
    )
    lines.append("")
    lines.append("hover eigenvalues, bare airframe [u v w p q r phi theta]:")
    lines.append("  " + ", ".join(_fmt_ev(e) for e in d.eigenvalues))
    lines.append("  data sheet (AH-1S, JSBSim 1.3.3): ")
    lines[-1] += ", ".join(_fmt_ev(complex(e)) for e in d.reference_eigenvalues)
    if d.eigenvalues_scas is not None:
        lines.append("hover eigenvalues with the model's SCAS (quasi-steady actuators):")
        lines.append("  " + ", ".join(_fmt_ev(e) for e in d.eigenvalues_scas))
    return "\n".join(lines) + "\n"


def as_dict(d: PlantDescription) -> dict:
    """JSON-ready (complex numbers as [re, im])."""

    def c(ev):
        return None if ev is None else [[e.real, e.imag] for e in ev]

    return dict(
        name=d.name,
        scas=d.scas,
        trims=list(d.trims),
        derivatives={k: list(v) for k, v in d.derivatives.items()},
        control_per_stick=[list(r) for r in d.control_per_stick],
        control_per_rad=d.control_per_rad,
        eigenvalues=c(d.eigenvalues),
        eigenvalues_scas=c(d.eigenvalues_scas),
        reference_eigenvalues=c(tuple(complex(e) for e in d.reference_eigenvalues)),
    )


__all__ = ["PlantDescription", "as_dict", "describe", "render"]
