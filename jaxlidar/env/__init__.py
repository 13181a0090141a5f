"""The multi-LiDAR placement environment: pure, jittable, K agents on a leading axis.

gymnax-style API::

    env = LidarEnv(EnvConfig(n_agents=4))
    params = env.make_params(paper_map(4))            # validated; builds the visibility table
    obs, state = env.reset(key, params)
    obs, state, reward, terminated, truncated, info = env.step(key, state, actions, params)
    env.action_space(params), env.observation_space(params)   # shapes, dtypes, bounds

Static configuration (shapes, sensor model, episode length, observation kind) lives in the
hashable :class:`EnvConfig`; everything tunable (the map, its table, reward weights and band) is a
traced leaf of :class:`EnvParams`, so one compiled step serves many maps/weights under ``vmap``.

The pieces are module-level pure functions: :func:`visible_masks`, :func:`state_from_pose`,
:func:`transition` (movement, :mod:`jaxlidar.env.actions`, then the new coverage),
:func:`~jaxlidar.env.environment.step_reward` (Eq. 8, :mod:`jaxlidar.env.reward`) and
:func:`observe` (:mod:`jaxlidar.env.observation`); the class only validates input
(:mod:`jaxlidar.env.checks`: shapes always, values out of jit) and composes them.

* :mod:`~jaxlidar.env.types`: :class:`EnvConfig`, :class:`EnvParams`, :class:`EnvState`.
* :mod:`~jaxlidar.env.environment`: :class:`LidarEnv` and the pure pieces it composes.
* :mod:`~jaxlidar.env.actions`: the 11 actions and how a joint action moves the sensors.
* :mod:`~jaxlidar.env.reward`: coverage, overlap, the band reward, penalties, the team reward.
* :mod:`~jaxlidar.env.observation`: the "pose" and "rich" observations and their space.
* :mod:`~jaxlidar.env.spaces`: Discrete / Box / Dict specs (gymnax style).
* :mod:`~jaxlidar.env.checks`: what the env checks of its input.
* :mod:`~jaxlidar.env.render`: a state as an RGB picture (the paper's Figs. 1-2).
"""

from jaxlidar.env.environment import (
    LidarEnv,
    observe,
    reward_axes,
    sample_start,
    select_map,
    stack_maps,
    state_from_pose,
    transition,
    visible_masks,
)
from jaxlidar.env.types import EnvConfig, EnvParams, EnvState

__all__ = [
    "EnvConfig",
    "EnvParams",
    "EnvState",
    "LidarEnv",
    "observe",
    "reward_axes",
    "sample_start",
    "select_map",
    "stack_maps",
    "state_from_pose",
    "transition",
    "visible_masks",
]
