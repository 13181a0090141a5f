"""DQN in Flax + optax (paper Sec. III-B2): one Q-network per sensor, shared team reward.

* One MLP per agent (K parameter sets, vmapped) over the agent's rich observation (pooled
  obstacle / team coverage / own coverage / own position image, plus its pose and C, O).
* Uniform replay of observations, the pooled image stored exactly as uint8 block counts (a
  pooled cell is a fraction of obs_pool**2 cells), a hard-updated target network, epsilon-greedy
  with a linear decay, Huber loss, Adam with gradient clipping; Double DQN on by default (``double=False`` gives the
  plain DQN target).
* ``n_envs`` env copies step in parallel and auto-reset after T steps: to the run's start poses on
  its one map (``train_start="fixed"``, map-specific), or to a random map of the training set and
  random start poses (``"random"``, zero-shot); the run's budget is ``total_steps`` env steps
  (paper: 40,000 per (map, K)).
* Map-specific: train on one map, evaluate on it. Zero-shot: train on several maps (a
  :func:`~jaxlidar.env.stack_maps` stack), then :func:`evaluate` the frozen networks elsewhere.

``make_train(env, config) -> train(key, maps) -> DQNResult`` is pure; seeds run as
``jax.vmap(train, in_axes=(0, None))``. Names: ``net_params`` are the networks' weights,
``params`` / ``maps`` the env's :class:`~jaxlidar.env.EnvParams`.
"""

from __future__ import annotations

import dataclasses

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax import struct

from jaxlidar.env import EnvParams, EnvState, LidarEnv, select_map
from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.env.observation import Observation
from jaxlidar.env.reward import nan_unless_finite
from jaxlidar.learners import replay
from jaxlidar.learners.keys import split_run_key
from jaxlidar.learners.rollout import Rollout, epsilon_greedy, greedy_rollout, keep_best
from jaxlidar.validation import check_bool, check_int, check_real, check_type


