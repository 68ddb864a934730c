import numpy as np
import pytest

import hdsim.catalog  # noqa: F401  (registers the controllers)
from hdsim.config import load_config


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def config(**sections):
    """The default configuration with some sections overridden."""
    return load_config(**sections)
