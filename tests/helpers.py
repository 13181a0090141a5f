"""Helpers the tests share (fixtures live in conftest.py)."""



def random_grid(rng, shape, density=0.3):
    """A random obstacle grid with at least one free cell."""
    g = rng.random(shape) < density
    if g.all():
        g[0, 0] = False
    return g
