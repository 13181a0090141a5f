"""A PettingZoo ``ParallelEnv`` over the JAX env, for tools that speak PettingZoo / Gymnasium.

    pip install -e ".[pettingzoo]"

    from jaxlidar.wrappers.pettingzoo_env import LidarParallelEnv
    env = LidarParallelEnv(paper_map(4), n_agents=4, render_mode="rgb_array")
    obs, infos = env.reset(seed=0)
    obs, rewards, terms, truncs, infos = env.step({a: env.action_space(a).sample() for a in env.agents})

One env copy, stepped by the jitted :meth:`LidarEnv.step` (compiled once per wrapper); agents are
``lidar_0 .. lidar_{K-1}``, each gets the shared team reward (Eq. 8). Spaces are the env's own
(:meth:`LidarEnv.observation_space`, per agent) in Gymnasium's types: ``"pose"`` gives each agent
its (r, c, d) in ``MultiDiscrete([H, W, n_dirs])``; ``"rich"`` gives a ``Dict`` of the pooled
image and the vector (see :mod:`jaxlidar.env.observation`).
Episodes end by truncation after ``episode_len`` steps (there is no terminal state). For speed,
use the JAX env directly under vmap; this wrapper is for interoperability.
"""

from __future__ import annotations

import functools

import jax
import numpy as np

try:
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ImportError as exc:  # an optional extra
    raise ImportError('the PettingZoo wrapper needs the optional extra: pip install -e ".[pettingzoo]"') from exc

from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.env import spaces as jl_spaces
from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.env.checks import check_actions
from jaxlidar.env.render import render
from jaxlidar.env.reward import RewardParams
from jaxlidar.validation import check_grid, check_int
from jaxlidar.visibility import SensorConfig


def _box(space: jl_spaces.Box) -> spaces.Box:
    """A Gymnasium Box with the bounds of one of ours."""
    low = np.broadcast_to(np.asarray(space.low, space.dtype), space.shape)
    high = np.broadcast_to(np.asarray(space.high, space.dtype), space.shape)
    return spaces.Box(low, high, space.shape, space.dtype)


class LidarParallelEnv(ParallelEnv):
    metadata = {"render_modes": ["rgb_array"], "name": "jaxlidar_v0", "is_parallelizable": True}

    def __init__(
        self,
        grid,
        n_agents: int = 4,
        episode_len: int = 800,
        obs_kind: str = "pose",
        obs_pool: int = 6,
        sensor: SensorConfig = SensorConfig(),
        reward: RewardParams = RewardParams(),
        render_mode: str | None = None,
    ):
        grid = check_grid(grid)
        check_int(n_agents, "n_agents", 1)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        h, w = grid.shape
        self.env = LidarEnv(
            EnvConfig(
                height=h,
                width=w,
                n_agents=n_agents,
                episode_len=episode_len,
                sensor=sensor,
                obs_kind=obs_kind,
                obs_pool=obs_pool,
            )
        )
        self.params = self.env.make_params(grid, reward=reward)
        self.render_mode = render_mode
        self.possible_agents = [f"lidar_{i}" for i in range(n_agents)]
        self.agents = []
        self._reset = jax.jit(self.env.reset)
        self._step = jax.jit(self.env.step)
        self._key = None
        self._state = None

    @functools.cache
    def observation_space(self, agent):
        own = jl_spaces.per_agent(self.env.observation_space(self.params)).spaces
        if self.env.config.obs_kind == "pose":
            return spaces.MultiDiscrete(np.asarray(own["pose"].high, np.int64) + 1)
        return spaces.Dict({name: _box(own[name]) for name in ("image", "vector")})

    @functools.cache
    def action_space(self, agent):
        return spaces.Discrete(jl_spaces.per_agent(self.env.action_space(self.params)).n)

    def _observations(self, obs) -> dict:
        if self.env.config.obs_kind == "pose":
            pose = np.asarray(obs.pose, np.int64)
            return {a: pose[i] for i, a in enumerate(self.possible_agents)}
        image, vector = np.asarray(obs.image, np.float32), np.asarray(obs.vector, np.float32)
        return {a: {"image": image[i], "vector": vector[i]} for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._key = jax.random.key(check_int(seed, "seed", 0, 2**32 - 1))
        elif self._key is None:
            self._key = jax.random.key(np.random.SeedSequence().entropy % 2**32)
        self._key, k = jax.random.split(self._key)
        obs, self._state = self._reset(k, self.params)
        self.agents = list(self.possible_agents)
        info = {"coverage": float(self._state.coverage), "overlap": float(self._state.overlap)}
        return self._observations(obs), {a: dict(info) for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict {{agent: action}}, got {type(actions).__name__}")
        missing = [a for a in self.agents if a not in actions]
        unknown = [a for a in actions if a not in self.agents]
        if missing or unknown:
            raise ValueError(
                f"actions must hold one action per live agent {self.agents}; missing {missing}, unknown {unknown}"
            )
        for name in self.possible_agents:  # one at a time: in one array a bool or a float would be cast
            v = np.asarray(actions[name])
            if v.shape != () or v.dtype == np.bool_ or not np.issubdtype(v.dtype, np.integer):
                raise ValueError(f"action of {name} must be an integer in [0, {N_ACTIONS - 1}], got {actions[name]!r}")
        a = np.array([int(actions[name]) for name in self.possible_agents], np.int64)
        check_actions(self.env.config, a)  # the env's own check (the jitted step cannot check values)
        a = a.astype(np.int32)
        obs, self._state, reward, terminated, truncated, info = self._step(None, self._state, a, self.params)
        agents = self.agents
        info = {k: float(v) for k, v in info.items()}
        out = (
            self._observations(obs),
            {n: float(reward) for n in agents},
            {n: bool(terminated) for n in agents},
            {n: bool(truncated) for n in agents},
            {n: dict(info) for n in agents},
        )
        if bool(terminated) or bool(truncated):
            self.agents = []
        return out

    def render(self):
        if self.render_mode is None or self._state is None:
            return None
        return render(self.env, self._state, self.params)

    def close(self):
        pass
