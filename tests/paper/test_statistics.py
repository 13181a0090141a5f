"""jaxlidar.paper.statistics: hand-worked aggregates, rliable as the reference, interval coverage."""

import numpy as np
import pytest
from rliable import library as rly
from rliable import metrics

from jaxlidar.paper import statistics as st


def test_iqm_of_known_arrays():
    assert st.iqm(np.arange(1, 9).reshape(4, 2)) == 4.5  # mean of 3, 4, 5, 6
    assert st.iqm([[1.0], [2.0], [3.0], [100.0]]) == 2.5  # the outlier is cut, and so is the lowest
    x = np.random.default_rng(0).random((13, 5))
    assert st.iqm(x) == pytest.approx(metrics.aggregate_iqm(x), abs=1e-15)


def test_mean_gap_and_spread_by_hand():
    s = np.array([[0.5, 1.2], [1.0, 0.8]])
    assert st.mean(s) == pytest.approx(0.875)
    assert st.optimality_gap(s) == pytest.approx(1 - (0.5 + 1.0 + 1.0 + 0.8) / 4)  # above 1 counts as 1
    assert st.optimality_gap(s) == pytest.approx(metrics.aggregate_optimality_gap(s))
    assert st.seed_spread([[0.0, 1.0], [2.0, 1.0]]) == pytest.approx(np.sqrt(2) / 2)  # sample stds sqrt(2) and 0
    assert st.seed_spread([[0.3, 0.4]]) == 0.0  # one run: no spread to measure


def test_the_bias_corrected_spread_interval_holds_its_estimate():
    """A resample repeats runs, so its spread is smaller: with 5 seeds x 15 tasks the plain
    percentile interval misses its own estimate; rescaled resamples must not."""
    x = np.random.default_rng(11).normal(0.7, 0.2, (5, 15))
    plain = st.interval(x, st.seed_spread, reps=1000)
    assert plain.high < plain.estimate
    iv = st.interval(x, st.seed_spread, reps=1000, on_resamples=st.resampled_seed_spread)
    assert iv.low <= iv.estimate <= iv.high
    assert st.resampled_seed_spread(x) == pytest.approx(st.seed_spread(x) * np.sqrt(5 / 4))


def test_probability_of_improvement_by_hand_and_against_rliable():
    # pairs (1,2) (1,3) (2,2) (2,3): one tie, no win
    assert st.probability_of_improvement([[1.0], [2.0]], [[2.0], [3.0]]) == 0.125
    assert st.probability_of_improvement([[1.0, 5.0]], [[1.0, 4.0]]) == 0.75  # a tie (0.5), a win (1)
    rng = np.random.default_rng(1)
    for runs_x, runs_y in ((7, 7), (5, 9), (12, 3)):
        x = rng.integers(0, 4, (runs_x, 6)).astype(float)  # many ties
        y = rng.integers(0, 4, (runs_y, 6)).astype(float)
        assert st.probability_of_improvement(x, y) == pytest.approx(metrics.probability_of_improvement(x, y), abs=1e-12)
        assert st.probability_of_improvement(x, y) + st.probability_of_improvement(y, x) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="same tasks"):
        st.probability_of_improvement(np.zeros((3, 2)), np.zeros((3, 3)))


def test_our_bootstrap_is_rliable_s_with_its_own_generator():
    """Same procedure: with a RandomState of seed s it draws what rliable draws after np.random.seed(s)."""
    x = np.random.default_rng(2).random((9, 4))
    stat = lambda s: np.array([st.iqm(s), st.mean(s)])  # noqa: E731
    ours = st._stratified_bootstrap(x, seed=np.random.RandomState(5)).conf_int(stat, reps=300, method="percentile")
    np.random.seed(5)
    theirs = rly.StratifiedBootstrap(x).conf_int(stat, reps=300, method="percentile")
    np.testing.assert_array_equal(ours, theirs)
    y = np.random.default_rng(3).random((6, 4))
    poi = lambda a, b: np.array([metrics.probability_of_improvement(a, b)])  # noqa: E731
    ours = st._stratified_independent_bootstrap(x, y, seed=np.random.RandomState(7)).conf_int(poi, reps=100)
    np.random.seed(7)
    theirs = rly.StratifiedIndependentBootstrap(x, y).conf_int(poi, reps=100)
    np.testing.assert_array_equal(ours, theirs)


