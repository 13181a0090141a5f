"""Placement by a trained gain network (:mod:`jaxlidar.gain.network`): sensors placed one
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

On a real site (:class:`SiteRules`, as ``jaxlidar place --method learned`` passes them through
:func:`jaxlidar.sites.place_by_network`) only mountable cells that keep the spacing are
ranked, one sensor a cell, and the cells that add nothing (outside the target, or seen already)
are shown to the network as covered. :func:`save_network` / :func:`load_network` are the
packaged format of one trained network (:data:`PACKAGED` is the repository's).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import time
from pathlib import Path

import jax
import numpy as np

from jaxlidar import checkpoint
from jaxlidar.gain.network import GainNetConfig, init_net, scores
from jaxlidar.validation import check_grid, check_int, check_real, check_type
from jaxlidar.visibility import SensorConfig, check_sensor, visibility_rows
from jaxlidar.visibility.bits import n_words, np_pack_bits, np_unpack_bits

# The network `jaxlidar place --method learned` uses: seed 0 of `python -m experiments.learned`
# (its default settings), written by its --package flag; 1.6 MB of float32 weights.
PACKAGED = Path(__file__).resolve().parent.parent / "data" / "gain_net.npz"
KIND = "jaxlidar gain network"  # the packaged format's mark (its meta "kind")
MAX_LEVELS, MAX_WIDTH = (
    8,
    1024,
)  # the largest network a file may claim (its template is allocated before the weights are read)


@dataclasses.dataclass(frozen=True)
class LearnedPlacement:
    """poses int64[K, 3] (r, c, d) in pick order; covered: the free cells they cover (exact; on a
    site, the target cells they add to what the pre-placed sensors see);
    seconds: the placement's wall time, which includes compiling the network for the map's shape
    on the first call of a shape (call :func:`score_map` once first to time the placement alone)."""

    poses: np.ndarray
    covered: int
    seconds: float


@dataclasses.dataclass(frozen=True)
class TrainedNetwork:
    """A trained gain network as packaged: its weights, the config it was built with, the sensor
    its training gains were cast for, and the rest of its record (how it was trained)."""

    net_params: dict
    config: GainNetConfig
    sensor: SensorConfig
    meta: dict


@dataclasses.dataclass(frozen=True)
class SiteRules:
    """A real site's rules for :func:`place` (as :mod:`jaxlidar.sites` states them): sensors
    stand on ``mount`` bool[H, W] cells (free ones), one per cell, at least ``min_spacing`` cells
    from each other and from the pre-placed sensors at ``fixed_rc`` int[n, 2]; only ``target``
    bool[H, W] cells count, and ``fixed_cover`` uint32[words] (bit-packed cells) are seen already."""

    mount: np.ndarray
    target: np.ndarray
    fixed_cover: np.ndarray
    fixed_rc: np.ndarray
    min_spacing: float = 0.0

    def check(self, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(the cells that may hold a sensor, the target's bits, the cells seen already and counted);
        ValueError naming the field that does not fit ``grid``."""
        shape = grid.shape
        for name in ("mount", "target"):
            v = np.asarray(getattr(self, name))
            if v.shape != shape or v.dtype != bool:
                raise ValueError(f"site.{name} must be bool{shape} (the grid's shape), got {v.dtype}{v.shape}")
        cover = np.asarray(self.fixed_cover)
        if cover.shape != (n_words(grid.size),) or cover.dtype != np.uint32:
            raise ValueError(
                f"site.fixed_cover must be uint32[{n_words(grid.size)}] (the grid's bit-packed cells), got "
                f"{cover.dtype}{cover.shape}"
            )
        rc = np.asarray(self.fixed_rc)
        if rc.ndim != 2 or rc.shape[1] != 2 or (len(rc) and ((rc < 0).any() or (rc >= np.array(shape)).any())):
            raise ValueError(
                f"site.fixed_rc must be int[n, 2] cells of the {shape[0]} x {shape[1]} grid, got {rc.tolist()}"
            )
        check_real(self.min_spacing, "site.min_spacing", 0.0, float("inf"), high_open=True)
        target_bits = np_pack_bits((np.asarray(self.target) & ~grid).reshape(-1))
        return np.asarray(self.mount) & ~grid, target_bits, cover & target_bits


def save_network(path, net_params, config: GainNetConfig, sensor: SensorConfig, meta: dict | None = None) -> None:
    """Write one network (no seed axis) in the packaged format, atomically: its weights
    (:mod:`jaxlidar.checkpoint`) and, in the meta, ``config``, ``sensor`` and ``meta``."""
    check_type(config, GainNetConfig, "config")
    check_type(sensor, SensorConfig, "sensor")
    check_net_params(net_params, config)
    record = dict(meta or {}, kind=KIND, config=dataclasses.asdict(config), sensor=dataclasses.asdict(sensor))
    checkpoint.save(path, net_params, record)


