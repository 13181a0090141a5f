"""The JaxMARL adapter, run the way a JaxMARL user runs it: JaxMARL's own LogWrapper and
CTRolloutManager under jit(vmap), beside our env stepped with the same keys and actions."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("jaxmarl", reason='the JaxMARL adapter is an optional extra: pip install -e ".[jaxmarl]"')
from jaxmarl.wrappers.baselines import CTRolloutManager, LogWrapper  # noqa: E402

from jaxlidar import registry  # noqa: E402
from jaxlidar.env import EnvConfig, LidarEnv  # noqa: E402
from jaxlidar.env.actions import MOVES, N_ACTIONS, STAY  # noqa: E402
from jaxlidar.wrappers.jaxmarl_env import LidarMARLEnv, make  # noqa: E402

# one worker under xdist: JaxMARL's import and the module's env are paid once
pytestmark = pytest.mark.xdist_group("jaxmarl")

ENV_ID = "LidarPlacement-Paper4obs-K2-v0"
EPISODE = 4  # short, so the rollouts below cross JaxMARL's automatic reset


@pytest.fixture(scope="module")
def marl():
    return make(ENV_ID, episode_len=EPISODE, world_state=True)


def test_agents_and_spaces_come_from_the_env_s_own(marl):
    assert marl.agents == ["lidar_0", "lidar_1"] and marl.num_agents == 2 and marl.name == "LidarPlacement"
    assert marl.agent_classes == {"lidar": ["lidar_0", "lidar_1"]}
    own = marl.env.observation_space(marl.params).spaces
    image_size = int(np.prod(own["image"].shape[1:]))
    space = marl.observation_space("lidar_1")
    assert space.shape == (image_size + 6,) == (406,)  # 10 x 10 x 4 image (pool 6), 6 numbers
    np.testing.assert_array_equal(space.low[image_size:], own["vector"].low)
    np.testing.assert_array_equal(space.high[:image_size], 1.0)
    assert marl.action_space("lidar_0").n == N_ACTIONS == 11
    assert marl.world_state_space.shape == (2 * 406,)


def _sample_actions(env, key):
    keys = jax.random.split(key, env.num_agents)
    return {a: env.action_space(a).sample(k) for a, k in zip(env.agents, keys)}


def test_random_rollout_under_log_wrapper_equals_our_env_on_the_same_keys(marl):
    wrapped = LogWrapper(marl)
    n_steps, n_envs = 2 * EPISODE + 1, 2

    def rollout(key):
        key, k0 = jax.random.split(key)
        obs, state = wrapped.reset(k0)

        def one(carry, key):
            state = carry
            k_act, k_step = jax.random.split(key)
            actions = _sample_actions(marl, k_act)
            obs, state, reward, done, info = wrapped.step(k_step, state, actions)
            return state, (
                actions,
                reward["lidar_0"],
                done["__all__"],
                info["coverage"][0],
                info["returned_episode_returns"][0],
                state.env_state.env_state.pose,
            )

        _, out = jax.lax.scan(one, state, jax.random.split(key, n_steps))
        return out

    keys = jax.random.split(jax.random.key(3), n_envs)
    actions, reward, done, coverage, returned, pose = jax.jit(jax.vmap(rollout))(keys)
    np.testing.assert_array_equal(done[:, EPISODE - 1], True)
    np.testing.assert_array_equal(done[:, : EPISODE - 1], False)
    # our env, stepped one env copy at a time with the same keys and actions (JaxMARL resets from
    # the second half of the step key's split when an episode ends)
    env, params = registry.make(ENV_ID, episode_len=EPISODE, obs_kind="rich", obs_pool=6)
    reset, step = jax.jit(env.reset), jax.jit(env.step)
    for b in range(n_envs):
        key, k0 = jax.random.split(keys[b])
        _, state = reset(k0, params)
        ep_return = 0.0
        for t, k in enumerate(jax.random.split(key, n_steps)):
            _, k_step = jax.random.split(k)
            joint = jnp.stack([actions[a][b, t] for a in marl.agents]).astype(jnp.int32)
            _, state, r, _, truncated, info = step(None, state, joint, params)
            assert float(info["coverage"]) == float(coverage[b, t])  # exact: a count over the free cells
            assert float(r) == pytest.approx(float(reward[b, t]), rel=1e-6, abs=1e-7)  # float sums: ulps apart
            ep_return += float(r)
            if bool(truncated):
                assert float(returned[b, t]) == pytest.approx(ep_return, rel=1e-5, abs=1e-6)
                ep_return = 0.0
                _, state = reset(jax.random.split(k_step)[1], params)
            np.testing.assert_array_equal(state.pose, pose[b, t])


def test_ct_rollout_manager_batches_it_with_global_state_and_reward(marl):
    manager = CTRolloutManager(marl, batch_size=4)

    @jax.jit
    def run(key):
        k0, k1, k2 = jax.random.split(key, 3)
        obs, state = manager.batch_reset(k0)
        actions = {a: manager.batch_sample(k, a) for a, k in zip(marl.agents, jax.random.split(k1, 2))}
        return obs, manager.batch_step(k2, state, actions), manager.get_valid_actions(state)

    obs, (obs2, _, reward, done, info), valid = run(jax.random.key(0))
    assert obs["lidar_0"].shape == (4, 406 + 2)  # flat observation + one-hot agent id
    np.testing.assert_array_equal(obs["lidar_1"][:, -2:], np.tile([0.0, 1.0], (4, 1)))
    assert obs2["__all__"].shape == (4, 2 * 406)
    np.testing.assert_allclose(reward["__all__"], 2 * reward["lidar_0"], rtol=1e-6)  # team reward, summed
    assert done["__all__"].shape == (4,) and info["coverage"].shape == (4, 2)
    assert valid["lidar_0"].shape == (4, N_ACTIONS)


def test_available_actions_are_the_moves_the_env_accepts():
    grid = np.zeros((12, 12), bool)
    grid[5:7, 5:7] = True
    env = LidarEnv(EnvConfig(height=12, width=12, n_agents=2, obs_kind="rich", obs_pool=6))
    marl = LidarMARLEnv(env, env.make_params(grid))
    _, state = marl.reset(jax.random.key(0))
    # by hand: a corner sensor cannot move west, north or diagonally out; the one below the
    # obstacle cannot move north into it
    corner_and_below = jnp.array([[0, 0, 0], [7, 5, 3]], jnp.int32)
    state = state.replace(env_state=env.state_from_pose(corner_and_below, marl.params))
    avail = jax.device_get(marl.get_avail_actions(state))
    assert [int(m) for m in np.flatnonzero(~avail["lidar_0"])] == [3, 4, 5, 6, 7]
    blocked = {tuple(d) for d in MOVES[~avail["lidar_1"][:8]]}
    assert blocked == {(-1, 0), (-1, 1)}  # (6, 5) and (6, 6) are obstacle cells
    # and in general: available <=> the env does not count the action invalid
    rng = np.random.default_rng(0)
    free = np.argwhere(~grid)
    poses = jnp.asarray(
        np.stack(
            [
                np.concatenate([free[rng.choice(len(free), 2, replace=False)], rng.integers(0, 24, (2, 1))], 1)
                for _ in range(8)
            ]
        ),
        jnp.int32,
    )  # [8 states, 2 sensors, 3]
    joints = np.full((2 * N_ACTIONS, 2), STAY, np.int32)  # each agent tries each action, the other stays
    joints[np.arange(2 * N_ACTIONS), np.repeat([0, 1], N_ACTIONS)] = np.tile(np.arange(N_ACTIONS), 2)

    @jax.jit
    def check(pose):
        st = state.replace(env_state=env.state_from_pose(pose, marl.params))
        avail = marl.get_avail_actions(st)
        n_invalid = jax.vmap(lambda a: env.step(None, st.env_state, a, marl.params)[5]["n_invalid"])(
            jnp.asarray(joints)
        )
        return jnp.concatenate([avail["lidar_0"], avail["lidar_1"]]), n_invalid

    avail, n_invalid = jax.vmap(check)(poses)
    np.testing.assert_array_equal(avail, n_invalid == 0)
    assert not avail.all()  # some states do have blocked moves


def test_image_observations_and_world_state(marl):
    image = LidarMARLEnv(marl.env, marl.params, obs_kind="image", world_state=True)
    obs, state = image.reset(jax.random.key(1))
    flat = jax.jit(marl.get_obs)(state)
    assert set(obs) == {"lidar_0", "lidar_1", "world_state"}
    assert obs["lidar_0"]["image"].shape == (10, 10, 4) and obs["lidar_0"]["vector"].shape == (6,)
    np.testing.assert_array_equal(
        jnp.concatenate([obs["lidar_1"]["image"].reshape(-1), obs["lidar_1"]["vector"]]), flat["lidar_1"]
    )
    np.testing.assert_array_equal(obs["world_state"], jnp.concatenate([flat["lidar_0"], flat["lidar_1"]]))
    np.testing.assert_array_equal(obs["world_state"], flat["world_state"])
    assert bool(image.observation_space("lidar_0").contains(obs["lidar_0"]))
    assert bool(marl.world_state_space.contains(flat["world_state"]))


def test_bad_arguments_are_refused(marl):
    pose_env = LidarEnv(EnvConfig(n_agents=2))  # the pose observation
    with pytest.raises(ValueError, match="obs_kind='rich'"):
        LidarMARLEnv(pose_env, marl.params)
    with pytest.raises(ValueError, match="obs_kind must be one of"):
        make(ENV_ID, obs_kind="pose")
    with pytest.raises(ValueError, match="world_state must be True or False"):
        make(ENV_ID, world_state=1)
    with pytest.raises(ValueError, match="unknown override"):
        make(ENV_ID, colour="red")


@pytest.mark.e2e
def test_the_ippo_example_trains_on_a_registered_id(capsys):
    """examples/jaxmarl_ippo.py, the JaxMARL-baseline-shaped script, on a tiny budget: two updates
    of 16 envs x 128 steps, episodes of 32 steps, so episodes end and are reported."""
    import re

    from examples import jaxmarl_ippo

    jaxmarl_ippo.main(
        ["--env-id", "LidarPlacement-Paper1obs-K2-v0", "--timesteps", "4096", "--episode-len", "32", "--seeds", "1"]
    )
    out = capsys.readouterr().out
    m = re.search(r"seed 0: mean team return (-?[\d.]+), final coverage ([\d.]+)%", out)
    assert m and np.isfinite(float(m.group(1))) and 0.0 < float(m.group(2)) <= 100.0, out
    assert "1 seed(s) x 4096 env steps: compile" in out
    with pytest.raises(ValueError, match="--timesteps must be at least one update's 2048 env steps"):
        jaxmarl_ippo.main(["--timesteps", "100"])
