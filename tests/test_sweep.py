"""The sweep CLI: same numbers whatever the chunking, and a kill -9 loses and duplicates nothing."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from experiments import sweep
from jaxlidar.maps import save_map

ROOT = Path(__file__).resolve().parents[1]


def records(path):
    rows = [json.loads(line) for line in Path(path).read_text().splitlines()]
    for r in rows:
        r.pop("wall_s")
    return sorted(rows, key=lambda r: (r["map"], r["K"], r["seed"]))


def args(map_file, out, chunk):
    return ["--method", "iql", "--maps", f"file:{map_file}", "--ks", "1", "2", "--seeds", "6",
            "--chunk", str(chunk), "--episodes", "2", "--episode-len", "10", "--out", str(out)]


def test_kill_and_resume_gives_the_uninterrupted_result(tmp_path):
    grid = np.zeros((10, 10), bool)
    grid[3:6, 4:7] = True
    map_file = tmp_path / "room.txt"
    save_map(map_file, grid)
    sweep.main(args(map_file, tmp_path / "clean.jsonl", chunk=6))
    clean = records(tmp_path / "clean.jsonl")
    assert len(clean) == 12 and len({(r["K"], r["seed"]) for r in clean}) == 12

    out = tmp_path / "killed.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "experiments.sweep", *args(map_file, out, chunk=2)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while time.time() < deadline and (not out.exists() or len(out.read_text().splitlines()) < 2):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    n_before = len(out.read_text().splitlines())
    assert 2 <= n_before < 12, n_before  # interrupted part-way
    with open(out, "a") as f:
        f.write('{"method": "iql", "map": "torn')  # a line cut off mid-write
    sweep.main(args(map_file, out, chunk=4))  # different chunking on purpose
    assert records(out) == clean
