"""Obstacle grids: the paper's three fixed maps, random rectangle maps in JAX, text/.npy files.

A grid is ``bool[H, W]`` with True = obstacle; cell (r, c) has r the row (downwards) and c the
column (rightwards).
"""

from __future__ import annotations

import dataclasses
import io
import os
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.io import atomic_write_bytes
from jaxlidar.validation import check_grid, check_int, check_key, check_real, check_type, is_concrete

PAPER_SIZE = 60

# (row, col, height, width) of each obstacle, in cells. The paper does not publish its layouts.
# Ours are calibrated to the two numbers it does give: with 1 obstacle the best single sensor
# covers 68.3% (Fig. 1 reports 68.03%), and with 4 obstacles 4 sensors reach 97.2% by static
# greedy (Fig. 2 reports 97.06%). See README, "Paper maps", and experiments/ for the check.
_PAPER_LAYOUTS = {
    1: [(27, 27, 6, 6)],
    2: [(16, 18, 8, 6), (36, 36, 6, 8)],
    4: [(18, 24, 4, 6), (26, 38, 6, 4), (36, 18, 6, 4), (38, 32, 4, 6)],
}


def paper_map(n_obstacles: int) -> np.ndarray:
    """bool[60, 60]: the fixed evaluation map with 1, 2 or 4 rectangular obstacles."""
    if (
        isinstance(n_obstacles, (bool, np.bool_))
        or not isinstance(n_obstacles, (int, np.integer))
        or n_obstacles not in _PAPER_LAYOUTS
    ):
        raise ValueError(f"n_obstacles must be one of {sorted(_PAPER_LAYOUTS)}, got {n_obstacles!r}")
    grid = np.zeros((PAPER_SIZE, PAPER_SIZE), bool)
    for r, c, h, w in _PAPER_LAYOUTS[n_obstacles]:
        grid[r : r + h, c : c + w] = True
    return grid


PAPER_OBSTACLE_COUNTS = tuple(sorted(_PAPER_LAYOUTS))


@dataclasses.dataclass(frozen=True)
class RandomMapSpec:
    """Random maps of ``n_obstacles`` axis-aligned rectangles, sides uniform in [side_min, side_max].

    A rectangle that would push the free fraction below ``min_free_fraction`` is redrawn, up to
    ``max_tries`` times; if every try fails the slot stays empty, so the free fraction is always
    guaranteed (and the number of obstacles actually placed is returned alongside).
    """

    height: int = PAPER_SIZE
    width: int = PAPER_SIZE
    n_obstacles: int = 2
    side_min: int = 5
    side_max: int = 12
    min_free_fraction: float = 0.5
    max_tries: int = 16

    def __post_init__(self):
        check_int(self.height, "height", 1)
        check_int(self.width, "width", 1)
        check_int(self.n_obstacles, "n_obstacles", 0)
        check_int(self.side_min, "side_min", 1, min(self.height, self.width))
        check_int(self.side_max, "side_max", self.side_min, min(self.height, self.width))
        check_real(self.min_free_fraction, "min_free_fraction", 0.0, 1.0, high_open=True)
        check_int(self.max_tries, "max_tries", 1)


def paper_train_spec(n_obstacles: int) -> RandomMapSpec:
    """The paper's zero-shot pre-training distribution: obstacle sides 5-12 cells."""
    return RandomMapSpec(n_obstacles=n_obstacles, side_min=5, side_max=12)


def paper_test_spec(n_obstacles: int) -> RandomMapSpec:
    """The paper's zero-shot test distribution: obstacle sides 6-18 cells."""
    return RandomMapSpec(n_obstacles=n_obstacles, side_min=6, side_max=18)


# The paper's zero-shot distributions: (seed of the map keys, spec by obstacle count). Train and
# test maps come from disjoint seeds.
ZERO_SHOT_DISTRIBUTIONS = {"train": (1_000, paper_train_spec), "test": (2_000, paper_test_spec)}


