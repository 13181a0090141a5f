"""Property-based: random malformed input thrown at the validators, configs, map parsers, the
checkpoint loader, the env's entry checks and the sweep's map specs. Each must either accept the
input (and then return something well formed) or raise ValueError; any other exception fails."""

import dataclasses
import string

import hypothesis.strategies as st
import jax
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from experiments import sweep
from jaxlidar import checkpoint
from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.env.reward import RewardParams
from jaxlidar.learners.dqn import DQNConfig
from jaxlidar.learners.iql import IQLConfig
from jaxlidar.maps import RandomMapSpec, load_map, map_from_text
from jaxlidar.validation import check_int, check_real
from jaxlidar.visibility import SensorConfig

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

anything = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.binary(max_size=6),
    st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.just(np.float32(0.5)),
    st.just(np.int64(3)),
    st.just(np.array([1.0, 2.0])),
    st.just(object()),
)


@FUZZ
@given(value=anything, low=st.integers(-5, 5))
def test_check_int_and_check_real_accept_or_raise_value_error(value, low):
    for check in (lambda: check_int(value, "x", low, low + 10), lambda: check_real(value, "x", low, low + 10.0)):
        try:
            out = check()
        except ValueError as exc:
            assert "x" in str(exc)
        else:
            assert isinstance(out, (int, float)) and low <= out <= low + 10


@FUZZ
@given(
    field=st.sampled_from(
        ["height", "n_agents", "episode_len", "obs_pool", "obs_kind", "start", "visibility", "sensor"]
    ),
    value=anything,
)
def test_env_config_fields_accept_or_raise_value_error(field, value):
    try:
        cfg = EnvConfig(**{**dict(height=6, width=6, n_agents=1), field: value})
    except ValueError:
        return
    assert (
        int(cfg.height) == cfg.height >= 1 and cfg.obs_kind in ("pose", "rich") and isinstance(cfg.sensor, SensorConfig)
    )


@FUZZ
@given(config=st.sampled_from([SensorConfig, IQLConfig, DQNConfig, RandomMapSpec]), data=st.data())
def test_learner_and_sensor_configs_accept_or_raise_value_error(config, data):
    field = data.draw(st.sampled_from([f.name for f in dataclasses.fields(config)]))
    try:
        config(**{field: data.draw(anything)})
    except ValueError:
        pass


@FUZZ
@given(field=st.sampled_from([f for f in RewardParams.__dataclass_fields__]), value=anything)
def test_reward_params_validate_accepts_or_raises_value_error(field, value):
    try:
        RewardParams(**{field: value}).validate()
    except ValueError:
        pass


@FUZZ
@given(text=st.text(alphabet="#.\n \t x\x00é", max_size=40))
def test_map_text_parses_to_a_valid_grid_or_raises_value_error(text):
    try:
        grid = map_from_text(text)
    except ValueError:
        return
    assert grid.dtype == np.bool_ and grid.ndim == 2 and not grid.all()


@FUZZ
@given(content=st.binary(max_size=200), suffix=st.sampled_from([".txt", ".map", ".npy", ".NPY", ".npz", ".csv"]))
def test_map_files_of_random_bytes_load_or_raise_value_error(tmp_path, content, suffix):
    path = tmp_path / f"m{suffix}"
    path.write_bytes(content)
    try:
        grid = load_map(path)
    except ValueError as exc:
        assert str(path) in str(exc) or suffix in str(exc)
        return
    assert grid.dtype == np.bool_ and grid.ndim == 2 and not grid.all()


@pytest.fixture(scope="module")
def saved_checkpoint(tmp_path_factory):
    tree = {"q": np.arange(40, dtype=np.float32).reshape(4, 10), "b": np.ones(3, np.int32)}
    path = tmp_path_factory.mktemp("ckpt") / "good.npz"
    checkpoint.save(path, tree, meta={"K": 2})
    return tree, path.read_bytes()


