"""JaxMARL's IPPO, in the shape of its published baseline, on a jaxlidar env through the adapter.

    pip install -e ".[jaxmarl]"
    python -m examples.jaxmarl_ippo --env-id LidarPlacement-Paper4obs-K4-v0 --timesteps 200000 --seeds 2

JaxMARL's baselines (``baselines/IPPO/ippo_ff_mpe.py`` and the others) are scripts in its
repository, not part of the ``jaxmarl`` wheel. Any of them runs on jaxlidar by replacing its env
construction, ``env = jaxmarl.make(config["ENV_NAME"], **config["ENV_KWARGS"])``, with

    from jaxlidar.wrappers.jaxmarl_env import make
    env = make("LidarPlacement-Paper4obs-K4-v0", episode_len=800)   # any jaxlidar.make id and overrides

since the adapter is a ``MultiAgentEnv`` with dict observations and ``Discrete`` actions, as
those scripts expect. This file is such a script, kept short: parameter-shared feed-forward IPPO
(actor-critic MLP, GAE, clipped surrogate and value losses, entropy bonus), purejaxrl style
(``make_train(config)`` returns a pure ``train(key)``; seeds run as ``jit(vmap(train))``), with
one addition: logits of moves that :meth:`get_avail_actions` marks unavailable are masked.
It prints the mean team return and coverage of the episodes that ended in the last updates.
"""

from __future__ import annotations

import argparse
import time
from typing import NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax.training.train_state import TrainState
from jaxmarl.wrappers.baselines import LogWrapper

from jaxlidar import cli
from jaxlidar.wrappers.jaxmarl_env import make

CONFIG = dict(
    LR=2.5e-4,
    NUM_ENVS=16,
    NUM_STEPS=128,
    TOTAL_TIMESTEPS=200_000,
    UPDATE_EPOCHS=4,
    NUM_MINIBATCHES=4,
    GAMMA=0.99,
    GAE_LAMBDA=0.95,
    CLIP_EPS=0.2,
    ENT_COEF=0.01,
    VF_COEF=0.5,
    MAX_GRAD_NORM=0.5,
    ENV_ID="LidarPlacement-Paper4obs-K4-v0",
    ENV_KWARGS={"episode_len": 200},
)


class ActorCritic(nn.Module):
    action_dim: int

    @nn.compact
    def __call__(self, x):
        ortho = nn.initializers.orthogonal
        a = nn.tanh(nn.Dense(64, kernel_init=ortho(np.sqrt(2)))(x))
        a = nn.tanh(nn.Dense(64, kernel_init=ortho(np.sqrt(2)))(a))
        logits = nn.Dense(self.action_dim, kernel_init=ortho(0.01))(a)
        c = nn.tanh(nn.Dense(64, kernel_init=ortho(np.sqrt(2)))(x))
        c = nn.tanh(nn.Dense(64, kernel_init=ortho(np.sqrt(2)))(c))
        return logits, jnp.squeeze(nn.Dense(1, kernel_init=ortho(1.0))(c), axis=-1)


class Transition(NamedTuple):
    done: jnp.ndarray
    action: jnp.ndarray
    value: jnp.ndarray
    reward: jnp.ndarray
    log_prob: jnp.ndarray
    obs: jnp.ndarray
    avail: jnp.ndarray
    info: dict


def batchify(x: dict, agents, num_actors):
    return jnp.stack([x[a] for a in agents]).reshape((num_actors, -1))


def unbatchify(x, agents, num_envs, num_agents):
    x = x.reshape((num_agents, num_envs, -1))
    return {a: x[i] for i, a in enumerate(agents)}


def masked(logits, avail):
    return jnp.where(avail, logits, -1e9)


