"""The sweep CLI: same numbers whatever the chunking, and a kill -9 loses and duplicates nothing."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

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


def test_results_do_not_depend_on_the_device_count(tmp_path):
    grid = np.zeros((10, 10), bool)
    grid[2:4, 5:8] = True
    map_file = tmp_path / "room.txt"
    save_map(map_file, grid)
    outs = {}
    for n_dev in (1, 4):
        out = tmp_path / f"dev{n_dev}.jsonl"
        env = dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={n_dev}", JAX_PLATFORMS="cpu")
        proc = subprocess.run([sys.executable, "-m", "experiments.sweep", *args(map_file, out, chunk=3)], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert f"over {n_dev} device(s)" in proc.stdout + proc.stderr
        outs[n_dev] = records(out)
    assert len(outs[1]) == 12 and outs[1] == outs[4]


def test_memory_budget_shrinks_the_chunk_or_fails_clearly(tmp_path, capsys):
    map_file = tmp_path / "hall.txt"
    save_map(map_file, np.zeros((30, 30), bool))  # IQL tables: 2 x 21,600 states x 11 x 4 B = 1.9 MB per run
    sweep.main(args(map_file, tmp_path / "fits.jsonl", chunk=6) + ["--ks", "2", "--memory-budget-mb", "6"])
    captured = capsys.readouterr()
    printed = captured.out + captured.err
    chunk = int(printed.split("K=2: ")[1].split(" runs per batch")[0])
    assert 1 <= chunk < 6
    assert len(records(tmp_path / "fits.jsonl")) == 6
    with pytest.raises(ValueError, match="memory budget 1 MiB per device is too small"):
        sweep.main(args(map_file, tmp_path / "tiny.jsonl", chunk=6) + ["--ks", "2", "--memory-budget-mb", "1"])
