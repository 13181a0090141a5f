"""experiments.iql_scale's bad arguments are refused before any compute (its greedy + 1-swap on
streamed sets is tested in tests/optimum/test_streamed.py)."""

import pytest

from experiments import iql_scale


def test_bad_sides_are_refused_before_any_compute():
    with pytest.raises(ValueError, match=r"--sides must be in \[4, 512\]"):
        iql_scale.main(["--visibility", "runs", "--sides", "600"])
    with pytest.raises(ValueError, match=r"--sides must be in \[4, 200\]"):
        iql_scale.main(["--sides", "256"])
