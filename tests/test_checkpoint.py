"""Checkpoints: round trip, validation, atomic writes, no pickle."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar import checkpoint
from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.learners.dqn import DQNConfig, init_net_params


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


def test_every_damaged_or_wrong_file_is_a_value_error_naming_it(tmp_path):
    tree = {"q": np.arange(1000, dtype=np.float32)}
    path = tmp_path / "q.npz"
    checkpoint.save(path, tree, meta={"K": 1})
    data = path.read_bytes()
    cases = {"truncated.npz": data[: len(data) // 2], "empty.npz": b""}
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0xFF  # inside the array's bytes: the zip CRC check fails
    cases["flipped.npz"] = bytes(flipped)
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(ValueError, match=f"checkpoint .*{name} is not a readable .npz file"):
            checkpoint.load(tmp_path / name, tree)
    np.save(tmp_path / "one.npy", np.zeros(3))
    (tmp_path / "one.npz").write_bytes((tmp_path / "one.npy").read_bytes())
    with pytest.raises(ValueError, match="holds one array"):
        checkpoint.load(tmp_path / "one.npz", tree)
    np.savez(tmp_path / "meta.npz", q=tree["q"], __meta__=np.array("{not json"))
    with pytest.raises(ValueError, match="corrupt metadata record"):
        checkpoint.load(tmp_path / "meta.npz", tree)
    with pytest.raises(ValueError, match="does not exist"):
        checkpoint.load(tmp_path / "missing.npz", tree)
    with pytest.raises(ValueError, match="must end in .npz"):
        checkpoint.load(tmp_path / "one.npy", tree)
    with pytest.raises(ValueError, match="must end in .npz"):
        checkpoint.save(tmp_path / "q.pkl", tree)
    checkpoint.save(tmp_path / "Q.NPZ", tree)  # suffixes in any case
    checkpoint.load(tmp_path / "Q.NPZ", tree)
