"""The paper's learners on a real site: IQL and DQN trained on a placement problem's own table,
and the placement each found, made to keep the site's rules (``jaxlidar place --method iql|dqn``).

**The env** (:func:`site_env`) is the paper's env over the site: its rows are the problem's
table (:func:`jaxlidar.sites.visible_sets.build_table`: every model's headings side by side, one sensor
model per agent), cut to the target cells the pre-placed sensors leave uncovered, so C and O
count what the placed sensors add; sensors start on and move to mountable cells only. Rewards,
budgets and hyperparameters are the paper's (:class:`~jaxlidar.learners.iql.IQLConfig`,
:class:`~jaxlidar.learners.dqn.DQNConfig` defaults; T = 800), one run per ``seed``.

**The placement** a run found is the better of its best joint pose visited while training and
the best state of its greedy rollout after training (the two readings the protocol reports).
The env lets two sensors share a cell (the paper's collision, a penalty) and knows no minimum
spacing, so :func:`jaxlidar.sites.solver.solve` then keeps the sensors that break no rule, the
largest first, and places the others again by greedy under the rules (the plan's status says how
many). The bound is the submodular one, as for greedy.
"""

from __future__ import annotations

import jax
import numpy as np

from jaxlidar.env import EnvConfig, EnvParams, LidarEnv, stack_maps
from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.learners import dqn, iql
from jaxlidar.validation import check_int, check_type
from jaxlidar.visibility import SensorConfig, memory_budget_bytes
from jaxlidar.visibility.memory import q_table_bytes, table_bytes

METHODS = ("iql", "dqn")
LABELS = {"iql": "IQL", "dqn": "DQN"}
OBS_POOL = 6  # DQN's pooling window, as in the paper protocol (protocol.dqn_env)
EPISODE_LEN = 800  # T, the paper's episode length


def agent_models(problem) -> np.ndarray:
    """int32[K]: each placed sensor's model (the problem's sensors in order, count by count)."""
    return np.repeat(np.arange(len(problem.sensors)), [n for _, n in problem.sensors]).astype(np.int32)


def site_env(
    problem,
    residual: np.ndarray,
    targets: np.ndarray,
    *,
    obs_kind: str = "pose",
    episode_len: int = EPISODE_LEN,
    reward=None,
    **overrides,
) -> tuple[LidarEnv, EnvParams]:
    """(env, params) of the site: ``residual`` the problem's table cut to what the pre-placed
    sensors leave (uint32[H W M n_dirs, words]), ``targets`` bool[H W] the target cells they leave
    (:func:`jaxlidar.sites.visible_sets.residual_table`). ``obs_kind`` "pose" (IQL) or "rich" (DQN, pooled
    ``OBS_POOL`` x ``OBS_POOL`` unless ``obs_pool`` says otherwise); ``overrides``: other
    :class:`EnvConfig` fields (``start``, ``obs_pool``); ``reward`` a RewardParams."""
    h, w = problem.grid.shape
    overrides.setdefault("obs_pool", min(OBS_POOL, max(h, w)))
    config = EnvConfig(
        height=h,
        width=w,
        n_agents=problem.k,
        sensor=SensorConfig(n_dirs=problem.n_dirs),
        episode_len=episode_len,
        obs_kind=obs_kind,
        n_models=len(problem.sensors),
        **overrides,
    )
    env = LidarEnv(config)
    params = env.make_params(
        problem.grid,
        table=residual,
        mount=problem.mount,
        target=targets.reshape(h, w),
        agent_model=agent_models(problem),
        **({} if reward is None else {"reward": reward}),
    )
    return env, params


def learner_bytes(problem, method: str, config=None) -> int:
    """About the memory a run takes beyond the problem's table: IQL's Q tables (K x H W n_dirs x
    11 float32, :data:`~jaxlidar.learners.iql.Q_COPIES` live copies in its loops), DQN's replay
    (two pooled images and vectors per sensor and stored step) and the table's device copy for
    both."""
    h, w = problem.grid.shape
    k, table = problem.k, table_bytes((h, w), len(problem.sensors) * problem.n_dirs)
    if method == "iql":
        return table + iql.Q_COPIES * q_table_bytes(k, h * w * problem.n_dirs, N_ACTIONS)
    pool = min(OBS_POOL, max(h, w))
    image = -(-h // pool) * -(-w // pool) * 4  # uint8 block counts
    return table + 2 * (config or dqn.DQNConfig()).buffer_size * k * (image + 4 * 6)


def check_memory(problem, method: str, config=None) -> None:
    """ValueError before any compute if a run would not fit the memory budget."""
    need, budget = learner_bytes(problem, method, config), memory_budget_bytes()
    if need > budget:
        raise ValueError(
            f"--method {method} on this site needs about {need / 2**20:,.0f} MiB besides the table, over the memory "
            f"budget of {budget / 2**20:,.0f} MiB: use a coarser cell, fewer headings, a larger budget "
            f"(--memory-budget-mb), or --method optimum / greedy"
        )


def check_config(method: str, config, episode_len: int):
    """The learner's config (its type checked; None: the paper's defaults) and episode length."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    kind = iql.IQLConfig if method == "iql" else dqn.DQNConfig
    config = kind() if config is None else config
    check_type(config, kind, "learner_config")
    return config, check_int(episode_len, "episode_len", 1)


def train(
    problem,
    method: str,
    residual: np.ndarray,
    targets: np.ndarray,
    seed: int,
    config=None,
    episode_len: int = EPISODE_LEN,
) -> tuple[np.ndarray, dict]:
    """(the global table rows int64[K] of the placement the run found, facts about the run).
    ``config``: an :class:`~jaxlidar.learners.iql.IQLConfig` / :class:`~jaxlidar.learners.dqn.DQNConfig`
    (default the paper's), ``episode_len`` T."""
    config, episode_len = check_config(method, config, episode_len)
    env, params = site_env(
        problem, residual, targets, obs_kind="pose" if method == "iql" else "rich", episode_len=episode_len
    )
    key = jax.random.key(seed)
    if method == "iql":
        result = jax.jit(iql.make_train(env, config))(key, params)
        steps = config.n_episodes * episode_len
    else:
        result = jax.jit(dqn.make_train(env, config))(key, stack_maps([params])[0])
        steps = config.iterations * config.n_envs
    found = {
        "training": (float(result.train_best_coverage), np.asarray(result.train_best_pose)),
        "greedy rollout": (float(result.best_coverage), np.asarray(result.best_pose)),
    }
    reading = max(found, key=lambda name: found[name][0])  # training first on a tie
    pose = found[reading][1].astype(np.int64)
    m, n_dirs = len(problem.sensors), problem.n_dirs
    w = problem.grid.shape[1]
    rows = ((pose[:, 0] * w + pose[:, 1]) * m + agent_models(problem)) * n_dirs + pose[:, 2]
    return rows, {"reading": reading, "env_steps": int(steps), "seed": seed}
