"""The pilot of the paper's Sec. II.A ([pilot], guidance.PilotGate), scripted and headless."""

from __future__ import annotations

import numpy as np
import pytest

from noeflight.scenario import ScenarioError, load_scenario
from noeflight.sim.loop import fly


def _fly(*overrides):
    return fly(load_scenario("fig9", list(overrides)), sensor_threads=1)


def _first(r, kind):
    return next(e.t for e in r.events if e.kind == kind)


def _speed_between(r, t0, t1):
    t = r.column("t_s")
    sel = (t > t0) & (t < t1)
    return r.column("speed_mps")[sel]


def test_an_approving_pilot_gives_contour_flight_after_the_delay_in_a_hover():
    r = _fly(("pilot.response", "approve"), ("pilot.delay_s", 8.0))
    alert = _first(r, "pilot_alert")
    assert _first(r, "pilot_response") == pytest.approx(alert + 8.0, abs=0.11)
    assert _first(r, "contour") == pytest.approx(alert + 8.0, abs=0.11)
    # one alert for the blockage, and the answer before the mode it allows
    kinds = [e.kind for e in r.events if e.t <= alert + 8.2]
    assert kinds.count("pilot_alert") == 1
    assert kinds.index("pilot_response") < kinds.index("contour")
    assert np.max(_speed_between(r, alert + 4.0, alert + 8.0)) < 1.0  # waiting in a hover
    assert r.summary["outcome"] == "reached" and r.summary["gates_crossed"] == ["over_trees"]


def test_no_answer_is_taken_for_an_incapacitated_pilot_after_the_timeout():
    r = _fly(("pilot.response", "none"), ("pilot.timeout_s", 6.0))
    alert = _first(r, "pilot_alert")
    assert _first(r, "pilot_timeout") == pytest.approx(alert + 6.0, abs=0.11)
    assert _first(r, "contour") == pytest.approx(alert + 6.0, abs=0.11)
    assert not any(e.kind == "pilot_response" for e in r.events)
    assert r.summary["outcome"] == "reached"


def test_a_declining_pilot_keeps_the_hover_and_the_wider_search_goes_round():
    r = _fly(("pilot.response", "decline"), ("pilot.delay_s", 2.0))
    assert any(e.kind == "pilot_response" and "decline" in e.detail for e in r.events)
    assert not any(e.kind == "contour" for e in r.events)  # never climbed over
    assert "over_trees" not in r.summary["gates_crossed"]
    assert r.summary["outcome"] == "reached" and not r.summary["collided"]


def test_without_a_pilot_table_the_switch_to_contour_is_at_once():
    # No pilot to wait for: contour follows the blockage at once (within 2 s of the alert when
    # the law hover-turned first; fig9 as flown goes from its turn straight to contour), and
    # at least 6 s before it does with a pilot who approves after 8 s.
    r = _fly()
    contour = _first(r, "contour")
    alerts = [e.t for e in r.events if e.kind == "pilot_alert"]
    if alerts:
        assert contour - alerts[0] < 2.0
    assert not any(e.kind in ("pilot_response", "pilot_timeout") for e in r.events)
    waited = _fly(("pilot.response", "approve"), ("pilot.delay_s", 8.0))
    assert _first(waited, "contour") - contour > 6.0


def test_a_bad_pilot_table_is_refused_naming_the_key():
    with pytest.raises(ScenarioError) as e:
        load_scenario("fig9", [("pilot.response", "maybe")])
    assert any("pilot.response" in line for line in e.value.problems)