@dataclasses.dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters (the paper gives none for its MATLAB DQN; these are ours, see README)."""

    hidden: tuple[int, ...] = (64, 64)
    lr: float = 1e-3
    gamma: float = 0.95
    batch_size: int = 32
    buffer_size: int = 20_000
    n_envs: int = 32
    total_steps: int = 40_000
    learning_starts: int = 1_000
    train_every: int = 1  # iterations (of n_envs env steps) per gradient update
    target_every: int = 100  # gradient updates per hard target update
    eps_start: float = 1.0
    eps_end: float = 0.05
    eps_fraction: float = 0.5  # fraction of training over which epsilon decays linearly
    double: bool = True
    huber_delta: float = 1.0
    max_grad_norm: float = 10.0
    eval_steps: int | None = None  # default: the env's episode length
    curve_points: int = 50
    train_start: str = (
        "fixed"  # "fixed": every episode from the run's start on its one map (as IQL); "random": random map and poses
    )

    def __post_init__(self):
        if not isinstance(self.hidden, tuple):
            raise ValueError(
                f"hidden must be a tuple of layer widths (() for a linear Q-function), got {self.hidden!r}"
            )
        for h in self.hidden:
            check_int(h, "hidden", 1)
        check_real(self.lr, "lr", 0.0, 1.0, low_open=True)
        check_real(self.gamma, "gamma", 0.0, 1.0)
        check_int(self.curve_points, "curve_points", 1)  # before total_steps, whose bound it sets
        check_int(self.batch_size, "batch_size", 1)
        check_int(self.n_envs, "n_envs", 1)
        check_int(self.buffer_size, "buffer_size", self.n_envs)
        check_int(self.total_steps, "total_steps", self.n_envs * self.curve_points)
        last = (self.total_steps // self.n_envs) * self.n_envs - 1  # the last env step of the last iteration
        check_int(self.learning_starts, "learning_starts", 0, last)  # past it: never trains
        if self.batch_size > self.buffer_size:
            raise ValueError(f"batch_size must be <= buffer_size ({self.buffer_size}), got {self.batch_size}")
        check_int(self.train_every, "train_every", 1)
        check_int(self.target_every, "target_every", 1)
        check_real(self.eps_start, "eps_start", 0.0, 1.0)
        check_real(self.eps_end, "eps_end", 0.0, self.eps_start)
        check_real(self.eps_fraction, "eps_fraction", 0.0, 1.0, low_open=True)
        check_real(self.huber_delta, "huber_delta", 0.0, float("inf"), low_open=True, high_open=True)
        check_real(self.max_grad_norm, "max_grad_norm", 0.0, float("inf"), low_open=True, high_open=True)
        check_bool(self.double, "double")
        if self.train_start not in ("random", "fixed"):
            raise ValueError(f"train_start must be 'random' or 'fixed', got {self.train_start!r}")
        if self.eval_steps is not None:
            check_int(self.eval_steps, "eval_steps", 1)

    @property
    def iterations(self) -> int:
        return self.total_steps // self.n_envs


class QNetwork(nn.Module):
    """MLP: [flattened image, vector] -> Q-values float32[..., 11]."""

    hidden: tuple[int, ...]

    @nn.compact
    def __call__(self, image: jax.Array, vector: jax.Array) -> jax.Array:
        x = jnp.concatenate([image.reshape(image.shape[:-3] + (-1,)), vector], axis=-1)
        for width in self.hidden:
            x = nn.relu(nn.Dense(width)(x))
        return nn.Dense(N_ACTIONS)(x)


@struct.dataclass
class DQNResult(Rollout):
    """The greedy evaluation rollout (see :class:`Rollout`) on the training map (map-specific) or
    map 0, plus training: train_curve float32[curve_points] mean coverage of the training envs;
    loss_curve float32[curve_points]; net_params: the K networks; train_best_coverage/_overlap
    float32 and train_best_pose int32[K, 3]: the best joint pose any training copy visited, on
    map train_best_map int32 (its index in the training stack: 0 for one map)."""

    train_curve: jax.Array = None
    loss_curve: jax.Array = None
    net_params: object = None
    train_best_coverage: jax.Array | None = None
    train_best_overlap: jax.Array | None = None
    train_best_pose: jax.Array | None = None
    train_best_map: jax.Array | None = None


@struct.dataclass
class TrainCarry:
    """What one training iteration carries to the next (n_envs env copies on a leading axis).

    net_params, target_params: the K online and target networks (pytrees with a leading agent
    axis); opt_state: Adam's state; buffer: the replay buffer of packed observations; obs:
    Observation of every copy; states: EnvState of every copy; map_ids int32[n_envs]: each copy's
    map in the training stack; n_updates int32 gradient updates so far; best: the best EnvState any
    copy visited, best_map int32 its map."""

    net_params: object
    target_params: object
    opt_state: object
    buffer: replay.Buffer
    obs: Observation
    states: EnvState
    map_ids: jax.Array
    n_updates: jax.Array
    best: EnvState
    best_map: jax.Array


def _check_env(env: LidarEnv):
    if env.config.obs_kind != "rich":
        raise ValueError("DQN needs an env with EnvConfig(obs_kind='rich')")


def q_values(net: QNetwork, net_params, obs) -> jax.Array:
    """float32[K, 11]: each agent's network on its own observation (obs of one env copy)."""
    return jax.vmap(net.apply)(net_params, obs.image, obs.vector)


def init_net_params(env: LidarEnv, config: DQNConfig, key: jax.Array):
    """K independent network parameter sets (a leading agent axis on every leaf), shaped by the
    env's observation space."""
    _check_env(env)
    space = env.observation_space()
    image, vector = (jnp.zeros(space.spaces[f].shape[1:], space.spaces[f].dtype) for f in ("image", "vector"))
    net = QNetwork(config.hidden)
    return jax.vmap(lambda k: net.init(k, image, vector))(jax.random.split(key, env.config.n_agents))


def evaluate(
    env: LidarEnv, config: DQNConfig, net_params, params: EnvParams, start: jax.Array, key: jax.Array
) -> DQNResult:
    """Greedy (eps = 0, random tie-break) rollout of the frozen networks from ``start``."""
    _check_env(env)
    net = QNetwork(config.hidden)
    steps = config.eval_steps or env.config.episode_len
    rollout = greedy_rollout(env, lambda obs: q_values(net, net_params, obs), params, start, key, steps)
    return DQNResult(**rollout.fields(), net_params=net_params)


def independent_td_loss(config: DQNConfig):
    """The paper's independent learners: each agent's own TD error against the team reward,
    ``loss(q_taken, q_next, reward)`` with q_taken, q_next float32[B, K] (the taken action's
    Q-value, the bootstrap target's) and reward float32[B]; the Huber loss is averaged over the
    batch and summed over agents, so each network gets its own TD gradient."""

    def loss(q_taken, q_next, reward):
        y = jax.lax.stop_gradient(reward[:, None] + config.gamma * q_next)
        return jnp.sum(jnp.mean(optax.huber_loss(q_taken, y, delta=config.huber_delta), axis=0))

    return loss


