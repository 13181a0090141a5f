"""The multi-LiDAR placement environment: pure, jittable, K agents on a leading axis.

gymnax-style API::

    env = LidarEnv(EnvConfig(n_agents=4))
    params = env.make_params(paper_map(4))            # validated; builds the visibility table
    obs, state = env.reset(key, params)
    obs, state, reward, terminated, truncated, info = env.step(key, state, actions, params)

Static configuration (shapes, sensor model, episode length, observation kind) lives in the
hashable :class:`EnvConfig`; everything tunable (the map, its table, reward weights and band) is a
traced leaf of :class:`EnvParams`, so one compiled step serves many maps/weights under ``vmap``.

Actions (int32[K]): 0-7 move to the Moore neighbour at angle 45 * a degrees in the heading
convention (0 = +column, 2 = +row, ...), 8 rotate +1 heading step, 9 rotate -1, 10 stay. A move off
the grid or into an obstacle leaves the sensor in place and counts as invalid (not as a move); an
action outside 0..10 inside jit is treated the same way (out of jit it raises). Sensors may share a
cell; each pair that does is a collision (Xi) and each sensor in such a pair pays w_collide.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from jaxlidar import reward as rw
from jaxlidar.bits import n_words, pack_bits, unpack_bits
from jaxlidar.validation import check_grid, check_int
from jaxlidar.visibility import SensorConfig, _visible_mask, pose_index, visibility_table

N_ACTIONS = 11
MOVES = np.array([(0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1)], np.int32)
ROTATE_POS, ROTATE_NEG, STAY = 8, 9, 10
_DELTA = np.concatenate([MOVES, np.zeros((3, 2), np.int32)])  # per action: cell offset
_TURN = np.array([0] * 8 + [1, -1, 0], np.int32)  # per action: heading change
OBS_KINDS = ("pose", "rich")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Static environment configuration.

    height, width: grid shape. n_agents: K >= 1. sensor: the static sensor model.
    episode_len: steps before ``truncated`` (T; paper: 800). use_table: look visible sets up in a
    precomputed table (fixed map) instead of ray casting on the fly (a different map per copy).
    obs_kind: "pose" (own pose, for tabular IQL) or "rich" (adds a pooled image, for DQN).
    obs_pool: side of the square pooling window of the rich image (must divide H and W).
    start: "random" (distinct random free cells, random headings; seeded) or "fixed" (params.start).
    """

    height: int = 60
    width: int = 60
    n_agents: int = 4
    sensor: SensorConfig = SensorConfig()
    episode_len: int = 800
    use_table: bool = True
    obs_kind: str = "pose"
    obs_pool: int = 4
    start: str = "random"

    def __post_init__(self):
        check_int(self.height, "height", 1)
        check_int(self.width, "width", 1)
        check_int(self.n_agents, "n_agents", 1, self.height * self.width)
        check_int(self.episode_len, "episode_len", 1)
        check_int(self.obs_pool, "obs_pool", 1)
        if self.obs_kind not in OBS_KINDS:
            raise ValueError(f"obs_kind must be one of {OBS_KINDS}, got {self.obs_kind!r}")
        if self.start not in ("random", "fixed"):
            raise ValueError(f"start must be 'random' or 'fixed', got {self.start!r}")
        if self.obs_kind == "rich" and (self.height % self.obs_pool or self.width % self.obs_pool):
            raise ValueError(f"obs_pool must divide height and width, got {self.obs_pool} for {self.height}x{self.width}")

    @property
    def n_words(self) -> int:
        return n_words(self.height * self.width)


@struct.dataclass
class EnvParams:
    """Traced parameters. grid bool[H, W]; table uint32[H*W*n_dirs, n_words] (or [0, n_words] when
    the env casts rays on the fly); n_free int32; free_cells int32[H*W]: the free cells' flat
    indices first, in increasing order (then the obstacles); start int32[K, 3] (used when
    config.start == 'fixed'); reward: :class:`~jaxlidar.reward.RewardParams`; table_offset int32:
    this map's first row in ``table`` (non-zero when several maps share one stacked table, see
    :func:`stack_maps`)."""

    grid: jax.Array
    table: jax.Array
    n_free: jax.Array
    free_cells: jax.Array
    start: jax.Array
    reward: rw.RewardParams = rw.RewardParams()
    table_offset: jax.Array = 0


