"""noeflight: automatic nap-of-the-earth obstacle-avoidance guidance and control.

After V. H. L. Cheng and T. Lam, "Automatic Guidance and Control for Helicopter Obstacle
Avoidance", NASA Ames Research Center.

Importing the package does nothing else: no file is read or written (the numba cache is set
up by the jitted modules themselves, ``noeflight._jit``).
"""

from __future__ import annotations

from noeflight._version import __version__

__all__ = ["__version__"]


# The Python API (noeflight.api, docs/api.md), imported on first use: `import noeflight` loads
# none of the simulation (numba, Embree, pydantic) until one of these names is used.
_LAZY = {
    "load_scenario": "noeflight.api",
    "fly": "noeflight.api",
    "FlightResult": "noeflight.sim.result",
    "Scenario": "noeflight.scenario.schema",
    "ScenarioError": "noeflight.scenario.errors",
}
__all__ += list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # once: later look-ups do not come here
        return value
    raise AttributeError(f"module 'noeflight' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
