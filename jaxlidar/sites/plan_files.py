"""A site plan as files an installer can use: ``plan.yaml`` (each sensor's model and pose in the
map frame, and its cell pose), ``plan.json`` (the same with coverage, overlap, the proven bound and
gap, single-failure robustness, the solver's status and time, and the rules), ``plan.png`` (the
picture). Each file is written atomically."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from jaxlidar.io import atomic_write_bytes, atomic_write_text
from jaxlidar.sites.plan import Plan
from jaxlidar.sites.problem import SiteProblem
from jaxlidar.sites.visible_sets import sensor_rows
from jaxlidar.visibility.bits import np_unpack_bits


def sensor_entries(problem: SiteProblem, plan: Plan) -> list[dict]:
    """One dict per sensor: model, label, x and y (m), yaw (degrees, map frame), cell [r, c, d], fixed."""
    models = problem.models_by_name
    return [
        dict(
            model=s.model,
            label=models[s.model].label,
            x=round(s.x, 6),
            y=round(s.y, 6),
            yaw_deg=round(s.yaw_deg, 6),
            cell=[s.r, s.c, s.d],
            fixed=s.fixed,
        )
        for s in plan.sensors
    ]


def plan_dict(problem: SiteProblem, plan: Plan) -> dict:
    """Everything ``plan.json`` holds."""
    frame = problem.site.frame
    res = frame.resolution
    return dict(
        sensors=sensor_entries(problem, plan),
        coverage=plan.coverage,
        overlap=plan.overlap,
        upper_bound=plan.upper_bound,
        gap=plan.gap,
        proven_optimal=plan.proven_optimal,
        robustness=dict(
            min_coverage_one_failed=plan.robustness_min,
            mean_coverage_one_failed=plan.robustness_mean,
            min_coverage_one_failed_upper_bound=plan.robust_upper_bound,
        ),
        objective=plan.objective,
        covered_cells=plan.covered,
        target_cells=plan.n_target,
        method=plan.method,
        status=plan.status,
        seconds=round(plan.seconds, 3),
        site=dict(shape=list(problem.grid.shape), resolution=res, origin=list(frame.origin)),
        rules=dict(
            mountable_cells=int(problem.mount.sum()),
            target_cells=int(problem.target.sum()),
            min_spacing_m=problem.min_spacing * res,
            n_dirs=problem.n_dirs,
            sensors={m.name: n for m, n in problem.sensors},
        ),
    )


def visible_sets(problem: SiteProblem, plan: Plan) -> np.ndarray:
    """bool[n_sensors, H, W]: what each sensor of the plan sees, cut to the target cells."""
    models = problem.models_by_name
    h, w = problem.grid.shape
    rows = sensor_rows(problem, [(models[s.model], (s.r, s.c, s.d)) for s in plan.sensors])
    return np_unpack_bits(rows, h * w).reshape(len(rows), h, w)


def write_plan(folder, problem: SiteProblem, plan: Plan, title: str | None = None) -> list[Path]:
    """Write plan.yaml, plan.json and plan.png into ``folder`` (made if missing); their paths."""
    import matplotlib.pyplot as plt
    import yaml

    from jaxlidar.sites.plan_plot import site_plan

    folder = Path(folder)
    entries = sensor_entries(problem, plan)
    paths = [folder / "plan.yaml", folder / "plan.json", folder / "plan.png"]
    frame = problem.site.frame
    doc = dict(
        frame=dict(resolution=frame.resolution, origin=list(frame.origin)),
        sensors=[{k: e[k] for k in ("model", "x", "y", "yaw_deg", "cell", "fixed")} for e in entries],
    )
    models = problem.models_by_name
    title = title or (
        f"coverage {100 * plan.coverage:.1f}% (bound {100 * plan.upper_bound:.1f}%), "
        f"overlap {100 * plan.overlap:.1f}%, one failed: >= {100 * plan.robustness_min:.1f}%"
    )
    ax = site_plan(problem.site, problem.target, visible_sets(problem, plan), plan.sensors, models, title=title)
    buf = io.BytesIO()
    ax.figure.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(ax.figure)
    # every file is rendered before any is written: a failure leaves no partial plan
    text = json.dumps(plan_dict(problem, plan), indent=1, allow_nan=False) + "\n"
    atomic_write_text(paths[0], yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    atomic_write_text(paths[1], text)
    atomic_write_bytes(paths[2], buf.getvalue())
    return paths
