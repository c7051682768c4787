"""A deterministic stand-in for a flight: tests and benchmarks of the campaign machinery.

``StandInFlight`` is a flight function (``FlightTask -> summary dict``) whose summary is a pure
function of the task's seed and overrides, with the keys of a real ``summary.json``. It can
burn a fixed amount of CPU work (``work_iters``: a CPU-bound flight of known cost, for the
scaling benchmark), sleep (``sleep_s``: a slow flight for the kill test), and raise for
chosen seeds (``fail_seeds``).

The one test fixture in the package (the others are under ``tests/``), because campaign
worker processes must import it: the runner hands the flight function to spawned processes
and Dask workers, which unpickle it by its module's name in a fresh interpreter. The package
is importable in any of them; ``tests/`` is no package and is on the path only by pytest's
doing, which a spawned child may inherit but a Dask worker started on its own does not.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass

import numpy as np

STANDIN_BASE_SEED = 100  # the "scenario seed" the stand-in resolver reports for any source
_OUTCOMES = ("reached", "collided", "timeout")
_OUTCOME_P = (0.7, 0.2, 0.1)  # arbitrary, only so that every outcome appears


def standin_base_seed(source: str, overrides: tuple[str, ...]) -> int:
    """Resolver for the stand-in: every source has seed STANDIN_BASE_SEED; refuses 'bad' keys."""
    from noeflight.scenario.errors import ScenarioError

    bad = [o for o in overrides if o.startswith("bad.")]
    if bad:
        raise ScenarioError([f"{source}: {o.split('=')[0]}: unknown key" for o in bad])
    return STANDIN_BASE_SEED


def busy_work(iters: int) -> float:
    """A fixed amount of pure-Python CPU work (holds the GIL, so threads cannot share it)."""
    acc = 0.0
    for i in range(iters):
        acc += (i % 7) * 0.5
    return acc


@dataclass(frozen=True)
class StandInFlight:
    work_iters: int = 0
    sleep_s: float = 0.0
    fail_seeds: tuple[int, ...] = ()

    def __call__(self, task) -> dict:
        if self.work_iters:
            busy_work(self.work_iters)
        if self.sleep_s:
            time.sleep(self.sleep_s)
        if task.seed in self.fail_seeds:
            raise RuntimeError(f"stand-in flight fails for seed {task.seed}")
        return standin_summary(task.source, task.overrides, task.seed)


def standin_summary(source: str, overrides: tuple[str, ...], seed: int) -> dict:
    """A summary-like dict from (source, overrides, seed) alone."""
    salt = zlib.crc32("\n".join((source, *overrides)).encode())
    rng = np.random.default_rng([seed, salt])
    outcome = str(rng.choice(_OUTCOMES, p=_OUTCOME_P))
    n_turns = int(rng.integers(0, 4))
    climbs = int(rng.integers(0, 2))
    events = [{"t": float(i), "kind": "turn_left", "detail": ""} for i in range(n_turns)]
    events += [{"t": 10.0 + i, "kind": "contour", "detail": ""} for i in range(climbs)]
    counts = {}
    if n_turns:
        counts["turn_left"] = n_turns
    if climbs:
        counts["contour"] = climbs
    return {
        "scenario": source,
        "outcome": outcome,
        "collided": outcome == "collided",
        "flight_time_s": float(rng.uniform(50.0, 100.0)),
        "distance_m": float(rng.uniform(300.0, 700.0)),
        "min_clearance_m": float(rng.uniform(-1.0, 6.0)),
        "mean_agl_m": float(rng.uniform(2.0, 6.0)),
        "max_agl_m": float(rng.uniform(6.0, 20.0)),
        "events": events,
        "counts": counts,
        "wall_time_s": 0.0,
        "realtime_factor": 0.0,
        "version": "standin",
    }
