import numpy as np
import pytest

from pipeline.robot.model import load_robot


@pytest.fixture(scope="session")
def robot():
    return load_robot("talos")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def tiny_params(repo_params: str) -> str:
    """params.yaml shrunk to a preset that runs the whole chain in well under a minute."""
    replacements = {
        "resolution: [37, 31]": "resolution: [3, 3]",
        "  budget: 512\n  seed: 0\n  chunk_size: 32\n": "  budget: 48\n  seed: 0\n  chunk_size: 8\n",
        "  budget: 512              # new f evaluations chosen by the tree": "  budget: 24",
        "  batch: 16 ": "  batch: 8 ",
        "  test_budget: 400 ": "  test_budget: 24 ",
        "  curve_points: 4": "  curve_points: 2",
        "  initial_rest: 1.2 ": "  initial_rest: 0.4 ",
        "  final_rest: 1.2 ": "  final_rest: 0.4 ",
        "  duration: 10.0           # s per walk (500 QPs)": "  duration: 0.4",
    }
    for old, new in replacements.items():
        assert old in repo_params, old
        repo_params = repo_params.replace(old, new)
    return repo_params
