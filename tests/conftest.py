"""Test-wide settings: Hypothesis runs derandomized in CI so a green build stays green."""

from __future__ import annotations

import os

from hypothesis import settings

# CI (CI=true) replays the same examples every run; locally each run explores new ones.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
