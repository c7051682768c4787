"""The registry of built-in scenarios: the TOML files shipped in ``scenario/builtin/``.

A built-in's name is its file's stem (``builtin/demo.toml`` is ``demo``). Adding a scenario is
adding a file; nothing here lists them by hand.
"""

from __future__ import annotations

import tomllib
from importlib.resources import files
from pathlib import Path

from noeflight.scenario.errors import ScenarioError

BUILTIN_SUFFIX = ".toml"


def _builtin_dir() -> Path:
    # The package ships as plain files (setuptools package-data), so the resource is a path.
    return Path(str(files("noeflight.scenario").joinpath("builtin")))


def builtin_names() -> list[str]:
    """The names of the built-in scenarios, sorted."""
    return sorted(p.stem for p in _builtin_dir().glob(f"*{BUILTIN_SUFFIX}") if p.is_file())


def is_builtin(name: str) -> bool:
    return name in builtin_names()


def builtin_path(name: str) -> Path:
    """The file of built-in ``name``; ScenarioError naming the built-ins when there is none."""
    path = _builtin_dir() / f"{name}{BUILTIN_SUFFIX}"
    if not path.is_file():
        raise ScenarioError(
            [f"{name}: no built-in scenario of that name (built-ins: {', '.join(builtin_names())})"]
        )
    return path


def builtin_descriptions() -> dict[str, str]:
    """``{name: description}`` for every built-in (the file's ``description`` key, unvalidated)."""
    out: dict[str, str] = {}
    for name in builtin_names():
        try:
            raw = tomllib.loads(builtin_path(name).read_text(encoding="utf-8"))
            text = raw.get("description", "")
        except (OSError, tomllib.TOMLDecodeError):
            text = "(unreadable: run `noe check` on it)"
        out[name] = text if isinstance(text, str) else ""
    return out