@FUZZ
@given(data=st.data())
def test_damaged_checkpoints_load_identically_or_raise_value_error(tmp_path, saved_checkpoint, data):
    tree, good = saved_checkpoint
    damaged = bytearray(good)
    how = data.draw(st.sampled_from(["flip", "cut", "random"]))
    if how == "flip":
        for i in data.draw(st.lists(st.integers(0, len(good) - 1), min_size=1, max_size=4)):
            damaged[i] ^= data.draw(st.integers(1, 255))
    elif how == "cut":
        damaged = damaged[: data.draw(st.integers(0, len(good) - 1))]
    else:
        damaged = bytearray(data.draw(st.binary(max_size=300)))
    path = tmp_path / "c.npz"
    path.write_bytes(bytes(damaged))
    try:
        back, meta = checkpoint.load(path, tree)
    except ValueError as exc:
        assert str(path) in str(exc)
        return
    # a flip in a part zip does not check (e.g. a file comment) may leave the content intact
    assert meta == {"K": 2} and all(np.array_equal(back[k], tree[k]) for k in tree)


@pytest.fixture(scope="module")
def small_env():
    env = LidarEnv(EnvConfig(height=5, width=5, n_agents=2, sensor=SensorConfig(n_dirs=4, fov_deg=90.0), episode_len=3))
    grid = np.zeros((5, 5), bool)
    grid[1, 1] = True
    params = env.make_params(grid)
    _, state = env.reset(jax.random.key(0), params)
    return env, params, state


poses = st.one_of(
    st.lists(st.lists(st.integers(-3, 8), min_size=3, max_size=3), min_size=1, max_size=3).map(np.array),
    st.lists(st.lists(st.floats(-2, 6) | st.just(float("nan")), min_size=3, max_size=3), min_size=2, max_size=2).map(
        np.array
    ),
    anything,
)
actions = st.one_of(
    st.lists(st.integers(-2, 12), min_size=1, max_size=3).map(np.array),
    st.lists(st.floats(allow_nan=True), min_size=2, max_size=2).map(np.array),
    anything,
)


@FUZZ
@given(pose=poses, action=actions)
def test_state_from_pose_and_step_accept_valid_input_or_raise_value_error(small_env, pose, action):
    env, params, state = small_env
    grid = np.asarray(params.grid)
    for make in (lambda: env.state_from_pose(pose, params), lambda: env.step(None, state, action, params)[1]):
        try:
            new = make()
        except ValueError:
            continue
        p = np.asarray(new.pose)
        assert p.shape == (2, 3) and (p >= 0).all() and (p[:, :2] < 5).all() and not grid[p[:, 0], p[:, 1]].any()
        assert 0.0 < float(new.coverage) <= 1.0


@FUZZ
@given(
    spec=st.one_of(
        st.text(alphabet=string.ascii_letters + string.digits + ":-_./", max_size=20),
        st.builds(
            lambda k, a: f"{k}:{a}",
            st.sampled_from(["paper", "random-train", "random-test", "file", "nope"]),
            st.text(alphabet=string.digits + ":-x", max_size=8),
        ),
    )
)
def test_sweep_map_specs_resolve_or_raise_value_error(spec):
    if spec.startswith(("random-train:", "random-test:")) and spec.count(":") == 2:
        parts = spec.split(":")[1:]
        if all(p.isdigit() for p in parts) and int(parts[0]) <= 64:
            return  # a valid spec draws a 60 x 60 map in JAX: valid input, not what this test is about
    try:
        grid = sweep.resolve_map(spec)
    except ValueError as exc:
        assert spec in str(exc) or "map file" in str(exc)
        return
    assert grid.dtype == np.bool_ and grid.ndim == 2


def test_the_fuzzed_checkpoint_is_a_real_one(saved_checkpoint, tmp_path):
    """The property above starts from a loadable file (else it would test nothing)."""
    tree, good = saved_checkpoint
    (tmp_path / "g.npz").write_bytes(good)
    back, meta = checkpoint.load(tmp_path / "g.npz", tree)
    assert meta == {"K": 2} and sorted(back) == sorted(tree)
    assert good[:2] == b"PK"  # a zip archive
