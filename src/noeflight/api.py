"""The Python API: load a scenario, fly it, look at the flight (docs/api.md).

    import noeflight

    sc = noeflight.load_scenario("fig7", seed=3, **{"flight.speed_kt": 20})
    result = noeflight.fly(sc, **{"guidance.law": "contour-only"})
    result.summary["outcome"], result.to_pandas(), result.plot()

The same calls as ``noe fly``: ``load_scenario`` is the CLI's loading (built-in names, files,
``--set``, ``--seed``) and ``fly`` its closed loop (``noeflight.sim.loop.fly``), so a scenario
flown here and with ``noe fly`` with the same overrides and seed is the same flight, bit for bit.

Overrides are the keys ``noe fly --set`` takes, as keyword arguments, in either form:

- dotted: ``**{"flight.speed_kt": 20, "region[0].count": 30, "guidance.params.height_m": 4}``;
- nested: ``flight={"speed_kt": 20}``, ``guidance={"law": "vfh", "rate_hz": 5}``: a dict value
  is a table, set key by key (the keys it leaves out keep the scenario's values); any other
  value is set whole (``tree=[...]`` replaces the array).

Values are Python values (numbers, strings, booleans, lists, dicts), not TOML text. A problem
raises ``noeflight.scenario.ScenarioError`` with one line per problem, naming the scenario and
the key; a key given as an override is named as on the command line (``--set KEY``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

from noeflight.scenario.load import load_scenario as _load
from noeflight.scenario.load import scenario_from_dict, scenario_to_dict
from noeflight.scenario.schema import Scenario
from noeflight.sim.result import FlightResult


def overrides_list(overrides: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """Keyword overrides as (dotted key, value) pairs, nested dicts flattened in order:
    ``{"flight": {"speed_kt": 20}, "seed": 3}`` -> ``[("flight.speed_kt", 20), ("seed", 3)]``."""
    pairs: list[tuple[str, Any]] = []

    def walk(key: str, value: Any) -> None:
        if isinstance(value, Mapping) and value:
            for sub, v in value.items():
                walk(f"{key}.{sub}", v)
        else:
            pairs.append((key, value))

    for key, value in overrides.items():
        walk(str(key), value)
    return pairs


def load_scenario(
    name_or_path: str | os.PathLike[str], seed: int | None = None, **overrides: Any
) -> Scenario:
    """The validated scenario of a built-in name (``"fig6"``) or a TOML file, with its seed
    replaced when ``seed`` is given and the overrides applied (module docstring). Raises
    ``ScenarioError`` listing every problem."""
    return _load(name_or_path, overrides=overrides_list(overrides), seed=seed)


def with_overrides(scenario: Scenario, seed: int | None = None, **overrides: Any) -> Scenario:
    """``scenario`` with the overrides applied and validated again (the scenario itself when
    there are none): the same scenario ``load_scenario`` gives for them from its file."""
    if seed is None and not overrides:
        return scenario
    return scenario_from_dict(
        scenario_to_dict(scenario),
        source=scenario.source,
        overrides=overrides_list(overrides),
        seed=seed,
    )


def fly(
    scenario: Scenario | str | os.PathLike[str],
    *,
    seed: int | None = None,
    snapshots: Sequence[float] = (),
    progress=None,
    sensor_threads: int = 2,
    **overrides: Any,
) -> FlightResult:
    """Fly one scenario to its end (reached, collided, timeout or diverged) and return its
    ``FlightResult``: ``.summary`` (summary.json's keys), ``.events``, ``.log`` (an Arrow
    table; ``.to_pandas()``), ``.plot()``, ``.save(folder)``.

    ``scenario``: a ``Scenario`` (``load_scenario``) or a built-in name or file path (loaded
    first). ``seed`` and the overrides as for ``load_scenario``. ``snapshots``: times (s) at
    which to keep the range image and the database (``result.snapshots``). ``progress``: a
    callable ``progress(t_s, max_time_s, decisions)`` called every simulated second.
    ``sensor_threads``: threads sharing each range image's ray cast (the same image with
    any number)."""
    from noeflight.sim.loop import fly as fly_loop  # the closed loop (imports numba, Embree)

    if isinstance(scenario, Scenario):
        scenario = with_overrides(scenario, seed, **overrides)
    else:
        scenario = load_scenario(scenario, seed, **overrides)
    return fly_loop(scenario, snapshots=snapshots, progress=progress, sensor_threads=sensor_threads)


__all__ = ["FlightResult", "Scenario", "fly", "load_scenario", "overrides_list", "with_overrides"]
