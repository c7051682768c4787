"""noeflight: automatic nap-of-the-earth obstacle-avoidance guidance and control.

After V. H. L. Cheng and T. Lam, "Automatic Guidance and Control for Helicopter Obstacle
Avoidance", NASA Ames Research Center.
"""

from __future__ import annotations

import hashlib
import os
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

try:
    __version__ = version("noeflight")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__", "numba_cache_dir"]


def numba_cache_dir(src: Path | None = None) -> Path:
    """Where numba keeps this package's compiled functions: one folder per source state.

    Numba decides whether a cached function is current from that function's own file only, so
    a jitted function that calls a jitted function of another module keeps a stale copy of the
    callee after the callee's file is edited (seen here: a flight that differed in its last
    bits from a fresh compile). Keying the cache folder on a hash of every source file of the
    package makes any edit start from a clean cache, so the same source always gives the same
    flight. The hash reads ~60 small files at import (about a millisecond).
    """
    src = Path(src) if src is not None else Path(__file__).resolve().parent
    h = hashlib.sha256(__version__.encode())
    for p in sorted(src.rglob("*.py")):
        h.update(p.relative_to(src).as_posix().encode())
        h.update(p.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "noeflight" / "numba" / h.hexdigest()[:20]


def _use_numba_cache_dir() -> None:
    # An explicit NUMBA_CACHE_DIR from the user wins; otherwise ours, set before numba is
    # imported (numba reads it at import) and, if it already is, on its live configuration.
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    try:
        path = numba_cache_dir()
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # read-only home: numba then falls back to its own locations
        return
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = str(path)
    _prune(path)


KEEP_CACHE_STATES = 4  # cache folders of other source states kept (newest first)


def _prune(current: Path) -> None:
    """Remove all but the newest few cache folders of earlier source states."""
    import shutil

    try:
        os.utime(current)
        others = [p for p in current.parent.iterdir() if p.is_dir() and p != current]
        others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
        for old in others[KEEP_CACHE_STATES - 1 :]:
            shutil.rmtree(old, ignore_errors=True)
    except OSError:
        pass


_use_numba_cache_dir()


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
