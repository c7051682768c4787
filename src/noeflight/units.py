"""Unit conversions. SI inside the package; these are used only at the edges (files, CLI, plots)."""

KT_TO_MPS = 1852.0 / 3600.0
FT_TO_M = 0.3048
DEG_TO_RAD = 0.017453292519943295
RAD_TO_DEG = 57.29577951308232
SLUG_FT2_TO_KG_M2 = 1.3558179483314004
LB_TO_KG = 0.45359237
G0 = 9.80665  # standard gravity, m/s^2


def kt_to_mps(kt: float) -> float:
    return kt * KT_TO_MPS


def mps_to_kt(mps: float) -> float:
    return mps / KT_TO_MPS


def ft_to_m(ft: float) -> float:
    return ft * FT_TO_M


def m_to_ft(m: float) -> float:
    return m / FT_TO_M
