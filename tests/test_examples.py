"""The example campaign specs shipped in examples/ stay valid (every case loads), and the
scenario files they fly (``scenes/``) pass the scenario checks."""

from __future__ import annotations

from pathlib import Path

import pytest

from noeflight.campaign.spec import load_spec
from noeflight.scenario.load import load_scenario

CAMPAIGNS = Path(__file__).parent.parent / "examples" / "campaigns"
SCENES = sorted(CAMPAIGNS.rglob("scenes/*.toml"))
EXAMPLES = sorted(p for p in CAMPAIGNS.rglob("*.toml") if p not in SCENES)


def test_there_are_examples():
    assert len(EXAMPLES) >= 2


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_campaign_loads_every_case(path):
    spec = load_spec(path)
    cases = spec.cases()
    assert cases  # at least one (a literal-reading spec is one case over its seeds)
    assert len({tuple(c.values) for c in cases}) == len(cases)  # distinct combinations


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_example_scene_loads(path):
    sc = load_scenario(path)
    assert sc.route.length_m() > 0
