"""Shared fixtures: the two arms, built once per session, and seeded random configurations."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from k1207 import K1207

REPO = Path(__file__).resolve().parents[1]
# CI draws the same hypothesis examples every run, so a red CI is reproducible; locally each run
# draws new ones (a failure prints how to reproduce it either way).
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

N_RANDOM = 1000  # issue 2: at least 1000 random configurations per comparison


@pytest.fixture(scope="session", params=[False, True], ids=["offset", "zero_offset"])
def arm(request: pytest.FixtureRequest) -> K1207:
    return K1207(zero_offset=request.param)


@pytest.fixture(scope="session")
def offset_arm() -> K1207:
    return K1207()


@pytest.fixture(scope="session")
def random_q() -> np.ndarray:
    return np.random.default_rng(1207).uniform(-np.pi, np.pi, size=(N_RANDOM, 7))
