"""Shared bits of the benchmark and experiment scripts: the machine header, a timer, and which
of ``experiments.reproduce``'s settings determine each method's records."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import jax
import numpy as np


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


# glibc's malloc asks the kernel for transparent huge pages (2 MiB) when this tunable is set at
# process start (glibc >= 2.35; the Makefile's experiment targets set it). XLA's CPU buffers come
# from malloc, so IQL's Q-tables and the visibility table are then mapped in huge pages: a random
# row costs fewer TLB misses (dear under a VM's nested paging). Numbers do not change.
HUGE_PAGES = "glibc.malloc.hugetlb=1"


def huge_pages() -> str:
    """How this process's malloc maps memory, for benchmark headers: 'on' (the tunable is set and
    the kernel's transparent huge pages are not off), or why not."""
    try:
        with open("/sys/kernel/mm/transparent_hugepage/enabled") as f:
            if "[never]" in f.read():
                return "off (the kernel's transparent huge pages are disabled)"
    except OSError:
        return "off (no transparent huge pages on this system)"
    if HUGE_PAGES not in os.environ.get("GLIBC_TUNABLES", "").split(":"):
        return f"off (start the process with GLIBC_TUNABLES={HUGE_PAGES}, as the Makefile does)"
    return "on"


def print_header(title: str) -> None:
    print(f"# {title}")
    print(f"# cpu: {cpu_name()} ({os.cpu_count()} logical cores) | devices: {jax.devices()}")
    print(
        f"# python {platform.python_version()} | jax {jax.__version__} | jaxlib {jax.lib.__version__} | malloc huge "
        f"pages: {huge_pages()}"
    )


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


def method_settings(method: str, settings: dict, runs: bool = True) -> dict:
    """The part of a reproduce settings dict that determines ``method``'s records (its budgets,
    :attr:`jaxlidar.paper.methods.Method.budget`, and the episode length); with ``runs``
    also the seed count and K values (which runs there are), else only how each run is made."""
    from jaxlidar.paper.methods import METHODS  # the paper extra's: only the scripts that run methods ask

    keys = (
        set(METHODS[method].budget if method in METHODS else ())
        | {"episode_len"}
        | ({"n_seeds", "ks"} if runs else set())
    )
    return {k: v for k, v in settings.items() if k in keys}


def load_records(path: Path, settings: dict) -> list[dict]:
    """The records of ``path`` ({"settings", "records"} JSON, as the learned-placement experiments
    write it after each map) if it was written with ``settings``; [] if there is no file;
    ValueError (before any compute) for another run's file or one that is not a record file."""
    path = Path(path)
    if not path.exists():
        return []
    try:
        saved = json.loads(path.read_text())
        ok = saved["settings"] == settings and isinstance(saved["records"], list)
    except (ValueError, KeyError, TypeError):
        ok = False
    if not ok:
        raise ValueError(
            f"{path} holds records of other settings or is not a record file; use another --out, or move it aside"
        )
    return saved["records"]


def check_placement_args(args, max_k: int, quick_out: str, out: str) -> None:
    """The learned-placement experiments' shared flags: --ks (unique, 1..``max_k``), --time-limit
    (> 0 s) and --out (``quick_out`` with --quick, else ``out``, when not given; made now)."""
    from jaxlidar import cli
    from jaxlidar.validation import check_int, check_real

    for k in args.ks:
        check_int(k, "--ks", 1, max_k)
    cli.check_unique(args.ks, "--ks")
    check_real(args.time_limit, "--time-limit", 0.0, float("inf"), low_open=True, high_open=True)
    args.out = args.out or Path(quick_out if args.quick else out)
    cli.check_output_dir(args.out)


def score_intervals(scores, reps: int, name: str):
    """(mean, IQM) of float[runs, K] scores, each a :class:`jaxlidar.paper.statistics.Interval` with its
    95% stratified-bootstrap interval (runs resampled within each K column)."""
    from jaxlidar.paper import statistics

    return (
        statistics.interval(scores, statistics.mean, reps=reps, name=f"{name}/mean"),
        statistics.interval(scores, statistics.iqm, reps=reps, name=f"{name}/iqm"),
    )


def percent(interval) -> str:
    """'95.9 [95.5, 96.2]': an interval of a fraction, in percent."""
    return f"{100 * interval.estimate:.1f} [{100 * interval.low:.1f}, {100 * interval.high:.1f}]"


def csv_fields(mean, iqm) -> list[str]:
    """The CSV columns mean, mean_low, mean_high, iqm, iqm_low, iqm_high of two intervals."""
    return [f"{v:.4f}" for v in (mean.estimate, mean.low, mean.high, iqm.estimate, iqm.low, iqm.high)]


def timed_table(grid, cfg):
    """(the visibility table of ``grid`` for sensor ``cfg`` as NumPy, the seconds its build took):
    what a method that needs the table pays on a new map (compile the builder for the shape first
    to time the build alone)."""
    from jaxlidar.visibility import visibility_table

    t0 = time.perf_counter()
    table = np.asarray(jax.block_until_ready(visibility_table(grid, cfg)))
    return table, time.perf_counter() - t0