def test_resamples_stay_within_their_task():
    x = np.stack([np.linspace(0, 1, 8), np.linspace(10, 11, 8)], axis=1)
    bs = st._stratified_bootstrap(x, seed=np.random.default_rng(0))
    for data, _ in bs.bootstrap(50):
        resample = data[0]
        assert resample.shape == x.shape
        assert np.all(resample[:, 0] <= 1) and np.all(resample[:, 1] >= 10)


def test_intervals_are_reproducible_by_seed_and_contain_the_estimate():
    x = np.random.default_rng(4).random((20, 3))
    a, b = st.interval(x, st.iqm, 500, seed=1, name="m"), st.interval(x, st.iqm, 500, seed=1, name="m")
    assert a == b
    assert st.interval(x, st.iqm, 500, seed=2, name="m") != a
    assert a.low <= a.estimate <= a.high
    agg = st.aggregate_intervals({"m": x}, reps=300)
    assert set(agg["m"]) == {"IQM", "Mean", "Optimality gap"}
    assert agg["m"]["Mean"].estimate == pytest.approx(x.mean())


def test_a_95_percent_interval_contains_the_true_mean_about_95_percent_of_the_time():
    true_mean, hits, repeats = 0.7, 0, 150
    for rep in range(repeats):
        scores = np.random.default_rng(1000 + rep).normal(true_mean, 0.1, (30, 3))
        iv = st.interval(scores, st.mean, reps=500, seed=rep)
        hits += iv.low <= true_mean <= iv.high
    assert 0.89 <= hits / repeats <= 0.99, hits / repeats  # binomial sd at 150 repeats: 1.8 points


def test_improvement_and_difference_intervals():
    rng = np.random.default_rng(5)
    good, bad = rng.normal(0.9, 0.02, (20, 4)), rng.normal(0.6, 0.02, (25, 4))
    poi = st.improvement_interval(good, bad, reps=300)
    assert poi.estimate == 1.0 and poi.above(0.5)
    diff = st.difference_interval(bad, good, st.mean, reps=300)  # mean(good) - mean(bad)
    assert diff.estimate == pytest.approx(good.mean() - bad.mean()) and diff.above(0.25)
    same = st.improvement_interval(good, good, reps=300)
    assert same.estimate == 0.5 and same.low < 0.5 < same.high


def test_performance_profile_by_hand_and_against_rliable():
    s = np.array([[0.2, 0.6], [1.0, 0.4]])
    np.testing.assert_array_equal(st.score_distribution(s, [0.0, 0.5, 1.0]), [1.0, 0.5, 0.0])
    x = np.random.default_rng(6).random((10, 3))
    taus = np.linspace(0, 1, 11)
    np.testing.assert_allclose(st.score_distribution(x, taus), rly.score_distributions(x, taus), atol=1e-15)
    ((profile, low, high),) = st.performance_profiles({"m": x}, taus, reps=200).values()
    assert np.all(low <= profile + 1e-12) and np.all(profile <= high + 1e-12)
    assert np.all(np.diff(profile) <= 0)


@pytest.mark.parametrize(
    "scores, match",
    [
        (np.zeros(5), "runs, tasks"),
        (np.zeros((0, 3)), "at least one"),
        (np.array([[0.5, np.nan]]), "NaN"),
    ],
)
def test_bad_scores_are_refused(scores, match):
    with pytest.raises(ValueError, match=match):
        st.interval(scores, st.mean, 200)


@pytest.mark.parametrize("reps", [0, 99, 2_000_000, 1.5, True])
def test_bad_reps_are_refused(reps):
    with pytest.raises(ValueError, match="reps must be an integer in"):
        st.interval(np.ones((3, 2)), st.mean, reps)