def make_train(config):
    env = LogWrapper(make(config["ENV_ID"], **config["ENV_KWARGS"]))
    n_agents, n_envs = env.num_agents, config["NUM_ENVS"]
    num_actors = n_agents * n_envs
    num_updates = config["TOTAL_TIMESTEPS"] // config["NUM_STEPS"] // n_envs
    minibatch = num_actors * config["NUM_STEPS"] // config["NUM_MINIBATCHES"]
    n_actions = env.action_space(env.agents[0]).n

    def avail_of(env_state):
        return batchify(jax.vmap(env.get_avail_actions)(env_state.env_state), env.agents, num_actors).astype(bool)

    def train(rng):
        # INIT NETWORK AND OPTIMISER
        network = ActorCritic(n_actions)
        rng, k_init, k_reset = jax.random.split(rng, 3)
        params = network.init(k_init, jnp.zeros(env.observation_space(env.agents[0]).shape))
        tx = optax.chain(optax.clip_by_global_norm(config["MAX_GRAD_NORM"]), optax.adam(config["LR"], eps=1e-5))
        train_state = TrainState.create(apply_fn=network.apply, params=params, tx=tx)
        obsv, env_state = jax.vmap(env.reset)(jax.random.split(k_reset, n_envs))

        def _update_step(runner_state, unused):
            # COLLECT TRAJECTORIES
            def _env_step(runner_state, unused):
                train_state, env_state, last_obs, rng = runner_state
                obs_batch = batchify(last_obs, env.agents, num_actors)
                avail = avail_of(env_state)
                logits, value = network.apply(train_state.params, obs_batch)
                logits = masked(logits, avail)
                rng, k_act, k_step = jax.random.split(rng, 3)
                action = jax.random.categorical(k_act, logits)
                log_prob = jnp.take_along_axis(jax.nn.log_softmax(logits), action[:, None], axis=-1)[:, 0]
                env_act = {a: v.squeeze(-1) for a, v in unbatchify(action, env.agents, n_envs, n_agents).items()}
                obsv, env_state, reward, done, info = jax.vmap(env.step)(
                    jax.random.split(k_step, n_envs), env_state, env_act
                )
                info = jax.tree.map(lambda x: x.reshape((num_actors,)), info)
                transition = Transition(
                    batchify(done, env.agents, num_actors).squeeze(-1),
                    action,
                    value,
                    batchify(reward, env.agents, num_actors).squeeze(-1),
                    log_prob,
                    obs_batch,
                    avail,
                    info,
                )
                return (train_state, env_state, obsv, rng), transition

            runner_state, traj_batch = jax.lax.scan(_env_step, runner_state, None, config["NUM_STEPS"])

            # CALCULATE ADVANTAGE
            train_state, env_state, last_obs, rng = runner_state
            _, last_val = network.apply(train_state.params, batchify(last_obs, env.agents, num_actors))

            def _get_advantages(gae_and_next_value, transition):
                gae, next_value = gae_and_next_value
                delta = transition.reward + config["GAMMA"] * next_value * (1 - transition.done) - transition.value
                gae = delta + config["GAMMA"] * config["GAE_LAMBDA"] * (1 - transition.done) * gae
                return (gae, transition.value), gae

            _, advantages = jax.lax.scan(
                _get_advantages, (jnp.zeros_like(last_val), last_val), traj_batch, reverse=True
            )
            targets = advantages + traj_batch.value

            # UPDATE NETWORK
            def _update_epoch(update_state, unused):
                def _update_minibatch(train_state, batch_info):
                    traj, adv, tgt = batch_info

                    def _loss_fn(params):
                        logits, value = network.apply(params, traj.obs)
                        logp_all = jax.nn.log_softmax(masked(logits, traj.avail))
                        log_prob = jnp.take_along_axis(logp_all, traj.action[:, None], axis=-1)[:, 0]
                        value_clipped = traj.value + (value - traj.value).clip(-config["CLIP_EPS"], config["CLIP_EPS"])
                        value_loss = 0.5 * jnp.maximum(jnp.square(value - tgt), jnp.square(value_clipped - tgt)).mean()
                        ratio = jnp.exp(log_prob - traj.log_prob)
                        norm = (adv - adv.mean()) / (adv.std() + 1e-8)
                        clipped = jnp.clip(ratio, 1 - config["CLIP_EPS"], 1 + config["CLIP_EPS"])
                        actor_loss = -jnp.minimum(ratio * norm, clipped * norm).mean()
                        entropy = -(jnp.exp(logp_all) * logp_all).sum(-1).mean()
                        return actor_loss + config["VF_COEF"] * value_loss - config["ENT_COEF"] * entropy

                    grads = jax.grad(_loss_fn)(train_state.params)
                    return train_state.apply_gradients(grads=grads), None

                train_state, traj_batch, advantages, targets, rng = update_state
                rng, k_perm = jax.random.split(rng)
                batch_size = minibatch * config["NUM_MINIBATCHES"]
                batch = jax.tree.map(
                    lambda x: x.reshape((batch_size,) + x.shape[2:]), (traj_batch, advantages, targets)
                )
                perm = jax.random.permutation(k_perm, batch_size)
                minibatches = jax.tree.map(
                    lambda x: jnp.take(x, perm, axis=0).reshape((config["NUM_MINIBATCHES"], -1) + x.shape[1:]), batch
                )
                train_state, _ = jax.lax.scan(_update_minibatch, train_state, minibatches)
                return (train_state, traj_batch, advantages, targets, rng), None

            update_state = (train_state, traj_batch, advantages, targets, rng)
            update_state, _ = jax.lax.scan(_update_epoch, update_state, None, config["UPDATE_EPOCHS"])
            train_state, rng = update_state[0], update_state[-1]
            ended = traj_batch.info["returned_episode"]  # per actor: sums over the episodes that ended
            metric = dict(
                ended=ended.sum(),
                return_sum=jnp.where(ended, traj_batch.info["returned_episode_returns"], 0).sum(),
                coverage_sum=jnp.where(ended, traj_batch.info["coverage"], 0).sum(),
            )
            return (train_state, env_state, last_obs, rng), metric

        rng, k_run = jax.random.split(rng)
        runner_state, metrics = jax.lax.scan(_update_step, (train_state, env_state, obsv, k_run), None, num_updates)
        return {"runner_state": runner_state, "metrics": metrics}

    return train


