"""Multi-rate scheduling on integer ticks of the base rate.

Every rate must divide the base rate; time is ``k * dt``, never accumulated.
"""

from __future__ import annotations

from dataclasses import dataclass


class RateError(ValueError):
    """A rate that does not divide the base rate (names the key in the message)."""


@dataclass(frozen=True)
class RateSchedule:
    base_hz: float
    periods: dict[str, int]  # ticks between runs of each component

    @classmethod
    def build(cls, base_hz: float, rates_hz: dict[str, float]) -> RateSchedule:
        periods: dict[str, int] = {}
        problems = []
        for name, hz in rates_hz.items():
            if hz <= 0 or hz > base_hz:
                problems.append(f"{name}: {hz:g} Hz must be in (0, {base_hz:g}] Hz")
                continue
            ratio = base_hz / hz
            n = round(ratio)
            if abs(ratio - n) > 1e-9 * ratio:
                problems.append(
                    f"{name}: {hz:g} Hz does not divide the base rate {base_hz:g} Hz "
                    f"(base/rate = {ratio:g} is not a whole number)"
                )
                continue
            periods[name] = n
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