@struct.dataclass
class EnvState:
    """pose int32[K, 3] = (r, c, d); coverage, overlap float32 = C(s), O(s); t int32 steps taken
    this episode. (Visible sets are not carried: a table lookup is cheaper than carrying them.)"""

    pose: jax.Array
    coverage: jax.Array
    overlap: jax.Array
    t: jax.Array


@struct.dataclass
class Observation:
    """pose int32[K, 3]; state_index int32[K] = (r * W + c) * n_dirs + d (the tabular state);
    image float32[K, H/pool, W/pool, 4] (rich only): pooled obstacle fraction, team coverage
    fraction, own coverage fraction, own position; vector float32[K, 6] (rich only):
    r/(H-1), c/(W-1), sin(theta), cos(theta), C(s), O(s)."""

    pose: jax.Array
    state_index: jax.Array
    image: jax.Array | None = None
    vector: jax.Array | None = None


@dataclasses.dataclass(frozen=True)
class LidarEnv:
    config: EnvConfig = EnvConfig()

    # ------------------------------------------------------------ params

    def make_params(self, grid, table=None, start=None, reward: rw.RewardParams = rw.RewardParams()) -> EnvParams:
        """Validated params for one map. Builds the visibility table when ``use_table`` and none is given."""
        cfg = self.config
        grid = check_grid(grid)
        if grid.shape != (cfg.height, cfg.width):
            raise ValueError(f"grid shape must be ({cfg.height}, {cfg.width}) for this config, got {grid.shape}")
        n_free = int((~grid).sum())
        if cfg.n_agents > n_free:
            raise ValueError(f"n_agents must be in [1, {n_free}] (the number of free cells), got {cfg.n_agents}")
        reward.validate()
        rows = cfg.height * cfg.width * cfg.sensor.n_dirs
        if not cfg.use_table:
            table = jnp.zeros((0, cfg.n_words), jnp.uint32)
        elif table is None:
            table = jax.jit(visibility_table, static_argnums=1)(grid, cfg.sensor)
        elif tuple(table.shape) != (rows, cfg.n_words) or table.dtype != jnp.uint32:
            raise ValueError(f"table must be uint32[{rows}, {cfg.n_words}], got {table.dtype}{tuple(table.shape)}")
        if start is None:
            start = np.zeros((cfg.n_agents, 3), np.int32)
            if cfg.start == "fixed":
                raise ValueError("start poses are required when config.start == 'fixed'")
        else:
            start = self._check_start(grid, start)
        return EnvParams(
            grid=jnp.asarray(grid), table=jnp.asarray(table), n_free=jnp.int32(n_free),
            free_cells=jnp.asarray(np.argsort(grid.reshape(-1), kind="stable"), jnp.int32),
            start=jnp.asarray(start, jnp.int32), reward=reward, table_offset=jnp.int32(0),
        )

    def _check_start(self, grid, start):
        cfg = self.config
        start = np.asarray(start)
        if start.shape != (cfg.n_agents, 3):
            raise ValueError(f"start must have shape ({cfg.n_agents}, 3), got {start.shape}")
        for k, (name, hi) in enumerate((("start row", cfg.height - 1), ("start column", cfg.width - 1), ("start heading", cfg.sensor.n_dirs - 1))):
            if (start[:, k] < 0).any() or (start[:, k] > hi).any():
                raise ValueError(f"{name} must be in [0, {hi}], got {start[:, k].tolist()}")
        if grid[start[:, 0], start[:, 1]].any():
            raise ValueError("start poses must lie on free cells")
        return start

    # ------------------------------------------------------------ core

    def visible_masks(self, pose: jax.Array, params: EnvParams) -> jax.Array:
        """uint32[K, n_words]: the bit-packed visible sets of poses int32[K, 3]."""
        cfg = self.config
        if cfg.use_table:
            return params.table[pose_index(pose, cfg.width, cfg.sensor.n_dirs) + params.table_offset]
        masks = jax.vmap(lambda p: _visible_mask(params.grid, p, cfg.sensor))(pose)
        return pack_bits(masks.reshape(cfg.n_agents, -1))

    def state_from_pose(self, pose: jax.Array, params: EnvParams, t=0) -> EnvState:
        """The state of sensors at poses int32[K, 3] after t steps (coverage and overlap computed)."""
        masks = self.visible_masks(pose, params)
        c, o = rw.coverage_and_overlap(masks, params.n_free)
        return EnvState(pose=pose, coverage=c, overlap=o, t=jnp.asarray(t, jnp.int32))

    def sample_start(self, key: jax.Array, params: EnvParams) -> jax.Array:
        """int32[K, 3]: K distinct free cells (uniform without replacement) and uniform headings.

        Floyd's algorithm draws a uniform K-subset of the n_free free cells with K draws (not one
        per cell), then a random permutation assigns the subset to the agents.
        """
        cfg = self.config
        k = cfg.n_agents
        keys = jax.random.split(key, k + 2)
        chosen = []
        for i in range(k):
            top = params.n_free - k + i  # draw from [0, top]
            t = jax.random.randint(keys[i], (), 0, top + 1)
            dup = jnp.any(jnp.stack([t == c for c in chosen])) if chosen else jnp.bool_(False)
            chosen.append(jnp.where(dup, top, t))
        order = jax.random.permutation(keys[k], k)
        cells = params.free_cells[jnp.stack(chosen)[order]]
        d = jax.random.randint(keys[k + 1], (k,), 0, cfg.sensor.n_dirs)
        return jnp.stack([cells // cfg.width, cells % cfg.width, d], axis=-1).astype(jnp.int32)

    def reset(self, key: jax.Array, params: EnvParams) -> tuple[Observation, EnvState]:
        pose = self.sample_start(key, params) if self.config.start == "random" else params.start
        state = self.state_from_pose(pose, params, 0)
        return self.observe(state, params), state

    def step(self, key: jax.Array, state: EnvState, actions: jax.Array, params: EnvParams):
        """One joint step. actions int32[K]. Returns (obs, state, reward float32, terminated bool,
        truncated bool, info dict). The key is unused (transitions are deterministic) but kept for
        the gymnax signature. No automatic reset: call ``reset`` when ``truncated``."""
        del key
        cfg = self.config
        if not isinstance(actions, jax.core.Tracer):
            a = np.asarray(actions)
            if a.shape != (cfg.n_agents,):
                raise ValueError(f"actions must have shape ({cfg.n_agents},), got {a.shape}")
            if (a < 0).any() or (a >= N_ACTIONS).any():
                raise ValueError(f"actions must be in [0, {N_ACTIONS - 1}], got {a.tolist()}")
        actions = jnp.asarray(actions, jnp.int32)
        known = (actions >= 0) & (actions < N_ACTIONS)
        a = jnp.where(known, actions, STAY)
        target = state.pose[:, :2] + jnp.asarray(_DELTA)[a]
        inside = (target[:, 0] >= 0) & (target[:, 0] < cfg.height) & (target[:, 1] >= 0) & (target[:, 1] < cfg.width)
        cell = jnp.clip(target[:, 0], 0, cfg.height - 1) * cfg.width + jnp.clip(target[:, 1], 0, cfg.width - 1)
        is_move = a < 8
        valid_move = is_move & inside & ~params.grid.reshape(-1)[cell]
        invalid = (is_move & ~valid_move) | ~known
        rotated = (a == ROTATE_POS) | (a == ROTATE_NEG)
        rc = jnp.where(valid_move[:, None], target, state.pose[:, :2])
        d = (state.pose[:, 2] + jnp.asarray(_TURN)[a]) % cfg.sensor.n_dirs
        new_pose = jnp.concatenate([rc, d[:, None]], axis=-1).astype(jnp.int32)

        new_state = self.state_from_pose(new_pose, params, state.t + 1)
        xi, collided = rw.colliding_pairs(rc)
        r = rw.team_reward(
            new_state.coverage - state.coverage, new_state.overlap, valid_move, rotated, invalid, collided, rc, params.reward
        )
        terminated = jnp.bool_(False)
        truncated = new_state.t >= cfg.episode_len
        info = {
            "coverage": new_state.coverage,
            "overlap": new_state.overlap,
            "n_invalid": jnp.sum(invalid).astype(jnp.int32),
            "n_colliding_pairs": xi,
        }
        return self.observe(new_state, params), new_state, r, terminated, truncated, info

    # ------------------------------------------------------------ observations

    def observe(self, state: EnvState, params: EnvParams) -> Observation:
        cfg = self.config
        idx = pose_index(state.pose, cfg.width, cfg.sensor.n_dirs)
        if cfg.obs_kind == "pose":
            return Observation(pose=state.pose, state_index=idx)
        h, w, p = cfg.height, cfg.width, cfg.obs_pool
        hp, wp = h // p, w // p

        def pool(cells):  # bool[..., H * W] -> float32[..., H/p, W/p]: fraction set per block
            # integer block sums (not pooling matmuls: those were 20x slower per env copy)
            blocks = cells.reshape(cells.shape[:-1] + (hp, p, wp, p))
            return jnp.sum(blocks, axis=(-3, -1), dtype=jnp.int32).astype(jnp.float32) * (1.0 / (p * p))

        masks = self.visible_masks(state.pose, params)  # (K, words)
        team = jax.lax.reduce(masks, jnp.uint32(0), jax.lax.bitwise_or, (0,))
        own = pool(unpack_bits(masks, h * w))  # (K, hp, wp)
        shared = pool(jnp.stack([params.grid.reshape(-1), unpack_bits(team, h * w)]))  # (2, hp, wp)
        # own position, one-hot over pooled blocks (comparisons, not a scatter: cheap under vmap)
        here = (jnp.arange(hp)[None, :, None] == (state.pose[:, 0] // p)[:, None, None]) & (
            jnp.arange(wp)[None, None, :] == (state.pose[:, 1] // p)[:, None, None]
        )
        image = jnp.concatenate(
            [jnp.broadcast_to(jnp.moveaxis(shared, 0, -1), (cfg.n_agents, hp, wp, 2)), own[..., None], here[..., None].astype(jnp.float32)],
            axis=-1,
        )
        theta = state.pose[:, 2].astype(jnp.float32) * (2 * jnp.pi / cfg.sensor.n_dirs)
        vector = jnp.stack(
            [
                state.pose[:, 0] / max(h - 1, 1),
                state.pose[:, 1] / max(w - 1, 1),
                jnp.sin(theta),
                jnp.cos(theta),
                jnp.broadcast_to(state.coverage, (cfg.n_agents,)),
                jnp.broadcast_to(state.overlap, (cfg.n_agents,)),
            ],
            axis=-1,
        ).astype(jnp.float32)
        return Observation(pose=state.pose, state_index=idx, image=image, vector=vector)


def stack_maps(params: list[EnvParams]) -> tuple[EnvParams, EnvParams]:
    """Several maps of one size as (per-map params with a leading map axis, in_axes for vmap).

    The tables are concatenated into one shared table (not copied per env copy); each map keeps
    its rows through ``table_offset``. Vmap over maps with ``jax.vmap(f, in_axes=axes)``, or pick
    one map inside jit with :func:`select_map`.
    """
    if not params:
        raise ValueError("params must hold at least one map")
    rows = params[0].table.shape[0]
    per_map = jax.tree.map(lambda *x: jnp.stack(x), *[p.replace(table=None) for p in params])
    per_map = per_map.replace(table_offset=jnp.arange(len(params), dtype=jnp.int32) * rows)
    axes = jax.tree.map(lambda _: 0, per_map)  # table stays None: shared, not mapped
    return per_map.replace(table=jnp.concatenate([p.table for p in params], axis=0)), axes


def select_map(stacked: EnvParams, index: jax.Array) -> EnvParams:
    """The params of map ``index`` from :func:`stack_maps` output (the shared table stays whole)."""
    one = jax.tree.map(lambda x: x[index], stacked.replace(table=None))
    return one.replace(table=stacked.table)
