"""A JaxMARL ``MultiAgentEnv`` over the JAX env, for JaxMARL's wrappers and baselines.

    pip install -e ".[jaxmarl]"

    from jaxlidar.wrappers.jaxmarl_env import make
    env = make("LidarPlacement-Paper4obs-K4-v0")            # any registered id, with overrides
    obs, state = env.reset(key)                              # {"lidar_0": float32[406], ...}
    obs, state, rewards, dones, infos = env.step(key, state, {a: 10 for a in env.agents})

JaxMARL's conventions, not ours: the map and reward weights are fixed at construction (JaxMARL's
``reset(key)`` takes no params), observations and actions are dicts keyed by agent
(``lidar_0 .. lidar_{K-1}``), every agent gets the team reward (Eq. 8), ``dones`` holds one flag
per agent and ``"__all__"``, and :meth:`step` (JaxMARL's own) resets automatically when
``dones["__all__"]``, from the second half of its key split. Episodes end by truncation after
``episode_len`` steps (there is no terminal state).

Observations: ``"flat"`` (default) is the rich observation (:mod:`jaxlidar.env.observation`)
flattened, image then vector, in a ``Box`` (float32[hp * wp * 4 + 6] in [-1, 1]): the shape
JaxMARL's ``CTRolloutManager`` and MLP baselines expect; ``"image"`` keeps it a ``Dict`` of
the pooled image and the vector, for convolutional policies. ``world_state=True`` adds
``obs["world_state"]``, every agent's flat observation concatenated, for centralised critics
(MAPPO-style). :meth:`get_avail_actions` masks the moves that would leave the grid or enter an
obstacle (the env would count them invalid and leave the sensor in place); rotating and staying
are always available. ``infos`` values carry a leading agent axis (float32[K]), as JaxMARL's
baselines reshape them per actor.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

try:
    from jaxmarl.environments import spaces as jm_spaces
    from jaxmarl.environments.multi_agent_env import MultiAgentEnv
except ImportError as exc:  # an optional extra
    raise ImportError('the JaxMARL adapter needs the optional extra: pip install -e ".[jaxmarl]"') from exc

from jaxlidar import registry
from jaxlidar.env import EnvParams, EnvState, LidarEnv, observe
from jaxlidar.env.actions import N_ACTIONS, apply_actions
from jaxlidar.env.checks import check_params
from jaxlidar.env.observation import observation_space

OBS_KINDS = ("flat", "image")


@struct.dataclass
class LidarMARLState:
    """JaxMARL's State (done, step) around ours. env_state: EnvState; done bool[] the episode
    ended at the last step; step int32[] steps taken this episode."""

    env_state: EnvState
    done: jax.Array
    step: jax.Array


class LidarMARLEnv(MultiAgentEnv):
    """K LiDARs as JaxMARL agents on one map (``env``'s config must have ``obs_kind="rich"``)."""

    def __init__(self, env: LidarEnv, params: EnvParams, obs_kind: str = "flat", world_state: bool = False):
        if not isinstance(env, LidarEnv):
            raise ValueError(f"env must be a LidarEnv, got {type(env).__name__}")
        if env.config.obs_kind != "rich":
            raise ValueError(
                f"the JaxMARL adapter observes the rich observation: make the env with obs_kind='rich', "
                f"got {env.config.obs_kind!r}"
            )
        if obs_kind not in OBS_KINDS:
            raise ValueError(f"obs_kind must be one of {OBS_KINDS}, got {obs_kind!r}")
        if not isinstance(world_state, bool):
            raise ValueError(f"world_state must be True or False, got {world_state!r}")
        check_params(env.config, params)
        super().__init__(num_agents=env.config.n_agents)
        self.env, self.params, self.obs_kind, self.world_state = env, params, obs_kind, world_state
        self.agents = [f"lidar_{i}" for i in range(self.num_agents)]
        # one agent's share of the env's own spaces (the one source of shapes and bounds)
        own = observation_space(env.config).spaces
        image, vector = own["image"], own["vector"]
        image_low, image_high = (
            np.broadcast_to(np.asarray(b, np.float32), image.shape[1:]) for b in (image.low, image.high)
        )
        vector_low, vector_high = (
            np.broadcast_to(np.asarray(b, np.float32), vector.shape[1:]) for b in (vector.low, vector.high)
        )
        flat_low = np.concatenate([image_low.reshape(-1), vector_low])
        flat_high = np.concatenate([image_high.reshape(-1), vector_high])
        self.obs_dim = flat_low.size
        if obs_kind == "flat":
            space = jm_spaces.Box(flat_low, flat_high, (self.obs_dim,), jnp.float32)
        else:
            space = jm_spaces.Dict(
                {
                    "image": jm_spaces.Box(image_low, image_high, image.shape[1:], jnp.float32),
                    "vector": jm_spaces.Box(vector_low, vector_high, vector.shape[1:], jnp.float32),
                }
            )
        self.observation_spaces = {a: space for a in self.agents}
        self.action_spaces = {a: jm_spaces.Discrete(N_ACTIONS) for a in self.agents}
        self.world_state_space = (
            jm_spaces.Box(
                np.tile(flat_low, self.num_agents),
                np.tile(flat_high, self.num_agents),
                (self.num_agents * self.obs_dim,),
                jnp.float32,
            )
            if world_state
            else None
        )

    @property
    def name(self) -> str:
        return "LidarPlacement"

    @property
    def agent_classes(self) -> dict:
        return {"lidar": list(self.agents)}

    # ------------------------------------------------------------ JaxMARL's API

    @partial(jax.jit, static_argnums=(0,))
    def reset(self, key: jax.Array):
        _, env_state = self.env.reset(key, self.params)
        state = LidarMARLState(env_state, jnp.bool_(False), jnp.int32(0))
        return self.get_obs(state), state

    def step_env(self, key: jax.Array, state: LidarMARLState, actions: dict):
        joint = jnp.stack([jnp.asarray(actions[a], jnp.int32).reshape(()) for a in self.agents])
        _, env_state, reward, terminated, truncated, info = self.env.step(key, state.env_state, joint, self.params)
        done = terminated | truncated
        new = LidarMARLState(env_state, done, state.step + 1)
        rewards = {a: reward for a in self.agents}
        dones = {a: done for a in self.agents} | {"__all__": done}
        infos = {name: jnp.full((self.num_agents,), value, jnp.float32) for name, value in info.items()}
        return self.get_obs(new), new, rewards, dones, infos

    def get_obs(self, state: LidarMARLState) -> dict:
        obs = observe(self.env.config, state.env_state, self.params)
        flat = jnp.concatenate([obs.image.reshape(self.num_agents, -1), obs.vector], axis=-1)
        if self.obs_kind == "flat":
            out = {a: flat[i] for i, a in enumerate(self.agents)}
        else:
            out = {a: {"image": obs.image[i], "vector": obs.vector[i]} for i, a in enumerate(self.agents)}
        if self.world_state:
            out["world_state"] = flat.reshape(-1)
        return out

    @partial(jax.jit, static_argnums=(0,))
    def get_avail_actions(self, state: LidarMARLState) -> dict:
        pose = state.env_state.pose
        blocked, n_dirs = ~self.params.mount, self.env.config.sensor.n_dirs
        # every agent tries every action (one at a time: availability is per agent)
        invalid = jax.vmap(
            lambda a: apply_actions(pose, jnp.full((self.num_agents,), a, jnp.int32), blocked, n_dirs).invalid
        )(jnp.arange(N_ACTIONS))  # bool[11, K]
        return {a: ~invalid[:, i] for i, a in enumerate(self.agents)}


def make(env_id: str, obs_kind: str = "flat", world_state: bool = False, **overrides) -> LidarMARLEnv:
    """The JaxMARL env of a registered id (:func:`jaxlidar.make`; ``overrides`` as there). Here
    ``obs_kind`` is the JaxMARL observation ("flat" / "image"): the env underneath always makes
    the rich one, pooled 6 x 6 as DQN's unless ``obs_pool`` says otherwise."""
    overrides.setdefault("obs_pool", 6)
    env, params = registry.make(env_id, obs_kind="rich", **overrides)
    return LidarMARLEnv(env, params, obs_kind, world_state)
