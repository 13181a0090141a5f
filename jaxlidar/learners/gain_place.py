"""Placement by a trained gain network (:mod:`jaxlidar.learners.gain_net`): sensors placed one
after another where the network scores best, on any map, with no visibility table.

Each of the K steps runs the network once on the map and the cells covered so far, then either
* ``verify=0``: takes the pose with the highest score, or
* ``verify=M``: takes the M positions whose best heading scores highest, casts their exact line
  of sight (:func:`jaxlidar.visibility.visibility_rows`, bit for bit the table's rows, a few
  milliseconds for M = 32 on 60 x 60) and takes the pose of largest exact gain among their
  M n_dirs poses (the network proposes, exact visibility decides).
:func:`place_random` is the ablation that shows what the network adds: the same exact choice
among ``verify`` positions drawn at random.

Either way the chosen pose's exact visible set is added to the cover, so the next step's input
and the reported coverage are exact. Ties go to the lowest pose index (the table's order).
"""

from __future__ import annotations

import dataclasses
import functools
import time

import jax
import numpy as np

from jaxlidar.bits import n_words, np_unpack_bits
from jaxlidar.learners.gain_net import GainNetConfig, init_net, scores
from jaxlidar.validation import check_grid, check_int, check_type
from jaxlidar.visibility import SensorConfig, check_sensor, visibility_rows


@dataclasses.dataclass(frozen=True)
class LearnedPlacement:
    """poses int64[K, 3] (r, c, d) in pick order; covered: the free cells they cover (exact);
    seconds: the placement's wall time, which includes compiling the network for the map's shape
    on the first call of a shape (call :func:`score_map` once first to time the placement alone)."""

    poses: np.ndarray
    covered: int
    seconds: float


@functools.lru_cache(maxsize=8)
def _net_shapes(config: GainNetConfig):
    shapes = jax.eval_shape(lambda: init_net(jax.random.key(0), config, (8, 8)))
    return jax.tree.structure(shapes), [(x.shape, x.dtype) for x in jax.tree.leaves(shapes)]


def check_net_params(net_params, config: GainNetConfig) -> None:
    """ValueError unless ``net_params`` are parameters of the network ``config`` describes."""
    structure, leaves = _net_shapes(config)
    try:
        ok = jax.tree.structure(net_params) == structure and [(np.shape(x), x.dtype) for x in jax.tree.leaves(net_params)] == leaves
    except Exception:  # noqa: BLE001 (anything that is not a tree of arrays)
        ok = False
    if not ok:
        raise ValueError(f"net_params must be the parameters of a GainNet with widths {config.widths} and n_dirs {config.n_dirs} "
                         f"(gain_net.init_net or a trained network of that config)")


@functools.lru_cache(maxsize=8)
def _scorer(config: GainNetConfig):
    return jax.jit(lambda net_params, grid, covered: scores(net_params, config, grid, covered, native=True))


def score_map(net_params, config: GainNetConfig, grid, covered) -> np.ndarray:
    """float32[H, W, n_dirs]: the network's scores of every pose (one compiled program a map shape)."""
    return np.asarray(_scorer(config)(net_params, grid, covered))


def place(net_params, config: GainNetConfig, grid, k: int, cfg: SensorConfig = SensorConfig(), *, verify: int = 32) -> LearnedPlacement:
    """K poses on ``grid`` bool[H, W] (True = obstacle) by the network ``net_params`` (trained
    with ``config``) for sensor ``cfg``, checking ``verify`` positions a step exactly (module
    docstring; 0: the network alone)."""
    check_type(config, GainNetConfig, "config")
    check_type(cfg, SensorConfig, "cfg")
    if cfg.n_dirs != config.n_dirs:
        raise ValueError(f"cfg.n_dirs ({cfg.n_dirs}) must be the network's n_dirs ({config.n_dirs})")
    check_net_params(net_params, config)
    return _construct(grid, k, cfg, verify, lambda covered: score_map(net_params, config, grid, covered))


def place_random(grid, k: int, cfg: SensorConfig = SensorConfig(), *, verify: int = 32, seed: int = 0) -> LearnedPlacement:
    """The network's ablation: each step checks ``verify`` free positions drawn uniformly at
    random (from ``seed``) instead of the network's best, the same exact choice among them."""
    seed = check_int(seed, "seed", 0)
    check_int(verify, "verify", 1)
    rng = np.random.default_rng(seed)
    return _construct(grid, k, cfg, verify, lambda covered: np.broadcast_to(rng.random(np.shape(grid))[..., None], np.shape(grid) + (cfg.n_dirs,)))


def _construct(grid, k: int, cfg: SensorConfig, verify: int, score) -> LearnedPlacement:
    """The constructive loop of the module docstring, ``score(covered bool[H, W])`` ranking the poses."""
    grid = check_grid(grid)
    check_type(cfg, SensorConfig, "cfg")
    check_sensor(cfg)
    h, w = grid.shape
    n_free = int((~grid).sum())
    if not n_free:
        raise ValueError("grid has no free cell: nowhere to place a sensor")
    k = check_int(k, "k", 1, n_free * cfg.n_dirs)  # K distinct poses on free cells must exist
    verify = check_int(verify, "verify", 0, n_free)
    free_cells = np.flatnonzero(~grid.reshape(-1))
    start = time.perf_counter()
    n = cfg.n_dirs
    covered = np.zeros(n_words(h * w), np.uint32)
    rows_of: dict[tuple[int, int], np.ndarray] = {}  # a position's rows (one per heading), cast once

    def rows(positions):
        new = [p for p in map(tuple, positions) if p not in rows_of]
        if new:
            for p, r in zip(new, visibility_rows(grid, cfg, np.array(new)).reshape(len(new), n, -1)):
                rows_of[p] = r
        return np.stack([rows_of[p] for p in map(tuple, positions)])

    poses = []
    for _ in range(k):
        s = np.asarray(score(np_unpack_bits(covered, h * w).reshape(h, w))).reshape(h * w, n)[free_cells]
        if not np.isfinite(s).all():
            raise ValueError("the scores of free cells are not all finite: net_params hold NaN or Inf (a diverged training run?)")
        if verify == 0:
            i, d = np.unravel_index(int(np.argmax(s)), s.shape)  # free cells in row-major order: the lowest pose index on ties
            r, c = divmod(int(free_cells[i]), w)
        else:
            cells = free_cells[np.sort(np.argsort(-s.max(axis=-1), kind="stable")[:verify])]  # ties to the lowest pose index
            positions = np.stack(np.unravel_index(cells, (h, w)), axis=1)
            gain = np.bitwise_count(rows(positions) & ~covered).sum(axis=-1)  # [M, n_dirs]
            i, d = np.unravel_index(int(np.argmax(gain)), gain.shape)
            r, c = positions[i]
        poses.append((int(r), int(c), int(d)))
        covered = covered | rows([(r, c)])[0, d]
    seconds = time.perf_counter() - start
    return LearnedPlacement(poses=np.array(poses, np.int64), covered=int(np.bitwise_count(covered).sum()), seconds=seconds)
