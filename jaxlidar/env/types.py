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
VISIBILITY = ("table", "rays", "runs")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Static environment configuration.

    height, width: grid shape. n_agents: K >= 1. sensor: the static sensor model.
    episode_len: steps before ``truncated`` (T; paper: 800). visibility: where a sensor's visible
    set comes from: "table" looks it up in a precomputed table (a fixed map); "rays" casts rays on
    the fly (a different map per copy, every free cell a target); "runs" reads it from its cell's line of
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
    ``params.agent_model`` says which model each sensor is. Needs a given table (visibility "table").
    """

    height: int = 60
    width: int = 60
    n_agents: int = 4
    sensor: SensorConfig = SensorConfig()
    episode_len: int = 800
    visibility: str = "table"
    obs_kind: str = "pose"
    obs_pool: int = 4
    start: str = "random"
    n_models: int = 1

    def __post_init__(self):
        if not isinstance(self.sensor, SensorConfig):
            raise ValueError(f"sensor must be a SensorConfig, got {type(self.sensor).__name__}")
        if self.visibility not in VISIBILITY:
            raise ValueError(f"visibility must be one of {VISIBILITY}, got {self.visibility!r}")
        if self.visibility == "runs" and self.sensor.beam_step_deg is not None:
            raise ValueError(
                "visibility 'runs' needs the exact line of sight (sensor.beam_step_deg=None), got beam_step_deg="
                f"{self.sensor.beam_step_deg}"
            )
        check_int(self.height, "height", 1)
        check_int(self.width, "width", 1)
        check_int(self.n_agents, "n_agents", 1, self.height * self.width)
        check_int(self.episode_len, "episode_len", 1)
        check_int(self.obs_pool, "obs_pool", 1)
        if self.obs_kind not in OBS_KINDS:
            raise ValueError(f"obs_kind must be one of {OBS_KINDS}, got {self.obs_kind!r}")
        check_int(self.n_models, "n_models", 1)
        if self.n_models > 1 and self.visibility != "table":
            raise ValueError(
                f"n_models > 1 needs a table-backed env (visibility 'table', a table from jaxlidar.sites.build_table), "
                f"got n_models {self.n_models} with visibility {self.visibility!r}"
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
    """Traced parameters of one map (or several stacked, :func:`~jaxlidar.env.stack_maps`): every
    leaf may vary between copies under ``vmap``. The table's rows see target cells only."""

    grid: jax.Array  # bool[H, W]: obstacles
    table: jax.Array  # uint32[config.table_rows, n_words]; [0, n_words] when visibility is not "table"
    n_target: jax.Array  # int32: the cells coverage counts (the denominator of C: every free cell in the paper)
    mount: jax.Array  # bool[H, W]: where a sensor may stand (start, and move to; every free cell by default)
    mount_cells: jax.Array  # int32[H W]: the mountable cells' flat indices first, in increasing order, then the rest
    n_mount: jax.Array  # int32: how many cells are mountable
    agent_model: jax.Array  # int32[K]: each sensor's model (all 0 with one model)
    start: jax.Array  # int32[K, 3]: the start poses where config.start == "fixed"
    reward: rw.RewardParams = rw.RewardParams()  # the weights and the overlap band (Eq. 8-11)
    table_offset: jax.Array = 0  # int32: this map's first row in a table several maps share (stack_maps)
    los: los_runs.LosRuns | None = None  # the map's line of sight as runs where visibility == "runs", else None


@struct.dataclass
class EnvState:
    """One episode's sensors and coverage. Visible sets are not carried: a table lookup is cheaper."""

    pose: jax.Array  # int32[K, 3]: (row, column, heading) of each sensor
    coverage: jax.Array  # float32: C(s), Eq. 2
    overlap: jax.Array  # float32: O(s), Eq. 4
    t: jax.Array  # int32: steps taken this episode
