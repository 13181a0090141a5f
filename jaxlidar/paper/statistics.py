"""Statistics that hold up: optimum-normalised scores, IQM and mean with stratified-bootstrap
confidence intervals, probability of improvement and performance profiles over (map, K) tasks x seeds.

The method is Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical
Precipice" (NeurIPS 2021), through its library, rliable: a score is a run's coverage divided by
the best known (certified optimal on the paper's maps) coverage of the same (map, K), so 1.0 is
optimal and 1 - score is the optimality gap; a method's scores form a matrix [runs, tasks]; an
interval is the percentile interval of the statistic over bootstrap resamples that redraw the runs
of each task apart (stratified by task; the tasks are fixed, as in rliable's default).

Two departures from calling rliable 1.2 as it stands, both tested against it:
- its bootstraps draw their resampling indices from NumPy's *global* generator, so its
  ``random_state`` does not make an interval reproducible: ours draw from the bootstrap's own
  seeded generator (every interval here is a pure function of its inputs and ``seed``);
- its probability of improvement runs a Mann-Whitney U test per task per resample: ours counts the
  same statistic, P(X > Y) + P(X = Y) / 2 per task, by broadcasting (exactly equal, and a resample
  costs one array operation instead of a test per task).
"""

from __future__ import annotations

import dataclasses
import functools
import zlib
from collections.abc import Callable, Mapping

import numpy as np

CONFIDENCE = 0.95
DEFAULT_REPS = 2000  # bootstrap resamples (rliable's default for profiles; its 50,000 buys a third digit)
PROFILE_TAUS = np.linspace(0.0, 1.0, 101)  # score thresholds of a performance profile


@dataclasses.dataclass(frozen=True)
class Interval:
    """A point estimate and its ``CONFIDENCE`` bootstrap interval [low, high]."""

    estimate: float
    low: float
    high: float

    def __str__(self) -> str:
        return f"{self.estimate:.3f} [{self.low:.3f}, {self.high:.3f}]"

    def above(self, value: float) -> bool:
        return self.low > value

    def below(self, value: float) -> bool:
        return self.high < value


# ---------------------------------------------------------------------------------------------
# Aggregates of a score matrix [runs, tasks]


def iqm(scores) -> float:
    """Interquartile mean over all runs and tasks: the mean of the middle 50% of the pooled scores,
    scipy's ``trim_mean(.., 0.25)`` (which cuts floor(n / 4) from each end), as rliable defines it."""
    import scipy.stats  # on first use, like rliable below: importing scipy.stats takes a second

    return float(scipy.stats.trim_mean(np.asarray(scores, float), proportiontocut=0.25, axis=None))


def mean(scores) -> float:
    return float(np.mean(scores))


def optimality_gap(scores, gamma: float = 1.0) -> float:
    """Mean shortfall from ``gamma`` (1.0 = the optimum); scores above it count as 0."""
    return float(gamma - np.mean(np.minimum(scores, gamma)))


def seed_spread(scores) -> float:
    """The spread between seeds: the sample standard deviation over runs (ddof 1) of each task,
    averaged over tasks (the paper's "variance" claim, on normalised scores). Its intervals take
    :func:`resampled_seed_spread` as the bootstrap statistic."""
    scores = np.asarray(scores, float)
    return float(np.mean(np.std(scores, axis=0, ddof=1))) if scores.shape[0] > 1 else 0.0


def resampled_seed_spread(scores) -> float:
    """:func:`seed_spread` of a bootstrap resample, rescaled by sqrt(n / (n - 1)): a resample of n
    runs drawn with replacement has, on average, (n - 1) / n of the variance of the runs it was
    drawn from (it repeats some), which would pull a percentile interval below the estimate
    (with 5 seeds, entirely below it)."""
    n = np.shape(scores)[0]
    return seed_spread(scores) * float(np.sqrt(n / (n - 1))) if n > 1 else 0.0


AGGREGATES: dict[str, Callable[[np.ndarray], float]] = {"IQM": iqm, "Mean": mean, "Optimality gap": optimality_gap}


def probability_of_improvement(x, y) -> float:
    """P(X > Y) for a random run of X and one of Y on the same task (ties count half), averaged
    over tasks: x float[runs_x, tasks], y float[runs_y, tasks] (run counts may differ)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1]:
        raise ValueError(f"x and y must be [runs, tasks] with the same tasks, got shapes {x.shape} and {y.shape}")
    greater = (x[:, None, :] > y[None, :, :]).mean(axis=(0, 1))
    equal = (x[:, None, :] == y[None, :, :]).mean(axis=(0, 1))
    return float(np.mean(greater + 0.5 * equal))


# ---------------------------------------------------------------------------------------------
# Seeded stratified bootstraps (rliable's, drawing from their own generator)


@functools.cache
def _bootstrap_types() -> tuple[type, type]:
    """rliable's two stratified bootstraps with our index draws. Imported on first use: rliable
    and its ``arch`` dependency take about 2 s to import, which every command that imports this
    module (``experiments.reproduce``, ``experiments.stats``) would pay before checking its arguments."""
    from rliable import library as rly

    class StratifiedBootstrap(rly.StratifiedBootstrap):
        def update_indices(self):
            return (self.generator.choice(self._num_items, self._args_shape, replace=True), *self._strata_indices)

    class StratifiedIndependentBootstrap(rly.StratifiedIndependentBootstrap):
        def _get_indices(self, num_runs, array_shape, strata_indices):
            return (self.generator.choice(num_runs, array_shape, replace=True), *strata_indices)

    return StratifiedBootstrap, StratifiedIndependentBootstrap


def _stratified_bootstrap(scores, seed):
    """rliable's StratifiedBootstrap over the runs of ``scores`` [runs, tasks], drawing from ``seed``."""
    return _bootstrap_types()[0](scores, seed=seed)


