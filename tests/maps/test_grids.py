"""Paper maps, random maps and map files."""

import jax
import numpy as np
import pytest

from jaxlidar.maps import (
    RandomMapSpec,
    load_map,
    map_from_text,
    map_to_text,
    paper_map,
    paper_test_spec,
    paper_train_spec,
    random_map,
    random_maps,
    save_map,
)


def components(grid):
    """Number of 4-connected obstacle components (plain flood fill)."""
    seen = np.zeros_like(grid)
    n = 0
    for start in zip(*np.nonzero(grid)):
        if seen[start]:
            continue
        n += 1
        stack = [start]
        while stack:
            r, c = stack.pop()
            if not (0 <= r < grid.shape[0] and 0 <= c < grid.shape[1]) or seen[r, c] or not grid[r, c]:
                continue
            seen[r, c] = True
            stack += [(r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)]
    return n


@pytest.mark.parametrize("n", [1, 2, 4])
def test_paper_maps(n):
    g = paper_map(n)
    assert g.shape == (60, 60) and g.dtype == bool
    assert components(g) == n
    assert not g[0].any() and not g[-1].any() and not g[:, 0].any() and not g[:, -1].any()
    np.testing.assert_array_equal(g, paper_map(n))


def test_paper_map_bad_count():
    with pytest.raises(ValueError, match="n_obstacles"):
        paper_map(3)


def test_single_random_rectangle_has_sides_in_range():
    spec = RandomMapSpec(height=30, width=30, n_obstacles=1, side_min=4, side_max=9)
    grids, placed = random_maps(jax.random.key(0), spec, 64)
    for g in np.asarray(grids):
        rows, cols = np.nonzero(g)
        h, w = np.ptp(rows) + 1, np.ptp(cols) + 1
        assert 4 <= h <= 9 and 4 <= w <= 9 and g.sum() == h * w  # one solid rectangle
    assert (np.asarray(placed) == 1).all()


def test_random_maps_guarantee_free_fraction_and_are_deterministic():
    spec = RandomMapSpec(height=20, width=20, n_obstacles=8, side_min=5, side_max=10, min_free_fraction=0.6)
    grids, placed = random_maps(jax.random.key(3), spec, 50)
    free = 1 - np.asarray(grids).mean(axis=(1, 2))
    assert (free >= 0.6).all() and (np.asarray(placed) <= 8).all()
    again, _ = random_maps(jax.random.key(3), spec, 50)
    np.testing.assert_array_equal(np.asarray(grids), np.asarray(again))
    other, _ = random_maps(jax.random.key(4), spec, 50)
    assert not np.array_equal(np.asarray(grids), np.asarray(other))


def test_vmap_equals_loop():
    spec = paper_train_spec(2)
    keys = jax.random.split(jax.random.key(0), 5)
    batched, _ = jax.jit(jax.vmap(lambda k: random_map(k, spec)))(keys)
    for k, b in zip(keys, np.asarray(batched)):
        np.testing.assert_array_equal(np.asarray(random_map(k, spec)[0]), b)


def test_presets():
    assert (paper_train_spec(4).side_min, paper_train_spec(4).side_max) == (5, 12)
    assert (paper_test_spec(1).side_min, paper_test_spec(1).side_max) == (6, 18)
    grids, placed = random_maps(jax.random.key(1), paper_test_spec(4), 8)
    assert grids.shape == (8, 60, 60) and (np.asarray(placed) == 4).all()


def test_bad_specs():
    with pytest.raises(ValueError, match="side_max"):
        RandomMapSpec(side_min=6, side_max=5)
    with pytest.raises(ValueError, match="side_min"):
        RandomMapSpec(height=4, width=4, side_min=5, side_max=5)
    with pytest.raises(ValueError, match="min_free_fraction"):
        RandomMapSpec(min_free_fraction=1.0)
    with pytest.raises(ValueError, match="n_obstacles"):
        RandomMapSpec(n_obstacles=-1)


def test_text_and_npy_round_trip(tmp_path):
    g = paper_map(4)
    for name in ("m.txt", "m.npy"):
        save_map(tmp_path / name, g)
        np.testing.assert_array_equal(load_map(tmp_path / name), g)
    assert map_to_text(np.array([[True, False]])) == "#.\n"
    np.testing.assert_array_equal(map_from_text("\n#.\n..\n\n"), [[True, False], [False, False]])


def test_malformed_map_files(tmp_path):
    with pytest.raises(ValueError, match="equal length"):
        map_from_text("#..\n#.\n")
    with pytest.raises(ValueError, match="only '#' and '.'"):
        map_from_text("#x.\n")
    with pytest.raises(ValueError, match="empty"):
        map_from_text("\n\n")
    with pytest.raises(ValueError, match="no free cell"):
        map_from_text("##\n##\n")
    np.save(tmp_path / "bad.npy", np.zeros((3, 3), np.int64))
    with pytest.raises(ValueError, match="dtype bool"):
        load_map(tmp_path / "bad.npy")
    np.save(tmp_path / "bad3.npy", np.zeros((3, 3, 3), bool))
    with pytest.raises(ValueError, match="2-D"):
        load_map(tmp_path / "bad3.npy")
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="plain .npy"):
        load_map(tmp_path / "obj.npy")


def test_zero_shot_map_i_is_one_map_for_the_protocol_and_the_sweep():
    from experiments.sweep import resolve_map
    from jaxlidar.maps import zero_shot_map, zero_shot_maps

    five = zero_shot_maps("test", 2, 5)
    for i in range(5):  # map I drawn alone is map I of the batch: it does not depend on n
        np.testing.assert_array_equal(zero_shot_map("test", 2, i), five[i])
    np.testing.assert_array_equal(resolve_map("random-test:2:3"), five[3])
    np.testing.assert_array_equal(resolve_map("random-train:4:1"), zero_shot_map("train", 4, 1))
    assert not np.array_equal(zero_shot_map("train", 2, 0), zero_shot_map("test", 2, 0))
    with pytest.raises(ValueError, match="split"):
        zero_shot_maps("validation", 2, 1)


def test_map_files_check_their_suffix_and_every_read_error_names_the_file(tmp_path):
    from jaxlidar.maps import load_map, save_map

    grid = np.zeros((3, 4), bool)
    grid[1, 1] = True
    with pytest.raises(ValueError, match="must end in one of"):
        save_map(tmp_path / "x.npz", grid)  # was: written as text under a NumPy name
    save_map(tmp_path / "X.NPY", grid)  # any case, the format the suffix names
    assert np.load(tmp_path / "X.NPY").dtype == np.bool_
    np.testing.assert_array_equal(load_map(tmp_path / "X.NPY"), grid)
    (tmp_path / "empty.npy").write_bytes(b"")
    (tmp_path / "latin.txt").write_bytes("#.\xe9\n".encode("latin-1"))
    (tmp_path / "ragged.txt").write_text("#..\n#.\n")
    (tmp_path / "folder.txt").mkdir()
    for name, match in (
        ("empty.npy", "is not a plain .npy array"),
        ("latin.txt", "is not UTF-8 text"),
        ("ragged.txt", "ragged.txt: map text row 1 has length 2"),
        ("folder.txt", "is a folder"),
        ("missing.txt", "does not exist"),
        ("plan.csv", "must end in one of"),
    ):
        with pytest.raises(ValueError, match=f"map file .*{match}" if "map text" not in match else match):
            load_map(tmp_path / name)
