"""The guidance's numba kernels give what the numpy code they replaced gives, bit for bit.

The same random range maps and height grids as benchmarks/bench_guidance.py (which checks
2000 maps before it times anything), fewer of them: a faster kernel that changed a result,
on this machine's compiler and libm, would change every flight.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import bench_guidance as bg  # noqa: E402


@pytest.fixture
def few(monkeypatch):
    monkeypatch.setattr(bg, "N_CHECK_MAPS", 300)
    monkeypatch.setattr(bg, "N_CHECK_GRIDS", 300)


def test_path_selection_kernels_equal_numpy(few):
    seen = bg.check_path_selection(np.random.default_rng(11))
    assert seen > 200  # the maps did produce turning candidates to compare


def test_footprint_kernel_equals_numpy(few):
    bg.check_footprint(np.random.default_rng(12))  # raises SystemExit on a difference