def _stratified_independent_bootstrap(x, y, seed):
    """rliable's StratifiedIndependentBootstrap of ``x`` and ``y``, drawing from ``seed``."""
    return _bootstrap_types()[1](x, y, seed=seed)


def _generator(seed: int, name: str) -> np.random.Generator:
    """A generator per (seed, statistic name): an interval does not depend on what else is computed."""
    return np.random.default_rng([int(seed), zlib.crc32(name.encode())])


def _check_scores(scores, name: str) -> np.ndarray:
    arr = np.asarray(scores, float)
    if arr.ndim != 2 or min(arr.shape) < 1:
        raise ValueError(
            f"{name} must be a [runs, tasks] score matrix with at least one of each, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} holds NaN or infinite scores")
    return arr


def _check_reps(reps) -> int:
    if not isinstance(reps, (int, np.integer)) or isinstance(reps, bool) or not 100 <= reps <= 1_000_000:
        raise ValueError(f"reps must be an integer in [100, 1000000], got {reps!r}")
    return int(reps)


def _percentile_interval(bs, fn, reps, confidence=CONFIDENCE) -> np.ndarray:
    """float[2, outputs]: the percentile interval of ``fn`` over ``reps`` resamples of ``bs``."""
    return bs.conf_int(lambda *a: np.atleast_1d(fn(*a)), reps=_check_reps(reps), size=confidence, method="percentile")


def interval(
    scores,
    statistic: Callable[[np.ndarray], float],
    reps: int = DEFAULT_REPS,
    seed: int = 0,
    name: str = "",
    confidence: float = CONFIDENCE,
    on_resamples: Callable | None = None,
) -> Interval:
    """``statistic(scores)`` and its stratified-bootstrap percentile interval, of
    ``on_resamples`` (default: ``statistic``) over the resamples."""
    scores = _check_scores(scores, "scores")
    bs = _stratified_bootstrap(scores, seed=_generator(seed, name))
    low, high = _percentile_interval(bs, on_resamples or statistic, reps, confidence)[:, 0]
    return Interval(float(statistic(scores)), float(low), float(high))


def aggregate_intervals(
    scores: Mapping[str, np.ndarray], reps: int = DEFAULT_REPS, seed: int = 0, aggregates=AGGREGATES
) -> dict[str, dict[str, Interval]]:
    """{method: {aggregate name: Interval}} for every score matrix in ``scores``."""
    return {m: {a: interval(s, fn, reps, seed, f"{m}/{a}") for a, fn in aggregates.items()} for m, s in scores.items()}


def improvement_interval(x, y, reps: int = DEFAULT_REPS, seed: int = 0, name: str = "") -> Interval:
    """P(X > Y) and its interval, the runs of X and of Y resampled independently within each task."""
    x, y = _check_scores(x, "x"), _check_scores(y, "y")
    probability_of_improvement(x, y)  # shape check
    bs = _stratified_independent_bootstrap(x, y, seed=_generator(seed, f"poi/{name}"))
    low, high = _percentile_interval(bs, probability_of_improvement, reps)[:, 0]
    return Interval(probability_of_improvement(x, y), float(low), float(high))


def difference_interval(
    x,
    y,
    statistic: Callable[[np.ndarray], float] = mean,
    reps: int = DEFAULT_REPS,
    seed: int = 0,
    name: str = "",
    confidence: float = CONFIDENCE,
    on_resamples: Callable | None = None,
) -> Interval:
    """statistic(Y) - statistic(X) and its interval (X and Y resampled independently within
    tasks; ``confidence`` and ``on_resamples`` as in :func:`interval`)."""
    x, y = _check_scores(x, "x"), _check_scores(y, "y")
    bs = _stratified_independent_bootstrap(x, y, seed=_generator(seed, f"diff/{name}"))
    resampled = on_resamples or statistic
    low, high = _percentile_interval(bs, lambda a, b: resampled(b) - resampled(a), reps, confidence)[:, 0]
    return Interval(statistic(y) - statistic(x), float(low), float(high))


def score_distribution(scores, taus=PROFILE_TAUS) -> np.ndarray:
    """The performance profile: the fraction of all runs (over all tasks) scoring above each tau."""
    flat = np.asarray(scores, float).reshape(-1)
    return (flat[None, :] > np.asarray(taus, float)[:, None]).mean(axis=1)


def performance_profiles(
    scores: Mapping[str, np.ndarray], taus=PROFILE_TAUS, reps: int = DEFAULT_REPS, seed: int = 0
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """{method: (profile, low, high)} over ``taus``, with pointwise stratified-bootstrap intervals."""
    taus = np.asarray(taus, float)
    out = {}
    for m, s in scores.items():
        s = _check_scores(s, m)
        bs = _stratified_bootstrap(s, seed=_generator(seed, f"profile/{m}"))
        ci = _percentile_interval(bs, lambda a: score_distribution(a, taus), reps)
        out[m] = (score_distribution(s, taus), ci[0], ci[1])
    return out
