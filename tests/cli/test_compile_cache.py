"""The persistent compilation cache: where it lives, bad settings refused, results unchanged."""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import pytest

from jaxlidar import cli
from jaxlidar.cli import compile_cache

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = ("jax_compilation_cache_dir", "jax_persistent_cache_min_compile_time_secs", "jax_compilation_cache_max_size")


@pytest.fixture
def no_jax_cache():
    """JAX's cache settings cleared for the test and put back after (nothing compiles in between,
    so JAX's cache is never opened in the test's folder)."""
    saved = {name: getattr(jax.config, name) for name in SETTINGS}
    jax.config.update("jax_compilation_cache_dir", None)
    jax.config.update("jax_compilation_cache_max_size", -1)
    yield
    for name, value in saved.items():
        jax.config.update(name, value)


def test_the_folder_is_the_one_jaxlidar_cache_names(monkeypatch, tmp_path):
    monkeypatch.delenv("JAXLIDAR_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compile_cache.cache_dir() == tmp_path / "xdg" / "jaxlidar" / "xla"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert compile_cache.cache_dir() == Path.home() / ".cache" / "jaxlidar" / "xla"
    monkeypatch.setenv("JAXLIDAR_CACHE", str(tmp_path / "mine"))
    assert compile_cache.cache_dir() == tmp_path / "mine"
    monkeypatch.setenv("JAXLIDAR_CACHE", "0")
    assert compile_cache.cache_dir() is None
    monkeypatch.setenv("JAXLIDAR_CACHE", " ")
    with pytest.raises(ValueError, match="JAXLIDAR_CACHE must be 0"):
        compile_cache.cache_dir()


def test_enable_turns_jax_s_cache_on_there_and_keeps_a_folder_jax_has(monkeypatch, tmp_path, no_jax_cache):
    monkeypatch.setenv("JAXLIDAR_CACHE", "0")
    assert compile_cache.enable() is None and jax.config.jax_compilation_cache_dir is None
    monkeypatch.setenv("JAXLIDAR_CACHE", str(tmp_path / "a" / "b"))
    assert compile_cache.enable() == tmp_path / "a" / "b" and (tmp_path / "a" / "b").is_dir()
    assert jax.config.jax_compilation_cache_dir == str(tmp_path / "a" / "b")
    assert jax.config.jax_persistent_cache_min_compile_time_secs == compile_cache.MIN_COMPILE_SECONDS
    assert jax.config.jax_compilation_cache_max_size == compile_cache.MAX_BYTES
    monkeypatch.setenv("JAXLIDAR_CACHE", str(tmp_path / "other"))
    assert compile_cache.enable() == tmp_path / "a" / "b"  # JAX's folder stays
    assert not (tmp_path / "other").exists()


def test_an_unusable_default_folder_means_no_cache_with_a_warning_not_a_failure(monkeypatch, tmp_path, no_jax_cache):
    (tmp_path / "file").write_text("")
    monkeypatch.delenv("JAXLIDAR_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file"))  # the default folder would be under a file
    with pytest.warns(UserWarning, match="no persistent compilation cache"):
        assert compile_cache.enable() is None
    assert jax.config.jax_compilation_cache_dir is None
    monkeypatch.setenv("JAXLIDAR_CACHE", " rel ")
    monkeypatch.chdir(tmp_path)
    assert compile_cache.cache_dir() == tmp_path / "rel"  # stripped, and made absolute


def test_a_folder_that_cannot_be_is_one_line_and_exit_2_before_the_script_runs(
    monkeypatch, tmp_path, capsys, no_jax_cache
):
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("JAXLIDAR_CACHE", str(tmp_path / "file" / "xla"))
    ran = []
    with pytest.raises(SystemExit) as exit_:
        cli.run(lambda: ran.append(1), "prog")
    assert exit_.value.code == 2 and not ran
    err = capsys.readouterr().err
    assert err.startswith("prog: error: JAXLIDAR_CACHE ") and "is a file" in err and err.count("\n") == 1
    assert jax.config.jax_compilation_cache_dir is None


def test_compile_seconds_counts_a_new_program():
    before = compile_cache.compile_seconds()
    jax.jit(lambda x: x * 3 + 1)(jax.numpy.arange(7.0)).block_until_ready()  # a shape no other test compiles
    assert compile_cache.compile_seconds() > before


def test_records_are_the_same_with_the_cache_cold_and_warm(tmp_path):
    """Two sweeps with their own, empty cache folder: the first stores its programs there, the
    second loads them and writes the same records."""
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    env.update(JAXLIDAR_CACHE=str(tmp_path / "xla"), PYTHONPATH=str(ROOT))
    records = []
    for run in ("cold", "warm"):
        out = subprocess.run(
            [
                sys.executable,
                "-m",
                "experiments.sweep",
                "--method",
                "iql",
                "--maps",
                "paper:1",
                "--ks",
                "2",
                "--seeds",
                "2",
                "--episodes",
                "2",
                "--episode-len",
                "20",
                "--out",
                str(tmp_path / f"{run}.jsonl"),
            ],
            env=env,
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert out.returncode == 0, out.stderr
        if run == "cold":
            stored = {p.name.split("-")[0] for p in (tmp_path / "xla").iterdir()}
            assert "jit_batch" in stored  # the learner's program
        records.append(
            [
                {k: v for k, v in json.loads(line).items() if k != "wall_s"}
                for line in (tmp_path / f"{run}.jsonl").read_text().splitlines()
            ]
        )
    assert records[0] == records[1] and len(records[0]) == 2
