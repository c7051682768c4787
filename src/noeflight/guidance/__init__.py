"""Obstacle-avoidance guidance (Sec. II.A; the first four blocks of Fig. 2).

reference_point -> range_map -> path_selection (Fig. 3) -> altitude_profile (Fig. 4), with the
safe speed of Sec. II.B; ``guidance.Guidance`` runs them each cycle. See docs/guidance.md.

The names below are loaded when first asked for (``from noeflight.guidance import Guidance``),
not when the package is: the scenario imports ``guidance.params`` (the parameter dataclasses,
below the scenario in tests/test_layers.py's order), which must not load the guidance laws.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "EVENT_KINDS": "noeflight.guidance.guidance",
    "ContourOnlyGuidance": "noeflight.guidance.guidance",
    "Guidance": "noeflight.guidance.guidance",
    "GuidanceOutput": "noeflight.guidance.base",
    "Mode": "noeflight.guidance.modes",
    "make_guidance": "noeflight.guidance.guidance",
    "KNOWN_LAWS": "noeflight.guidance.params",
    "GuidanceParams": "noeflight.guidance.params",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'noeflight.guidance' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
