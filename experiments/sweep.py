"""Seed sweeps: any method on any maps, K values and number of seeds, resumable.

    python -m experiments.sweep --method iql --maps paper:1 paper:4 file:my_map.txt \\
        --ks 1 2 3 --seeds 100 --out sweeps/iql.jsonl

Maps: ``paper:N`` (N in 1, 2, 4), ``random-train:N_OBS:I`` / ``random-test:N_OBS:I`` (map I of the
paper's zero-shot distributions, the same map the protocol trains or tests on:
``jaxlidar.maps.zero_shot_map``), ``file:PATH`` (.txt or .npy). Runs are batched under vmap in
chunks of at most ``--chunk`` seeds, sharded over every JAX device (``jaxlidar.sharding``; several
hosts after ``jax.distributed.initialize()``, see README "Scaling out"), and halved until XLA's
compiled memory fits ``--memory-budget-mb`` per device. Every finished chunk is appended to the
JSONL file (by process 0), one line per run, and fsynced; a rerun (after an interruption, even ``kill -9``) skips the runs already there, drops a
torn last line, and ends with the same records as an uninterrupted run. Run (map, K, seed) always
uses the same key, so the same seed gives the same numbers whatever the chunking and the device
count (bit for bit for greedy and IQL, tested; DQN's matmuls may round differently per batch shape).
"""

from __future__ import annotations

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)

import argparse
import json
import os
import time
import zlib
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

from jaxlidar import sharding
from jaxlidar.learners import dqn, greedy, iql
from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.maps import load_map, paper_map, zero_shot_map
from jaxlidar.validation import check_int

METHODS = ("greedy", "iql", "dqn_map")


def resolve_map(spec: str) -> np.ndarray:
    kind, _, rest = spec.partition(":")
    if kind == "paper":
        return paper_map(int(rest))
    if kind in ("random-train", "random-test"):
        n_obs, _, index = rest.partition(":")
        return zero_shot_map(kind.removeprefix("random-"), int(n_obs), int(index))  # the protocol's map I
    if kind == "file":
        return load_map(rest)
    raise ValueError(f"map spec must be paper:N, random-train:N_OBS:I, random-test:N_OBS:I or file:PATH, got {spec!r}")


def run_key(base_seed: int, map_spec: str, k: int, seed: int) -> jax.Array:
    key = jax.random.fold_in(jax.random.key(base_seed), zlib.crc32(map_spec.encode()) & 0x7FFFFFFF)
    return jax.random.fold_in(jax.random.fold_in(key, k), seed)


def read_done(path: Path) -> dict:
    """{(map, K, seed): record} of complete lines; a torn last line is cut off the file."""
    if not path.exists():
        return {}
    data = path.read_bytes()
    keep = data[: data.rfind(b"\n") + 1]  # everything up to the last complete line
    if len(keep) != len(data):
        with open(path, "r+b") as f:
            f.truncate(len(keep))
    done = {}
    for line in keep.decode().splitlines():
        if line.strip():
            rec = json.loads(line)
            done[(rec["map"], rec["K"], rec["seed"])] = rec
    return done


def append(path: Path, records) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "ab") as f:
        f.write("".join(json.dumps(r, sort_keys=True) + "\n" for r in records).encode())
        f.flush()
        os.fsync(f.fileno())


