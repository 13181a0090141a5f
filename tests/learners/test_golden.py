"""Golden numbers: IQL bit for bit and DQN to 4 digits, as release 0f81e1f computed them (before
the learners/optimum split). A refactor that changes a learner's numbers fails here. The setting
(map, sensor, K, budgets, keys) is in golden_runs.py; conftest.py runs each learner once per session."""

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tests import suite_xla_flags
from tests.learners import golden_runs

IQL_BEST = ["0x1.0df6b00000000p-1", "0x1.3c82540000000p-1", "0x1.61bed60000000p-1"]
IQL_FINAL = ["0x1.bed61c0000000p-4", "0x1.bed61c0000000p-3", "0x1.3c82540000000p-2"]
IQL_CURVE = [
    "0x1.1aff120000000p-2",
    "0x1.138c900000000p-3",
    "0x1.094f1e0000000p-2",
    "0x1.403b960000000p-2",
    "0x1.97bcfa0000000p-2",
    "0x1.f6b0de0000000p-3",
    "0x1.d0860a0000000p-2",
    "0x1.02caf20000000p-1",
    "0x1.99999a0000000p-2",
]
DQN_BEST = [0.9454545, 0.8545455, 0.8545455]  # 0x1.e4129ep-1, 0x1.b586fap-1
DQN_FINAL = [0.4182, 0.7273, 0.3818]
DQN_LOSS = [0.0893, 0.0439, 0.098, 0.0599, 0.0988, 0.0532]


def _hex(x):
    return [float(v).hex() for v in np.asarray(x).ravel()]


def check_iql(run):
    assert _hex(run["train_best_coverage"]) == IQL_BEST
    assert _hex(run["final_coverage"]) == IQL_FINAL
    assert _hex(run["train_curve"]) == IQL_CURVE


def check_dqn(run):
    np.testing.assert_allclose(np.asarray(run["train_best_coverage"]), DQN_BEST, atol=1e-6)
    np.testing.assert_allclose(np.asarray(run["final_coverage"]), DQN_FINAL, atol=5e-5)
    np.testing.assert_allclose(np.asarray(run["loss_curve"]).ravel(), DQN_LOSS, atol=5e-5)


def _fields(result, method):
    return {f: getattr(result, f) for f in golden_runs.PINNED[method]}


@pytest.mark.e2e
def test_iql_numbers_are_bit_for_bit_those_of_the_previous_release(golden_iql):
    check_iql(_fields(golden_iql, "iql"))


@pytest.mark.e2e
def test_dqn_numbers_are_those_of_the_previous_release_to_four_digits(golden_dqn):
    check_dqn(_fields(golden_dqn, "dqn"))


@pytest.mark.e2e
def test_the_compiler_settings_of_the_experiments_give_the_same_numbers(golden):
    """The suite compiles with XLA's legacy CPU emitters (tests/suite_xla_flags.py); the
    experiments with XLA's default ones: the same runs compiled with the suite's flag undone
    (an XLA option of these compilations alone; the process's other flags are the experiments')
    give the same golden numbers."""
    name, value = suite_xla_flags.FLAG.lstrip("-").split("=")
    assert value == "false"
    experiments_compiler = {name: True}
    if suite_xla_flags.FLAG in os.environ.get("XLA_FLAGS", ""):  # the option takes effect: another program
        tiny = jax.jit(jnp.cumsum).lower(jnp.ones(64))
        assert tiny.compile().as_text() != tiny.compile(compiler_options=experiments_compiler).as_text()
    check_iql(_fields(golden_runs.run_iql(golden, experiments_compiler), "iql"))
    check_dqn(_fields(golden_runs.run_dqn(golden, experiments_compiler), "dqn"))