def zero_shot_maps(split: str, n_obstacles: int, n: int) -> np.ndarray:
    """bool[n, 60, 60]: maps 0..n-1 of the paper's zero-shot ``split`` ("train": obstacle sides
    5-12, "test": 6-18) with ``n_obstacles`` rectangles. The one derivation of "random map I":
    map I is ``random_map(split(fold_in(key(seed), n_obstacles), n)[I])``, and since
    ``jax.random.split`` is prefix-stable, map I is the same for every n > I (the protocol's
    test maps and the sweep's ``random-test:N:I`` are one map)."""
    check_int(n, "n", 1)
    key, spec = _zero_shot_stream(split, n_obstacles)
    return np.asarray(_random_maps(jax.random.split(key, n), spec)[0])


def zero_shot_map(split: str, n_obstacles: int, index: int) -> np.ndarray:
    """bool[60, 60]: map ``index`` of :func:`zero_shot_maps` (the same map whatever n), drawn alone."""
    key, spec = _zero_shot_stream(split, n_obstacles)
    check_int(index, "index", 0)
    return np.asarray(_random_map(jax.random.split(key, index + 1)[index], spec)[0])


def _zero_shot_stream(split: str, n_obstacles: int):
    """(the key that split ``split``'s maps come from, their spec), checked."""
    if split not in ZERO_SHOT_DISTRIBUTIONS:
        raise ValueError(f"split must be one of {sorted(ZERO_SHOT_DISTRIBUTIONS)}, got {split!r}")
    check_int(n_obstacles, "n_obstacles", 0)
    seed, spec = ZERO_SHOT_DISTRIBUTIONS[split]
    return jax.random.fold_in(jax.random.key(seed), n_obstacles), spec(n_obstacles)


def random_map(key: jax.Array, spec: RandomMapSpec) -> tuple[jax.Array, jax.Array]:
    """(bool[H, W] grid, int32 number of obstacles placed). Pure; vmap over keys for a batch."""
    check_type(spec, RandomMapSpec, "spec")
    if is_concrete(key):
        check_key(key)
    return _draw(key, *_draw_args(spec))


def _draw_args(spec: RandomMapSpec) -> tuple:
    """The arguments of :func:`_draw` after the key: the traced counts, then the static shape."""
    return _counts(spec), spec.height, spec.width, spec.max_tries, _slots(spec.n_obstacles)


def _counts(spec: RandomMapSpec) -> jax.Array:
    """int32[4]: the spec's numbers that are data, not shapes: n_obstacles, side_min, side_max and
    the free cells a map must keep. Traced, so that every spec of one size compiles one program."""
    min_free = int(np.ceil(spec.min_free_fraction * spec.height * spec.width))
    if spec.min_free_fraction > 0 and min_free == 0:
        min_free = 1
    return jnp.array([spec.n_obstacles, spec.side_min, spec.side_max, max(min_free, 1)], jnp.int32)


def _slots(n_obstacles: int) -> int:
    """Obstacle slots drawn for ``n_obstacles`` (8, or the next power of two): the slots past
    n_obstacles are drawn and ignored. ``split(key, n)`` is a prefix of ``split(key, slots)``, so
    the first n slots draw exactly what a scan over n keys would."""
    return max(8, 1 << max(n_obstacles - 1, 0).bit_length())


def _draw(key, counts, h: int, w: int, max_tries: int, slots: int):
    n_obstacles, side_min, side_max, min_free = counts[0], counts[1], counts[2], counts[3]
    rr = jnp.arange(h)[:, None]
    cc = jnp.arange(w)[None, :]

    def place(carry, slot):
        grid, placed = carry
        i, key = slot
        k_size, k_pos = jax.random.split(key)
        sides = jax.random.randint(k_size, (max_tries, 2), side_min, side_max + 1)
        u = jax.random.uniform(k_pos, (max_tries, 2))
        top = jnp.floor(u[:, 0] * (h - sides[:, 0] + 1)).astype(jnp.int32)
        left = jnp.floor(u[:, 1] * (w - sides[:, 1] + 1)).astype(jnp.int32)
        rect = (
            (rr >= top[:, None, None])
            & (rr < (top + sides[:, 0])[:, None, None])
            & (cc >= left[:, None, None])
            & (cc < (left + sides[:, 1])[:, None, None])
        )
        candidate = grid[None] | rect
        ok = jnp.sum(~candidate, axis=(1, 2)) >= min_free
        first = jnp.argmax(ok)
        placed_here = ok[first] & (i < n_obstacles)
        grid = jnp.where(placed_here, candidate[first], grid)
        return (grid, placed + placed_here.astype(jnp.int32)), None

    init = (jnp.zeros((h, w), bool), jnp.int32(0))
    (grid, placed), _ = jax.lax.scan(place, init, (jnp.arange(slots), jax.random.split(key, slots)))
    return grid, placed


