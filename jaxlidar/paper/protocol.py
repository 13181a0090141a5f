"""The paper's evaluation protocol as library functions: every method over maps x K x seeds.

Each ``run_*`` returns a list of flat records (one per map, K and seed) that the experiment
scripts print, tabulate and save; ``on_k(k)``, if given, is called after each K (progress bars).
Seeds are reproducible: run s on map m uses ``fold_in(fold_in(key(base_seed), m), s)``
(:func:`run_keys`), which every method splits the same way
(:func:`jaxlidar.learners.keys.split_run_key`), so the same seed gives the same start poses to
Greedy, IQL and DQN. The certified optimum's records come from :mod:`jaxlidar.optimum.records`.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.learners import dqn, greedy, iql, vdn
from jaxlidar.learners.keys import extra_map_keys, split_run_key
from jaxlidar.maps import PAPER_OBSTACLE_COUNTS, paper_map
from jaxlidar.maps import zero_shot_maps as zero_shot_grids
from jaxlidar.paper import sharding
from jaxlidar.validation import check_int
from jaxlidar.visibility import SensorConfig, visibility_table

PAPER_KS = (1, 2, 3, 4, 5)


def run_keys(base_seed: int, n_maps: int, n_seeds: int) -> jax.Array:
    """keys[m, s] for map m and seed s."""
    base = jax.random.key(base_seed)
    return jax.vmap(
        lambda m: jax.vmap(lambda s: jax.random.fold_in(jax.random.fold_in(base, m), s))(jnp.arange(n_seeds))
    )(jnp.arange(n_maps))


def paper_tables(sensor: SensorConfig = SensorConfig()) -> dict:
    """{n_obstacles: (grid, table)} for the three fixed maps (tables do not depend on K)."""
    return {n: (paper_map(n), visibility_table(paper_map(n), sensor)) for n in PAPER_OBSTACLE_COUNTS}


def _stack(params_list):
    return jax.tree.map(lambda *x: jnp.stack(x), *params_list)


def _records(method, obstacles, k, result, fields, extra=None, lists=()):
    """One flat record per (map, seed): scalars as floats, ``lists`` fields (poses, curves) as lists."""
    out = []
    arrays = {f: np.asarray(getattr(result, f)) for f in list(fields) + list(lists)}
    n_maps, n_seeds = arrays[fields[0]].shape[:2]
    for m in range(n_maps):
        for s in range(n_seeds):
            row = dict(method=method, n_obstacles=int(obstacles[m]), K=k, seed=s)
            row.update({f: float(arrays[f][m, s]) for f in fields})
            row.update({f: arrays[f][m, s].tolist() for f in lists})
            row.update(extra or {})
            out.append(row)
    return out


def _devices(devices) -> list:
    """The devices a runner shards over: all by default, else a checked non-empty list."""
    devices = jax.devices() if devices is None else list(devices)
    if not devices or not all(isinstance(d, jax.Device) for d in devices):
        raise ValueError(f"devices must be a non-empty list of jax devices (e.g. jax.devices()[:1]), got {devices!r}")
    return devices


def _timed(fn, keys, *args, devices=None):
    """Compile and run ``fn(keys[m, s], *args)``, timed apart, on ``devices`` (default: all). With
    several devices the seed axis is sharded over them (padded with copies of the last seed, dropped
    after), the other arguments replicated: on a 2-core CPU split into 2 XLA devices this runs 2-3x
    faster than one device, whose loop bodies run on one core. A run's numbers do not depend on it
    (Greedy, IQL)."""
    devices = _devices(devices)
    n_dev, n_seeds = len(devices), keys.shape[1]
    if n_dev == 1:
        keys, args = jax.device_put((keys, args), devices[0])
    else:
        mesh = sharding.runs_mesh(devices)
        pad = sharding.padded_size(n_seeds, n_dev) - n_seeds
        keys = jnp.concatenate([keys, jnp.repeat(keys[:, -1:], pad, axis=1)], axis=1)
        keys = jax.device_put(keys, sharding.NamedSharding(mesh, sharding.PartitionSpec(None, sharding.AXIS)))
        args = jax.device_put(args, sharding.NamedSharding(mesh, sharding.PartitionSpec()))
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(keys, *args).compile()
    t1 = time.perf_counter()
    out = jax.block_until_ready(compiled(keys, *args))
    if n_dev > 1:
        out = jax.tree.map(lambda x: x[:, :n_seeds], out)
    return out, dict(compile_s=t1 - t0, run_s=time.perf_counter() - t1)


def notify(on_k, k):
    """Progress hook: ``on_k(k)`` after each K is done (e.g. a tqdm bar's update)."""
    if on_k is not None:
        on_k(k)


def paper_params(env: LidarEnv, tables, obstacles):
    """EnvParams of the fixed maps ``obstacles`` (keys of ``tables``), stacked on a leading map
    axis (each with its own table): vmap a method over them with ``in_axes=0``."""
    return _stack([env.make_params(tables[n][0], table=tables[n][1]) for n in obstacles])


def map_shape(tables) -> tuple[int, int]:
    """The one grid shape of the maps in ``tables`` ({n_obstacles: (grid, table)}); the paper's
    are 60 x 60, any other shared shape works the same."""
    shapes = {tuple(np.shape(grid)) for grid, _ in tables.values()}
    if len(shapes) != 1:
        raise ValueError(f"tables must hold maps of one shape, got {sorted(shapes)}")
    return shapes.pop()


def _run_on_fixed_maps(method, make_batched, fields, lists, tables, ks, n_seeds, base_seed, episode_len, on_k, devices):
    """Records of ``make_batched(env)(keys[m, s], params[m])`` on the fixed maps, for each K."""
    devices = _devices(devices)
    check_int(n_seeds, "n_seeds", 1)
    obstacles = sorted(tables)
    h, w = map_shape(tables)
    records = []
    for k in ks:
        env = LidarEnv(EnvConfig(height=h, width=w, n_agents=k, episode_len=episode_len))
        params, keys = paper_params(env, tables, obstacles), run_keys(base_seed, len(obstacles), n_seeds)
        res, t = _timed(make_batched(env), keys, params, devices=devices)
        records += _records(method, obstacles, k, res, fields, t, lists=lists)
        notify(on_k, k)
    return records


def run_greedy(
    tables,
    ks=PAPER_KS,
    n_seeds=5,
    base_seed=0,
    config=greedy.LocalSearchConfig(),
    episode_len=800,
    on_k=None,
    devices=None,
):
    """Local-search greedy (Eq. 5-6) from each seed's start poses; tau from static greedy (Eq. 7).
    ``devices``: the XLA devices the seeds are sharded over (default: all)."""

    def make_batched(env):
        return jax.vmap(jax.vmap(greedy.make_solve(env, config), in_axes=(0, None)), in_axes=(0, 0))

    return _run_on_fixed_maps(
        "greedy",
        make_batched,
        ["coverage", "overlap", "tau"],
        ["pose"],
        tables,
        ks,
        n_seeds,
        base_seed,
        episode_len,
        on_k,
        devices,
    )


IQL_FIELDS = ["train_best_coverage", "train_best_overlap", "final_coverage", "final_overlap", "best_coverage"]


def run_iql(
    tables, ks=PAPER_KS, n_seeds=5, base_seed=0, config=iql.IQLConfig(), episode_len=800, on_k=None, devices=None
):
    """IQL trained and evaluated per map (E x M x T = n_episodes x episode_len env steps), the seeds
    sharded over ``devices`` (default: all)."""
    return _run_on_fixed_maps(
        "iql",
        lambda env: iql.make_train_on_maps(env, config),
        IQL_FIELDS,
        ["train_best_pose", "train_curve"],
        tables,
        ks,
        n_seeds,
        base_seed,
        episode_len,
        on_k,
        devices,
    )


def run_iql_per_map(
    grids,
    ks=PAPER_KS,
    n_seeds=1,
    base_seed=0,
    config=iql.IQLConfig(),
    episode_len=800,
    chunk=8,
    sensor: SensorConfig = SensorConfig(),
    on_k=None,
    devices=None,
):
    """IQL trained and evaluated on each of many maps, as :func:`run_iql` on the fixed maps, in
    bounded memory: each map brings its own table (39 MB at 60 x 60), so only ``chunk`` maps'
    tables are held at once.

    ``grids`` is a list of bool[H, W] maps of one shape. They are taken ``chunk`` at a time (rounded
    up to a multiple of the device count; the maps are the sharded axis; the last chunk padded with
    copies of its last map, dropped after): the chunk's tables are built, then trained on for every
    K, one program compiled per K for every chunk. Run s on map m uses
    ``run_keys(base_seed, len(grids), n_seeds)[m, s]``, so a map's numbers do not depend on the
    chunk or the device count. Records (in run_iql's order: K, map, seed) carry ``map`` (the index
    in ``grids``) where run_iql's carry ``n_obstacles``, ``table_s`` the map's table build,
    ``compile_s`` the K's compile and ``run_s`` its chunk's run time over the chunk's size
    (throughput: ``chunk`` maps train together, one alone takes longer)."""
    devices = _devices(devices)
    check_int(n_seeds, "n_seeds", 1)
    check_int(chunk, "chunk", 1)
    if not len(grids):
        raise ValueError("grids must hold at least one map")
    shapes = {tuple(np.shape(g)) for g in grids}
    if len(shapes) != 1:
        raise ValueError(f"grids must be maps of one shape, got {sorted(shapes)}")
    ((h, w),) = shapes
    mesh = sharding.runs_mesh(devices)
    chunk = sharding.padded_size(min(chunk, len(grids)), len(devices))
    split = sharding.NamedSharding(mesh, sharding.PartitionSpec(sharding.AXIS))
    all_keys = run_keys(base_seed, len(grids), n_seeds)
    envs = {k: LidarEnv(EnvConfig(height=h, width=w, n_agents=k, episode_len=episode_len, sensor=sensor)) for k in ks}
    compiled, records = {}, []
    for start in range(0, len(grids), chunk):
        index = [min(i, len(grids) - 1) for i in range(start, start + chunk)]  # padded with the last map
        n_real = min(chunk, len(grids) - start)
        tables, table_s = [], []
        for i in index[:n_real]:
            t0 = time.perf_counter()
            tables.append(jax.block_until_ready(visibility_table(grids[i], sensor)))
            table_s.append(time.perf_counter() - t0)
        tables += tables[-1:] * (chunk - n_real)
        keys = jax.device_put(all_keys[np.asarray(index)], split)
        for k in ks:
            env = envs[k]
            params = jax.device_put(_stack([env.make_params(grids[i], table=t) for i, t in zip(index, tables)]), split)
            if k not in compiled:
                t0 = time.perf_counter()
                compiled[k] = (
                    jax.jit(iql.make_train_on_maps(env, config)).lower(keys, params).compile(),
                    time.perf_counter() - t0,
                )
            t0 = time.perf_counter()
            res = jax.tree.map(lambda x: x[:n_real], jax.block_until_ready(compiled[k][0](keys, params)))
            timing = dict(compile_s=compiled[k][1], run_s=(time.perf_counter() - t0) / chunk)
            for j, row in enumerate(
                _records(
                    "iql",
                    list(range(start, start + n_real)),
                    k,
                    res,
                    IQL_FIELDS,
                    timing,
                    lists=["train_best_pose", "train_curve"],
                )
            ):
                row["map"] = row.pop("n_obstacles")
                row["table_s"] = table_s[j // n_seeds]
                records.append(row)
        if start + chunk >= len(grids):
            for k in ks:
                notify(on_k, k)
    order = list(ks)
    return sorted(records, key=lambda r: (order.index(r["K"]), r["map"], r["seed"]))


def dqn_env(k: int, episode_len: int = 800, obs_pool: int = 6, shape: tuple[int, int] = (60, 60)) -> LidarEnv:
    """The env DQN trains in: rich observations pooled ``obs_pool`` x ``obs_pool``."""
    return LidarEnv(
        EnvConfig(
            height=shape[0], width=shape[1], n_agents=k, episode_len=episode_len, obs_kind="rich", obs_pool=obs_pool
        )
    )


DQN_FIELDS = ["train_best_coverage", "train_best_overlap", "final_coverage", "final_overlap", "best_coverage"]


def run_dqn_map_specific(
    tables, ks=PAPER_KS, n_seeds=5, base_seed=0, config=dqn.DQNConfig(), episode_len=800, on_k=None, devices=None
):
    """DQN trained from scratch on each fixed map and evaluated on it, the seeds sharded over
    ``devices`` (default: all)."""
    return _run_q_network("dqn_map", dqn.make_train, tables, ks, n_seeds, base_seed, config, episode_len, on_k, devices)


def run_vdn(
    tables, ks=PAPER_KS, n_seeds=5, base_seed=0, config=dqn.DQNConfig(), episode_len=800, on_k=None, devices=None
):
    """VDN (:mod:`jaxlidar.learners.vdn`, beyond the paper) on each fixed map, exactly as
    :func:`run_dqn_map_specific` runs DQN: same env, budget, seeds and start poses."""
    return _run_q_network("vdn", vdn.make_train, tables, ks, n_seeds, base_seed, config, episode_len, on_k, devices)


def _run_q_network(method, make_train, tables, ks, n_seeds, base_seed, config, episode_len, on_k, devices):
    devices = _devices(devices)
    obstacles = sorted(tables)
    records = []
    for k in ks:
        env = dqn_env(k, episode_len, shape=map_shape(tables))
        stacks = [stack_maps([env.make_params(tables[n][0], table=tables[n][1])])[0] for n in obstacles]
        train = jax.vmap(jax.vmap(make_train(env, config), in_axes=(0, None)), in_axes=(0, 0))
        res, t = _timed(
            lambda keys, maps: train(keys, maps).replace(net_params=None),
            run_keys(base_seed, len(obstacles), n_seeds),
            _stack(stacks),
            devices=devices,
        )
        records += _records(method, obstacles, k, res, DQN_FIELDS, t, lists=["train_best_pose", "train_curve"])
        notify(on_k, k)
    return records


def zero_shot_maps(split: str, n_obstacles: int, n_maps: int, sensor: SensorConfig) -> list:
    """[(grid, table)] of maps 0..n_maps-1 of the zero-shot ``split`` ("train" / "test", see
    :func:`jaxlidar.maps.zero_shot_maps`); K-independent, so built once for every K."""
    return [(g, visibility_table(g, sensor)) for g in zero_shot_grids(split, n_obstacles, n_maps)]


def run_dqn_zero_shot(
    tables,
    ks=PAPER_KS,
    n_seeds=5,
    base_seed=0,
    config=dqn.DQNConfig(),
    episode_len=800,
    n_train_maps=5,
    n_test_maps=5,
    on_k=None,
    devices=None,
):
    """DQN pre-trained on ``n_train_maps`` random maps (sides 5-12) per (#obstacles, K), frozen, and
    evaluated from each seed's start poses on the fixed map with that obstacle count and on
    ``n_test_maps`` random test maps (sides 6-18; map seeds disjoint from training). Training shards
    the seeds over ``devices`` (default: all)."""
    obstacles = sorted(tables)
    if map_shape(tables) != (60, 60):
        raise ValueError(
            f"zero-shot DQN trains on the paper's 60 x 60 random maps, so the fixed maps must be 60 x 60, "
            f"got {map_shape(tables)}"
        )
    devices = _devices(devices)
    config = dataclasses.replace(config, train_start="random")
    sensor = SensorConfig()
    train_maps = {n: zero_shot_maps("train", n, n_train_maps, sensor) for n in obstacles}
    test_maps = {n: zero_shot_maps("test", n, n_test_maps, sensor) for n in obstacles}
    records = []
    for k in ks:
        env = dqn_env(k, episode_len)

        def params_of(maps):
            return [env.make_params(g, table=t) for g, t in maps]

        train_stacks = [stack_maps(params_of(train_maps[n]))[0] for n in obstacles]
        keys = run_keys(base_seed, len(obstacles), n_seeds)
        # no evaluation inside training: the frozen networks are evaluated below, on other maps
        train = jax.vmap(jax.vmap(dqn.make_train(env, config, evaluate_after=False), in_axes=(0, None)), in_axes=(0, 0))
        res, t = _timed(train, keys, _stack(train_stacks), devices=devices)
        eval_maps = _stack(
            [_stack([env.make_params(tables[n][0], table=tables[n][1])] + params_of(test_maps[n])) for n in obstacles]
        )
        fixed_res, test_cov = _zero_shot_eval(env, config)(keys, res.net_params, eval_maps)
        for m, n in enumerate(obstacles):
            for s in range(n_seeds):
                records.append(
                    dict(
                        method="dqn_zero_shot",
                        n_obstacles=n,
                        K=k,
                        seed=s,
                        final_coverage=float(fixed_res.final_coverage[m, s]),
                        best_coverage=float(fixed_res.best_coverage[m, s]),
                        final_overlap=float(fixed_res.final_overlap[m, s]),
                        test_best_coverage_mean=float(np.mean(test_cov[m, s])),
                        test_best_coverage_std=float(np.std(test_cov[m, s])),
                        test_best_coverage=[float(c) for c in test_cov[m, s]],  # test map i's, i = 0..n_test_maps-1
                        pretrain_best_coverage=float(res.train_best_coverage[m, s]),
                        **t,
                    )
                )
        notify(on_k, k)
    return records


def _zero_shot_eval(env, config):
    """Frozen greedy rollouts, one vmap over [fixed map, test maps...]: the fixed map from the
    run's start poses and evaluation stream (as every other method), test map i from the keys of
    :func:`~jaxlidar.learners.keys.extra_map_keys` (its own start, its own rollout noise)."""

    def one(key, net_params, maps):
        keys = split_run_key(key)
        n_test = maps.n_target.shape[0] - 1
        test_start, test_rollout = jax.vmap(lambda i: extra_map_keys(keys, i))(jnp.arange(n_test))
        start_keys = jnp.concatenate([keys.start[None], test_start])
        eval_keys = jnp.concatenate([keys.eval[None], test_rollout])

        def on_map(params, k_s, k_e):
            return dqn.evaluate(env, config, net_params, params, env.sample_start(k_s, params), k_e).replace(
                net_params=None
            )

        res = jax.vmap(on_map)(maps, start_keys, eval_keys)
        return jax.tree.map(lambda x: x[0], res), res.best_coverage[1:]

    seeds = jax.vmap(one, in_axes=(0, 0, None))
    return jax.jit(jax.vmap(seeds, in_axes=(0, 0, 0)))
