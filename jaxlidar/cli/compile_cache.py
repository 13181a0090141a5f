"""Compile once: JAX's persistent compilation cache, and how long a run spent compiling.

XLA compiles every program a process meets, and our learners' programs take seconds each
(``experiments.reproduce`` prints its compile time): most of a short run, a notebook or a test. JAX can keep
the compiled executables on disk and load them in the next process instead. The experiment
scripts (``python -m experiments.X``, through :func:`jaxlidar.cli.run`), the ``jaxlidar``
command and the notebooks turn it on with :func:`enable`; a library import never does.

Where it lives, by ``JAXLIDAR_CACHE``:

* unset: ``$XDG_CACHE_HOME/jaxlidar/xla`` (``~/.cache/jaxlidar/xla``);
* a folder path: that folder (made if missing; it must take files);
* ``0``: off.

A cache folder JAX was already given (``JAX_COMPILATION_CACHE_DIR``, or
``jax.config.update("jax_compilation_cache_dir", ...)``) is kept as it is. Programs that
compiled in under :data:`MIN_COMPILE_SECONDS` are not stored (compiling them again is about as
quick as reading them back), and the folder is held under :data:`MAX_BYTES` by dropping the
least recently used entries. A hit returns the executable the same compile would have made, so
results do not depend on the cache (a test pins it). JAX's own warning applies: the cache is
trusted code; do not share the folder with users you do not trust.

:func:`compile_seconds` is the time this process has spent tracing, lowering and compiling (or
loading from the cache), from JAX's own monitoring events; ``experiments.reproduce`` prints it.
"""

from __future__ import annotations

import os
import threading
import warnings
from pathlib import Path

import jax
from jax import monitoring

from jaxlidar.io import check_output_dir

ENV = "JAXLIDAR_CACHE"
MIN_COMPILE_SECONDS = 0.2
MAX_BYTES = 4 * 2**30
# JAX's events for the three stages every jit program passes through once per process; the last
# one wraps the persistent cache's lookup, so a hit counts the time to load the executable
COMPILE_EVENTS = (
    "/jax/core/compile/jaxpr_trace_duration",
    "/jax/core/compile/jaxpr_to_mlir_module_duration",
    "/jax/core/compile/backend_compile_duration",
)

_lock = threading.Lock()
_seconds = {e: 0.0 for e in COMPILE_EVENTS}


def _listen(event: str, duration: float, **_) -> None:
    if event in _seconds:
        with _lock:
            _seconds[event] += duration


monitoring.register_event_duration_secs_listener(_listen)


def compile_seconds() -> float:
    """Seconds this process has spent so far tracing, lowering and compiling jit programs
    (a persistent cache hit counts the time it took to load)."""
    with _lock:
        return sum(_seconds.values())


def default_dir() -> Path:
    """``$XDG_CACHE_HOME/jaxlidar/xla``, or ``~/.cache/jaxlidar/xla``."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "jaxlidar" / "xla"


def cache_dir() -> Path | None:
    """The folder ``JAXLIDAR_CACHE`` asks for (see the module docstring), or None for ``0``.
    ValueError naming ``JAXLIDAR_CACHE`` if it is empty or names something that is not a folder
    taking files."""
    value = os.environ.get(ENV)
    if value is None:
        return default_dir()
    value = value.strip()
    if value == "0":
        return None
    if not value:
        raise ValueError(f"{ENV} must be 0 (no cache) or a folder path, got an empty value")
    return Path(value).expanduser().absolute()  # the same folder from wherever a script or kernel starts


def enable() -> Path | None:
    """Turn JAX's persistent compilation cache on in the folder :func:`cache_dir` gives (made
    now, and checked to take files) and return it; None (and nothing changed) for
    ``JAXLIDAR_CACHE=0``, or with a warning where the default folder cannot be used (a folder
    ``JAXLIDAR_CACHE`` names that cannot be used is a ValueError). A folder JAX already has is kept and returned.
    Programs compiled
    earlier in this process are not stored; later ones are, from their first compile."""
    current = jax.config.jax_compilation_cache_dir
    if current:
        return Path(current)
    folder = cache_dir()
    if folder is None:
        return None
    try:
        check_output_dir(folder, ENV)  # made now, and proven to take a file
    except ValueError as exc:
        if ENV in os.environ:  # the user's folder: their error
            raise
        warnings.warn(
            f"no persistent compilation cache: the default folder cannot be used ({exc}); set {ENV}", stacklevel=2
        )
        return None
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
    if jax.config.jax_compilation_cache_max_size == -1:  # JAX's default: no limit
        jax.config.update("jax_compilation_cache_max_size", MAX_BYTES)
    return folder
