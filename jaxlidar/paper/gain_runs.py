"""The gain network (beyond the paper, :mod:`jaxlidar.gain`) in the protocol: networks trained on
random maps by seed (:func:`train_gain_nets`), and their placements on the protocol's maps as
flat records (:func:`run_gain_net`, :func:`gain_net_record`)."""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar import gain
from jaxlidar.paper.protocol import PAPER_KS, notify
from jaxlidar.validation import check_int, check_type
from jaxlidar.visibility import SensorConfig

MAX_SEED = 2**20  # a gain network's largest seed index (its key is split(key, index + 1)[index])


def train_gain_nets(seeds, config=None, n_train_maps: int = 300, data_seed: int = 0, base_seed: int = 0, on_map=None):
    """The gain network's training (beyond the paper, :mod:`jaxlidar.gain.network`): states of
    greedy placements on ``n_train_maps`` random training maps (:mod:`jaxlidar.gain.data`,
    drawn from ``data_seed``), then the networks of ``seeds`` (a count n: seeds 0..n-1; or a list
    of seed indices) in one ``jax.jit(jax.vmap(train))``. Network s trains from
    ``split(key(base_seed), n)[s]`` for any n > s (``jax.random.split`` is prefix-stable), so a
    network's draws do not depend on which others are trained with it; its weights may differ in
    the last bits with how many train at once (batched convolutions and Adam round differently
    per batch shape, as DQN's matmuls do; tested to rtol 1e-4). Returns (net_params with a leading
    seed axis in the order of ``seeds``, loss float32[seeds, points], info dict with n_states,
    data_s, train_s: seconds of the data and of the training, compile included)."""
    config = gain.GainNetConfig() if config is None else config
    check_type(config, gain.GainNetConfig, "config")
    seeds = (
        list(range(check_int(seeds, "seeds", 1, MAX_SEED + 1)))
        if np.ndim(seeds) == 0
        else [check_int(s, "seeds", 0, MAX_SEED) for s in seeds]
    )
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be a count >= 1 or distinct seed indices, got {seeds}")
    check_int(n_train_maps, "n_train_maps", 1)
    check_int(base_seed, "base_seed", 0, 2**31 - 1)
    t0 = time.perf_counter()
    data = gain.build(gain.training_maps(n_train_maps), seed=check_int(data_seed, "data_seed", 0), on_map=on_map)
    data_s = time.perf_counter() - t0
    train = jax.jit(jax.vmap(gain.make_train(config), in_axes=(0, None)))
    t0 = time.perf_counter()
    keys = jax.random.split(jax.random.key(base_seed), max(seeds) + 1)[np.asarray(seeds)]
    result = jax.block_until_ready(train(keys, jax.tree.map(jnp.asarray, data)))
    return (
        result.net_params,
        np.asarray(result.loss),
        dict(n_states=len(data), data_s=data_s, train_s=time.perf_counter() - t0),
    )


def gain_net_record(net_params, config, grid, k: int, verify: int) -> dict:
    """One gain network's placement of K sensors on ``grid``, alone and with its ``verify`` best
    positions a step checked: the record fields :func:`run_gain_net` and the sweep share."""
    alone = gain.place(net_params, config, grid, k, verify=0)
    checked = gain.place(net_params, config, grid, k, verify=verify)
    n_free = int((~np.asarray(grid)).sum())
    return dict(
        coverage=alone.covered / n_free,
        checked_coverage=checked.covered / n_free,
        place_s=alone.seconds,
        checked_place_s=checked.seconds,
        pose=alone.poses.tolist(),
        checked_pose=checked.poses.tolist(),
    )


def run_gain_net(
    tables,
    ks=PAPER_KS,
    n_seeds=5,
    base_seed=0,
    config=None,
    n_train_maps=300,
    data_seed=0,
    verify=32,
    nets=None,
    on_k=None,
):
    """The gain network (beyond the paper) on the fixed maps: ``n_seeds`` networks trained on random
    maps only (:func:`train_gain_nets`; or ``nets``, already trained with ``config``, a leading
    seed axis, and then the training arguments are unused), frozen, each placing K sensors on every
    map (:func:`gain_net_record`: alone, ``coverage``, and checked, ``checked_coverage``, over the
    map's free cells; the first call on a map shape compiles the network for it). One record per
    (map, K, seed), network s serving every map and K; ``network`` is its
    :func:`~jaxlidar.gain.construct.digest`. K and ``verify`` are checked against every map
    before any training."""
    config = gain.GainNetConfig() if config is None else config
    check_type(config, gain.GainNetConfig, "config")
    check_int(n_seeds, "n_seeds", 1)
    for grid, _ in tables.values():
        n_free = int((~np.asarray(grid, bool)).sum())
        for k in ks:
            check_int(k, "ks", 1, n_free * config.n_dirs)
        check_int(verify, "verify", 1, n_free)
    if nets is None:
        nets, _, info = train_gain_nets(n_seeds, config, n_train_maps, data_seed, base_seed)
    else:
        info = {}
        if jax.tree.leaves(nets)[0].shape[0] != n_seeds:
            raise ValueError(
                f"nets must hold n_seeds = {n_seeds} networks (a leading seed axis), got "
                f"{jax.tree.leaves(nets)[0].shape[0]}"
            )
    seed_nets = [jax.tree.map(lambda x, s=s: x[s], nets) for s in range(n_seeds)]
    ids = [gain.digest(gain.TrainedNetwork(net, config, SensorConfig(), {})) for net in seed_nets]
    records = []
    for k in ks:
        for n in sorted(tables):
            for seed, net in enumerate(seed_nets):
                records.append(
                    dict(
                        method="gain_net",
                        n_obstacles=int(n),
                        K=k,
                        seed=seed,
                        network=ids[seed],
                        **gain_net_record(net, config, np.asarray(tables[n][0]), k, verify),
                        **info,
                    )
                )
        notify(on_k, k)
    return records
