"""jaxlidar.make and the open registry: the paper's ids are the paper's maps and settings,
overrides reach the env, and every bad id or override is a ValueError listing what exists."""

import jax
import numpy as np
import pytest

import jaxlidar
from jaxlidar import registry
from jaxlidar.env import EnvConfig
from jaxlidar.env.reward import RewardParams
from jaxlidar.maps import paper_map, zero_shot_maps
from jaxlidar.visibility import SensorConfig, visibility_table


def test_the_paper_ids_are_the_paper_maps_with_k_sensors_and_the_paper_settings():
    ids = [f"LidarPlacement-Paper{n}obs-K{k}-v0" for n in (1, 2, 4) for k in range(1, 6)]
    assert set(ids) <= set(jaxlidar.registered_environments())
    for env_id in ids:
        n, k = int(env_id.split("Paper")[1][0]), int(env_id.split("-K")[1][0])
        env, params = jaxlidar.make(env_id, visibility="rays")
        np.testing.assert_array_equal(np.asarray(params.grid), paper_map(n))
        cfg = env.config
        assert (cfg.n_agents, cfg.height, cfg.width, cfg.episode_len) == (k, 60, 60, 800)
        assert (cfg.sensor.n_dirs, cfg.sensor.fov_deg, cfg.obs_kind, cfg.start) == (24, 70.4, "pose", "random")


def test_zero_shot_ids_are_the_protocol_s_test_maps():
    protocol_maps = zero_shot_maps("test", 4, 3)  # the maps the zero-shot protocol evaluates on
    for i in (0, 2):
        _, params = jaxlidar.make("LidarPlacement-ZeroShotTest4obs-K2-v0", map_index=i, visibility="rays")
        np.testing.assert_array_equal(np.asarray(params.grid), protocol_maps[i])
    _, first = jaxlidar.make("LidarPlacement-ZeroShotTest4obs-K2-v0", visibility="rays")  # map_index 0 by default
    np.testing.assert_array_equal(np.asarray(first.grid), protocol_maps[0])


def test_overrides_reach_the_env_and_the_params():
    band = RewardParams(band_low=0.1, band_high=0.2)
    env, params = jaxlidar.make(
        "LidarPlacement-Paper1obs-K2-v0",
        visibility="rays",
        obs_kind="rich",
        obs_pool=6,
        episode_len=50,
        start="random",
        reward=band,
    )
    assert (env.config.obs_kind, env.config.obs_pool, env.config.episode_len, env.config.n_agents) == ("rich", 6, 50, 2)
    assert float(params.reward.band_low) == pytest.approx(0.1) and float(params.reward.band_high) == pytest.approx(0.2)
    env, _ = jaxlidar.make(
        "LidarPlacement-Paper1obs-K2-v0", visibility="rays", n_agents=5, sensor=SensorConfig(n_dirs=8, fov_deg=90.0)
    )
    assert env.config.n_agents == 5 and env.config.sensor.n_dirs == 8


@pytest.mark.parametrize(
    "env_id, overrides, match",
    [
        (
            "LidarPlacement-Paper9obs-K4-v0",
            {},
            r"unknown env_id 'LidarPlacement-Paper9obs-K4-v0'; registered: .*LidarPlacement-Paper4obs-K4-v0",
        ),
        (
            "LidarPlacement-Paper4obs-K4-v0",
            dict(n_agent=3),
            r"unknown override\(s\) \['n_agent'\] .*allowed: n_agents, sensor",
        ),
        ("LidarPlacement-Paper4obs-K4-v0", dict(height=30), r"\['height'\].*fixed by the id"),
        ("LidarPlacement-Paper4obs-K4-v0", dict(map_index=1), r"unknown override\(s\) \['map_index'\]"),
        ("LidarPlacement-Paper4obs-K4-v0", dict(n_agents=0), r"n_agents must be in \[1, 3600\], got 0"),
        ("LidarPlacement-Paper4obs-K4-v0", dict(obs_kind="image"), r"obs_kind must be one of"),
        ("LidarPlacement-Paper4obs-K4-v0", dict(reward={"w_move": 0.1}), r"reward must be a RewardParams, got dict"),
        ("LidarPlacement-ZeroShotTest1obs-K1-v0", dict(map_index=-1), r"map_index must be"),
        ("LidarPlacement-ZeroShotTest1obs-K1-v0", dict(map_index=1.5), r"map_index must be"),
    ],
)
def test_bad_ids_and_overrides_are_refused_naming_what_exists(env_id, overrides, match):
    with pytest.raises(ValueError, match=match):
        jaxlidar.make(env_id, **overrides)