def main(argv=None) -> None:
    ap = cli.Parser(
        prog="examples.jaxmarl_ippo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--env-id", default=CONFIG["ENV_ID"])
    ap.add_argument(
        "--timesteps", type=int, default=CONFIG["TOTAL_TIMESTEPS"], help="env steps per seed (all env copies)"
    )
    ap.add_argument("--episode-len", type=int, default=CONFIG["ENV_KWARGS"]["episode_len"])
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args(argv)
    config = dict(CONFIG, ENV_ID=args.env_id, ENV_KWARGS={"episode_len": args.episode_len})
    steps_per_update = config["NUM_STEPS"] * config["NUM_ENVS"]
    if not isinstance(args.timesteps, int) or args.timesteps < steps_per_update:
        raise ValueError(
            f"--timesteps must be at least one update's {steps_per_update} env steps, got {args.timesteps}"
        )
    if not 1 <= args.seeds <= 64:
        raise ValueError(f"--seeds must be in [1, 64], got {args.seeds}")
    config["TOTAL_TIMESTEPS"] = args.timesteps
    train = jax.jit(jax.vmap(make_train(config)))  # builds the env: a bad id or override stops here
    keys = jax.random.split(jax.random.key(0), args.seeds)
    t0 = time.perf_counter()
    compiled = train.lower(keys).compile()
    t1 = time.perf_counter()
    metrics = jax.block_until_ready(compiled(keys))["metrics"]
    t2 = time.perf_counter()
    last = slice(-max(1, metrics["ended"].shape[1] // 10), None)  # the last tenth of the updates
    for s in range(args.seeds):
        n = float(metrics["ended"][s, last].sum())
        if n == 0:
            print(f"seed {s}: no episode ended in the last updates (episodes longer than they are)")
            continue
        print(
            f"seed {s}: mean team return {float(metrics['return_sum'][s, last].sum()) / n:.2f}, final coverage "
            f"{100 * float(metrics['coverage_sum'][s, last].sum()) / n:.1f}% (episodes ending in the last tenth of the "
            "updates)"
        )
    print(f"{args.seeds} seed(s) x {args.timesteps} env steps: compile {t1 - t0:.1f} s, run {t2 - t1:.1f} s")


if __name__ == "__main__":
    cli.run(main, "examples.jaxmarl_ippo")
