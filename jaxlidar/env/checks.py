"""Host-side checks of what a user hands the env: params, poses, states, actions, keys.

The env's public methods call these before any compute. Two kinds of check:

- **Shapes** are static, so they are checked always, even while tracing under ``jit``/``vmap``
  (a params built for another map size raises at trace time).
- **Values** (poses in range and on free cells, integer actions in range, finite reward weights)
  can only be read from concrete arrays, so they are checked out of ``jit``; a traced value is
  never checked (nothing can raise inside a compiled program). What happens to bad values inside
  ``jit`` is stated where it matters: an unknown action leaves the sensor in place and counts as
  invalid (:mod:`jaxlidar.env.actions`); an out-of-range pose reads a clamped table row (XLA's gather
  semantics), a wrong but finite number; a NaN reward weight that enters the reward (the
  penalty weights, and the band and proximity terms where they apply) makes it NaN, never a
  silent 0, and a learner's whole result NaN (:func:`jaxlidar.env.reward.nan_unless_finite`).
"""

from __future__ import annotations

import numpy as np

from jaxlidar import visibility
from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.env.types import EnvParams, EnvState
from jaxlidar.validation import is_concrete


def check_params(config, params) -> None:
    """params is an EnvParams for this config's map size (shapes always; values when concrete)."""
    if not isinstance(params, EnvParams):
        raise ValueError(f"params must be the EnvParams of env.make_params(grid), got {type(params).__name__}")
    h, w = config.height, config.width
    if tuple(np.shape(params.grid)) != (h, w):
        raise ValueError(
            f"params.grid has shape {tuple(np.shape(params.grid))}, but this env is {h} x {w}: "
            f"params must come from this env's make_params"
        )
    rows, words = config.table_rows, config.n_words
    t_shape = tuple(np.shape(params.table))
    if config.visibility == "table" and (
        len(t_shape) != 2 or t_shape[1] != words or t_shape[0] < rows or t_shape[0] % rows
    ):
        raise ValueError(f"params.table must be uint32[{rows} x n_maps, {words}] for this env, got {t_shape}")
    if (config.visibility == "runs") != (params.los is not None) or (
        config.visibility == "runs" and tuple(np.shape(params.los.start)) != (h * w + 1,)
    ):
        raise ValueError(
            f"params.los must be the {h} x {w} map's line-of-sight runs where visibility is 'runs', and None otherwise "
            f"(visibility {config.visibility!r}): params must come from this env's make_params"
        )
    for field, shape in (("mount", (h, w)), ("agent_model", (config.n_agents,))):
        if tuple(np.shape(getattr(params, field))) != shape:
            raise ValueError(
                f"params.{field} has shape {tuple(np.shape(getattr(params, field)))}, but this env needs {shape}: "
                f"params must come from this env's make_params"
            )
    if is_concrete(params.reward):
        params.reward.validate()


def check_pose(config, pose, grid, name: str = "pose", mount=None) -> None:
    """pose int[K, 3]: shape always; when concrete, integers in range (:func:`jaxlidar.visibility.check_pose`)
    on free cells of ``grid``, and on ``mount`` cells (bool[H, W]) when given."""
    if tuple(np.shape(pose)) != (config.n_agents, 3):
        raise ValueError(
            f"{name} must have shape ({config.n_agents}, 3) (K x (row, column, heading)), got {tuple(np.shape(pose))}"
        )
    visibility.check_pose(pose, config.sensor.n_dirs, config.height, config.width, name)
    if not is_concrete(pose) or not is_concrete(grid):
        return
    p = np.asarray(pose)
    on_obstacle = np.asarray(grid)[p[:, 0], p[:, 1]]
    if on_obstacle.any():
        raise ValueError(
            f"{name} must lie on free cells; sensors {np.flatnonzero(on_obstacle).tolist()} are on obstacles"
        )
    if mount is not None and is_concrete(mount):
        off = ~np.asarray(mount)[p[:, 0], p[:, 1]]
        if off.any():
            raise ValueError(
                f"{name} must lie on mountable cells (params.mount); sensors {np.flatnonzero(off).tolist()} are not"
            )


def check_state(config, state, params) -> None:
    """An EnvState of this env: its poses (see :func:`check_pose`) and step counter."""
    if not isinstance(state, EnvState):
        raise ValueError(f"state must be the EnvState that reset/step returned, got {type(state).__name__}")
    check_pose(config, state.pose, params.grid, "state.pose", mount=params.mount)
    if is_concrete(state.t) and (np.ndim(state.t) != 0 or int(state.t) < 0):
        raise ValueError(f"state.t must be a step count >= 0, got {state.t}")


def check_actions(config, actions) -> None:
    """actions int[K]: shape always; when concrete, integers in [0, N_ACTIONS)."""
    k = config.n_agents
    if tuple(np.shape(actions)) != (k,):
        raise ValueError(f"actions must have shape ({k},) (one per sensor), got {tuple(np.shape(actions))}")
    if not is_concrete(actions):
        return
    a = np.asarray(actions)
    if a.dtype == np.bool_ or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"actions must be integers in [0, {N_ACTIONS - 1}], got dtype {a.dtype}: {a.tolist()}")
    if (a < 0).any() or (a >= N_ACTIONS).any():
        raise ValueError(f"actions must be in [0, {N_ACTIONS - 1}], got {a.tolist()}")
