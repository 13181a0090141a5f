"""Input checks run on the host before any compute, so bad input fails with a clear ValueError."""

from __future__ import annotations

import numbers

import jax
import jax.numpy as jnp
import numpy as np


def check_mask(mask, name: str, shape: tuple[int, int]) -> np.ndarray:
    """``mask`` as a NumPy bool[H, W] of a map's cells (``shape``), else a ValueError naming it."""
    arr = np.asarray(mask)
    if arr.shape != tuple(shape) or arr.dtype != np.bool_:
        raise ValueError(
            f"{name} must be bool[{shape[0]}, {shape[1]}] (a mask of the map's cells), got {arr.dtype}{arr.shape}"
        )
    return arr


def check_grid(grid, name: str = "grid") -> np.ndarray:
    """A concrete 2-D boolean obstacle grid (True = obstacle) with at least one free cell."""
    try:
        arr = np.asarray(grid)
    except Exception as exc:  # e.g. a tracer: grids are validated outside jit
        raise ValueError(f"{name} must be a concrete 2-D bool array, got {type(grid).__name__}") from exc
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 2-D (H, W), got shape {arr.shape}")
    if arr.dtype != np.bool_:
        raise ValueError(f"{name} must have dtype bool (True = obstacle), got {arr.dtype}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{name} must have H >= 1 and W >= 1, got shape {arr.shape}")
    if arr.all():
        raise ValueError(f"{name} has no free cell; at least one cell must be False (free)")
    return arr


def _scalar(value, kind):
    """``value`` as a Python int (kind "integer") or float ("real"), or None if it is not one:
    Python and NumPy numbers (0-d NumPy arrays too) count, bools never do. JAX arrays do not:
    these checks guard static, hashable settings (traced numbers go through check_real_array)."""
    if isinstance(value, (bool, np.bool_)):
        return None
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype != np.bool_:
        value = value[()]
    if kind == "integer":
        return int(value) if isinstance(value, numbers.Integral) else None
    if isinstance(value, numbers.Real):
        try:
            return float(value)
        except OverflowError:  # an int beyond float range
            return None
    return None


def _jax_hint(value) -> str:
    return (
        " (a JAX array: this is a static setting, pass a Python number, e.g. float(x))"
        if type(value).__module__.startswith("jax")
        else ""
    )


def check_bool(value, name: str) -> bool:
    """True or False (NumPy bools count; 0/1 and strings such as "no" do not)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_type(value, cls, name: str):
    """``value`` if it is a ``cls``, else a ValueError naming what was given."""
    if not isinstance(value, cls):
        article = "an" if cls.__name__[0] in "AEIOU" else "a"
        raise ValueError(f"{name} must be {article} {cls.__name__}, got {type(value).__name__}")
    return value


def check_int(value, name: str, low: int, high: int | None = None) -> int:
    """An integer in [low, high] (high None = unbounded); NumPy integers count."""
    number = _scalar(value, "integer")
    if number is None:
        raise ValueError(f"{name} must be an integer, got {value!r}{_jax_hint(value)}")
    value = number
    if value < low or (high is not None and value > high):
        allowed = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be {allowed}, got {value}")
    return value


def check_real(value, name: str, low: float, high: float, low_open: bool = False, high_open: bool = False) -> float:
    """A finite real number in the interval given by low/high and their openness (NumPy numbers count)."""
    number = _scalar(value, "real")
    if number is None or not np.isfinite(number):
        raise ValueError(f"{name} must be a finite real number, got {value!r}{_jax_hint(value)}")
    value = number
    bad_low = value <= low if low_open else value < low
    bad_high = value >= high if high_open else value > high
    if bad_low or bad_high:
        interval = f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
        raise ValueError(f"{name} must be in {interval}, got {value}")
    return value


def check_real_array(
    value, name: str, low: float, high: float, low_open: bool = False, high_open: bool = False
) -> np.ndarray:
    """A real number or an array of them (a batch of settings), every element finite and in the
    interval (as :func:`check_real`). Returns it as a float64 NumPy array."""
    try:
        arr = np.asarray(value)
    except Exception as exc:  # a tracer: values can only be checked outside jit
        raise ValueError(
            f"{name} must be a concrete real number or array (check it outside jit), got {type(value).__name__}"
        ) from exc
    if arr.dtype == np.bool_ or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise ValueError(f"{name} must be a finite real number or an array of them, got {value!r}")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {value!r}")
    bad_low = arr <= low if low_open else arr < low
    bad_high = arr >= high if high_open else arr > high
    if bad_low.any() or bad_high.any():
        interval = f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return arr


def is_concrete(x) -> bool:
    """True for values that can be read on the host (NumPy, Python, committed JAX arrays)."""
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree.leaves(x))


def check_key(key, name: str = "key") -> None:
    """A JAX PRNG key: a typed key (``jax.random.key(seed)``) or raw uint32[2] key data."""
    if isinstance(key, jax.Array) and jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        if key.shape != ():
            raise ValueError(
                f"{name} must be a single PRNG key (shape ()), got a key array of shape {key.shape}; "
                f"vmap over keys instead"
            )
        return
    if isinstance(key, (jax.Array, np.ndarray)) and key.dtype == np.uint32 and key.shape in ((2,), (4,)):
        return  # raw key data (threefry: 2 words, rbg: 4)
    raise ValueError(
        f"{name} must be a JAX PRNG key (jax.random.key(seed)), got {type(key).__name__} "
        f"{getattr(key, 'dtype', '')}{tuple(getattr(key, 'shape', ()))}"
    )
