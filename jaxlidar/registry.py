"""An open registry of named, versioned env settings (jumanji / gymnax style):

    env, params = jaxlidar.make("LidarPlacement-Paper4obs-K4-v0")
    env, params = jaxlidar.make("LidarPlacement-Paper4obs-K4-v0", obs_kind="rich", episode_len=200)
    jaxlidar.register("MyHall-K3-v0", lambda: my_grid, EnvConfig(height=40, width=80, n_agents=3))

An id names a map and a setting; its version changes whenever either would (a new map, other
defaults), so a published id always means the same env. Overrides are :class:`EnvConfig` fields
(not the map's height and width) and ``reward`` (a :class:`~jaxlidar.env.reward.RewardParams`);
random-map ids also take ``map_index``. Anything else, and any id not registered, is a
ValueError that lists what exists.

Registered here: the paper's three evaluation maps for K = 1..5
(``LidarPlacement-Paper{1,2,4}obs-K{K}-v0``), the zero-shot protocol's random test maps
(``LidarPlacement-ZeroShotTest{1,2,4}obs-K{K}-v0``, map ``map_index`` of
:func:`jaxlidar.maps.zero_shot_map`, the same map the protocol and ``random-test:N:I`` use), and
the three example sites with the sensors and mount rule of the README's plans
(``LidarPlacement-SiteOffice-K3-v0``, ``-SiteWarehouse-K4-v0``, ``-SiteIntersection-K3-v0``,
:mod:`jaxlidar.sites.example_sites`): mixed sensor models, sensors only on mountable cells (the env has
no spacing rule). Their table is built by ``make`` (seconds); site ids take the overrides
``episode_len``, ``obs_kind``, ``obs_pool``, ``start`` and ``reward``.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable

import numpy as np

from jaxlidar.env import EnvConfig, EnvParams, LidarEnv
from jaxlidar.env import reward as rw
from jaxlidar.maps import PAPER_SIZE, paper_map, zero_shot_map
from jaxlidar.validation import check_grid, check_int

ID_PATTERN = re.compile(r"^[A-Za-z][A-Za-z0-9_.]*(-[A-Za-z0-9_.]+)*-v[0-9]+$")
CONFIG_FIELDS = tuple(f.name for f in dataclasses.fields(EnvConfig) if f.name not in ("height", "width"))


@dataclasses.dataclass(frozen=True)
class EnvSpec:
    """One registered setting: ``grid(map_index)`` gives its bool[H, W] map (``random_maps``:
    whether map_index selects among many; otherwise it must be 0), ``config`` its defaults."""

    env_id: str
    grid: Callable[[int], np.ndarray]
    config: EnvConfig
    description: str = ""
    random_maps: bool = False
    site: Callable[[], object] | None = None  # a site id: its placement problem (jaxlidar.sites.SiteProblem)


SITE_OVERRIDES = ("episode_len", "obs_kind", "obs_pool", "start", "reward")


_REGISTRY: dict[str, EnvSpec] = {}


def register(
    env_id: str,
    grid: Callable[[int], np.ndarray] | Callable[[], np.ndarray],
    config: EnvConfig,
    description: str = "",
    random_maps: bool = False,
    overwrite: bool = False,
) -> EnvSpec:
    """Adds ``env_id`` (``Name-vN``). ``grid`` is called when the env is made: with no argument,
    or with ``map_index`` when ``random_maps``. An id already registered is refused unless
    ``overwrite`` (a new setting deserves a new version, not a changed old one)."""
    if not isinstance(env_id, str) or not ID_PATTERN.match(env_id):
        raise ValueError(
            f"env_id must look like 'Name-v0' (letters, digits, '-', '_', '.', ending in -v<N>), got {env_id!r}"
        )
    if not callable(grid):
        raise ValueError(f"grid must be a callable returning the map, got {type(grid).__name__}")
    if not isinstance(config, EnvConfig):
        raise ValueError(f"config must be an EnvConfig, got {type(config).__name__}")
    if env_id in _REGISTRY and not overwrite:
        raise ValueError(
            f"env_id {env_id!r} is already registered; register a new version (e.g. -v{_next_version(env_id)}) "
            "or pass overwrite=True"
        )
    spec = EnvSpec(env_id, grid if random_maps else (lambda _index, g=grid: g()), config, description, random_maps)
    _REGISTRY[env_id] = spec
    return spec


def registered_environments() -> list[str]:
    """Every registered id, sorted."""
    return sorted(_REGISTRY)


def spec(env_id: str) -> EnvSpec:
    if env_id not in _REGISTRY:
        raise ValueError(f"unknown env_id {env_id!r}; registered: {', '.join(registered_environments())}")
    return _REGISTRY[env_id]


def make(env_id: str, **overrides) -> tuple[LidarEnv, EnvParams]:
    """(env, params) of a registered setting, with ``overrides`` (EnvConfig fields, ``reward``,
    and ``map_index`` for random-map ids) applied; every value is checked before the table is built."""
    s = spec(env_id)
    if s.site is not None:
        return _make_site(s, overrides)
    allowed = CONFIG_FIELDS + ("reward",) + (("map_index",) if s.random_maps else ())
    unknown = sorted(set(overrides) - set(allowed))
    if unknown:
        fixed = (
            " (the map, and so its height and width, is fixed by the id)" if {"height", "width"} & set(unknown) else ""
        )
        raise ValueError(f"unknown override(s) {unknown} for {env_id!r}; allowed: {', '.join(allowed)}{fixed}")
    map_index = check_int(overrides.pop("map_index", 0), "map_index", 0)
    reward = overrides.pop("reward", rw.RewardParams())
    config = dataclasses.replace(s.config, **overrides)  # EnvConfig checks every field
    grid = check_grid(s.grid(map_index), f"the map of {env_id!r}")
    if grid.shape != (config.height, config.width):
        raise ValueError(f"{env_id!r} made a {grid.shape} map, but its config is {config.height} x {config.width}")
    env = LidarEnv(config)
    return env, env.make_params(grid, reward=reward)


def _make_site(s: EnvSpec, overrides: dict) -> tuple[LidarEnv, EnvParams]:
    from jaxlidar import sites
    from jaxlidar.sites import learners

    unknown = sorted(set(overrides) - set(SITE_OVERRIDES))
    if unknown:
        raise ValueError(
            f"unknown override(s) {unknown} for {s.env_id!r}; allowed: {', '.join(SITE_OVERRIDES)} (the site fixes "
            f"its map, sensors and rules)"
        )
    config = dataclasses.replace(s.config, **{k: v for k, v in overrides.items() if k != "reward"})  # checks the fields
    reward = overrides.get("reward", rw.RewardParams())
    problem = s.site()
    residual, targets = sites.residual_table(problem, sites.build_table(problem))
    return learners.site_env(
        problem,
        residual,
        targets,
        obs_kind=config.obs_kind,
        episode_len=config.episode_len,
        reward=reward,
        obs_pool=config.obs_pool,
        start=config.start,
    )


def _next_version(env_id: str) -> int:
    return int(env_id.rsplit("-v", 1)[1]) + 1


def _register_defaults():
    square = dict(height=PAPER_SIZE, width=PAPER_SIZE)
    for n in (1, 2, 4):
        for k in range(1, 6):
            register(
                f"LidarPlacement-Paper{n}obs-K{k}-v0",
                lambda n=n: paper_map(n),
                EnvConfig(n_agents=k, **square),
                description=f"the paper's 60 x 60 evaluation map with {n} obstacle(s), K = {k}, its sensor and "
                "episode length",
            )
            register(
                f"LidarPlacement-ZeroShotTest{n}obs-K{k}-v0",
                lambda i, n=n: zero_shot_map("test", n, i),
                EnvConfig(n_agents=k, **square),
                random_maps=True,
                description=f"zero-shot test map map_index ({n} obstacle(s) of sides 6-18), K = {k}",
            )
    _register_sites()


def _register_sites():
    from jaxlidar import sites
    from jaxlidar.sites import example_sites

    for name, rules in example_sites.RULES.items():
        k = sum(n for _, n in rules.sensors)
        site = example_sites.EXAMPLES[name]()  # milliseconds: rectangles drawn, then resampled
        h, w = (sites.resample(site, rules.cell) if rules.cell is not None else site).shape
        config = EnvConfig(height=h, width=w, n_agents=k, n_models=len(rules.sensors), obs_pool=min(6, max(h, w)))
        env_id = f"LidarPlacement-Site{name.capitalize()}-K{k}-v0"
        spec_ = EnvSpec(
            env_id,
            lambda _index: None,
            config,
            f"the {name} example site, {rules.flags()} (no spacing in the env)",
            site=lambda name=name: example_sites.problem(name),
        )
        _REGISTRY[env_id] = spec_


_register_defaults()
