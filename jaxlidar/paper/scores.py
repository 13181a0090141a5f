"""Protocol and sweep records as normalised score matrices: one row per seed, one column per task.

A task is a (map, K) pair; a map is named as the sweep CLI names it (``paper:4``, ``random-test:2:7``,
``file:PATH``): the protocol's records (:mod:`jaxlidar.paper.protocol`), which carry ``n_obstacles``,
are on the paper's maps, ``paper:N``. A run's score is its coverage divided by the best known
coverage of its task (the "optimum" records of :mod:`jaxlidar.optimum.records`; certified
optimal on the paper's maps), so 1.0 is the optimum.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Measure:
    """One number per run: ``field`` of ``method``'s records, shown as ``label``."""

    label: str
    method: str
    field: str


# What each method reports (README, "Which coverage is reported"): the best placement visited in
# training, and the trained policy's greedy rollout from the start poses.
MEASURES = (
    Measure("Greedy", "greedy", "coverage"),
    Measure("IQL, best visited", "iql", "train_best_coverage"),
    Measure("IQL, policy", "iql", "final_coverage"),
    Measure("DQN map-specific, best visited", "dqn_map", "train_best_coverage"),
    Measure("DQN map-specific, policy", "dqn_map", "final_coverage"),
    Measure("DQN zero-shot, frozen policy", "dqn_zero_shot", "best_coverage"),
    Measure("VDN map-specific, best visited", "vdn", "train_best_coverage"),  # beyond the paper
    Measure("VDN map-specific, policy", "vdn", "final_coverage"),
)


def map_name(record: dict) -> str:
    """The map a record ran on: its ``map`` (sweep records) or ``paper:<n_obstacles>`` (protocol)."""
    if "map" in record:
        return str(record["map"])
    return f"paper:{record['n_obstacles']}"


def task_of(record: dict) -> tuple[str, int]:
    return map_name(record), int(record["K"])


@dataclasses.dataclass(frozen=True)
class Optimum:
    coverage: float  # the best known coverage of the task
    upper_bound: float  # a proven bound on any placement's
    proven: bool


def optima(records) -> dict[tuple[str, int], Optimum]:
    """{task: Optimum} from the "optimum" records among ``records`` (one per task)."""
    out = {}
    for r in records:
        if r["method"] != "optimum":
            continue
        task = task_of(r)
        if task in out:
            raise ValueError(f"two optimum records for map {task[0]}, K = {task[1]}")
        out[task] = Optimum(float(r["coverage"]), float(r["upper_bound"]), bool(r["proven_optimal"]))
    return out


@dataclasses.dataclass(frozen=True)
class ScoreMatrix:
    """scores float[runs, tasks]: run i of column j is seed ``seeds[i]`` on ``tasks[j]``."""

    scores: np.ndarray
    tasks: tuple[tuple[str, int], ...]
    seeds: tuple[int, ...]
    dropped: int  # runs left out because their seed is missing on some other task

    def column(self, task) -> np.ndarray:
        return self.scores[:, self.tasks.index(task)]


def runs_by_task(records, measure: Measure) -> dict[tuple[str, int], dict[int, float]]:
    """{task: {seed: value}} of one measure (ValueError on a repeated (task, seed))."""
    out: dict = {}
    for r in records:
        if r["method"] != measure.method:
            continue
        task = task_of(r)
        seeds, seed = out.setdefault(task, {}), int(r["seed"])
        if seed in seeds:
            raise ValueError(f"{measure.method}: two records for map {task[0]}, K = {task[1]}, seed {seed}")
        seeds[seed] = float(r[measure.field])
    return out


def score_matrix(records, measure: Measure, best: dict, tasks=None, normalise: bool = True) -> ScoreMatrix | None:
    """The measure's runs as a [seeds, tasks] matrix, each value over its task's best known coverage
    (raw coverage with ``normalise=False``); ``tasks`` restricts and orders the columns (default:
    every task the method ran, sorted). Seeds missing on any task are dropped (``dropped`` counts
    the runs that cost). None if the method has no records on these tasks."""
    by_task = runs_by_task(records, measure)
    tasks = tuple(sorted(by_task) if tasks is None else tasks)
    missing_runs = [t for t in tasks if t not in by_task]
    if len(missing_runs) == len(tasks):  # no runs of this method here (none at all, or none on these tasks)
        return None
    if missing_runs:
        raise ValueError(f"{measure.label}: no runs on {task_names(missing_runs)}")
    if normalise:
        missing = [t for t in tasks if t not in best]
        if missing:
            raise ValueError(
                f"no best known coverage for {task_names(missing)}: give the optimum records of these maps"
            )
    seeds = sorted(set.intersection(*(set(by_task[t]) for t in tasks)))
    if not seeds:
        raise ValueError(f"{measure.label}: no seed ran on every task")
    scores = np.array([[by_task[t][s] / (best[t].coverage if normalise else 1.0) for t in tasks] for s in seeds])
    dropped = sum(len(by_task[t]) for t in tasks) - scores.size
    return ScoreMatrix(scores, tasks, tuple(seeds), dropped)


def common_tasks(records, measures, best) -> tuple[tuple[str, int], ...]:
    """The (map, K) tasks every present measure ran, sorted (ValueError if they share none):
    comparisons between methods are only made on these."""
    mats = [m for m in (score_matrix(records, measure, best) for measure in measures) if m is not None]
    if not mats:
        raise ValueError("no records of a known method (" + ", ".join(sorted({m.method for m in measures})) + ")")
    common = set.intersection(*(set(m.tasks) for m in mats))
    if not common:
        raise ValueError("the methods share no (map, K) task")
    return tuple(sorted(common))


def task_names(tasks) -> str:
    """ "paper:1 K=1, paper:1 K=2, ..." for error messages and reports."""
    return ", ".join(f"{m} K={k}" for m, k in tasks)
