"""The closed loop's clock: the ``[sim]`` parameters, the rate check, and the schedule.

The loop counts integer ticks of the base rate; every other rate must divide it, and time is
``k * dt``, never accumulated. This module imports nothing of noeflight, so every layer (the
plant, the autopilot, the loop, the scenario schema) reads the base rate and the rate check
from here: the default lives once (``SimParams``), and the check is written once
(``rate_problem``), used by the schema when a file loads and by ``RateSchedule.build``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SimParams:
    """The scenario's ``[sim]`` table. The one place where its defaults live."""

    base_rate_hz: float = 100.0  # the plant's integration rate; every other rate divides it
    log_rate_hz: float = 20.0  # one log row per slow-loop step
    # The sensor pipeline (sim.loop): the range image taken at t is cast on a helper thread
    # while the guidance and the autopilot run, and is in the database from t + one sensor
    # period. A named one-frame latency (0.1 s at 10 Hz), as any real range sensor and its
    # processing have; false gives the zero-latency loop (sense and guide in one cycle).
    sensor_pipeline: bool = True


class RateError(ValueError):
    """A rate that does not divide the base rate (names the key in the message)."""


def rate_problem(base_hz: float, hz: float) -> str | None:
    """Why a component cannot run at ``hz`` on integer ticks of ``base_hz`` (None: it can)."""
    if not hz > 0.0:
        return f"{hz:g} Hz is not a positive rate"
    if hz > base_hz:
        return f"{hz:g} Hz exceeds sim.base_rate_hz = {base_hz:g} Hz"
    ratio = base_hz / hz
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        return (
            f"{hz:g} Hz does not divide sim.base_rate_hz = {base_hz:g} Hz "
            f"(base / rate = {ratio:g} is not a whole number)"
        )
    return None


@dataclass(frozen=True)
class RateSchedule:
    base_hz: float
    periods: dict[str, int]  # ticks between runs of each component

    @classmethod
    def build(cls, base_hz: float, rates_hz: dict[str, float]) -> RateSchedule:
        """The period in ticks of each named rate; ``RateError`` naming every rate that does
        not divide ``base_hz`` (a scenario's rates were already checked when it loaded)."""
        periods: dict[str, int] = {}
        problems = []
        for name, hz in rates_hz.items():
            why = rate_problem(base_hz, hz)
            if why is None:
                periods[name] = round(base_hz / hz)
            else:
                problems.append(f"{name}: {why}")
        if problems:
            raise RateError("; ".join(problems))
        return cls(base_hz=base_hz, periods=periods)

    @property
    def dt(self) -> float:
        return 1.0 / self.base_hz

    def due(self, name: str, k: int) -> bool:
        return k % self.periods[name] == 0

    def time(self, k: int) -> float:
        return k / self.base_hz
