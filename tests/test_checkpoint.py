"""Checkpoints: round trip, validation, atomic writes, no pickle."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar import checkpoint
from jaxlidar.learners.dqn import DQNConfig, init_net_params
from jaxlidar.env import EnvConfig, LidarEnv


def test_round_trip_q_table_and_network(tmp_path):
    q = jnp.asarray(np.random.default_rng(0).normal(size=(2, 30, 11)), jnp.float32)
    checkpoint.save(tmp_path / "q.npz", {"q": q}, meta={"alpha": 0.1, "K": 2})
    back, meta = checkpoint.load(tmp_path / "q.npz", {"q": q}, meta={"alpha": 0.1, "K": 2})
    np.testing.assert_array_equal(np.asarray(back["q"]), np.asarray(q))
    assert meta == {"K": 2, "alpha": 0.1}
    env = LidarEnv(EnvConfig(height=12, width=12, n_agents=2, obs_kind="rich", obs_pool=3))
    params = init_net_params(env, DQNConfig(), jax.random.key(0))
    checkpoint.save(tmp_path / "net.npz", params)
    restored, _ = checkpoint.load(tmp_path / "net.npz", params)
    jax.tree.map(lambda a, b: np.testing.assert_array_equal(np.asarray(a), np.asarray(b)), params, restored)
    assert [p.name for p in tmp_path.iterdir() if p.suffix == ".tmp"] == []


def test_mismatches_are_refused(tmp_path):
    checkpoint.save(tmp_path / "q.npz", {"q": jnp.zeros((2, 3), jnp.float32)}, meta={"K": 2})
    with pytest.raises(ValueError, match="expected float32\\(3, 3\\)"):
        checkpoint.load(tmp_path / "q.npz", {"q": jnp.zeros((3, 3), jnp.float32)})
    with pytest.raises(ValueError, match="expected int32"):
        checkpoint.load(tmp_path / "q.npz", {"q": jnp.zeros((2, 3), jnp.int32)})
    with pytest.raises(ValueError, match="leaves"):
        checkpoint.load(tmp_path / "q.npz", {"w": jnp.zeros((2, 3), jnp.float32)})
    with pytest.raises(ValueError, match="meta"):
        checkpoint.load(tmp_path / "q.npz", {"q": jnp.zeros((2, 3), jnp.float32)}, meta={"K": 3})
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable"):
        checkpoint.load(tmp_path / "junk.npz", {"q": jnp.zeros((2, 3))})
    np.savez(tmp_path / "foreign.npz", q=np.zeros((2, 3), np.float32))
    with pytest.raises(ValueError, match="no metadata"):
        checkpoint.load(tmp_path / "foreign.npz", {"q": jnp.zeros((2, 3), jnp.float32)})
    np.savez(tmp_path / "pickled.npz", q=np.array([{"a": 1}], dtype=object), __meta__=np.array("{}"))
    with pytest.raises(ValueError, match="not a readable"):
        checkpoint.load(tmp_path / "pickled.npz", {"q": jnp.zeros((1,), jnp.float32)})
