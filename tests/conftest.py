"""Shared fixtures, and the property tests' profile: the suite is a contract, so hypothesis draws the same examples
on every run (derandomize, no example database); ``HYPOTHESIS_PROFILE=explore`` draws fresh ones, to hunt for new
counterexamples by hand."""

import os

import numpy as np
import pytest
from hypothesis import settings

settings.register_profile("contract", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "contract"))

SEED_LAMBDAS = (0.6, 0.9, 1.1, 1.5)
MODELS = ("viscous", "dry", "contensou")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
