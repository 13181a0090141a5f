import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_grid(rng, shape, density=0.3):
    g = rng.random(shape) < density
    if g.all():
        g[0, 0] = False
    return g
