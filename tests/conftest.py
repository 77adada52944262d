import numpy as np
import pytest

from pipeline.robot import load_robot


@pytest.fixture(scope="session")
def robot():
    return load_robot("talos")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