def make_runner(method: str, k: int, shape, args):
    """(env, run(one_key, params) -> result, metric fields) for one (map size, K)."""
    if method == "dqn_map":
        env = LidarEnv(EnvConfig(height=shape[0], width=shape[1], n_agents=k, episode_len=args.episode_len, obs_kind="rich", obs_pool=args.obs_pool))
        train = dqn.make_train(env, dqn.DQNConfig(total_steps=args.steps))
        return env, lambda key, params: train(key, stack_maps([params])[0]).replace(net_params=None), (
            "train_best_coverage", "final_coverage", "best_coverage", "final_overlap")
    env = LidarEnv(EnvConfig(height=shape[0], width=shape[1], n_agents=k, episode_len=args.episode_len))
    if method == "iql":
        return env, iql.make_train(env, iql.IQLConfig(n_episodes=args.episodes)), ("train_best_coverage", "final_coverage", "best_coverage", "final_overlap")
    return env, greedy.make_solve(env, greedy.LocalSearchConfig(max_sweeps=args.episode_len)), ("coverage", "overlap", "tau")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--method", required=True, choices=METHODS)
    ap.add_argument("--maps", nargs="+", default=["paper:1", "paper:2", "paper:4"])
    ap.add_argument("--ks", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 0 .. N-1 per (map, K)")
    ap.add_argument("--chunk", type=int, default=25, help="at most this many seeds per sharded, vmapped batch")
    ap.add_argument("--memory-budget-mb", type=int, default=4096, help="XLA memory per device for one batch (chunks shrink to fit)")
    ap.add_argument("--base-seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=50, help="IQL episodes")
    ap.add_argument("--episode-len", type=int, default=800)
    ap.add_argument("--steps", type=int, default=40_000, help="DQN env steps per run")
    ap.add_argument("--obs-pool", type=int, default=6, help="DQN observation pooling")
    ap.add_argument("--out", required=True, help="JSONL file (appended; rerun to resume)")
    args = ap.parse_args(argv)
    check_int(args.seeds, "seeds", 1)
    check_int(args.chunk, "chunk", 1)
    check_int(args.memory_budget_mb, "memory_budget_mb", 1)
    for k in args.ks:
        check_int(k, "ks", 1, 5)
    out = Path(args.out)
    grids = {spec: resolve_map(spec) for spec in args.maps}
    done = read_done(out)
    mesh = sharding.runs_mesh()
    writer = jax.process_index() == 0
    total = len(grids) * len(args.ks) * args.seeds
    print(f"{len(done)} runs already in {out}; {mesh.size} device(s) over {jax.process_count()} process(es)")
    bar = tqdm(total=total, initial=sum(1 for key in done if key[0] in grids and key[1] in args.ks and key[2] < args.seeds),
               desc=args.method, unit="run", disable=not writer)
    for spec, grid in grids.items():
        for k in args.ks:
            todo = [s for s in range(args.seeds) if (spec, k, s) not in done]
            if not todo:
                continue
            env, run, fields = make_runner(args.method, k, grid.shape, args)
            fn, plan = sharding.make_sharded(run, env.make_params(grid), mesh, len(todo), args.chunk, args.memory_budget_mb * 2**20)
            tqdm.write(f"{spec} K={k}: {plan.chunk} runs per batch over {plan.n_devices} device(s), "
                       f"{plan.bytes_per_device / 2**20:.1f} MiB per device (budget {plan.budget_bytes / 2**20:.0f} MiB)")
            for i in range(0, len(todo), plan.chunk):
                seeds = todo[i : i + plan.chunk]
                raw = np.stack([np.asarray(jax.random.key_data(run_key(args.base_seed, spec, k, s))) for s in seeds])
                raw = np.concatenate([raw, np.repeat(raw[-1:], plan.chunk - len(seeds), axis=0)])  # pad: copies, dropped
                t0 = time.perf_counter()
                res = sharding.gather(jax.block_until_ready(fn(raw)))
                wall = time.perf_counter() - t0
                rows = [
                    dict(method=args.method, map=spec, K=k, seed=s, wall_s=wall / len(seeds),
                         **{f: float(np.asarray(getattr(res, f))[j]) for f in fields})
                    for j, s in enumerate(seeds)
                ]
                if writer:
                    append(out, rows)
                bar.update(len(seeds))
    bar.close()
    if writer:
        summary(read_done(out), args)


def summary(done: dict, args) -> None:
    field = {"greedy": "coverage"}.get(args.method, "train_best_coverage")
    print(f"\n{field} (%), mean +- std over seeds")
    for spec in args.maps:
        for k in args.ks:
            vals = [100 * r[field] for (m, kk, s), r in done.items() if m == spec and kk == k and s < args.seeds]
            if vals:
                print(f"{spec:>20} K={k}: {np.mean(vals):5.1f} +- {np.std(vals):4.1f}  ({len(vals)} seeds)")


if __name__ == "__main__":
    main()
