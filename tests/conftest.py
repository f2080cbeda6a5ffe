"""pytest fixtures; the shared helpers live in support.py (tests/ is on sys.path)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
