"""The env's pieces as pure functions (:func:`visible_masks`, :func:`state_from_pose`,
:func:`transition`, :func:`step_reward`, :func:`observe`, :func:`sample_start`), the class
:class:`LidarEnv` that validates input and composes them (the API in :mod:`jaxlidar.env`), and
the map stacking of :func:`stack_maps` / :func:`select_map`. The pieces check no values of their
own (only :func:`~jaxlidar.visibility.pose_index` range-checks concrete poses): they are what runs
inside compiled programs. Sensors may share a cell; each pair that does is a collision (Xi) and
each sensor in such a pair pays w_collide."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.env import reward as rw
from jaxlidar.env import spaces
from jaxlidar.env.actions import N_ACTIONS, Movement, apply_actions
from jaxlidar.env.checks import check_actions, check_params, check_pose, check_state
from jaxlidar.env.observation import Observation, observation_space, rich_observation, state_index
from jaxlidar.env.types import EnvConfig, EnvParams, EnvState
from jaxlidar.validation import check_grid, check_int, check_key, check_mask, is_concrete
from jaxlidar.visibility import check_table_sees_free_cells_only, los_runs, pose_index, ray_cast_mask, visibility_table
from jaxlidar.visibility.bits import pack_bits

# ---------------------------------------------------------------- the pure pieces


def visible_masks(config: EnvConfig, pose: jax.Array, params: EnvParams) -> jax.Array:
    """uint32[K, n_words]: the bit-packed visible sets of poses int32[K, 3]."""
    if config.visibility == "table":
        if config.n_models == 1:
            row = pose_index(pose, config.width, config.sensor.n_dirs, height=config.height)
        else:  # model m's headings are rows m * n_dirs .. of its cell
            n_dirs = config.sensor.n_dirs
            model_pose = pose.at[:, 2].add(params.agent_model * n_dirs)
            row = pose_index(model_pose, config.width, config.n_models * n_dirs, height=config.height)
        return params.table[row + params.table_offset]
    if config.visibility == "runs":
        return los_runs.visible_masks(params.los, pose, (config.height, config.width))
    masks = jax.vmap(lambda p: ray_cast_mask(params.grid, p, config.sensor))(pose)
    return pack_bits(masks.reshape(config.n_agents, -1))


def state_from_pose(config: EnvConfig, pose: jax.Array, params: EnvParams, t=0) -> EnvState:
    """The state of sensors at poses int32[K, 3] after t steps (coverage and overlap computed)."""
    c, o = rw.coverage_and_overlap(visible_masks(config, pose, params), params.n_target)
    return EnvState(pose=pose, coverage=c, overlap=o, t=jnp.asarray(t, jnp.int32))


def transition(config: EnvConfig, state: EnvState, actions: jax.Array, params: EnvParams) -> tuple[EnvState, Movement]:
    """The state after joint ``actions`` int32[K] (no reward), and how each sensor moved."""
    movement = apply_actions(state.pose, actions, ~params.mount, config.sensor.n_dirs)
    return state_from_pose(config, movement.pose, params, state.t + 1), movement


def step_reward(state: EnvState, new_state: EnvState, movement: Movement, params: EnvParams) -> jax.Array:
    """float32: the team reward of Eq. 8 for the transition state -> new_state."""
    _, collided = rw.colliding_pairs(movement.pose[:, :2])
    return rw.team_reward(
        new_state.coverage - state.coverage,
        new_state.overlap,
        movement.moved,
        movement.rotated,
        movement.invalid,
        collided,
        movement.pose[:, :2],
        params.reward,
    )


def observe(config: EnvConfig, state: EnvState, params: EnvParams) -> Observation:
    """The observation of ``state`` (see :mod:`jaxlidar.env.observation`)."""
    if config.obs_kind == "pose":
        return Observation(pose=state.pose, state_index=state_index(state.pose, config))
    masks = visible_masks(config, state.pose, params)
    return rich_observation(config, state.pose, state.coverage, state.overlap, masks, params.grid)


def sample_start(config: EnvConfig, key: jax.Array, params: EnvParams) -> jax.Array:
    """int32[K, 3]: K distinct mountable cells (uniform without replacement) and uniform headings.

    Floyd's algorithm draws a uniform K-subset of the n_mount mountable cells with K draws (not one
    per cell), then a random permutation assigns the subset to the agents. (The paper's setting:
    every free cell is mountable.)
    """
    k = config.n_agents
    keys = jax.random.split(key, k + 2)
    tops = params.n_mount - k + jnp.arange(k)  # draw i from [0, tops[i]]
    # the K draws as one vmapped randint: the same numbers as K separate calls on keys[i] (the
    # random bits are elementwise in the key), at half the compile time of K inlined generators
    draws = jax.vmap(lambda kk, top: jax.random.randint(kk, (), 0, top + 1))(keys[:k], tops)
    chosen = []
    for i in range(k):
        t = draws[i]
        dup = jnp.any(jnp.stack([t == c for c in chosen])) if chosen else jnp.bool_(False)
        chosen.append(jnp.where(dup, tops[i], t))
    order = jax.random.permutation(keys[k], k)
    cells = params.mount_cells[jnp.stack(chosen)[order]]
    d = jax.random.randint(keys[k + 1], (k,), 0, config.sensor.n_dirs)
    return jnp.stack([cells // config.width, cells % config.width, d], axis=-1).astype(jnp.int32)


# ---------------------------------------------------------------- the env


@dataclasses.dataclass(frozen=True)
class LidarEnv:
    """The env: host-side validation of its input (:mod:`jaxlidar.env.checks`), then the pure
    pieces above."""

    config: EnvConfig = EnvConfig()

    def __post_init__(self):
        if not isinstance(self.config, EnvConfig):
            raise ValueError(f"config must be an EnvConfig, got {type(self.config).__name__}")

    def make_params(
        self,
        grid,
        table=None,
        start=None,
        reward: rw.RewardParams = rw.RewardParams(),
        *,
        mount=None,
        target=None,
        agent_model=None,
    ) -> EnvParams:
        """Validated params for one map. Builds the visibility table when ``visibility`` is "table" and none is
        given, the line-of-sight runs when it is "runs". ``reward`` fields may be arrays (a batch
        of settings to vmap over, see :func:`reward_axes`); every value is checked.

        A site's rules (:mod:`jaxlidar.sites` builds them): ``mount`` bool[H, W] the cells a
        sensor may stand on (within the free cells; default all of them), ``target`` bool[H, W]
        the cells coverage counts (within the free cells; default all of them; a given table must
        see no other cell, a built one is cut to them), ``agent_model`` int[K] each sensor's model
        in [0, config.n_models) (default all 0)."""
        cfg = self.config
        grid = check_grid(grid)
        if grid.shape != (cfg.height, cfg.width):
            raise ValueError(f"grid shape must be ({cfg.height}, {cfg.width}) for this config, got {grid.shape}")
        mount = self._check_mask(grid, mount, "mount")
        target = self._check_mask(grid, target, "target")
        n_free, n_mount, n_target = int((~grid).sum()), int(mount.sum()), int(target.sum())
        if cfg.n_agents > n_mount:
            what = "free" if n_mount == n_free else "mountable"
            raise ValueError(f"n_agents must be in [1, {n_mount}] (the number of {what} cells), got {cfg.n_agents}")
        if n_target == 0:
            raise ValueError("target must leave at least one free cell to cover")
        if agent_model is None:
            agent_model = np.zeros(cfg.n_agents, np.int32)
        agent_model = np.asarray(agent_model)
        if agent_model.shape != (cfg.n_agents,) or not np.issubdtype(agent_model.dtype, np.integer):
            raise ValueError(
                f"agent_model must be int[{cfg.n_agents}] (a model per sensor), got "
                f"{agent_model.dtype}{agent_model.shape}"
            )
        if agent_model.min() < 0 or agent_model.max() >= cfg.n_models:
            raise ValueError(
                f"agent_model must be in [0, {cfg.n_models - 1}] (config.n_models = {cfg.n_models}), "
                f"got {agent_model.tolist()}"
            )
        if not isinstance(reward, rw.RewardParams):
            raise ValueError(f"reward must be a RewardParams, got {type(reward).__name__}")
        reward.validate()
        los = None
        if cfg.visibility != "table":
            if n_target != n_free and cfg.visibility != "runs":
                raise ValueError(
                    "a target needs visibility 'table' or 'runs': rays cast on the fly count every free cell"
                )
            table = jnp.zeros((0, cfg.n_words), jnp.uint32)
        elif table is None:
            if cfg.n_models > 1:
                raise ValueError(
                    f"a table is required with n_models = {cfg.n_models} (jaxlidar.sites.build_table builds one)"
                )
            table = visibility_table(grid, cfg.sensor)
            if n_target < n_free:
                table = table & jnp.asarray(pack_bits(jnp.asarray(target.reshape(-1))))
        else:
            self._check_table(target, table)
        if start is None:
            start = np.zeros((cfg.n_agents, 3), np.int32)
            if cfg.start == "fixed":
                raise ValueError("start poses are required when config.start == 'fixed'")
        else:
            check_pose(cfg, start, grid, "start", mount=mount)
        if cfg.visibility == "runs":  # last: the sweep is the costly part, after every check
            los = los_runs.build(grid, cfg.sensor, mount=mount, target=target)
        return EnvParams(
            grid=jnp.asarray(grid),
            table=jnp.asarray(table),
            n_target=jnp.int32(n_target),
            mount=jnp.asarray(mount),
            mount_cells=jnp.asarray(np.argsort(~mount.reshape(-1), kind="stable"), jnp.int32),
            n_mount=jnp.int32(n_mount),
            agent_model=jnp.asarray(agent_model, jnp.int32),
            start=jnp.asarray(start, jnp.int32),
            reward=reward,
            table_offset=jnp.int32(0),
            los=los,
        )

    def _check_mask(self, grid, mask, name) -> np.ndarray:
        """bool[H, W] within the free cells: ``mask`` (checked), or every free cell for None."""
        if mask is None:
            return ~grid
        arr = check_mask(mask, name, grid.shape)
        if (arr & grid).any():
            raise ValueError(
                f"{name} must lie within the free cells; it marks {int((arr & grid).sum())} obstacle cell(s)"
            )
        return arr

    def _check_table(self, target, table):
        """A given table: its shape and dtype, and (when concrete) that it sees target cells only."""
        cfg = self.config
        rows = cfg.table_rows
        if tuple(np.shape(table)) != (rows, cfg.n_words) or getattr(table, "dtype", None) != np.uint32:
            raise ValueError(
                f"table must be uint32[{rows}, {cfg.n_words}], got {getattr(table, 'dtype', type(table).__name__)}"
                f"{tuple(np.shape(table))}"
            )
        if is_concrete(table):
            check_table_sees_free_cells_only(table, ~target)  # obstacles are never targets

    def action_space(self, params: EnvParams | None = None) -> spaces.Discrete:
        """int32[K] joint actions, each in [0, 11) (see :mod:`jaxlidar.env.actions`)."""
        return spaces.Discrete(N_ACTIONS, (self.config.n_agents,))

    def observation_space(self, params: EnvParams | None = None) -> spaces.Dict:
        """The joint observation's fields, shapes, dtypes and bounds
        (:func:`~jaxlidar.env.observation.observation_space`)."""
        return observation_space(self.config)

    def visible_masks(self, pose: jax.Array, params: EnvParams) -> jax.Array:
        return visible_masks(self.config, pose, params)

    def state_from_pose(self, pose: jax.Array, params: EnvParams, t=0) -> EnvState:
        """The state of sensors at ``pose`` int[K, 3] (checked: see :mod:`jaxlidar.env.checks`)."""
        check_params(self.config, params)
        check_pose(self.config, pose, params.grid, mount=params.mount)
        return state_from_pose(self.config, jnp.asarray(pose, jnp.int32), params, t)

    def sample_start(self, key: jax.Array, params: EnvParams) -> jax.Array:
        if is_concrete(key):
            check_key(key)
        check_params(self.config, params)
        return sample_start(self.config, key, params)

    def observe(self, state: EnvState, params: EnvParams) -> Observation:
        check_params(self.config, params)
        check_state(self.config, state, params)
        return observe(self.config, state, params)

    def initial_pose(self, key: jax.Array, params: EnvParams) -> jax.Array:
        """int32[K, 3]: where an episode starts: ``sample_start(key)``, or ``params.start`` when
        ``config.start == "fixed"``."""
        return self.sample_start(key, params) if self.config.start == "random" else params.start

    def reset(self, key: jax.Array, params: EnvParams) -> tuple[Observation, EnvState]:
        if is_concrete(key):
            check_key(key)
        check_params(self.config, params)
        state = state_from_pose(self.config, self.initial_pose(key, params), params, 0)
        return observe(self.config, state, params), state

    def step(self, key: jax.Array, state: EnvState, actions: jax.Array, params: EnvParams):
        """One joint step. actions int32[K]. Returns (obs, state, reward float32, terminated bool,
        truncated bool, info dict). The key is unused (transitions are deterministic) but kept for
        the gymnax signature. No automatic reset: call ``reset`` when ``truncated``. Params, state
        and actions are checked (:mod:`jaxlidar.env.checks`: shapes always, values out of jit)."""
        del key
        check_params(self.config, params)
        check_state(self.config, state, params)
        check_actions(self.config, actions)
        new_state, movement = transition(self.config, state, actions, params)
        reward = step_reward(state, new_state, movement, params)
        xi, _ = rw.colliding_pairs(movement.pose[:, :2])
        info = {
            "coverage": new_state.coverage,
            "overlap": new_state.overlap,
            "n_invalid": jnp.sum(movement.invalid).astype(jnp.int32),
            "n_colliding_pairs": xi,
        }
        truncated = new_state.t >= self.config.episode_len
        return observe(self.config, new_state, params), new_state, reward, jnp.bool_(False), truncated, info


def reward_axes(params: EnvParams) -> EnvParams:
    """``in_axes`` for ``jax.vmap`` over params whose reward fields carry a leading batch axis
    (one compiled run over several reward settings, the map and its table shared)::

        params = env.make_params(grid, reward=RewardParams(band_low=jnp.array([0.0, 0.3]), ...))
        jax.vmap(train, in_axes=(None, reward_axes(params)))(key, params)

    Reward fields given as arrays are mapped over their leading axis, plain numbers are shared
    (see :func:`jaxlidar.env.reward.stack`)."""
    return jax.tree.map(lambda _: None, params).replace(
        reward=jax.tree.map(lambda x: 0 if np.ndim(x) else None, params.reward)
    )


def stack_maps(params: list[EnvParams]) -> tuple[EnvParams, EnvParams]:
    """Several maps of one size as (per-map params with a leading map axis, in_axes for vmap).

    The tables are concatenated into one shared table (not copied per env copy); each map keeps
    its rows through ``table_offset``. A runs-backed env's runs (``los``) are shared the same way,
    so its params stack only with copies of themselves (DQN's training takes a stack). Vmap over
    maps with ``jax.vmap(f, in_axes=axes)``, or pick one map inside jit with :func:`select_map`.
    """
    if not params:
        raise ValueError("params must hold at least one map")
    los = params[0].los
    if any(p.los is not los for p in params):  # a map's runs are as long as its own: no common shape to stack
        raise ValueError(
            "maps of a runs-backed env (visibility 'runs') cannot be stacked: one map's params, or copies of them"
        )
    rows = params[0].table.shape[0]
    per_map = jax.tree.map(lambda *x: jnp.stack(x), *[p.replace(table=None, los=None) for p in params])
    per_map = per_map.replace(table_offset=jnp.arange(len(params), dtype=jnp.int32) * rows)
    axes = jax.tree.map(lambda _: 0, per_map)  # table and los stay None: shared, not mapped
    return per_map.replace(table=jnp.concatenate([p.table for p in params], axis=0), los=los), axes


def select_map(stacked: EnvParams, index: jax.Array) -> EnvParams:
    """The params of map ``index`` from :func:`stack_maps` output (the shared table and runs stay whole).
    A concrete index is checked; a traced one out of range is wrapped if negative, then clamped
    (JAX's indexing)."""
    if is_concrete(index):
        check_int(
            np.asarray(index)[()] if np.ndim(index) == 0 else index, "index", 0, int(np.shape(stacked.n_target)[0]) - 1
        )
    one = jax.tree.map(lambda x: x[index], stacked.replace(table=None, los=None))
    return one.replace(table=stacked.table, los=stacked.los)