def test_the_registry_is_open_and_an_id_is_never_silently_redefined(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))  # this test's additions vanish after it
    hall = np.zeros((4, 6), bool)
    hall[1, 2:4] = True
    jaxlidar.register("Hall-K2-v0", lambda: hall, EnvConfig(height=4, width=6, n_agents=2, episode_len=10))
    assert "Hall-K2-v0" in jaxlidar.registered_environments()
    env, params = jaxlidar.make("Hall-K2-v0")
    np.testing.assert_array_equal(np.asarray(params.grid), hall)
    assert env.config.n_agents == 2  # and the table is the map's, built by make
    np.testing.assert_array_equal(np.asarray(params.table), np.asarray(visibility_table(hall, SensorConfig())))
    with pytest.raises(ValueError, match=r"'Hall-K2-v0' is already registered; register a new version \(e.g. -v1\)"):
        jaxlidar.register("Hall-K2-v0", lambda: hall, EnvConfig(height=4, width=6))
    jaxlidar.register("Hall-K2-v0", lambda: hall, EnvConfig(height=4, width=6, n_agents=3), overwrite=True)
    assert jaxlidar.make("Hall-K2-v0", visibility="rays")[0].config.n_agents == 3
    jaxlidar.register("Wrong-v0", lambda: hall, EnvConfig(height=5, width=6))
    with pytest.raises(ValueError, match=r"'Wrong-v0' made a \(4, 6\) map, but its config is 5 x 6"):
        jaxlidar.make("Wrong-v0")
    jaxlidar.register("Ints-v0", lambda: hall.astype(int), EnvConfig(height=4, width=6))
    with pytest.raises(ValueError, match=r"the map of 'Ints-v0' must have dtype bool"):  # never cast silently
        jaxlidar.make("Ints-v0")
    for bad_id in ("Hall", "Hall-v", "-v0", "Hall v0", 3):
        with pytest.raises(ValueError, match="env_id must look like 'Name-v0'"):
            jaxlidar.register(bad_id, lambda: hall, EnvConfig(height=4, width=6))
    with pytest.raises(ValueError, match="grid must be a callable"):
        jaxlidar.register("Hall-v9", hall, EnvConfig(height=4, width=6))
    with pytest.raises(ValueError, match="config must be an EnvConfig, got dict"):
        jaxlidar.register("Hall-v9", lambda: hall, {"height": 4})


def test_an_unknown_attribute_of_the_package_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'mak'"):
        jaxlidar.mak  # noqa: B018


def test_the_example_sites_are_registered_with_the_readme_s_sensors_and_mount_rule():
    from jaxlidar import sites
    from jaxlidar.sites import example_sites

    ids = {
        "office": "LidarPlacement-SiteOffice-K3-v0",
        "warehouse": "LidarPlacement-SiteWarehouse-K4-v0",
        "intersection": "LidarPlacement-SiteIntersection-K3-v0",
    }
    assert set(ids.values()) <= set(jaxlidar.registered_environments())
    for name, env_id in ids.items():
        assert example_sites.RULES[name].flags() in registry.spec(env_id).description
    assert example_sites.RULES["office"].flags() == (
        "--sensor livox-mid70:2 --sensor vlp16:1 --cell 0.1 --mount near-walls:0.3 --min-spacing 1.5"
    )  # the README's and the Makefile's office command
    with pytest.raises(
        ValueError,
        match=r"unknown override\(s\) \['n_agents'\] .*allowed: episode_len, obs_kind, obs_pool, start, "
        r"reward \(the site fixes its map, sensors and rules\)",
    ):
        jaxlidar.make(ids["intersection"], n_agents=2)
    env, params = jaxlidar.make(ids["intersection"], obs_kind="rich", episode_len=50)
    cfg = env.config
    assert (cfg.height, cfg.width, cfg.n_agents, cfg.n_models, cfg.episode_len, cfg.obs_pool) == (80, 80, 3, 2, 50, 6)
    assert np.asarray(params.agent_model).tolist() == [0, 1, 1]  # one Ouster OS1, two Livox Avia
    site = sites.resample(example_sites.intersection(), 0.2)
    grid = site.obstacles()
    np.testing.assert_array_equal(np.asarray(params.grid), grid)
    # mountable: free cells within 0.4 m = 2 cells of a wall cell's centre, by brute force
    walls = np.argwhere(grid)
    near = np.array(
        [[not grid[r, c] and bool((((walls - (r, c)) ** 2).sum(1) <= 4).any()) for c in range(80)] for r in range(80)]
    )
    np.testing.assert_array_equal(np.asarray(params.mount), near)
    assert int(params.n_target) == int((~grid).sum())  # every free cell is a target
    obs, state = env.reset(jax.random.key(0), params)
    assert obs.image.shape == (3, 14, 14, 4) and near[np.asarray(state.pose)[:, 0], np.asarray(state.pose)[:, 1]].all()
    assert sites.site_table_bytes(example_sites.problem("intersection")) == params.table.size * 4