def random_maps(key: jax.Array, spec: RandomMapSpec, n: int) -> tuple[jax.Array, jax.Array]:
    """A batch: (bool[n, H, W], int32[n]) from ``n`` independent keys split off ``key``."""
    check_int(n, "n", 1)
    check_type(spec, RandomMapSpec, "spec")
    if is_concrete(key):
        check_key(key)
    return _random_maps(jax.random.split(key, n), spec)


# Compiled once per map size, max_tries and slot count (not per spec): every paper distribution
# (1, 2 or 4 obstacles, train or test sides) is one program.
_draw_one = jax.jit(_draw, static_argnums=(2, 3, 4, 5))
_draw_many = jax.jit(jax.vmap(_draw, in_axes=(0,) + (None,) * 5), static_argnums=(2, 3, 4, 5))


def _random_map(key, spec: RandomMapSpec):
    return _draw_one(key, *_draw_args(spec))


def _random_maps(keys, spec: RandomMapSpec):
    return _draw_many(keys, *_draw_args(spec))


# ---------------------------------------------------------------- files


def map_to_text(grid) -> str:
    """'#' = obstacle, '.' = free, one line per row."""
    grid = check_grid(grid)
    return "\n".join("".join("#" if v else "." for v in row) for row in grid) + "\n"


def map_from_text(text: str) -> np.ndarray:
    """Parse the text format (blank lines and trailing whitespace ignored)."""
    if not isinstance(text, str):
        raise ValueError(f"map text must be a str, got {type(text).__name__}")
    lines = [ln.rstrip() for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise ValueError("map text is empty; expected rows of '#' (obstacle) and '.' (free)")
    width = len(lines[0])
    for i, ln in enumerate(lines):
        if len(ln) != width:
            raise ValueError(f"map text row {i} has length {len(ln)}, expected {width} (rows must be equal length)")
        bad = set(ln) - {"#", "."}
        if bad:
            raise ValueError(f"map text row {i} has characters {sorted(bad)}; only '#' and '.' are allowed")
    return check_grid(np.array([[ch == "#" for ch in ln] for ln in lines], bool))


MAP_SUFFIXES = {".txt": "text", ".map": "text", ".npy": "npy"}


def _map_path(path) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"map file path must be a str or path, got {type(path).__name__}")
    return Path(path)


def _map_format(path: Path) -> str:
    fmt = MAP_SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        raise ValueError(
            f"map file {path} must end in one of {sorted(MAP_SUFFIXES)} (text or NumPy), got {path.suffix!r}"
        )
    return fmt


def save_map(path, grid) -> None:
    """Write a grid atomically as text (``.txt``/``.map``) or NumPy (``.npy``), by suffix (any case;
    another suffix is refused rather than written in a format it does not name)."""
    path = _map_path(path)
    fmt = _map_format(path)
    grid = check_grid(grid)
    if fmt == "npy":
        buf = io.BytesIO()
        np.save(buf, grid, allow_pickle=False)
        atomic_write_bytes(path, buf.getvalue())
    else:
        atomic_write_bytes(path, map_to_text(grid).encode())


def load_map(path) -> np.ndarray:
    """Read a grid saved by :func:`save_map` (``.npy`` or text, by suffix), validated. Every
    problem with the file is a ValueError naming it."""
    path = _map_path(path)
    fmt = _map_format(path)
    if not path.is_file():
        raise ValueError(f"map file {path} {'is a folder' if path.is_dir() else 'does not exist'}")
    if fmt == "npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise ValueError(f"map file {path} is not a plain .npy array: {exc or type(exc).__name__}") from None
        return check_grid(arr, name=f"map file {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"map file {path} is not UTF-8 text (byte {exc.start}); expected rows of '#' and '.'"
        ) from None
    except OSError as exc:
        raise ValueError(f"map file {path} cannot be read: {exc.strerror}") from None
    try:
        return map_from_text(text)
    except ValueError as exc:
        raise ValueError(f"map file {path}: {exc}") from None
