"""Training data of the gain network (:mod:`jaxlidar.gain.network`): random maps, cover
states along greedy placements on them, and the exact marginal gain of every pose in each state.

A *state* is a map and the target cells that sensors placed so far already cover. Its *target*
is the gain of every pose (r, c, d): the free cells in the pose's visible set not yet covered,
exactly as the table counts them (:func:`jaxlidar.visibility.visibility_rows`, bit for bit the
table's rows), divided by the largest gain of the state, so that a target is in [0, 1] whatever
the map's size and the number of sensors already placed (the network learns to rank poses, and a
ranking has no scale).

The states of a map follow one placement: the first ``n_random`` poses at random (0, 1 or 2,
drawn per map, so that the network also sees covers greedy would not reach), then static greedy
(the largest gain, lowest pose index on ties), one state before each pick. A placement policy
that picks what the network ranks first then meets, step by step, the kind of states it was
trained on. States whose cells are all covered (largest gain 0) are left out.

Everything here is host-side NumPy (line of sight by the exact angular sweep); the network's
training (:func:`jaxlidar.gain.network.make_train`) reads the arrays as they are.
"""

from __future__ import annotations

import numpy as np
from flax import struct

from jaxlidar import maps
from jaxlidar.maps.floor_plans import random_rooms
from jaxlidar.validation import check_grid, check_int, check_type
from jaxlidar.visibility import SensorConfig, check_sensor, visibility_rows
from jaxlidar.visibility.bits import np_unpack_bits

TRAIN_OBSTACLES = (1, 2, 4)  # the paper's zero-shot training distribution (obstacle sides 5-12)
ROOMS_SEED = 10_000  # random floor plans of the training set: seeds ROOMS_SEED + i (test sets draw elsewhere)


@struct.dataclass
class GainData:
    """grids bool[N, H, W] (True = obstacle) and covered bool[N, H, W] (target cells already
    covered) of N states; gains float16[N, H, W, n_dirs]: each pose's marginal gain over the
    state's largest (0 on obstacles); map_id int32[N]: the map each state is on. A pytree:
    ``jax.tree.map(jnp.asarray, data)`` is what :func:`jaxlidar.gain.network.make_train`'s
    ``train`` reads."""

    grids: np.ndarray
    covered: np.ndarray
    gains: np.ndarray
    map_id: np.ndarray

    def __len__(self) -> int:
        return self.grids.shape[0]


def training_maps(n_maps: int, *, rooms_fraction: float = 0.25, shape: tuple[int, int] = (60, 60)) -> np.ndarray:
    """bool[n_maps, H, W]: the maps the network trains on, never a test map: the paper's
    zero-shot *training* distribution (1, 2 and 4 obstacles in turn, :func:`maps.zero_shot_maps`
    "train"; 60 x 60 only) and, for ``rooms_fraction`` of them, random floor plans
    (:func:`jaxlidar.maps.floor_plans.random_rooms`, rooms of 15 cells or more, seeds from
    ``ROOMS_SEED``). Map i is the same for every n_maps > i."""
    n_maps = check_int(n_maps, "n_maps", 1)
    if not 0.0 <= rooms_fraction <= 1.0:
        raise ValueError(f"rooms_fraction must be in [0, 1], got {rooms_fraction}")
    if shape != (60, 60) and rooms_fraction < 1.0:
        raise ValueError(f"the paper's random maps are 60 x 60; shape {shape} needs rooms_fraction=1")
    is_rooms = [int((i + 1) * rooms_fraction) > int(i * rooms_fraction) for i in range(n_maps)]
    n_paper = n_maps - sum(is_rooms)
    per = [
        maps.zero_shot_maps("train", n, -(-n_paper // len(TRAIN_OBSTACLES))) if n_paper else None
        for n in TRAIN_OBSTACLES
    ]
    out, paper, rooms = np.zeros((n_maps,) + tuple(shape), bool), 0, 0
    for i, room in enumerate(is_rooms):
        if room:
            out[i] = random_rooms(shape, ROOMS_SEED + rooms, min_room=15, door=5)
            rooms += 1
        else:
            out[i] = per[paper % len(TRAIN_OBSTACLES)][paper // len(TRAIN_OBSTACLES)]
            paper += 1
    return out


def map_states(grid, n_states: int, n_random: int, rng: np.random.Generator, cfg: SensorConfig = SensorConfig()):
    """(covered bool[J, H, W], gains int64[J, H, W, n_dirs]) of the J <= ``n_states`` states of
    one placement on ``grid``: ``n_random`` random poses, then static greedy (module docstring)."""
    grid = check_grid(grid)
    n_states = check_int(n_states, "n_states", 1)
    n_random = check_int(n_random, "n_random", 0)
    check_type(rng, np.random.Generator, "rng")
    check_type(cfg, SensorConfig, "cfg")
    check_sensor(cfg)
    h, w = grid.shape
    n = cfg.n_dirs
    positions = np.argwhere(~grid)
    if not len(positions):
        raise ValueError("grid has no free cell: nowhere to place a sensor")
    rows = visibility_rows(grid, cfg, positions)  # row i n_dirs + d: pose (positions[i], d)
    covered = np.zeros(rows.shape[1], np.uint32)
    out_cover, out_gains = [], []
    for j in range(n_states):
        gain = np.bitwise_count(rows & ~covered).sum(axis=1, dtype=np.int64)
        if gain.max() == 0:
            break
        full = np.zeros((h, w, n), np.int64)
        full[positions[:, 0], positions[:, 1]] = gain.reshape(-1, n)
        out_cover.append(np_unpack_bits(covered, h * w).reshape(h, w))
        out_gains.append(full)
        pick = int(rng.integers(len(gain))) if j < n_random else int(np.argmax(gain))
        covered = covered | rows[pick]
    return np.stack(out_cover), np.stack(out_gains)


def build(grids, n_states: int = 8, seed: int = 0, cfg: SensorConfig = SensorConfig(), on_map=None) -> GainData:
    """The :class:`GainData` of every map of ``grids`` bool[N, H, W]: up to ``n_states`` states
    each (module docstring), the random picks drawn from ``seed``. ``on_map(i)`` is called after
    map i (a progress bar)."""
    grids = np.asarray(grids)
    if grids.ndim != 3 or grids.dtype != bool or not len(grids):
        raise ValueError(f"grids must be bool[N, H, W] with N >= 1, got {grids.dtype}{grids.shape}")
    check_int(n_states, "n_states", 1)
    check_int(seed, "seed", 0)
    check_type(cfg, SensorConfig, "cfg")
    check_sensor(cfg)
    rng = np.random.default_rng(seed)
    covers, gains, ids = [], [], []
    for i, grid in enumerate(grids):
        cover, gain = map_states(grid, n_states, int(rng.integers(0, 3)), rng, cfg)
        covers.append(cover)
        gains.append((gain / gain.reshape(len(gain), -1).max(axis=1)[:, None, None, None]).astype(np.float16))
        ids.append(np.full(len(cover), i, np.int32))
        if on_map is not None:
            on_map(i)
    map_id = np.concatenate(ids)
    return GainData(grids=grids[map_id], covered=np.concatenate(covers), gains=np.concatenate(gains), map_id=map_id)
