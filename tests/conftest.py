"""Test-suite settings shared by every test module."""

from __future__ import annotations

import os

from hypothesis import settings

# CI runs a fixed sequence of hypothesis examples (the same on every run, so a red CI is
# reproducible); a developer's run explores new examples each time and keeps failures in
# the local .hypothesis database.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
