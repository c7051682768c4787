"""``noe plant``: both plants described by one procedure (vehicle/describe.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from noeflight.cli import app
from noeflight.vehicle.describe import describe
from noeflight.vehicle.params import DERIVATIVE_NAMES, generic_helicopter


def test_generic_description_reproduces_its_own_data_sheet():
    """An independent check of the procedure: linearised around its trims, the generic model
    gives back the derivative table it was built from, and its control derivatives per rad."""
    d = describe("generic")
    p = generic_helicopter()
    for name in DERIVATIVE_NAMES:
        # 1 %: at speed the trim has w != 0 and Zu fades beyond 40 kt (params.zu_fade_kt)
        np.testing.assert_allclose(
            d.derivatives[name], getattr(p, name), rtol=0.01, atol=2e-4, err_msg=name
        )
    G = np.array(d.control_per_stick)
    assert G[3, 1] / p.lat_gain_rad == pytest.approx(p.L_lat, rel=1e-4)  # L per lat stick
    assert G[4, 0] / p.long_gain_rad == pytest.approx(p.M_long, rel=1e-4)
    assert G[2, 2] / p.coll_gain_rad == pytest.approx(p.Z_coll, rel=1e-3)


def test_both_plants_have_the_data_sheets_hover_modes():
    """The data sheet's hover eigenvalues came from JSBSim; the generic model is built from
    its derivatives: both must show the unstable pitch oscillation 0.044 +- 0.401i."""
    for name in ("generic", "jsbsim"):
        ev = np.array(describe(name).eigenvalues)
        assert np.min(np.abs(ev - complex(0.044, 0.401))) < 0.03, (name, ev)
        assert np.min(np.abs(ev - (-11.9))) < 0.3, (name, ev)


def test_scas_closes_the_unstable_mode():
    for name in ("generic", "jsbsim"):
        d = describe(name, scas=True)
        assert max(e.real for e in d.eigenvalues) > 0.0
        assert max(e.real for e in d.eigenvalues_scas) < 0.0, (name, d.eigenvalues_scas)


def test_noe_plant_prints_and_refuses():
    r = CliRunner().invoke(app, ["plant", "jsbsim"])
    assert r.exit_code == 0, r.output
    assert "hover eigenvalues" in r.output and "Lp" in r.output
    r = CliRunner().invoke(app, ["plant", "generic", "--json"])
    assert r.exit_code == 0
    assert json.loads(r.output)["name"] == "generic"
    r = CliRunner().invoke(app, ["plant", "nope"])
    assert r.exit_code == 2
