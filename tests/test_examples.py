"""The example campaign specs shipped in examples/ stay valid (every case loads)."""

from __future__ import annotations

from pathlib import Path

import pytest

from noeflight.campaign.spec import load_spec

EXAMPLES = sorted((Path(__file__).parent.parent / "examples" / "campaigns").rglob("*.toml"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 2


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_campaign_loads_every_case(path):
    spec = load_spec(path)
    cases = spec.cases()
    assert cases  # at least one (a literal-reading spec is one case over its seeds)
    assert len({tuple(c.values) for c in cases}) == len(cases)  # distinct combinations
