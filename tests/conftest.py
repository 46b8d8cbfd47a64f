import numpy as np
import pytest

SEED_LAMBDAS = (0.6, 0.9, 1.1, 1.5)
MODELS = ("viscous", "dry", "contensou")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
