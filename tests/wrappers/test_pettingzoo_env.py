"""The PettingZoo adapter passes PettingZoo's own API test and steps like the JAX env; render gives RGB."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("pettingzoo")  # an optional extra; `make test` installs it through [dev]

from pettingzoo.test import parallel_api_test  # noqa: E402

from jaxlidar.env import EnvConfig, LidarEnv  # noqa: E402
from jaxlidar.env.render import render  # noqa: E402
from jaxlidar.wrappers.pettingzoo_env import LidarParallelEnv  # noqa: E402
from tests.helpers import random_grid  # noqa: E402


@pytest.mark.parametrize("obs_kind", ["pose", "rich"])
def test_parallel_api(rng, obs_kind):
    env = LidarParallelEnv(
        random_grid(rng, (12, 12), 0.2),
        n_agents=3,
        episode_len=25,
        obs_kind=obs_kind,
        obs_pool=3,
        render_mode="rgb_array",
    )
    parallel_api_test(env, num_cycles=60)


def test_steps_match_the_jax_env_and_episodes_truncate(rng):
    grid = random_grid(rng, (12, 12), 0.2)
    pz = LidarParallelEnv(grid, n_agents=2, episode_len=5)
    obs, _ = pz.reset(seed=3)
    jenv = LidarEnv(EnvConfig(height=12, width=12, n_agents=2, episode_len=5))
    params = jenv.make_params(grid)
    _, k = jax.random.split(jax.random.key(3))
    _, state = jenv.reset(k, params)
    assert [obs[a].tolist() for a in pz.agents] == np.asarray(state.pose).tolist()
    for t in range(5):
        actions = {a: (t + i) % 11 for i, a in enumerate(pz.agents)}
        obs, rewards, terms, truncs, infos = pz.step(actions)
        _, state, r, _, trunc, _ = jenv.step(None, state, np.array(list(actions.values()), np.int32), params)
        assert [obs[a].tolist() for a in obs] == np.asarray(state.pose).tolist()
        assert all(v == pytest.approx(float(r)) for v in rewards.values())
        assert all(v == bool(trunc) for v in truncs.values())
    assert pz.agents == [] and bool(trunc)
    with pytest.raises(RuntimeError, match="reset"):
        pz.step({"lidar_0": 0, "lidar_1": 0})


def test_bad_actions_and_render(rng):
    pz = LidarParallelEnv(random_grid(rng, (12, 12), 0.2), n_agents=2, episode_len=5, render_mode="rgb_array")
    pz.reset(seed=0)
    with pytest.raises(ValueError, match="missing"):
        pz.step({"lidar_0": 0})
    with pytest.raises(ValueError, match="actions must be in"):
        pz.step({"lidar_0": 0, "lidar_1": 11})
    img = pz.render()
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8 and img.std() > 0
    with pytest.raises(ValueError, match="render_mode"):
        LidarParallelEnv(np.zeros((6, 6), bool), n_agents=1, render_mode="human")


def test_render_shows_obstacles_and_coverage(rng):
    env = LidarEnv(EnvConfig(height=10, width=10, n_agents=1))
    grid = np.zeros((10, 10), bool)
    grid[:, :5] = True  # left half obstacle
    params = env.make_params(grid)
    state = env.state_from_pose(np.array([[5, 7, 0]], np.int32), params)
    img = render(env, state, params, size_px=200)
    assert img.shape == (200, 200, 3)
    left, right = img[60:180, 20:80].mean(), img[60:180, 120:180].mean()
    assert left < 80 < right  # dark obstacles on the left, light free/covered cells on the right
    with pytest.raises(ValueError, match="size_px"):
        render(env, state, params, size_px=10)
    with pytest.raises(ValueError, match="one unbatched state"):
        render(env, jax.tree.map(lambda x: x[None], state), params)


def test_unknown_agents_and_non_integer_actions_are_refused(rng):
    env = LidarParallelEnv(random_grid(rng, (6, 6), 0.1), n_agents=2, episode_len=5)
    env.reset(seed=0)
    ok = {"lidar_0": 10, "lidar_1": np.int64(10)}
    env.step(
        {"lidar_0": jnp.int32(10), "lidar_1": jnp.argmax(jnp.arange(11))}
    )  # a JAX policy's actions are integers too
    for bad, match in (
        ({**ok, "lidar_7": 0}, r"unknown \['lidar_7'\]"),
        ({"lidar_0": 10}, r"missing \['lidar_1'\]"),
        ({**ok, "lidar_0": 2.7}, "action of lidar_0 must be an integer"),
        ({**ok, "lidar_0": float("nan")}, "action of lidar_0 must be an integer"),
        ({**ok, "lidar_1": True}, "action of lidar_1 must be an integer"),
        ({**ok, "lidar_1": "3"}, "action of lidar_1 must be an integer"),
        ([10, 10], "actions must be a dict"),
    ):
        with pytest.raises(ValueError, match=match):
            env.step(bad)
    env.step(ok)  # still usable after the refusals
