"""[[gate]]: named segments whose crossings summary.json lists (sim/gates.py)."""

from __future__ import annotations

import numpy as np
import pytest

from noeflight.scenario import ScenarioError, load_scenario
from noeflight.scenario.load import loads_scenario, scenario_from_dict, scenario_to_dict
from noeflight.sim.gates import GateJudge


class _G:
    def __init__(self, name, a, b, above=None):
        self.name, self.from_, self.to, self.above_m = name, a, b, above


def _flat(n, e):
    return np.zeros_like(np.asarray(n, dtype=float))


def test_a_crossing_is_found_inside_a_tick_with_its_time_place_height_and_side():
    j = GateJudge([_G("g", (0.0, 0.0), (10.0, 0.0), above=4.0)], _flat)
    j.step(1.0, 0.1, 5.0, 2.0, 5.0, 5.0, -2.0, 3.0)  # east to west, 5 -> 3 m up
    (c,) = j.crossings
    assert c.t_s == pytest.approx(1.05) and (c.north_m, c.east_m) == pytest.approx((5.0, 0.0))
    assert c.h_agl_m == pytest.approx(4.0) and c.above is False
    assert c.side == "left"  # from the gate's right (east of a northward gate) to its left
    j.step(2.0, 0.1, 5.0, -2.0, 6.0, 5.0, 2.0, 6.0)
    assert j.crossings[-1].side == "right" and j.crossings[-1].above is True
    assert j.summary()["gates_crossed"] == ["g"] and len(j.summary()["gates"]) == 2


def test_no_crossing_beyond_the_ends_parallel_or_short_of_the_gate():
    j = GateJudge([_G("g", (0.0, 0.0), (10.0, 0.0))], _flat)
    j.step(0.0, 0.1, 11.0, 1.0, 5.0, 11.0, -1.0, 5.0)  # past the end
    j.step(0.0, 0.1, 1.0, 1.0, 5.0, 9.0, 1.0, 5.0)  # parallel
    j.step(0.0, 0.1, 5.0, 2.0, 5.0, 5.0, 0.5, 5.0)  # stops short
    assert j.crossings == []
    # touching the gate at the tick's end counts once (u = 1), not again at the next start
    j.step(0.0, 0.1, 5.0, 1.0, 5.0, 5.0, 0.0, 5.0)
    j.step(0.1, 0.1, 5.0, 0.0, 5.0, 5.0, -1.0, 5.0)
    assert len(j.crossings) == 1


def test_gate_names_are_unique_and_a_gate_has_a_length():
    d = scenario_to_dict(load_scenario("fig7"))
    d["gate"] = [*d["gate"], {**d["gate"][0]}]
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(d, "g.toml")
    assert any(line.startswith("g.toml: gate[4].name:") for line in e.value.problems)
    d["gate"] = [{"name": "x", "from": [5.0, 5.0], "to": [5.0, 5.0]}]
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(d, "g.toml")
    assert any("gate[0].to" in line and "length 0" in line for line in e.value.problems)


GATED = """
name = "gated"
[flight]
max_time_s = 30.0
[route]
waypoints = [[0.0, 0.0], [120.0, 0.0]]
[[gate]]
name = "across"
from = [60.0, -20.0]
to = [60.0, 20.0]
above_m = 3.0
[[gate]]
name = "aside"
from = [60.0, 30.0]
to = [60.0, 60.0]
"""


def test_gates_are_judged_every_tick_whatever_the_log_rate():
    from noeflight.sim.loop import fly

    a = fly(loads_scenario(GATED, "<g>"), sensor_threads=1)
    b = fly(loads_scenario(GATED, "<g>", overrides=[("sim.log_rate_hz", 0.1)]), sensor_threads=1)
    assert a.summary["gates_crossed"] == ["across"]
    (c,) = a.summary["gates"]
    assert c["side"] == "left" and c["above"] is True  # northward across an eastward gate
    assert b.summary["gates"] == a.summary["gates"]


def test_the_campaign_rates_each_gate_with_its_interval():
    import json

    from noeflight.campaign import report
    from noeflight.campaign.stats import group_stats

    def row(*crossings):
        gates = [{"gate": g, "above": a} for g, a in crossings]
        return {"status": "ok", "outcome": "reached", "gates": json.dumps(gates)}

    rows = [row(("opening", None), ("over", True)), row(("over", False)), row(), row()]
    g = group_stats("case 0", (), rows)
    opening, over = g.gates
    assert (opening.gate, opening.crossed.k, opening.crossed.n, opening.above) == (
        "opening", 1, 4, None
    )  # fmt: skip
    assert (over.crossed.k, over.above.k, over.above.n) == (2, 1, 4)
    md = report.markdown([g], "c")
    assert "| case 0 | opening | 25% [5%, 70%] | - |" in md
    assert "| case 0 | over | 50% [15%, 85%] | 25% [5%, 70%] |" in md
