"""Seed sweeps: any method on any maps, K values and number of seeds, resumable.

    python -m experiments.sweep --method iql --maps paper:1 paper:4 file:my_map.txt \\
        --ks 1 2 3 --seeds 100 --out sweeps/iql.jsonl

``--method gain_net`` sweeps the gain network (beyond the paper, trained on random maps only):
run (map, K, seed) is network ``seed`` placing K sensors on the map (``experiments/sweep_gain_net.py``;
the networks are kept beside the records and reused; ``--train-maps``, ``--train-steps``, ``--verify``).

Maps: ``paper:N`` (N in 1, 2, 4), ``random-train:N_OBS:I`` / ``random-test:N_OBS:I`` (map I of the
paper's zero-shot distributions, the same map the protocol trains or tests on:
``jaxlidar.maps.zero_shot_map``), ``file:PATH`` (.txt, .map or .npy). Runs are batched under vmap in
chunks of at most ``--chunk`` seeds, sharded over every JAX device (``jaxlidar.paper.sharding``; several
processes or hosts through ``experiments.launch``, see README "Scaling out"), and halved until XLA's
compiled memory fits ``--memory-budget-mb`` per device. Every finished chunk is appended to the
JSONL file (by process 0), one line per run, and fsynced; a rerun (after an interruption, even
``kill -9``) skips the runs already there, drops a torn last line, and ends with the same records
as an uninterrupted run.

What identifies a run (the resume contract): its (map, K, seed) and its ``settings``, stored in
every record: the method, every hyperparameter, the base seed, the env and sensor, the reward
weights, and a digest of the map's content. A rerun whose settings differ from the records in
the file (another ``--base-seed``, ``--episodes``, method, an edited map file...) refuses, naming
what differs; ``--beside`` writes such a run to ``<out stem>.<settings id><suffix>`` instead. A
sweep holds a lock (``fcntl.flock`` on ``<out>.lock``) while it reads, truncates, repairs or
appends, so two sweeps cannot interleave on one file. A corrupt line in the middle (a torn one can only be the last)
stops the
rerun with its line number; ``--repair`` moves bad lines to ``<out>.bad`` and keeps the good ones.

Bad arguments are refused before any compute: one line on stderr, exit status 2
(:mod:`jaxlidar.cli`). Run (map, K, seed) always
uses the same key, so the same seed gives the same numbers whatever the chunking and the device
count (bit for bit for greedy and IQL, tested; DQN's matmuls may round differently per batch shape).
"""

from __future__ import annotations

import argparse
import dataclasses
import fcntl
import hashlib
import json
import os
import time
import zlib
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)
from experiments import sweep_gain_net
from jaxlidar import cli
from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.env.reward import RewardParams
from jaxlidar.learners import dqn, greedy, iql, vdn
from jaxlidar.maps import PAPER_OBSTACLE_COUNTS, load_map, paper_map, zero_shot_map
from jaxlidar.optimum.table import digest
from jaxlidar.paper import sharding
from jaxlidar.validation import check_int
from jaxlidar.visibility import SensorConfig, table_bytes

METHODS = ("greedy", "iql", "dqn_map", "vdn", "gain_net")
Q_NETWORKS = {"dqn_map": dqn, "vdn": vdn}  # the learners on DQN's loop and env
MAX_MAP_INDEX = 2**31 - 1  # random-*:N:I — keys are folded from int32


def _spec_int(spec: str, text: str, what: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"map spec {spec!r}: {what} must be an integer, got {text!r}") from None
    if not low <= value <= high:
        raise ValueError(f"map spec {spec!r}: {what} must be in [{low}, {high}], got {value}")
    return value


def resolve_map(spec: str) -> np.ndarray:
    """The grid of one ``--maps`` entry; ValueError naming the spec if it does not parse or load."""
    kind, _, rest = spec.partition(":")
    if kind == "paper":
        n = _spec_int(spec, rest, "N", min(PAPER_OBSTACLE_COUNTS), max(PAPER_OBSTACLE_COUNTS))
        if n not in PAPER_OBSTACLE_COUNTS:
            raise ValueError(f"map spec {spec!r}: N must be one of {list(PAPER_OBSTACLE_COUNTS)}, got {n}")
        return paper_map(n)
    if kind in ("random-train", "random-test"):
        parts = rest.split(":")
        if len(parts) != 2:
            raise ValueError(f"map spec {spec!r} must be {kind}:N_OBS:I (two integers), got {rest!r}")
        n_obs = _spec_int(spec, parts[0], "N_OBS", 0, 64)
        index = _spec_int(spec, parts[1], "I", 0, MAX_MAP_INDEX)
        return zero_shot_map(kind.removeprefix("random-"), n_obs, index)  # the protocol's map I
    if kind == "file":
        if not rest:
            raise ValueError(f"map spec {spec!r}: give a path, file:PATH")
        return load_map(rest)
    raise ValueError(f"map spec must be paper:N, random-train:N_OBS:I, random-test:N_OBS:I or file:PATH, got {spec!r}")


