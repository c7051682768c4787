"""Numba's ``njit`` for this package, with its cache kept per source state.

Every jitted module takes ``njit`` from here (tests/test_numba_cache.py checks it), not from
numba: the first function it compiles points numba's cache at ``numba_cache_dir()``, a
folder keyed on a hash of every source file of the package. Numba decides whether a cached
function is current from that function's own file only, so a jitted function that calls a
jitted function of another module would keep a stale copy of the callee after the callee's
file is edited (seen here: a flight that differed in its last bits from a fresh compile).
Keyed on the whole source, any edit starts from a clean cache: the same source always gives
the same flight. The hash reads ~70 small files (about a millisecond), once per process.

Nothing happens when ``noeflight`` itself is imported; old folders are pruned by the ``noe``
command (``prune_cache_dirs``), not by an import.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numba

from noeflight._version import __version__

KEEP_CACHE_STATES = 4  # cache folders kept by prune_cache_dirs, the current one included
_PACKAGE = Path(__file__).resolve().parent
_state = {"configured": False}


def numba_cache_dir(src: Path | None = None) -> Path:
    """The cache folder of the package's source state (of the package at ``src``)."""
    src = Path(src) if src is not None else _PACKAGE
    h = hashlib.sha256(__version__.encode())
    for p in sorted(src.rglob("*.py")):
        h.update(p.relative_to(src).as_posix().encode())
        h.update(p.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "noeflight" / "numba" / h.hexdigest()[:20]


def use_cache_dir() -> Path | None:
    """Point numba's cache at ``numba_cache_dir()`` (once per process); returns it, or None
    where the user's own NUMBA_CACHE_DIR wins or the folder cannot be made (a read-only
    home: numba then uses its own locations)."""
    if _state["configured"]:
        return _state.get("path")
    _state["configured"] = True
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    try:
        path = numba_cache_dir()
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    # the environment for numba's configuration reloads and for worker processes; the live
    # configuration for the functions compiled from now on
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    numba.config.CACHE_DIR = str(path)
    _state["path"] = path
    return path


def njit(*args, **kwargs):
    """``numba.njit``, after ``use_cache_dir()``: same arguments, same result."""
    use_cache_dir()
    return numba.njit(*args, **kwargs)


def prune_cache_dirs(current: Path | None = None) -> list[Path]:
    """Remove all but the newest ``KEEP_CACHE_STATES`` cache folders (``current``, default
    this source state's, counts as the newest); returns the folders removed."""
    current = Path(current) if current is not None else numba_cache_dir()
    removed: list[Path] = []
    try:
        if not current.is_dir():
            return removed
        os.utime(current)
        others = [p for p in current.parent.iterdir() if p.is_dir() and p != current]
        others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
        for old in others[KEEP_CACHE_STATES - 1 :]:
            shutil.rmtree(old, ignore_errors=True)
            removed.append(old)
    except OSError:
        pass
    return removed


__all__ = ["njit", "numba_cache_dir", "prune_cache_dirs", "use_cache_dir"]
