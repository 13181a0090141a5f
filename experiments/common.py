"""Shared bits of the benchmark and experiment scripts: the machine header and a timer."""

from __future__ import annotations

import os
import platform
import time

import jax


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def print_header(title: str) -> None:
    print(f"# {title}")
    print(f"# cpu: {cpu_name()} ({os.cpu_count()} logical cores) | devices: {jax.devices()}")
    print(f"# python {platform.python_version()} | jax {jax.__version__} | jaxlib {jax.lib.__version__}")


def time_call(fn, *args, repeats: int = 3):
    """(first_call_seconds, best_of_repeats_seconds, result): first includes compilation."""
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return first, best, out
