"""The K = 3 pair-table branch and bound against brute force over all triples, and its bounds."""

import itertools

import numpy as np
import pytest

from jaxlidar.optimum.triples import best_triple, pair_intersections
from jaxlidar.visibility.bits import np_pack_bits


def random_rows(rng, n_rows, n_bits, p_on):
    """uint32 bit rows of random sets with varied sizes (p_on per row drawn around ``p_on``)."""
    probs = rng.uniform(0.3, 1.7, size=(n_rows, 1)) * p_on
    return np_pack_bits(rng.random((n_rows, n_bits)) < probs)


def brute_force(bits):
    """(best cells, all best triples) over every triple of rows, by plain Python sets."""
    sets = [frozenset(np.flatnonzero(np.unpackbits(r.view(np.uint8), bitorder="little"))) for r in bits]
    cells = {t: len(sets[t[0]] | sets[t[1]] | sets[t[2]]) for t in itertools.combinations(range(len(sets)), 3)}
    best = max(cells.values())
    return best, {t for t, c in cells.items() if c == best}


def test_pair_intersections_match_sets(rng):
    bits = random_rows(rng, 300, 100, 0.2)
    bools = np.unpackbits(bits.view(np.uint8), axis=1, bitorder="little").astype(np.int64)
    for block in (1024, 64, 7, 1):  # one block; several, so that blocks are paired from both ends; ragged
        assert (pair_intersections(bits, block=block) == bools @ bools.T).all()


@pytest.mark.parametrize("n_rows,n_bits,p_on", [(12, 40, 0.25), (30, 70, 0.15), (45, 90, 0.1)])
def test_best_triple_equals_brute_force(rng, n_rows, n_bits, p_on):
    for _ in range(3):
        bits = random_rows(rng, n_rows, n_bits, p_on)
        best, winners = brute_force(bits)
        res = best_triple(bits)
        assert res.complete and res.cells == res.bound == best
        assert tuple(int(r) for r in res.rows) in winners


def test_the_triple_found_is_the_first_best_one_in_size_order(rng):
    """Among several best triples, the one returned is the first in (i, j, k) order of the poses
    sorted by size (largest first, ties by index), whatever roots are searched side by side:
    few cells and many rows make many ties, within a root and across roots."""
    for n_rows, n_bits in ((40, 20), (60, 24), (25, 12)):
        bits = random_rows(rng, n_rows, n_bits, 0.2)
        best, _ = brute_force(bits)
        sets = [frozenset(np.flatnonzero(np.unpackbits(r.view(np.uint8), bitorder="little"))) for r in bits]
        order = sorted(range(n_rows), key=lambda r: -len(sets[r]))  # stable: ties by index
        first = next(t for t in itertools.combinations(order, 3) if len(sets[t[0]] | sets[t[1]] | sets[t[2]]) == best)
        for known in (-1, best - 2):
            res = best_triple(bits, known=known)
            assert res.cells == best and tuple(int(r) for r in res.rows) == tuple(sorted(first))


def test_a_known_optimum_is_proven_and_a_weaker_one_is_beaten(rng):
    bits = random_rows(rng, 30, 70, 0.15)
    best, winners = brute_force(bits)
    proven = best_triple(bits, known=best)
    assert proven.rows is None and proven.cells == proven.bound == best and proven.complete
    found = best_triple(bits, known=best - 3)
    assert found.cells == best and tuple(int(r) for r in found.rows) in winners


def test_a_time_limit_returns_a_valid_bound(rng):
    for _ in range(3):
        bits = random_rows(rng, 40, 80, 0.15)
        best, _ = brute_force(bits)
        res = best_triple(bits, known=best - 5, time_limit=1e-9)  # stops before the first root
        assert not res.complete and res.rows is None
        assert res.bound >= best >= res.cells


def test_bad_inputs(rng):
    bits = random_rows(rng, 10, 40, 0.3)
    with pytest.raises(ValueError, match="at least 3 rows"):
        best_triple(bits[:2])
    with pytest.raises(ValueError, match="time_limit"):
        best_triple(bits, time_limit=0.0)
    with pytest.raises(ValueError, match="known"):
        best_triple(bits, known=-2)
    full = np.full((3, 1024), 0xFFFFFFFF, np.uint32)  # 32,768 bits a row: past the int16 table
    for call in (best_triple, pair_intersections):
        with pytest.raises(ValueError, match="at most 32767 bits"):
            call(full)
