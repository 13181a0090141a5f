"""The env's static config and its two pytrees: :class:`EnvConfig` (hashable: shapes, sensor
model, episode length, observation kind), :class:`EnvParams` (a map, its visible sets and the
reward weights, every leaf traced) and :class:`EnvState` (one episode's sensors and coverage)."""

from __future__ import annotations

import dataclasses

import jax
from flax import struct

from jaxlidar.env import reward as rw
from jaxlidar.validation import check_int
from jaxlidar.visibility import SensorConfig, los_runs
from jaxlidar.visibility.bits import n_words

OBS_KINDS = ("pose", "rich")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Static environment configuration.

    height, width: grid shape. n_agents: K >= 1. sensor: the static sensor model.
    episode_len: steps before ``truncated`` (T; paper: 800). use_table: look visible sets up in a
    precomputed table (fixed map) instead of ray casting on the fly (a different map per copy).
    los_runs (with ``use_table=False``): read each sensor's visible set from its cell's line of
    sight, kept as runs of cells in sight (:mod:`jaxlidar.visibility.los_runs`, built once per map by
    ``make_params``), instead of casting rays each step: the same sets, for maps past the table's
    reach (it holds the runs, 8 bytes each, and builds each set a word of cells at a time; one map
    per params, whose arrays are as long as its runs, so each map compiles its own
    step, and :func:`stack_maps` takes only copies of one map's params; a target allowed; one
    sensor model; exact line of sight).
    obs_kind: "pose" (own pose, for tabular IQL) or "rich" (adds a pooled image, for DQN).
    obs_pool: side of the square pooling window of the rich image, <= max(H, W); where it does not
    divide H or W the last blocks reach past the map (:func:`~jaxlidar.env.observation.pooled_fraction`).
    start: "random" (distinct random mountable cells, random headings; seeded) or "fixed" (params.start).
    n_models: sensor models in the table (a site's mixed sensors, :mod:`jaxlidar.sites`): the
    table has ``n_models * n_dirs`` rows per cell, model m's heading d at ``m * n_dirs + d``, and
    ``params.agent_model`` says which model each sensor is. Needs a given table (``use_table``).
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
    n_models: int = 1
    los_runs: bool = False

    def __post_init__(self):
        if not isinstance(self.sensor, SensorConfig):
            raise ValueError(f"sensor must be a SensorConfig, got {type(self.sensor).__name__}")
        if not isinstance(self.use_table, bool):
            raise ValueError(f"use_table must be True or False, got {self.use_table!r}")
        if not isinstance(self.los_runs, bool):
            raise ValueError(f"los_runs must be True or False, got {self.los_runs!r}")
        if self.los_runs and (self.use_table or self.sensor.beam_step_deg is not None):
            raise ValueError(
                "los_runs needs use_table=False and the exact line of sight (sensor.beam_step_deg=None), got "
                f"use_table={self.use_table}, beam_step_deg={self.sensor.beam_step_deg}"
            )
        check_int(self.height, "height", 1)
        check_int(self.width, "width", 1)
        check_int(self.n_agents, "n_agents", 1, self.height * self.width)
        check_int(self.episode_len, "episode_len", 1)
        check_int(self.obs_pool, "obs_pool", 1)
        if self.obs_kind not in OBS_KINDS:
            raise ValueError(f"obs_kind must be one of {OBS_KINDS}, got {self.obs_kind!r}")
        check_int(self.n_models, "n_models", 1)
        if self.n_models > 1 and not self.use_table:
            raise ValueError(
                f"n_models > 1 needs a table-backed env (use_table=True, a table from jaxlidar.sites.build_table), "
                f"got n_models {self.n_models} with use_table=False"
            )
        if self.start not in ("random", "fixed"):
            raise ValueError(f"start must be 'random' or 'fixed', got {self.start!r}")
        if self.obs_kind == "rich" and self.obs_pool > max(self.height, self.width):
            raise ValueError(
                f"obs_pool must be in [1, {max(self.height, self.width)}] (the map's longer side), got {self.obs_pool}"
            )

    @property
    def n_words(self) -> int:
        return n_words(self.height * self.width)

    @property
    def table_rows(self) -> int:
        """Rows of one map's table: a row per (cell, model, heading)."""
        return self.height * self.width * self.n_models * self.sensor.n_dirs


@struct.dataclass
class EnvParams:
    """Traced parameters. grid bool[H, W] obstacles; table uint32[config.table_rows, n_words] (or
    [0, n_words] when the env casts rays on the fly), its rows seeing target cells only; n_free
    int32: the cells coverage counts (the denominator of C: every free cell in the paper's setting,
    a site's target cells); mount bool[H, W]: where a sensor may stand (start, and move to; every
    free cell by default); mount_cells int32[H*W]: the mountable cells' flat indices first, in
    increasing order (then the rest); n_mount int32 how many; agent_model int32[K]: each sensor's
    model (all 0 with one model); start int32[K, 3] (used when config.start == 'fixed'); reward:
    :class:`~jaxlidar.env.reward.RewardParams`; table_offset int32: this map's first row in ``table``
    (non-zero when several maps share one stacked table, see :func:`stack_maps`); los: the map's
    :class:`~jaxlidar.visibility.los_runs.LosRuns` where ``config.los_runs`` (else None)."""

    grid: jax.Array
    table: jax.Array
    n_free: jax.Array
    mount: jax.Array
    mount_cells: jax.Array
    n_mount: jax.Array
    agent_model: jax.Array
    start: jax.Array
    reward: rw.RewardParams = rw.RewardParams()
    table_offset: jax.Array = 0
    los: los_runs.LosRuns | None = None


@struct.dataclass
class EnvState:
    """pose int32[K, 3] = (r, c, d); coverage, overlap float32 = C(s), O(s); t int32 steps taken
    this episode. (Visible sets are not carried: a table lookup is cheaper than carrying them.)"""

    pose: jax.Array
    coverage: jax.Array
    overlap: jax.Array
    t: jax.Array
