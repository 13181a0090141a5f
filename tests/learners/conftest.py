"""Runs shared by several learner tests, computed once per session (each is a compiled program
of several seconds): the golden setting of test_golden.py (golden_runs.py), whose numbers are
pinned there."""

import pytest

from tests.learners import golden_runs


@pytest.fixture(scope="session")
def golden():
    """The golden setting: an 8 x 8 map, K = 2, 8 headings of 90 degrees, 20-step episodes, 3 seeds."""
    return golden_runs.setting()


@pytest.fixture(scope="session")
def golden_iql(golden):
    return golden_runs.run_iql(golden)


@pytest.fixture(scope="session")
def golden_dqn(golden):
    return golden_runs.run_dqn(golden)
