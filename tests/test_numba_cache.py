"""The numba cache folder follows the package's source, so an edit never meets a stale cache."""

from __future__ import annotations

import os
import subprocess
import sys

import noeflight


def test_cache_folder_changes_with_any_source_file(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    first = noeflight.numba_cache_dir(pkg)
    assert noeflight.numba_cache_dir(pkg) == first  # same source, same folder
    (pkg / "sub" / "b.py").write_text("y = 3\n")  # a callee's module edited
    second = noeflight.numba_cache_dir(pkg)
    assert second != first
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    assert noeflight.numba_cache_dir(pkg) == first


def test_importing_the_package_points_numba_there_unless_the_user_did():
    code = "import noeflight, numba; print(numba.config.CACHE_DIR)"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(noeflight.numba_cache_dir())
    env["NUMBA_CACHE_DIR"] = "/tmp/user-choice"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "/tmp/user-choice"
