"""Golden numbers: IQL bit for bit and DQN to 4 digits, as release 0f81e1f computed them (before
the learners/optimum split). A refactor that changes a learner's numbers fails here. The setting
(map, sensor, K, budgets, keys) is in conftest.py, which runs each learner once per session."""

import numpy as np

IQL_BEST = ["0x1.0df6b00000000p-1", "0x1.3c82540000000p-1", "0x1.61bed60000000p-1"]
IQL_FINAL = ["0x1.bed61c0000000p-4", "0x1.bed61c0000000p-3", "0x1.3c82540000000p-2"]
IQL_CURVE = ["0x1.1aff120000000p-2", "0x1.138c900000000p-3", "0x1.094f1e0000000p-2", "0x1.403b960000000p-2",
             "0x1.97bcfa0000000p-2", "0x1.f6b0de0000000p-3", "0x1.d0860a0000000p-2", "0x1.02caf20000000p-1",
             "0x1.99999a0000000p-2"]
DQN_BEST = [0.9454545, 0.8545455, 0.8545455]  # 0x1.e4129ep-1, 0x1.b586fap-1
DQN_FINAL = [0.4182, 0.7273, 0.3818]
DQN_LOSS = [0.0893, 0.0439, 0.098, 0.0599, 0.0988, 0.0532]


def _hex(x):
    return [float(v).hex() for v in np.asarray(x).ravel()]


def test_iql_numbers_are_bit_for_bit_those_of_the_previous_release(golden_iql):
    assert _hex(golden_iql.train_best_coverage) == IQL_BEST
    assert _hex(golden_iql.final_coverage) == IQL_FINAL
    assert _hex(golden_iql.train_curve) == IQL_CURVE


def test_dqn_numbers_are_those_of_the_previous_release_to_four_digits(golden_dqn):
    np.testing.assert_allclose(np.asarray(golden_dqn.train_best_coverage), DQN_BEST, atol=1e-6)
    np.testing.assert_allclose(np.asarray(golden_dqn.final_coverage), DQN_FINAL, atol=5e-5)
    np.testing.assert_allclose(np.asarray(golden_dqn.loss_curve).ravel(), DQN_LOSS, atol=5e-5)
