"""The numba cache folder follows the package's source, so an edit never meets a stale cache;
importing ``noeflight`` alone touches nothing; every jitted module compiles through it."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import noeflight
from noeflight import _jit

SRC = Path(noeflight.__file__).resolve().parent


def test_cache_folder_changes_with_any_source_file(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    first = _jit.numba_cache_dir(pkg)
    assert _jit.numba_cache_dir(pkg) == first  # same source, same folder
    (pkg / "sub" / "b.py").write_text("y = 3\n")  # a callee's module edited
    second = _jit.numba_cache_dir(pkg)
    assert second != first
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    assert _jit.numba_cache_dir(pkg) == first


def _run(code: str, env: dict) -> str:
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_importing_the_package_has_no_side_effect(tmp_path):
    # a fresh cache home: the import creates nothing in it, sets no NUMBA_CACHE_DIR and does
    # not import numba
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = (
        "import os, sys, noeflight; "
        "print(os.environ.get('NUMBA_CACHE_DIR'), 'numba' in sys.modules)"
    )
    assert _run(code, env) == "None False"
    assert list(tmp_path.iterdir()) == []


def test_a_jitted_module_points_numba_there_unless_the_user_did(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = "import noeflight.frames, numba; print(numba.config.CACHE_DIR)"
    expect = _run("from noeflight._jit import numba_cache_dir; print(numba_cache_dir())", env)
    assert expect.startswith(str(tmp_path))
    assert _run(code, env) == expect
    assert Path(expect).is_dir()
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "user-choice")
    assert _run(code, env) == str(tmp_path / "user-choice")


def test_every_jitted_module_takes_njit_from_noeflight_jit():
    # numba's own njit would compile into numba's default cache, keyed on its own file only
    # (the stale-callee problem above); a module that jits must take njit from _jit
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        if path.name == "_jit.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "numba":
                offenders += [f"{path.name}: {a.name}" for a in node.names if "jit" in a.name]
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id == "numba"
                and "jit" in node.attr
            ):
                offenders.append(f"{path.name}: numba.{node.attr}")
    assert offenders == []
    # ... and the check sees them: the modules that do jit are found through _jit
    users = [
        p.name for p in SRC.rglob("*.py") if "from noeflight._jit import njit" in p.read_text()
    ]
    assert {"frames.py", "model.py", "loop.py", "embree_packets.py"} <= set(users)


def test_the_cli_prunes_old_cache_folders_keeping_the_newest(tmp_path):
    current = tmp_path / "numba" / "current"
    current.mkdir(parents=True)
    old = []
    for i in range(6):
        p = tmp_path / "numba" / f"old{i}"
        p.mkdir()
        os.utime(p, (1000.0 + i, 1000.0 + i))  # old5 the newest of them
        old.append(p)
    removed = _jit.prune_cache_dirs(current)
    kept = sorted(p.name for p in (tmp_path / "numba").iterdir())
    assert kept == ["current", "old3", "old4", "old5"]  # KEEP_CACHE_STATES = 4 in all
    assert sorted(p.name for p in removed) == ["old0", "old1", "old2"]
    assert _jit.KEEP_CACHE_STATES == 4
