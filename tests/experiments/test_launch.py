"""The multi-process launcher: a sweep as 2 JAX processes gives the one-process records, even
after one of them is killed and the command rerun; bad arguments stop it before anything starts."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments import launch
from tests.helpers import iql_sweep_args, sweep_records

ROOT = Path(__file__).resolve().parents[2]


def test_two_processes_killed_and_rerun_end_with_the_one_process_records(iql_sweep, tmp_path):
    map_file, clean = iql_sweep  # 12 runs, one process with 2 devices
    out, err = tmp_path / "runs.jsonl", tmp_path / "launch.err"
    cmd = [
        sys.executable,
        "-m",
        "experiments.launch",
        "--processes",
        "2",
        "--devices-per-process",
        "1",
        "--",
        *iql_sweep_args(map_file, out, chunk=2),
    ]
    with open(err, "w") as f:
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=f)
    deadline = time.time() + 240
    while (
        time.time() < deadline and proc.poll() is None and (not out.exists() or len(out.read_text().splitlines()) < 2)
    ):
        time.sleep(0.05)
    assert proc.poll() is None, err.read_text()[-2000:]  # the launcher still running, part-way
    pids = [int(p) for p in re.search(r"pids (\d+) (\d+)", err.read_text()).groups()]
    os.kill(pids[1], signal.SIGKILL)  # process 1: process 0 would wait for it forever
    assert proc.wait(timeout=60) == 128 + signal.SIGKILL
    assert "experiments.launch: process 1 killed by signal 9" in err.read_text()
    for pid in pids:  # the launcher stopped process 0 too
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    n_before = len(out.read_text().splitlines())
    assert 2 <= n_before < 12, n_before  # interrupted part-way
    rerun = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert "2 device(s) over 2 process(es)" in rerun.stdout
    assert sweep_records(out) == clean


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--processes", "2"], "after --"),
        (["--processes", "0", "--"], "--processes must be in [1, 64]"),
        (["--processes", "2", "--coordinator", "h:1", "--"], "--coordinator and --process-id go together"),
        (["--processes", "2", "--coordinator", "h", "--process-id", "0", "--"], "HOST:PORT"),
        (["--processes", "2", "--coordinator", "h:1", "--process-id", "2", "--"], "--process-id must be in [0, 1]"),
        (["--processes", "2", "--port", "70000", "--"], "--port must be in [1, 65535]"),
        (["--processes", "2", "--", "--method", "iql", "--seeds", "0", "--out", "x.jsonl"], "--seeds must be"),
    ],
)
def test_bad_arguments_are_refused_before_any_process_starts(argv, message, monkeypatch):
    started = []
    monkeypatch.setattr(launch.subprocess, "Popen", lambda *a, **k: started.append(a))
    with pytest.raises(ValueError) as exc:
        launch.main(argv)
    assert message in str(exc.value) and not started


def test_local_processes_get_equal_shares_of_the_cores(monkeypatch):
    monkeypatch.setattr(launch.os, "sched_getaffinity", lambda pid: {3, 0, 2, 1, 5})
    assert launch._core_shares(2) == [{0, 1}, {2, 3}]  # runs of 5 // 2 cores; core 5 is left over
    assert launch._core_shares(5) == [{0}, {1}, {2}, {3}, {5}]
    assert launch._core_shares(6) is None  # more processes than cores: no pinning


def test_a_port_in_use_is_refused_before_any_process_starts(monkeypatch):
    import socket

    started = []
    monkeypatch.setattr(launch.subprocess, "Popen", lambda *a, **k: started.append(a))
    with socket.socket(socket.AF_INET6 if socket.has_ipv6 else socket.AF_INET) as held:
        held.bind(("", 0))
        held.listen()
        port = held.getsockname()[1]
        with pytest.raises(ValueError, match=f"--port {port} cannot be used"):
            launch.main(["--processes", "2", "--port", str(port), "--", "--method", "iql", "--out", "x.jsonl"])
    assert not started
