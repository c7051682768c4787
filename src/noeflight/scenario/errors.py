"""The one typed exception for input that cannot be flown."""

from __future__ import annotations


class ScenarioError(Exception):
    """A scenario (or campaign spec, or override) that cannot be flown.

    ``problems`` holds one line per problem, each naming the file, the key's location
    (as ``tree[3].height_m``) and what is wrong, e.g.
    ``"fig6.toml: tree[3].height_m: must be greater than 0"``.
    """

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))