def digest(network: TrainedNetwork) -> str:
    """A 16-hex-digit fingerprint of a network's weights, config and sensor (not of its file or
    its training record): two files of the same network have the same digest, so records keyed by
    it resume whichever file they are read from."""
    h = hashlib.sha256(
        json.dumps([dataclasses.asdict(network.config), dataclasses.asdict(network.sensor)], sort_keys=True).encode()
    )
    for path, leaf in jax.tree_util.tree_flatten_with_path(network.net_params)[0]:
        x = np.ascontiguousarray(leaf)
        h.update(f"{jax.tree_util.keystr(path)} {x.dtype} {x.shape}".encode())
        h.update(x.tobytes())
    return h.hexdigest()[:16]


def load_network(path=None) -> TrainedNetwork:
    """The network packaged at ``path`` (default :data:`PACKAGED`), checked: the format's mark,
    a valid config and sensor, the weights of that config (every leaf's shape and dtype), all
    finite. ValueError naming the file otherwise."""
    path = Path(PACKAGED if path is None else path)
    if not str(path).strip() or not path.is_file():
        what = "is a folder" if path.is_dir() and str(path).strip() else "does not exist"
        raise ValueError(
            f"gain network checkpoint {str(path)!r} {what} (python -m experiments.learned --package FILE writes one)"
        )
    try:
        meta = checkpoint.read_meta(path)
        if meta.get("kind") != KIND:
            raise ValueError(f"its meta has no kind {KIND!r}")
        for field in ("config", "sensor"):
            if not isinstance(meta.get(field), dict):
                raise ValueError(f"its meta has no {field} record")
        config = GainNetConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in meta["config"].items()})
        sensor = SensorConfig(**meta["sensor"])
        check_sensor(sensor)
        if sensor.n_dirs != config.n_dirs:
            raise ValueError(f"its network scores {config.n_dirs} headings, its sensor has {sensor.n_dirs}")
        if len(config.widths) > MAX_LEVELS or max(config.widths) > MAX_WIDTH:
            raise ValueError(
                f"its config claims a network of widths {config.widths} (at most {MAX_LEVELS} levels of "
                f"{MAX_WIDTH} channels are read)"
            )
        structure, leaves = _net_shapes(config)
        net_params, _ = checkpoint.load(path, jax.tree.unflatten(structure, [np.zeros(s, d) for s, d in leaves]))
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path} is not a packaged gain network: {exc}") from None
    if not all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(net_params)):
        raise ValueError(f"{path} holds weights that are not finite (NaN or Inf)")
    return TrainedNetwork(net_params=net_params, config=config, sensor=sensor, meta=meta)


@functools.lru_cache(maxsize=8)
def _net_shapes(config: GainNetConfig):
    shapes = jax.eval_shape(lambda: init_net(jax.random.key(0), config, (8, 8)))
    return jax.tree.structure(shapes), [(x.shape, x.dtype) for x in jax.tree.leaves(shapes)]


def check_net_params(net_params, config: GainNetConfig) -> None:
    """ValueError unless ``net_params`` are parameters of the network ``config`` describes."""
    structure, leaves = _net_shapes(config)
    try:
        ok = (
            jax.tree.structure(net_params) == structure
            and [(np.shape(x), x.dtype) for x in jax.tree.leaves(net_params)] == leaves
        )
    except Exception:  # noqa: BLE001 (anything that is not a tree of arrays)
        ok = False
    if not ok:
        raise ValueError(
            f"net_params must be the parameters of a GainNet with widths {config.widths} and n_dirs {config.n_dirs} "
            f"(gain.init_net or a trained network of that config)"
        )


@functools.lru_cache(maxsize=8)
def _scorer(config: GainNetConfig):
    return jax.jit(lambda net_params, grid, covered: scores(net_params, config, grid, covered, native=True))


def score_map(net_params, config: GainNetConfig, grid, covered) -> np.ndarray:
    """float32[H, W, n_dirs]: the network's scores of every pose (one compiled program a map shape)."""
    return np.asarray(_scorer(config)(net_params, grid, covered))


def place(
    net_params,
    config: GainNetConfig,
    grid,
    k: int,
    cfg: SensorConfig = SensorConfig(),
    *,
    verify: int = 32,
    site: SiteRules | None = None,
) -> LearnedPlacement:
    """K poses on ``grid`` bool[H, W] (True = obstacle) by the network ``net_params`` (trained
    with ``config``) for sensor ``cfg``, checking ``verify`` positions a step exactly (module
    docstring; 0: the network alone), under a real ``site``'s rules where given."""
    check_type(config, GainNetConfig, "config")
    check_type(cfg, SensorConfig, "cfg")
    if cfg.n_dirs != config.n_dirs:
        raise ValueError(f"cfg.n_dirs ({cfg.n_dirs}) must be the network's n_dirs ({config.n_dirs})")
    check_net_params(net_params, config)
    return _construct(grid, k, cfg, verify, lambda covered: score_map(net_params, config, grid, covered), site=site)


