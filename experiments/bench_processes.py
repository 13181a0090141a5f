"""One process or several: IQL sweep runs/s through ``experiments.sweep`` and ``experiments.launch``.

    python -m experiments.bench_processes [--seeds 1000] [--chunk 250] [--k 2]

The same sweep (IQL, the paper's budget, the 1-obstacle paper map) run three ways, each a fresh
command into an empty file: one process with one CPU device, one process with a device per
core (what ``sweep`` does by default), and ``experiments.launch`` with one process per core and
one device each. Per row: the run time (the sum of the sweep's per-chunk walls, compile and
start-up excluded), runs/s over it, and the command's whole wall time (start-up, table, compile
and run). Every way writes the same records (checked here; ``tests/experiments/test_launch.py`` pins it).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from experiments.common import print_header

ROOT = Path(__file__).resolve().parents[1]


def _records(path: Path) -> tuple[list, float]:
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    run_s = sum(r.pop("wall_s") for r in rows)
    return sorted(rows, key=lambda r: r["seed"]), run_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=1000)
    ap.add_argument("--chunk", type=int, default=250)
    ap.add_argument("--k", type=int, default=2)
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    print_header(
        f"IQL sweep, K={args.k}, 1-obstacle paper map, {args.seeds} seeds, chunk {args.chunk}, 40,000 env steps per run"
    )
    sweep_args = [
        "--method",
        "iql",
        "--maps",
        "paper:1",
        "--ks",
        str(args.k),
        "--seeds",
        str(args.seeds),
        "--chunk",
        str(args.chunk),
    ]
    ways = [
        ("1 process x 1 device", ["-m", "experiments.sweep"], 1),
        (f"1 process x {cores} devices", ["-m", "experiments.sweep"], cores),
        (
            f"{cores} processes x 1 device",
            ["-m", "experiments.launch", "--processes", str(cores), "--devices-per-process", "1", "--"],
            None,
        ),
    ]
    print(f"{'way':>28} {'run s':>8} {'runs/s':>8} {'wall s':>8}")
    reference = None
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, cmd, devices) in enumerate(ways):
            out = Path(tmp) / f"way{i}.jsonl"
            env = dict(os.environ, PYTHONPATH=str(ROOT), JAXLIDAR_CACHE="0")  # every way compiles its own programs
            if devices is not None:
                env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, *cmd, *sweep_args, "--out", str(out)],
                env=env,
                cwd=ROOT,
                check=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            wall = time.perf_counter() - t0
            rows, run_s = _records(out)
            if reference is None:
                reference = rows
            elif rows != reference:
                raise RuntimeError(f"{name} wrote other records than {ways[0][0]}")
            print(f"{name:>28} {run_s:>8.1f} {len(rows) / run_s:>8.1f} {wall:>8.1f}", flush=True)
    print("every way wrote the same records")


if __name__ == "__main__":
    main()
