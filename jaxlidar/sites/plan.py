"""A solved placement: its sensors in cells and in metres (:class:`PlacedSensor`) and its
certificate (:class:`Plan`), recounted from the visible sets by :func:`make_plan`: coverage,
overlap and single-failure robustness over the target cells."""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxlidar.visibility import pose_of
from jaxlidar.visibility.bits import np_pack_bits, np_unpack_bits


@dataclasses.dataclass(frozen=True)
class PlacedSensor:
    """One sensor of a plan: its model, cell pose (r, c, d), map-frame pose (x, y in metres, yaw
    in degrees) and whether it was pre-placed."""

    model: str
    r: int
    c: int
    d: int
    x: float
    y: float
    yaw_deg: float
    fixed: bool


@dataclasses.dataclass(frozen=True)
class Plan:
    """A placement and its certificate. coverage, overlap over the target cells (pre-placed
    sensors included); upper_bound a proven bound on coverage under the rules; gap
    (upper_bound - coverage) / upper_bound; robustness_min / robustness_mean the coverage left when
    one sensor fails (the worst and the average over every sensor, pre-placed ones included; 0
    with a single sensor); objective what the search maximised ("coverage" or "worst-failure");
    robust_upper_bound, with "worst-failure", a proven bound on robustness_min; status how the bound was proven;
    seconds the solve's wall time."""

    sensors: tuple[PlacedSensor, ...]
    n_target: int
    covered: int
    coverage: float
    overlap: float
    upper_bound: float
    gap: float
    proven_optimal: bool
    robustness_min: float
    robustness_mean: float
    method: str
    status: str
    seconds: float
    objective: str = "coverage"
    robust_upper_bound: float | None = None


def make_plan(problem, fixed, rows, placed, bound_cells, method, status, seconds) -> Plan:
    h, w = problem.grid.shape
    m, n_dirs = len(problem.sensors), problem.n_dirs
    n_cells = h * w
    target_bits = np_pack_bits(problem.target.reshape(-1))
    sets = np.concatenate([fixed, placed]) if len(fixed) else placed
    seen = np_unpack_bits(sets & target_bits, n_cells).astype(np.int64)  # (n_sensors, cells)
    counts = seen.sum(axis=0)
    n_target = int(problem.target.sum())
    covered = int((counts > 0).sum())
    fixed_cells = int((seen[: len(fixed)].sum(axis=0) > 0).sum()) if len(fixed) else 0
    if fixed_cells + bound_cells < covered:  # a bound below a recounted placement: a bug, not a result
        raise RuntimeError(f"bound {fixed_cells + bound_cells} cells is below the placement's {covered}")
    ub = min(n_target, fixed_cells + bound_cells)
    left = [int(((counts - seen[i]) > 0).sum()) for i in range(len(seen))]
    pose = pose_of(np.asarray(rows, np.int64), w, m * n_dirs, height=h)
    frame = problem.site.frame
    sensors = [placed_sensor(frame, f.model.name, f.pose, n_dirs, True) for f in problem.fixed]
    sensors += [
        placed_sensor(frame, problem.models[int(p[2]) // n_dirs].name, (p[0], p[1], int(p[2]) % n_dirs), n_dirs, False)
        for p in pose
    ]
    return Plan(
        sensors=tuple(sensors),
        n_target=n_target,
        covered=covered,
        coverage=covered / n_target,
        overlap=float((counts >= 2).sum()) / covered if covered else 0.0,
        upper_bound=ub / n_target,
        gap=(ub - covered) / ub if ub else 0.0,
        proven_optimal=covered == ub,
        robustness_min=min(left) / n_target,
        robustness_mean=float(np.mean(left)) / n_target,
        method=method,
        status=status,
        seconds=seconds,
    )


def placed_sensor(frame, model, pose, n_dirs, fixed) -> PlacedSensor:
    r, c, d = (int(v) for v in pose)
    x, y = frame.centre_of(r, c)
    return PlacedSensor(
        model=model,
        r=r,
        c=c,
        d=d,
        x=float(x),
        y=float(y),
        yaw_deg=float(frame.yaw_deg(d * 360.0 / n_dirs)),
        fixed=fixed,
    )
