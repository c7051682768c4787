"""The flythrough movie: an MP4 of the asked size and frame count, through ffmpeg."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from noeflight.viz.movie import write_movie
from noeflight.viz.params import VizParams
from noeflight.viz.scene import scene_from_result
from synthetic_flight import synthetic_result

pytestmark = pytest.mark.skipif(
    shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None,
    reason="ffmpeg is absent (Debian package ffmpeg)",
)


def test_movie_has_the_asked_size_and_frames(tmp_path):
    result = synthetic_result()
    params = VizParams(movie_max_frames=12, movie_size_px=(320, 240))
    path = write_movie(result, scene_from_result(result), tmp_path / "m.mp4", params)
    probe = subprocess.run(
        [
            "ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
            "-show_entries", "stream=width,height,nb_read_frames", "-of", "csv=p=0", str(path),
        ],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    w, h, frames = (int(x) for x in probe.stdout.strip().split(","))
    assert (w, h, frames) == (320, 240, 12)
