"""pytest fixtures; the shared helpers live in support.py (tests/ is on sys.path)."""

from __future__ import annotations

import os

import numpy as np
import pytest

# compile in the foreground, as under CI: nothing of a test run goes on in the background (the
# tests of the background compile switch it on for themselves)
os.environ.setdefault("PLANNER_BACKGROUND_COMPILE", "0")
os.environ.setdefault("PLANNER_BACKGROUND_NICE", "0")


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
