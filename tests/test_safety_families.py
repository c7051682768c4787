"""The generated scenario families flown in closed loop (noeflight.scenario.families):
starts beside walls (first leg toward and away, hover to 25 kt), narrow streets, houses beside
the first leg, an obstacle straight ahead. No flight collides, whatever its outcome.

The scenes are drawn with a seed other than the battery's default (``scripts/safety_battery.py``
flies the whole battery, seed 0): a sample nobody adjusted the guidance for. One flight per
scene, one sensor thread; the whole sample flies in about a minute on one core.
"""

import numpy as np
import pytest

from noeflight.scenario.families import ahead, houses, streets, walls
from noeflight.sim.battery import fly_scene

SEED = 7


def _sample():
    rng = np.random.default_rng(SEED)

    def half(scenes, k):
        return [scenes[i] for i in sorted(rng.choice(len(scenes), size=k, replace=False))]

    return (
        half(walls(tip_gaps_m=(1, 3, 8), seed=SEED), 12)
        + half(streets(widths_m=(18, 26), seed=SEED), 10)
        + half(houses(ahead_m=(5, 15), side_m=(10, 14), seed=SEED), 8)
        + half(ahead(seed=SEED), 6)
    )


SCENES = _sample()


@pytest.fixture(scope="module")
def rows():
    return [fly_scene(s) for s in SCENES]


def test_no_generated_scene_collides(rows):
    hits = [(r["name"], r["collision_t_s"]) for r in rows if r["collided"]]
    assert not hits, hits
    clear = np.array([r["min_clearance_m"] for r in rows])
    # every flight simulated to an end, and nothing touched
    assert len(rows) == len(SCENES) >= 30
    assert np.all(clear > 0.0)


def test_every_family_is_flown_and_mostly_reached(rows):
    fams = {r["family"] for r in rows}
    assert fams == {"walls", "streets", "houses", "ahead"}
    reached = np.mean([r["outcome"] == "reached" for r in rows])
    assert reached >= 0.7  # a stuck flight is a timeout: safe, but counted here
