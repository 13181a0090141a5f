"""The CLI contract (jaxlidar.cli): bad input is one line on stderr and exit status 2, found
before any compute; finished work is never overwritten by a run with other settings."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from experiments import optimum, reproduce
from jaxlidar import cli

ROOT = Path(__file__).resolve().parents[2]


def test_output_paths_are_checked_before_any_compute(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="is a folder"):
        cli.check_output_file(tmp_path)
    with pytest.raises(ValueError, match="a part of its folder path is a file"):
        cli.check_output_file(tmp_path / "file" / "out.jsonl")
    with pytest.raises(ValueError, match="cannot write into /proc"):
        cli.check_output_file(Path("/proc/jaxlidar-test/out.jsonl"))  # even root cannot; permission bits say it may
    with pytest.raises(ValueError, match="is a file; give a folder"):
        cli.check_output_dir(tmp_path / "file")
    cli.check_output_file(tmp_path / "new" / "deeper" / "out.jsonl")  # folders that can be made are fine
    cli.check_output_dir(tmp_path / "new")
    with pytest.raises(ValueError, match=r"--ks lists \[2\] more than once"):
        cli.check_unique([1, 2, 2], "--ks")


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--time-limit", "nan"], "must be a finite number"),
        (["--time-limit", "-1"], r"--time-limit must be in \(0.0, inf\)"),
        (["--ks", "1", "1"], "more than once"),
        (["--ks", "0"], "--ks must be in"),
        (["--ks", "100000"], "--ks must be in"),
        (["--band", "0.5", "0.4"], "LOW <= HIGH"),
        (["--radius", "-1"], "--radius must be >= 0"),
    ],
)
def test_optimum_cli_refuses_bad_arguments(tmp_path, argv, match, capsys):
    with pytest.raises((ValueError, SystemExit)) as info:
        optimum.main(["--out", str(tmp_path / "o"), *argv])
    if info.type is SystemExit:  # argparse's own checks: one line, status 2
        assert info.value.code == 2
        (msg,) = capsys.readouterr().err.strip().splitlines()
    else:
        msg = str(info.value)
    assert re.search(match, msg), msg
    assert not (tmp_path / "o").exists()


def test_optimum_cli_keeps_records_of_other_settings(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "optimum.json").write_text(
        json.dumps(dict(settings=dict(extend_top=8, time_limit=1.0, radius=1, band=None), wall_s=None, records=[]))
    )
    with pytest.raises(ValueError, match="holds records computed with other settings"):
        optimum.main(["--out", str(out), "--maps", "1", "--ks", "1"])
    (out / "optimum.json").write_text("{torn")
    with pytest.raises(ValueError, match="is not an optimum record file"):
        optimum.main(["--out", str(out), "--maps", "1", "--ks", "1"])


def test_reproduce_refuses_to_overwrite_records_of_other_settings(tmp_path):
    records = tmp_path / "results" / "records"
    records.mkdir(parents=True)
    full = reproduce.describe(reproduce.settings(quick=False))
    done = [dict(method="iql", n_obstacles=1, K=1, seed=0, best_coverage=0.5)]
    (records / "iql.json").write_text(json.dumps(dict(settings=full, wall_s=1.0, records=done)))
    before = (records / "iql.json").read_bytes()
    with pytest.raises(ValueError, match="holds records computed with other settings"):
        reproduce.main(["--quick", "--out", str(tmp_path / "results"), "--methods", "iql"])
    assert (records / "iql.json").read_bytes() == before
    quick = reproduce.describe(reproduce.settings(quick=True))
    for bad in (
        "[1, 2]",
        json.dumps(dict(settings=quick, wall_s=1.0, records=[])),  # empty: was "done earlier, 0 runs"
        json.dumps(dict(settings=quick, wall_s=1.0, records=[{"foo": 1}])),
    ):
        (records / "iql.json").write_text(bad)
        with pytest.raises(ValueError, match="is not a records file"):
            reproduce.main(["--quick", "--out", str(tmp_path / "results"), "--methods", "iql"])
    with pytest.raises(ValueError, match="more than once"):
        reproduce.main(["--quick", "--out", str(tmp_path / "results"), "--methods", "iql", "iql"])


def test_a_cli_run_as_a_module_prints_one_line_and_exits_2(tmp_path):
    """The real entry point once (``python -m``, a fresh process); the other CLIs in process below."""
    module = "experiments.reproduce"
    proc = subprocess.run(
        [sys.executable, "-m", module, "--out", str(tmp_path / "o"), "--seeds", "0"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and lines[0].startswith(f"{module}: error:"), proc.stderr
    assert "--seeds must be in [1, 200]" in lines[0]


@pytest.mark.parametrize(
    "module, argv, match",
    [
        ("experiments.optimum", ["--time-limit", "nan"], "must be a finite number"),
        ("experiments.reproduce", ["--methods", "nope"], "invalid choice"),
        ("experiments.stats", ["no-such-results"], "no such file or folder"),
    ],
)
def test_clis_print_one_line_and_exit_2(tmp_path, module, argv, match, monkeypatch, capsys):
    import importlib

    main = importlib.import_module(module).main
    source = Path(importlib.import_module(module).__file__).read_text()
    assert f'cli.run(main, "{module}")' in source  # what `python -m` runs, as the test above runs it
    monkeypatch.setattr(sys, "argv", [module, "--out", str(tmp_path / "o"), *argv])
    with pytest.raises(SystemExit) as exit_:
        cli.run(main, module, compile_cache=False)
    lines = capsys.readouterr().err.strip().splitlines()
    assert (
        exit_.value.code == 2 and len(lines) == 1 and lines[0].startswith(f"{module}: error:") and match in lines[0]
    ), lines


def test_bench_compile_refuses_a_count_below_one():
    from experiments import bench_compile

    with pytest.raises(ValueError, match=r"--repeats must be >= 1, got 0"):
        bench_compile.main(["--repeats", "0"])


def test_beam_study_refuses_a_step_that_does_not_divide_the_heading_step():
    from experiments import beam_study

    with pytest.raises(
        ValueError, match=r"--steps 2: beam_step_deg must divide the heading step 360 / n_dirs = 15 degrees"
    ):
        beam_study.main(["--steps", "2"])
