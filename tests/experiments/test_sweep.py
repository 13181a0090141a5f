"""The sweep CLI: same numbers whatever the chunking, and a kill -9 loses and duplicates nothing."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments import sweep
from jaxlidar import cli
from jaxlidar.maps import save_map
from jaxlidar.paper import gain_runs
from tests.helpers import iql_sweep_args, sweep_records

ROOT = Path(__file__).resolve().parents[2]


def test_kill_and_resume_gives_the_uninterrupted_result(iql_sweep, tmp_path):
    map_file, clean = iql_sweep
    out = tmp_path / "killed.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "experiments.sweep", *iql_sweep_args(map_file, out, chunk=2)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 240
    while time.time() < deadline and (not out.exists() or len(out.read_text().splitlines()) < 2):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    n_before = len(out.read_text().splitlines())
    assert 2 <= n_before < 12, n_before  # interrupted part-way
    with open(out, "a") as f:
        f.write('{"method": "iql", "map": "torn')  # a line cut off mid-write
    sweep.main(iql_sweep_args(map_file, out, chunk=4))  # different chunking on purpose
    assert sweep_records(out) == clean


def test_results_do_not_depend_on_the_device_count(iql_sweep, tmp_path):
    # 4 devices, 3 runs per chunk padded to 4 (one padding run dropped), against 2 devices, 6 per chunk
    map_file, clean = iql_sweep
    out = tmp_path / "dev4.jsonl"
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4", JAX_PLATFORMS="cpu")
    proc = subprocess.run(
        [sys.executable, "-m", "experiments.sweep", *iql_sweep_args(map_file, out, chunk=3)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "over 4 device(s)" in proc.stdout + proc.stderr
    assert sweep_records(out) == clean


def test_memory_budget_shrinks_the_chunk_or_fails_clearly(tmp_path, capsys):
    map_file = tmp_path / "hall.txt"
    save_map(map_file, np.zeros((30, 30), bool))  # IQL tables: 2 x 21,600 states x 11 x 4 B = 1.9 MB per run
    sweep.main(iql_sweep_args(map_file, tmp_path / "fits.jsonl", chunk=6) + ["--ks", "2", "--memory-budget-mb", "6"])
    captured = capsys.readouterr()
    printed = captured.out + captured.err
    chunk = int(printed.split("K=2: ")[1].split(" runs per batch")[0])
    assert 1 <= chunk < 6
    assert len(sweep_records(tmp_path / "fits.jsonl")) == 6
    with pytest.raises(ValueError, match="its visibility table would take 2 MiB, over --memory-budget-mb 1"):
        sweep.main(
            iql_sweep_args(map_file, tmp_path / "tiny.jsonl", chunk=6) + ["--ks", "2", "--memory-budget-mb", "1"]
        )
    # the table (2.4 MiB) fits 3 MiB, a batch of one run (the table and 1.9 MB of Q-tables) does not
    with pytest.raises(ValueError, match="memory budget 3 MiB per device is too small"):
        sweep.main(
            iql_sweep_args(map_file, tmp_path / "tiny.jsonl", chunk=2) + ["--ks", "2", "--memory-budget-mb", "3"]
        )


def greedy_args(map_file, out, *extra):
    return [
        "--method",
        "greedy",
        "--maps",
        f"file:{map_file}",
        "--ks",
        "1",
        "--seeds",
        "2",
        "--episode-len",
        "4",
        "--out",
        str(out),
        *extra,
    ]


GREEDY_FILES = (Path("room.txt"), Path("greedy.jsonl"))  # relative: a run's key depends on its map spec


@pytest.fixture(scope="module")
def finished_greedy(tmp_path_factory):
    """A finished greedy sweep on a 6 x 6 file map, computed once: the folder holding GREEDY_FILES."""
    folder = tmp_path_factory.mktemp("greedy_sweep")
    grid = np.zeros((6, 6), bool)
    grid[2, 2:4] = True
    save_map(folder / GREEDY_FILES[0], grid)
    here = os.getcwd()
    os.chdir(folder)
    try:
        sweep.main(greedy_args(*GREEDY_FILES))
    finally:
        os.chdir(here)
    return folder


@pytest.fixture
def greedy_file(finished_greedy, tmp_path, monkeypatch):
    """A copy of the finished sweep in this test's folder, which is the working directory:
    (map file, its JSONL), both relative as the sweep was run."""
    for name in GREEDY_FILES:
        shutil.copyfile(finished_greedy / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return GREEDY_FILES


def test_a_rerun_with_other_settings_refuses_naming_what_differs(greedy_file, tmp_path):
    map_file, out = greedy_file
    before = out.read_bytes()
    with pytest.raises(ValueError, match="base_seed: 0 -> 7"):
        sweep.main(greedy_args(map_file, out, "--base-seed", "7"))
    with pytest.raises(ValueError, match=r"learner.max_sweeps: 4 -> 5"):
        sweep.main(greedy_args(map_file, out)[:-4] + ["--episode-len", "5", "--out", str(out)])
    with pytest.raises(ValueError, match="method: greedy -> iql"):  # was: everything skipped, then a KeyError
        sweep.main(["--method", "iql", *greedy_args(map_file, out)[2:], "--episodes", "1"])
    edited = np.zeros((6, 6), bool)
    edited[4, 1] = True
    save_map(map_file, edited)
    with pytest.raises(ValueError, match="map_digest"):
        sweep.main(greedy_args(map_file, out))
    assert out.read_bytes() == before  # nothing appended, nothing truncated
    assert all("settings" in r for r in sweep_records(out))


def test_beside_writes_a_run_with_other_settings_next_to_the_file(greedy_file, tmp_path):
    map_file, out = greedy_file
    sweep.main(greedy_args(map_file, out, "--base-seed", "7", "--beside"))
    (beside,) = [p for p in tmp_path.glob("greedy.*.jsonl")]
    sweep.main(greedy_args(map_file, tmp_path / "fresh.jsonl", "--base-seed", "7"))
    assert sweep_records(beside) == sweep_records(
        tmp_path / "fresh.jsonl"
    )  # the same as a fresh file with those settings
    assert sweep_records(beside) != sweep_records(out)


def test_two_sweeps_cannot_write_one_file_at_once(greedy_file):
    map_file, out = greedy_file
    held = sweep.lock(out)  # as a running sweep holds it
    try:
        with pytest.raises(ValueError, match="another sweep is writing"):
            sweep.main(greedy_args(map_file, out))
    finally:
        held.close()
    sweep.main(greedy_args(map_file, out))  # released: the rerun resumes (nothing to do)


def test_a_corrupt_middle_line_is_reported_by_number_and_repair_moves_it_aside(greedy_file):
    map_file, out = greedy_file
    good = out.read_text().splitlines()
    out.write_text("\n".join([good[0], '{"map": broken', good[1]]) + "\n")
    with pytest.raises(ValueError, match=r"greedy.jsonl line 2 is not a sweep record .*--repair"):
        sweep.main(greedy_args(map_file, out))
    sweep.main(greedy_args(map_file, out, "--repair"))
    assert out.read_text().splitlines() == good  # the good lines kept, nothing recomputed
    assert (out.parent / "greedy.jsonl.bad").read_text() == '{"map": broken\n'
    held = sweep.lock(out)
    try:  # a repair rewrites the file in place: the lock still guards it
        out.write_text(good[0] + "\n[1]\n")
        sweep.read_done(out, repair=True)
        with pytest.raises(ValueError, match="another sweep is writing"):
            sweep.lock(out)
    finally:
        held.close()


def test_a_file_with_maps_of_other_sizes_resumes(greedy_file, tmp_path):
    """Runs of a 7 x 5 and a 6 x 6 map in one file: a rerun on either map alone resumes."""
    map_file, out = greedy_file
    save_map("other.txt", np.zeros((7, 5), bool))
    sweep.main(greedy_args("other.txt", out))
    before = out.read_bytes()
    sweep.main(greedy_args(map_file, out))  # nothing to do: refused before the fix (env.height: 60 -> 6)
    assert out.read_bytes() == before


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--maps", "paper:x"], "map spec 'paper:x': N must be an integer"),
        (["--maps", "paper:3"], r"N must be one of \[1, 2, 4\]"),
        (["--maps", "random-train:2"], "must be random-train:N_OBS:I"),
        (["--maps", "random-train:-1:0"], r"N_OBS must be in \[0, 64\]"),
        (["--maps", "random-test:1:99999999999999999999"], r"I must be in \[0, 2147483647\]"),
        (["--maps", "file:"], "give a path"),
        (["--ks", "1", "1"], r"--ks lists \[1\] more than once"),
        (["--ks", "6"], r"--ks must be in \[1, 5\]"),
        (["--seeds", "0"], "--seeds must be >= 1"),
        (["--method", "gain_net", "--ks", "9"], r"--ks must be in \[1, 8\]"),
        (["--method", "gain_net", "--train-steps", "0"], "--train-steps must be >= 1"),
        (["--method", "gain_net", "--train-maps", "0"], "--train-maps must be >= 1"),
        (["--method", "gain_net", "--verify", "0"], "--verify must be >= 1"),
    ],
)
def test_bad_arguments_are_refused_before_any_compute(tmp_path, argv, match):
    base = {"--method": "greedy", "--maps": "paper:1", "--out": str(tmp_path / "x.jsonl")}
    flags = [a for a in argv if a.startswith("--")]
    full = [x for k, v in base.items() if k not in flags for x in (k, v)] + argv
    with pytest.raises(ValueError, match=match):
        sweep.main(full)
    assert not (tmp_path / "x.jsonl").exists()


def test_the_cli_prints_one_line_and_exits_2(tmp_path, monkeypatch, capsys):
    """As a user sees it: no traceback, status 2, for bad specs, a folder as --out and an oversized map
    (that one from a fresh interpreter; the others through the same ``cli.run`` in this process)."""
    big = tmp_path / "big.npy"
    save_map(big, np.zeros((200, 200), bool))
    base = ["--method", "greedy", "--maps", "paper:1", "--out", str(tmp_path / "x.jsonl")]
    for argv, match in ((["--maps", "paper:x"], "N must be an integer"), (["--out", str(tmp_path)], "is a folder")):
        monkeypatch.setattr(sys, "argv", ["experiments.sweep", *base, *argv])
        with pytest.raises(SystemExit) as stop:
            cli.run(sweep.main, "experiments.sweep")
        lines = capsys.readouterr().err.strip().splitlines()
        assert (
            stop.value.code == 2
            and len(lines) == 1
            and lines[0].startswith("experiments.sweep: error:")
            and match in lines[0]
        )
    proc = subprocess.run(
        [sys.executable, "-m", "experiments.sweep", *base, "--maps", f"file:{big}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert (
        len(lines) == 1
        and lines[0].startswith("experiments.sweep: error:")
        and "its visibility table would take 4,578 MiB" in lines[0]
    ), proc.stderr


def test_a_vdn_sweep_is_its_runs_one_by_one_and_feeds_the_report(tmp_path, capsys):
    """The Q-network path of the sweep (the 50-seed VDN rows of the README came through it):
    sharded and vmapped over seeds, its records are those of plain single runs on the same keys,
    and experiments.stats reports them."""
    import jax

    from experiments import stats
    from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
    from jaxlidar.learners import dqn, vdn

    grid = np.zeros((8, 8), bool)
    grid[2:5, 3:5] = True
    map_file = tmp_path / "room.txt"
    save_map(map_file, grid)
    out = tmp_path / "vdn.jsonl"
    sweep.main(
        [
            "--method",
            "vdn",
            "--maps",
            f"file:{map_file}",
            "--ks",
            "2",
            "--seeds",
            "3",
            "--steps",
            "1600",
            "--episode-len",
            "10",
            "--obs-pool",
            "4",
            "--out",
            str(out),
        ]
    )
    records = sweep_records(out)
    assert [(r["method"], r["K"], r["seed"]) for r in records] == [("vdn", 2, s) for s in range(3)]
    env = LidarEnv(EnvConfig(height=8, width=8, n_agents=2, episode_len=10, obs_kind="rich", obs_pool=4))
    train = jax.jit(vdn.make_train(env, dqn.DQNConfig(total_steps=1600)))
    maps = stack_maps([env.make_params(grid)])[0]
    for r in records:
        one = train(sweep.run_key(0, f"file:{map_file}", 2, r["seed"]), maps)
        for field in ("train_best_coverage", "final_coverage", "best_coverage", "final_overlap"):
            assert r[field] == float(getattr(one, field)), (r["seed"], field)
    stats.main([str(out), "--out", str(tmp_path / "report"), "--reps", "100"])
    report = (tmp_path / "report" / "stats.md").read_text()
    assert "VDN" in report


def test_a_gain_net_sweep_keeps_its_networks_and_places_as_the_protocol(tmp_path, monkeypatch):
    """--method gain_net: the networks beside the records are gain_runs.train_gain_nets', each run is
    gain_runs.run_gain_net's placement by that seed's network; a rerun trains and adds nothing, and
    records lost with their networks kept come back the same without training."""
    import jax
    import jax.numpy as jnp

    from jaxlidar import gain
    from jaxlidar.reference import visibility as ref_vis

    grid = np.zeros((10, 10), bool)
    grid[3:6, 4:7] = True
    map_file = tmp_path / "room.txt"
    save_map(map_file, grid)
    out = tmp_path / "gain.jsonl"
    argv = [
        "--method",
        "gain_net",
        "--maps",
        f"file:{map_file}",
        "--ks",
        "1",
        "2",
        "--seeds",
        "2",
        "--train-maps",
        "2",
        "--train-steps",
        "2",
        "--chunk",
        "2",
        "--out",
        str(out),
    ]
    sweep.main(argv)  # both networks in one chunk: the protocol's training below, the same program
    records = sweep_records(out)
    assert [(r["K"], r["seed"]) for r in records] == [(1, 0), (1, 1), (2, 0), (2, 1)]
    nets = [gain.load_network(tmp_path / "gain.jsonl.nets" / f"seed-{s}.npz") for s in (0, 1)]
    trained, _, _ = gain_runs.train_gain_nets([0, 1], nets[0].config, 2)
    for s, net in enumerate(nets):  # bit for bit (other chunk sizes round differently: tests/gain/test_network.py)
        for a, b in zip(jax.tree.leaves(net.net_params), jax.tree.leaves(trained)):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b)[s])
    stacked = jax.tree.map(lambda *x: jnp.stack(x), *[n.net_params for n in nets])
    expected = gain_runs.run_gain_net({0: (grid, None)}, ks=(1, 2), n_seeds=2, config=nets[0].config, nets=stacked)
    for r, e in zip(records, expected):
        assert (r["K"], r["seed"]) == (e["K"], e["seed"])
        assert (r["coverage"], r["checked_coverage"], r["pose"], r["checked_pose"]) == (
            e["coverage"],
            e["checked_coverage"],
            e["pose"],
            e["checked_pose"],
        )
        assert e["network"] == gain.digest(nets[e["seed"]])
        assert 0 < r["coverage"] <= 1 and 0 < r["checked_coverage"] <= 1
        for field, poses in (("coverage", r["pose"]), ("checked_coverage", r["checked_pose"])):  # recounted apart
            seen = np.any([ref_vis.visible_mask(grid, p, 24, 70.4) for p in poses], axis=0)
            assert r[field] == seen.sum() / (~grid).sum(), (field, r)

    monkeypatch.setattr(gain_runs, "train_gain_nets", lambda *a, **k: pytest.fail("a saved network was trained again"))
    sweep.main(argv)
    assert sweep_records(out) == records
    out.unlink()
    sweep.main(argv)
    assert sweep_records(out) == records
    with pytest.raises(ValueError, match="--verify 200 is more positions than"):
        sweep.main(argv[:-2] + ["--verify", "200", "--out", str(tmp_path / "other.jsonl")])
    (tmp_path / "file.jsonl.nets").write_text("")
    with pytest.raises(ValueError, match="is a file"):
        sweep.main(argv[:-1] + [str(tmp_path / "file.jsonl")])


def test_the_settings_id_of_a_sweep_is_the_one_older_sweeps_recorded():
    """Sweeps written before EnvConfig's visibility was one field resume: the ids below were
    printed by the sweep at 660cf0c (use_table and los_runs then) for the same arguments."""
    grid = np.zeros((10, 10), bool)
    grid[3:6, 4:7] = True
    ids = {}
    for method in ("iql", "greedy", "dqn_map"):
        args = sweep.parse_args(
            ["--method", method, "--maps", "paper:1", "--ks", "1", "--seeds", "2", "--out", "x.jsonl"]
        )
        ids[method] = sweep.settings_id(sweep.run_settings(args, grid))
    assert ids == {"iql": "29adca0ec28a", "greedy": "9e38e0efcd3f", "dqn_map": "e5c1b09d26c3"}