def run_key(base_seed: int, map_spec: str, k: int, seed: int) -> jax.Array:
    key = jax.random.fold_in(jax.random.key(base_seed), zlib.crc32(map_spec.encode()) & 0x7FFFFFFF)
    return jax.random.fold_in(jax.random.fold_in(key, k), seed)


# ---------------------------------------------------------------- what a run is


def learner_config(args):
    """The method's config, built (and so validated) from the arguments."""
    if args.method == "gain_net":
        return sweep_gain_net.net_config(args)
    if args.method in Q_NETWORKS:
        return dqn.DQNConfig(total_steps=args.steps)
    if args.method == "iql":
        return iql.IQLConfig(n_episodes=args.episodes)
    return greedy.LocalSearchConfig(max_sweeps=args.episode_len)


def env_config(args, shape, k: int) -> EnvConfig:
    if args.method in Q_NETWORKS:
        return EnvConfig(
            height=shape[0],
            width=shape[1],
            n_agents=k,
            episode_len=args.episode_len,
            obs_kind="rich",
            obs_pool=args.obs_pool,
        )
    return EnvConfig(height=shape[0], width=shape[1], n_agents=k, episode_len=args.episode_len)


def recorded_sensor(sensor: dict) -> dict:
    """A sensor as sweep records store it: fields added later (min_range, beam_step_deg) only
    when set, so older sweeps resume."""
    return {k: v for k, v in sensor.items() if (k, v) not in (("min_range", 0.0), ("beam_step_deg", None))}


def recorded_env(env: dict) -> dict:
    """An env config as sweep records store it: its visibility as the two flags the records held
    before it was one field (use_table, los_runs), so older sweeps resume."""
    env = dict(env)
    visibility = env.pop("visibility")
    return env | {"use_table": visibility == "table", "los_runs": visibility == "runs"}


def run_settings(args, grid: np.ndarray) -> dict:
    """Everything that determines a run's numbers besides (map spec, K, seed), as JSON values.
    (The chunk size and device count do not: tested bit for bit for greedy and IQL.)"""
    if args.method == "gain_net":  # no env: the network places on the map itself
        return json.loads(
            json.dumps(
                dict(
                    method=args.method,
                    base_seed=args.base_seed,
                    learner=sweep_gain_net.learner_settings(args),
                    sensor=recorded_sensor(dataclasses.asdict(SensorConfig())),
                    map_shape=list(grid.shape),
                    map_digest=digest(grid),
                )
            )
        )
    env = dataclasses.asdict(env_config(args, grid.shape, 1))
    for field in ("n_agents", "height", "width"):  # K is part of the record's key; the size is map_shape
        env.pop(field)
    env["sensor"] = recorded_sensor(env["sensor"])
    env = recorded_env(env)
    return json.loads(
        json.dumps(
            dict(
                method=args.method,
                base_seed=args.base_seed,
                learner=dataclasses.asdict(learner_config(args)),
                env=env,
                reward=dataclasses.asdict(RewardParams()),
                map_shape=list(grid.shape),
                map_digest=digest(grid),
            )
        )
    )


def settings_id(settings) -> str:
    return hashlib.sha1(json.dumps(settings, sort_keys=True).encode(), usedforsecurity=False).hexdigest()[:12]


def _flat(d, prefix=""):
    out = {}
    for key, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = v
    return out


def differences(old: dict, new: dict) -> list[str]:
    """``field: old -> new`` for every field where two settings differ."""
    a, b = _flat(old), _flat(new)
    return [
        f"{k}: {a.get(k, '(absent)')} -> {b.get(k, '(absent)')}"
        for k in sorted(set(a) | set(b))
        if a.get(k) != b.get(k)
    ]


