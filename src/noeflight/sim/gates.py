"""Gates that name behaviours: the crossings of the scenario's ``[[gate]]`` segments.

A gate is a segment ``from`` - ``to`` in [north, east] (docs/scenarios.md, "[[gate]]"). The
closed loop calls ``GateJudge.step`` on every plant tick with the centre of gravity's motion
over the tick, so a crossing is found whatever the log rate: the tick's horizontal segment is
intersected with every gate's. A crossing records, in the order they happen:

- ``gate``: its name; ``t_s``: the time of the crossing (linear within the tick);
- ``north_m``, ``east_m``: where; ``h_agl_m``: the centre of gravity's height above the true
  ground there;
- ``above``: ``h_agl_m > above_m`` for a gate with ``above_m`` (None without);
- ``side``: ``"left"`` when the helicopter crossed from the gate's right to its left (looking
  from ``from`` to ``to``), ``"right"`` the other way.

``summary.json`` lists them as ``gates`` and names the gates crossed, first crossings in order,
as ``gates_crossed``; the campaign summary rates each gate with its 95 % Wilson interval
(``campaign/stats.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

GroundHeight = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class GateCrossing:
    gate: str
    t_s: float
    north_m: float
    east_m: float
    h_agl_m: float
    above: bool | None
    side: str  # "left" | "right"

    def as_dict(self) -> dict:
        return {
            "gate": self.gate,
            "t_s": float(round(self.t_s, 6)),
            "north_m": self.north_m,
            "east_m": self.east_m,
            "h_agl_m": self.h_agl_m,
            "above": self.above,
            "side": self.side,
        }


class GateJudge:
    """The crossings of one flight (module docstring). ``gates``: the scenario's ``gate``
    entries (``name``, ``from_``, ``to``, ``above_m``)."""

    def __init__(self, gates: Sequence, ground_height: GroundHeight) -> None:
        self._gates = [
            (g.name, float(g.from_[0]), float(g.from_[1]), float(g.to[0]), float(g.to[1]),
             None if g.above_m is None else float(g.above_m))
            for g in gates
        ]  # fmt: skip
        self._ground = ground_height
        self.crossings: list[GateCrossing] = []

    def __bool__(self) -> bool:
        return bool(self._gates)

    def step(self, t0: float, dt: float, n0: float, e0: float, h0: float, n1: float,
             e1: float, h1: float) -> None:  # fmt: skip
        """The motion of one tick: from (n0, e0) at height h0 (up) at t0 to (n1, e1, h1)."""
        dn, de = n1 - n0, e1 - e0
        for name, an, ae, bn, be, above_m in self._gates:
            gn, ge = bn - an, be - ae
            den = dn * ge - de * gn  # cross(motion, gate)
            if den == 0.0:
                continue  # parallel (or no motion): no crossing this tick
            # p0 + u (p1 - p0) = a + w (b - a); u in (0, 1], w in [0, 1]
            qn, qe = an - n0, ae - e0
            u = (qn * ge - qe * gn) / den
            w = (qn * de - qe * dn) / den
            if not (0.0 < u <= 1.0 and 0.0 <= w <= 1.0):
                continue
            n, e = n0 + u * dn, e0 + u * de
            ground = float(self._ground(np.array([n]), np.array([e]))[0])
            h_agl = h0 + u * (h1 - h0) - ground
            above = None if above_m is None else bool(h_agl > above_m)
            # crossing from the gate's right to its left: cross(gate, motion) > 0 in (n, e)
            # is a left turn of the gate's direction (east is right of north)
            side = "left" if den > 0.0 else "right"
            self.crossings.append(
                GateCrossing(name, t0 + u * dt, float(n), float(e), float(h_agl), above, side)
            )

    def summary(self) -> dict:
        """``gates`` (every crossing, in order) and ``gates_crossed`` (first crossings)."""
        first: list[str] = []
        for c in self.crossings:
            if c.gate not in first:
                first.append(c.gate)
        return {"gates": [c.as_dict() for c in self.crossings], "gates_crossed": first}