def place_random(
    grid, k: int, cfg: SensorConfig = SensorConfig(), *, verify: int = 32, seed: int = 0
) -> LearnedPlacement:
    """The network's ablation: each step checks ``verify`` free positions drawn uniformly at
    random (from ``seed``) instead of the network's best, the same exact choice among them."""
    seed = check_int(seed, "seed", 0)
    check_int(verify, "verify", 1)
    rng = np.random.default_rng(seed)
    return _construct(
        grid,
        k,
        cfg,
        verify,
        lambda covered: np.broadcast_to(rng.random(np.shape(grid))[..., None], np.shape(grid) + (cfg.n_dirs,)),
    )


def _construct(
    grid, k: int, cfg: SensorConfig, verify: int, score, *, site: SiteRules | None = None
) -> LearnedPlacement:
    """The constructive loop of the module docstring, ``score(covered bool[H, W])`` ranking the
    poses (``covered``: the cells that add nothing: covered so far, and any outside the target).
    ``site``: a real site's rules (:class:`SiteRules`); None: the paper's (any free cell, a cell
    may hold several sensors, every free cell counts)."""
    grid = check_grid(grid)
    check_type(cfg, SensorConfig, "cfg")
    check_sensor(cfg)
    h, w = grid.shape
    n = cfg.n_dirs
    if site is None:
        allowed, target_bits, covered = ~grid, None, np.zeros(n_words(h * w), np.uint32)
    else:
        check_type(site, SiteRules, "site")
        allowed, target_bits, covered = site.check(grid)
    cells_allowed = np.flatnonzero(allowed.reshape(-1))
    # the cells still open to a sensor: on a site, one a cell, apart from the pre-placed and placed ones
    spacing2 = None if site is None else site.min_spacing**2
    open_ = np.ones(len(cells_allowed), bool) if site is None else _apart(cells_allowed, w, site.fixed_rc, spacing2)
    if not len(cells_allowed):
        raise ValueError("no cell may hold a sensor (the grid has no free cell, or no free cell is mountable)")
    k = check_int(k, "k", 1, len(cells_allowed) * (n if site is None else 1))  # K distinct poses must exist
    verify = check_int(verify, "verify", 0, len(cells_allowed))
    not_target = None if target_bits is None else ~np_unpack_bits(target_bits, h * w).reshape(h, w)
    start = time.perf_counter()
    rows_of: dict[tuple[int, int], np.ndarray] = {}  # a position's rows (one per heading), cast once

    def rows(positions):
        new = [p for p in map(tuple, positions) if p not in rows_of]
        if new:
            cast = visibility_rows(grid, cfg, np.array(new)).reshape(len(new), n, -1)
            for p, r in zip(new, cast if target_bits is None else cast & target_bits):
                rows_of[p] = r
        return np.stack([rows_of[p] for p in map(tuple, positions)])

    poses = []
    for _ in range(k):
        cand = cells_allowed[open_]
        if not len(cand):
            raise ValueError(
                f"the network could not fit {k} sensors: after {len(poses)}, no mountable cell keeps the minimum "
                f"spacing; lower the spacing or allow more mountable cells"
            )
        dead = np_unpack_bits(covered, h * w).reshape(h, w)
        s = np.asarray(score(dead if not_target is None else dead | not_target)).reshape(h * w, n)[cand]
        if not np.isfinite(s).all():
            raise ValueError(
                "the scores of free cells are not all finite: net_params hold NaN or Inf (a diverged training run?)"
            )
        if verify == 0:
            i, d = np.unravel_index(
                int(np.argmax(s)), s.shape
            )  # cells in row-major order: the lowest pose index on ties
            r, c = divmod(int(cand[i]), w)
        else:
            cells = cand[np.sort(np.argsort(-s.max(axis=-1), kind="stable")[:verify])]  # ties to the lowest pose index
            positions = np.stack(np.unravel_index(cells, (h, w)), axis=1)
            gain = np.bitwise_count(rows(positions) & ~covered).sum(axis=-1)  # [M, n_dirs]
            i, d = np.unravel_index(int(np.argmax(gain)), gain.shape)
            r, c = positions[i]
        poses.append((int(r), int(c), int(d)))
        covered = covered | rows([(r, c)])[0, d]
        if site is not None:
            open_ &= _apart(cells_allowed, w, [(r, c)], spacing2)
    seconds = time.perf_counter() - start
    if site is not None:
        covered = covered & ~site.fixed_cover  # what the placed sensors add to the pre-placed ones
    return LearnedPlacement(
        poses=np.array(poses, np.int64), covered=int(np.bitwise_count(covered).sum()), seconds=seconds
    )


def _apart(cells, w: int, taken, spacing2: float) -> np.ndarray:
    """bool[len(cells)]: the cells (flat indices) that are none of ``taken`` [(r, c)] and at
    least sqrt(spacing2) cells from each (the site's rule, as :mod:`jaxlidar.sites` keeps it)."""
    r, c = np.divmod(cells, w)
    ok = np.ones(len(cells), bool)
    for tr, tc in taken:
        d2 = (r - tr) ** 2 + (c - tc) ** 2
        ok &= (d2 > 0) & (d2 >= spacing2 - 1e-9)
    return ok