def check_resume(done: dict, settings: dict, path: Path) -> list[str]:
    """The differences between this run's settings ({map spec: settings}) and the records already
    in the file for those maps, plus any record of another method or base seed (one file holds
    one kind of run); [] when the rerun may resume."""
    for (spec, k, seed), rec in sorted(done.items()):
        if "settings" not in rec:
            return [
                f"{path} line for ({spec}, K={k}, seed {seed}) has no settings (written before runs were identified)"
            ]
        want = settings.get(spec)
        if want is None:
            any_spec = next(iter(settings.values()))
            shared = {f: rec["settings"].get(f) for f in ("method", "base_seed", "learner", "env", "reward")}
            diff = differences(shared, {f: any_spec[f] for f in shared})
        else:
            diff = differences(rec["settings"], want)
        if diff:
            return [f"{spec} K={k} seed {seed}: " + "; ".join(diff)]
    return []


# ---------------------------------------------------------------- the file


def lock_path(path: Path) -> Path:
    return path.with_name(path.name + ".lock")


def lock(path: Path):
    """An exclusive lock for writing ``path``, held for the life of the returned file; a
    ValueError at once if another sweep holds it. The lock is on a sidecar ``<path>.lock`` that
    is never replaced (a lock on ``path`` itself would not survive an atomic rewrite)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    f = open(lock_path(path), "ab")
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        raise ValueError(
            f"another sweep is writing {path} (it holds the file's lock); wait for it or use another --out"
        ) from None
    return f


def _parse(line: bytes, number: int, path: Path) -> dict:
    try:
        rec = json.loads(line)
        if not isinstance(rec, dict):
            raise ValueError("not a JSON object")
        check = (rec["map"], int(rec["K"]), int(rec["seed"]))
        if not isinstance(check[0], str):
            raise ValueError("map is not a string")
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
        raise ValueError(
            f"{path} line {number} is not a sweep record ({type(exc).__name__}: {exc}); "
            f"rerun with --repair to move bad lines to {bad_path(path)}"
        ) from None
    return rec


def bad_path(path: Path) -> Path:
    return path.with_name(path.name + ".bad")


def read_done(path: Path, repair: bool = False, write: bool = True) -> dict:
    """{(map, K, seed): record} of the file's complete lines; call it holding :func:`lock`. A torn
    last line (no newline: a write cut off) is cut off the file; a bad complete line raises with
    its line number, or with ``repair`` is appended to ``<path>.bad`` and the good lines are
    written back in place (the file is not replaced). ``write=False`` only reads (the processes
    other than 0 of a multi-host sweep, after process 0 has read and repaired)."""
    if not path.exists():
        return {}
    data = path.read_bytes()
    keep = data[: data.rfind(b"\n") + 1]  # everything up to the last complete line
    if len(keep) != len(data) and write:
        with open(path, "r+b") as f:
            f.truncate(len(keep))
    done, good, bad = {}, [], []
    for number, line in enumerate(keep.split(b"\n")[:-1], start=1):
        if not line.strip():
            continue
        try:
            rec = _parse(line, number, path)
        except ValueError:
            if not (repair and write):
                raise
            bad.append(line)
            continue
        good.append(line)
        done[(rec["map"], int(rec["K"]), int(rec["seed"]))] = rec
    if bad:
        with open(bad_path(path), "ab") as f:
            f.write(b"".join(b + b"\n" for b in bad))
            f.flush()
            os.fsync(f.fileno())
        with open(path, "r+b") as f:  # in place: the file (and what a reader holds open) stays the same inode
            f.write(b"".join(g + b"\n" for g in good))
            f.truncate()
            f.flush()
            os.fsync(f.fileno())
        print(f"moved {len(bad)} bad line(s) of {path} to {bad_path(path)}")
    return done


def append(path: Path, records) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "ab") as f:
        f.write("".join(json.dumps(r, sort_keys=True) + "\n" for r in records).encode())
        f.flush()
        os.fsync(f.fileno())


# ---------------------------------------------------------------- running


def make_runner(method: str, k: int, shape, args):
    """(env, run(one_key, params) -> result, metric fields) for one (map size, K)."""
    env = LidarEnv(env_config(args, shape, k))
    config = learner_config(args)
    if method in Q_NETWORKS:
        train = Q_NETWORKS[method].make_train(env, config)
        return (
            env,
            lambda key, params: train(key, stack_maps([params])[0]).replace(net_params=None),
            ("train_best_coverage", "final_coverage", "best_coverage", "final_overlap"),
        )
    if method == "iql":
        return (
            env,
            iql.make_train(env, config),
            ("train_best_coverage", "final_coverage", "best_coverage", "final_overlap"),
        )
    return env, greedy.make_solve(env, config), ("coverage", "overlap", "tau")


def parse_args(argv):
    ap = cli.Parser(prog="experiments.sweep", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--method", required=True, choices=METHODS)
    ap.add_argument("--maps", nargs="+", default=["paper:1", "paper:2", "paper:4"])
    ap.add_argument("--ks", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 0 .. N-1 per (map, K)")
    ap.add_argument("--chunk", type=int, default=25, help="at most this many seeds per sharded, vmapped batch")
    ap.add_argument(
        "--memory-budget-mb",
        type=int,
        default=4096,
        help="memory per device for one batch (chunks shrink to fit); a map's table must fit it too",
    )
    ap.add_argument("--base-seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=50, help="IQL episodes")
    ap.add_argument("--episode-len", type=int, default=800)
    ap.add_argument("--steps", type=int, default=40_000, help="DQN / VDN env steps per run")
    ap.add_argument("--obs-pool", type=int, default=6, help="DQN observation pooling")
    ap.add_argument("--train-maps", type=int, default=300, help="gain_net: random maps its training states come from")
    ap.add_argument("--train-steps", type=int, default=4000, help="gain_net: Adam steps per network")
    ap.add_argument(
        "--verify", type=int, default=32, help="gain_net: positions a step checked exactly (checked_coverage)"
    )
    ap.add_argument("--out", required=True, help="JSONL file (appended; rerun to resume)")
    ap.add_argument(
        "--beside",
        action="store_true",
        help="if the file holds runs with other settings, write this run to <out>.<settings id>.jsonl "
        "instead of refusing",
    )
    ap.add_argument(
        "--repair", action="store_true", help="move corrupt lines of --out to <out>.bad, keep the good ones"
    )
    args = ap.parse_args(argv)
    check_int(args.seeds, "--seeds", 1)
    check_int(args.chunk, "--chunk", 1)
    check_int(args.memory_budget_mb, "--memory-budget-mb", 1)
    check_int(args.base_seed, "--base-seed", 0, 2**31 - 1)
    check_int(args.episode_len, "--episode-len", 1)
    for k in args.ks:
        check_int(k, "--ks", 1, 8 if args.method == "gain_net" else 5)
    cli.check_unique(args.ks, "--ks")
    cli.check_unique(args.maps, "--maps")
    learner_config(args)  # every hyperparameter checked before any compute
    if args.method == "gain_net":
        sweep_gain_net.learner_settings(args)
    args.out = Path(args.out)
    cli.check_output_file(args.out)
    if (
        args.method == "gain_net"
        and sweep_gain_net.nets_folder(args.out).exists()
        and not sweep_gain_net.nets_folder(args.out).is_dir()
    ):
        raise ValueError(
            f"{sweep_gain_net.nets_folder(args.out)} (where this sweep keeps its networks) is a file; move it or use "
            "another --out"
        )
    return args


def main(argv=None) -> None:
    args = parse_args(argv)
    grids = {spec: resolve_map(spec) for spec in args.maps}
    budget = args.memory_budget_mb * 2**20
    for spec, grid in grids.items():
        if max(args.ks) > int((~grid).sum()):
            raise ValueError(f"{spec} has {int((~grid).sum())} free cells, fewer than K = {max(args.ks)}")
        if args.method == "gain_net":  # no env and no table: the network scores the map itself
            if args.verify > int((~grid).sum()):
                raise ValueError(
                    f"--verify {args.verify} is more positions than {spec}'s {int((~grid).sum())} free cells"
                )
            continue
        env_config(args, grid.shape, max(args.ks))  # map size against the env's rules (obs_pool, K)
        n_dirs = env_config(args, grid.shape, 1).sensor.n_dirs
        need = table_bytes(grid.shape, n_dirs)
        if need > budget:
            side = int((8 * budget / n_dirs) ** 0.25)  # (H W)^2 n_dirs / 8 bytes
            raise ValueError(
                f"{spec}: its visibility table would take {need / 2**20:,.0f} MiB, over --memory-budget-mb "
                f"{args.memory_budget_mb}; maps up to about {side} x {side} cells fit"
            )
    settings = {spec: run_settings(args, grid) for spec, grid in grids.items()}
    writer = jax.process_index() == 0
    held = []
    try:
        # process 0 locks, reads (and repairs) and decides; the others then read the same file
        refusal = None
        if writer:
            try:
                out, done = open_run(args, settings, held, write=True)
            except ValueError as exc:
                refusal = exc
        if jax.process_count() > 1:
            from jax.experimental import multihost_utils

            if not bool(multihost_utils.broadcast_one_to_all(np.int32(refusal is None))):
                raise refusal or ValueError("process 0 refused this sweep (see its message)")
            if not writer:
                out, done = open_run(args, settings, held, write=False)
        if refusal is not None:
            raise refusal
        sweep(args, grids, settings, done, out, writer)
    finally:
        for f in held:
            f.close()


def open_run(args, settings, held: list, write: bool):
    """(the file this run writes, its finished records): ``--out``, or with ``--beside`` and other
    settings there, ``<out stem>.<settings id><suffix>``. ``write``: lock it (kept in ``held``),
    cut a torn last line, repair if asked; else only read."""
    out = args.out
    candidates = [out, out.with_name(f"{out.stem}.{settings_id(settings)}{out.suffix or '.jsonl'}")]
    diffs = []
    for path in candidates[: 2 if args.beside else 1]:
        if write:
            held.append(lock(path))
        done = read_done(path, repair=args.repair, write=write)
        diffs.append(check_resume(done, settings, path))
        if not diffs[-1]:
            if len(diffs) > 1 and write:
                print(f"{out} holds runs with other settings ({diffs[0][0]}); writing this run to {path}")
            return path, done
    hint = "" if args.beside else ", or --beside to write this run next to it"
    raise ValueError(f"{path} holds runs with other settings than this one ({diffs[-1][0]}); use another --out{hint}")


def sweep(args, grids, settings, done, out, writer) -> None:
    if args.method == "gain_net":
        return sweep_gain_net.sweep(
            args, grids, settings, done, out, writer, append, lambda: summary(read_done(out), args)
        )
    mesh = sharding.runs_mesh()
    total = len(grids) * len(args.ks) * args.seeds
    print(f"{len(done)} runs already in {out}; {mesh.size} device(s) over {jax.process_count()} process(es)")
    bar = tqdm(
        total=total,
        initial=sum(1 for key in done if key[0] in grids and key[1] in args.ks and key[2] < args.seeds),
        desc=args.method,
        unit="run",
        disable=not writer,
    )
    for spec, grid in grids.items():
        for k in args.ks:
            todo = [s for s in range(args.seeds) if (spec, k, s) not in done]
            if not todo:
                continue
            env, run, fields = make_runner(args.method, k, grid.shape, args)
            fn, plan = sharding.make_sharded(
                run, env.make_params(grid), mesh, len(todo), args.chunk, args.memory_budget_mb * 2**20
            )
            tqdm.write(
                f"{spec} K={k}: {plan.chunk} runs per batch over {plan.n_devices} device(s), "
                f"{plan.bytes_per_device / 2**20:.1f} MiB per device (budget {plan.budget_bytes / 2**20:.0f} MiB)"
            )
            for i in range(0, len(todo), plan.chunk):
                seeds = todo[i : i + plan.chunk]
                raw = np.stack([np.asarray(jax.random.key_data(run_key(args.base_seed, spec, k, s))) for s in seeds])
                raw = np.concatenate(
                    [raw, np.repeat(raw[-1:], plan.chunk - len(seeds), axis=0)]
                )  # pad: copies, dropped
                t0 = time.perf_counter()
                res = sharding.gather(jax.block_until_ready(fn(raw)))
                wall = time.perf_counter() - t0
                rows = [
                    dict(
                        method=args.method,
                        map=spec,
                        K=k,
                        seed=s,
                        wall_s=wall / len(seeds),
                        settings=settings[spec],
                        **{f: float(np.asarray(getattr(res, f))[j]) for f in fields},
                    )
                    for j, s in enumerate(seeds)
                ]
                if writer:
                    append(out, rows)
                bar.update(len(seeds))
    bar.close()
    if writer:
        summary(read_done(out), args)


def summary(done: dict, args) -> None:
    field = {"greedy": "coverage", "gain_net": "checked_coverage"}.get(args.method, "train_best_coverage")
    print(f"\n{field} (%), mean +- std over seeds")
    for spec in args.maps:
        for k in args.ks:
            vals = [100 * r[field] for (m, kk, s), r in done.items() if m == spec and kk == k and s < args.seeds]
            if vals:
                print(f"{spec:>20} K={k}: {np.mean(vals):5.1f} +- {np.std(vals):4.1f}  ({len(vals)} seeds)")


if __name__ == "__main__":
    cli.run(main, "experiments.sweep")
