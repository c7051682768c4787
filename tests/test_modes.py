"""The guidance modes (guidance/modes.py): one enum, written as the spec's strings."""

from __future__ import annotations

import json

import numpy as np

from noeflight.guidance import EVENT_KINDS as GUIDANCE_EVENT_KINDS
from noeflight.guidance.modes import Mode
from noeflight.sim.recorder import NUMERIC_COLUMNS, Recorder
from noeflight.sim.result import Event
from spec_contract import EVENT_KINDS


def test_modes_are_the_spec_decision_kinds_in_fig3_order():
    # docs/spec/cli.md's event kinds are the modes and the database shift
    assert [m.value for m in Mode] == [k for k in EVENT_KINDS if k != "database_shift"]
    assert list(GUIDANCE_EVENT_KINDS[: len(Mode)]) == list(Mode)


def test_a_mode_is_its_string_in_every_output():
    assert Mode.HOVER_TURN == "hover_turn" and f"{Mode.TURN_LEFT}" == "turn_left"
    assert Mode("contour") is Mode.CONTOUR
    counts = {Mode.CONTOUR: 2, Mode.DIRECT: 1}
    assert json.dumps(dict(sorted(counts.items()))) == '{"contour": 2, "direct": 1}'
    ev = Event(1.5, Mode.TURN_RIGHT, "x")
    assert json.dumps(ev.to_dict(), sort_keys=True) == json.dumps(
        Event(1.5, "turn_right", "x").to_dict(), sort_keys=True
    )
    # a summary read back from JSON (plain strings) is looked up with the enum
    assert json.loads(json.dumps(counts)).get(Mode.CONTOUR) == 2


def test_log_mode_column_is_the_same_from_modes_or_strings():
    modes = [Mode.DIRECT, Mode.TURN_LEFT, Mode.HOVER_TURN, Mode.CONTOUR, Mode.DIRECT]
    a, b = Recorder(4), Recorder(4)
    idx = a.index(NUMERIC_COLUMNS)
    vals = np.zeros(len(NUMERIC_COLUMNS))
    for m in modes:
        a.append_values(m, idx, vals)
        b.append_values(m.value, idx, vals)
    ta, tb = a.to_table(), b.to_table()
    assert ta.column("mode").equals(tb.column("mode"))
    assert ta.column("mode").to_pylist() == [m.value for m in modes]
    assert all(type(v) is str for v in ta.column("mode").to_pylist())