def make_train(env: LidarEnv, config: DQNConfig = DQNConfig(), evaluate_after: bool = True, td_loss=None):
    """Returns pure ``train(key, maps) -> DQNResult``; ``maps`` is a :func:`stack_maps` stack
    (one map for the map-specific setting; several need ``train_start="random"``, else a
    ValueError). Evaluation runs on map 0 from the run's start poses; ``evaluate_after=False``
    skips it (the rollout fields are then None), for callers that evaluate the frozen networks
    elsewhere (zero-shot). ``td_loss`` (default :func:`independent_td_loss`) maps the config to
    ``loss(q_taken, q_next, reward) -> scalar``: the one place a learner built on this loop
    differs (:mod:`jaxlidar.learners.vdn` sums the agents' values first)."""
    check_type(env, LidarEnv, "env")
    check_type(config, DQNConfig, "config")
    check_bool(evaluate_after, "evaluate_after")
    if td_loss is not None and not callable(td_loss):
        raise ValueError(f"td_loss must be a function of the config (e.g. vdn.team_td_loss), got {td_loss!r}")
    _check_env(env)
    batch_loss = (td_loss or independent_td_loss)(config)
    cfg = env.config
    net = QNetwork(config.hidden)
    tx = optax.chain(optax.clip_by_global_norm(config.max_grad_norm), optax.adam(config.lr))
    n_envs, iters = config.n_envs, config.iterations
    decay_iters = max(1, int(config.eps_fraction * iters))
    start_iter = config.learning_starts // n_envs
    chunk = iters // config.curve_points

    cells = cfg.obs_pool**2
    if cells > 255:
        raise ValueError(f"obs_pool must be <= 15 for DQN (pooled counts are stored as uint8), got {cfg.obs_pool}")

    def pack_obs(obs):
        return dict(img=jnp.round(obs.image * cells).astype(jnp.uint8), vec=obs.vector)

    def unpack_obs(stored):
        return Observation(
            pose=None, state_index=None, image=stored["img"].astype(jnp.float32) * (1.0 / cells), vector=stored["vec"]
        )

    def loss_fn(net_params, target_params, batch):
        obs, nxt = unpack_obs(batch["obs"]), unpack_obs(batch["next_obs"])
        apply = jax.vmap(lambda p, o: q_values(net, p, o), (None, 0))  # over the batch
        q = apply(net_params, obs)  # (B, K, 11)
        q_a = jnp.take_along_axis(q, batch["action"][..., None], axis=-1)[..., 0]
        q_next_target = apply(target_params, nxt)
        if config.double:
            a_star = jnp.argmax(apply(net_params, nxt), axis=-1)
            q_next = jnp.take_along_axis(q_next_target, a_star[..., None], axis=-1)[..., 0]
        else:
            q_next = jnp.max(q_next_target, axis=-1)
        return batch_loss(q_a, q_next, batch["reward"])

    def reset_env(key, maps, start):
        if config.train_start == "fixed":
            params = select_map(maps, 0)
            state = env.state_from_pose(start, params, 0)
            return env.observe(state, params), state, jnp.int32(0)
        k_map, k_reset = jax.random.split(key)
        map_id = jax.random.randint(k_map, (), 0, maps.n_target.shape[0])
        obs, state = env.reset(k_reset, select_map(maps, map_id))
        return obs, state, map_id

    def train(key: jax.Array, maps: EnvParams) -> DQNResult:
        n_maps = maps.n_target.shape[0]
        if config.train_start == "fixed" and n_maps != 1:  # a static shape: raised while tracing
            raise ValueError(
                f'train_start="fixed" trains from the run\'s start poses on one map, got a stack of {n_maps} '
                'maps; use DQNConfig(train_start="random") to train on all of them'
            )
        keys = split_run_key(key)  # as in IQL and Greedy: same seed, same start
        k_init, k_envs, k_loop = jax.random.split(keys.train, 3)
        start = env.initial_pose(keys.start, select_map(maps, 0))
        net_params = init_net_params(env, config, k_init)
        obs, states, map_ids = jax.vmap(reset_env, (0, None, None))(jax.random.split(k_envs, n_envs), maps, start)
        one = jax.tree.map(lambda x: x[0], pack_obs(obs))
        example = dict(obs=one, next_obs=one, action=jnp.zeros((cfg.n_agents,), jnp.int32), reward=jnp.float32(0))
        carry = TrainCarry(
            net_params=net_params,
            target_params=net_params,
            opt_state=tx.init(net_params),
            buffer=replay.init(example, config.buffer_size),
            obs=obs,
            states=states,
            map_ids=map_ids,
            n_updates=jnp.int32(0),
            best=jax.tree.map(lambda x: x[0], states),
            best_map=map_ids[0],
        )

        def iteration(carry: TrainCarry, xs):
            it, it_key = xs
            k_act, k_reset, k_sample = jax.random.split(it_key, 3)
            frac = jnp.minimum(it / decay_iters, 1.0)
            eps = config.eps_start + frac * (config.eps_end - config.eps_start)

            # --- act: every copy steps its own map, epsilon-greedy on the online networks
            def env_step(obs, state, map_id, k):
                params = select_map(maps, map_id)
                a = epsilon_greedy(k, q_values(net, carry.net_params, obs), eps)
                obs2, nxt, r, _, _, _ = env.step(k, state, a, params)
                return a, obs2, nxt, r

            a, obs2, nxt, r = jax.vmap(env_step)(
                carry.obs, carry.states, carry.map_ids, jax.random.split(k_act, n_envs)
            )
            buffer = replay.add(
                carry.buffer, dict(obs=pack_obs(carry.obs), next_obs=pack_obs(obs2), action=a, reward=r)
            )

            # --- reset: all copies start together, so they truncate together, at iterations that
            # depend on `it` alone: a real cond (not a select) even when seeds are vmapped, so the
            # resets and the skipped updates cost nothing on other iterations.
            def reset_all(_):
                return jax.vmap(reset_env, (0, None, None))(jax.random.split(k_reset, n_envs), maps, start)

            obs, states, map_ids = jax.lax.cond(
                (it + 1) % cfg.episode_len == 0, reset_all, lambda _: (obs2, nxt, carry.map_ids), None
            )

            # --- learn: one gradient step on a replay sample, then maybe a hard target update
            def learn_step(_):
                sample = replay.sample(buffer, k_sample, config.batch_size)
                loss, grads = jax.value_and_grad(loss_fn)(carry.net_params, carry.target_params, sample)
                updates, opt_state = tx.update(grads, carry.opt_state, carry.net_params)
                return optax.apply_updates(carry.net_params, updates), opt_state, loss

            learn = (it >= start_iter) & (it % config.train_every == 0)
            net_params, opt_state, loss = jax.lax.cond(
                learn, learn_step, lambda _: (carry.net_params, carry.opt_state, jnp.float32(jnp.nan)), None
            )
            n_updates = carry.n_updates + learn.astype(jnp.int32)
            sync = learn & (n_updates % config.target_every == 0)
            target_params = jax.tree.map(lambda p, t: jnp.where(sync, p, t), net_params, carry.target_params)

            # --- track the best joint pose visited, with the map it was visited on
            top = jnp.argmax(nxt.coverage)
            best, best_map = keep_best(
                (carry.best, carry.best_map),
                (jax.tree.map(lambda x: x[top], nxt), carry.map_ids[top]),
                coverage=lambda b: b[0].coverage,
            )
            new = TrainCarry(
                net_params=net_params,
                target_params=target_params,
                opt_state=opt_state,
                buffer=buffer,
                obs=obs,
                states=states,
                map_ids=map_ids,
                n_updates=n_updates,
                best=best,
                best_map=best_map,
            )
            return new, (jnp.mean(nxt.coverage), loss)

        xs = (jnp.arange(iters), jax.random.split(k_loop, iters))
        carry, (cov, loss) = jax.lax.scan(iteration, carry, xs)
        curve = cov[: chunk * config.curve_points].reshape(config.curve_points, chunk).mean(axis=1)
        loss_curve = jnp.nanmean(loss[: chunk * config.curve_points].reshape(config.curve_points, chunk), axis=1)
        if evaluate_after:
            result = evaluate(env, config, carry.net_params, select_map(maps, 0), start, keys.eval)
        else:
            result = DQNResult(
                final_coverage=None,
                final_overlap=None,
                best_coverage=None,
                best_overlap=None,
                best_pose=None,
                start_pose=start,
                net_params=carry.net_params,
            )
        return nan_unless_finite(
            result.replace(
                train_curve=curve,
                loss_curve=loss_curve,
                train_best_coverage=carry.best.coverage,
                train_best_overlap=carry.best.overlap,
                train_best_pose=carry.best.pose,
                train_best_map=carry.best_map,
            ),
            maps.reward,
        )

    return train
