"""Figures: a placement (the paper's Figs. 1-2), coverage by K (Fig. 3), learning curves, the
statistics' aggregate metrics and performance profiles, and a site plan.

Matplotlib only, no global state: every function draws into an ``Axes`` it is given or creates.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")  # headless by default; notebooks may switch back
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Wedge  # noqa: E402

from jaxlidar.reference import visibility as ref_vis  # noqa: E402
from jaxlidar.sites import OCCUPIED, UNKNOWN  # noqa: E402
from jaxlidar.visibility import SensorConfig  # noqa: E402

METHOD_LABELS = {"greedy": "Greedy", "iql": "IQL", "dqn_map": "DQN (map-specific)", "dqn_zero_shot": "DQN (zero-shot)",
                 "vdn": "VDN (map-specific)", "optimum": "Best known placement"}
METHOD_COLORS = {"greedy": "tab:orange", "iql": "tab:blue", "dqn_map": "tab:green", "dqn_zero_shot": "tab:red",
                 "vdn": "tab:purple", "optimum": "black"}


def placement(grid, poses, masks, sensor: SensorConfig = SensorConfig(), title=None, ax=None):
    """Draw obstacles, covered (light) and multiply covered (dark) free cells, sensors and FOV wedges.

    grid bool[H, W]; poses int[K, 3]; masks bool[K, H, W] (the visible sets, e.g. from
    :func:`jaxlidar.visibility.pose_masks`); sensor: the model whose headings and FOV are drawn
    (wedges reach ``sensor.max_range`` when it is set). Rows are drawn downwards, so headings turn
    clockwise on screen (the library's convention).
    """
    grid = np.asarray(grid, bool)
    masks = np.asarray(masks, bool)
    h, w = grid.shape
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    count = masks.sum(axis=0) * ~grid
    img = np.ones((h, w, 3))
    img[count == 1] = (0.70, 0.85, 1.00)
    img[count >= 2] = (0.30, 0.55, 0.95)
    img[grid] = (0.15, 0.15, 0.15)
    ax.imshow(img, origin="upper", extent=(-0.5, w - 0.5, h - 0.5, -0.5), interpolation="nearest")
    reach = math.hypot(h, w) if sensor.max_range is None else sensor.max_range
    fov_deg = sensor.fov_deg
    for i, (r, c, d) in enumerate(np.asarray(poses)):
        theta = d * 360.0 / sensor.n_dirs
        # matplotlib measures angles counter-clockwise with y up; our y (rows) points down.
        ax.add_patch(Wedge((c, r), reach, -theta - fov_deg / 2, -theta + fov_deg / 2, alpha=0.08, color="k"))
        ax.plot(c, r, marker="o", ms=7, mec="k", mfc="gold")
        ax.annotate(str(i + 1), (c, r), xytext=(4, 4), textcoords="offset points", fontsize=8)
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    return ax


def placement_from_reference(grid, poses, sensor: SensorConfig = SensorConfig(), title=None, ax=None):
    """As :func:`placement`, computing the visible sets with the reference ray caster."""
    cache = {}
    masks = [ref_vis.visible_mask(grid, p, sensor.n_dirs, sensor.fov_deg, sensor.max_range, cache, sensor.min_range)
             for p in np.asarray(poses)]
    return placement(grid, poses, masks, sensor, title, ax)


def coverage_by_k(summary, optimum=None, title="Coverage by number of LiDARs"):
    """Fig. 3 as small multiples: a panel per obstacle count, a line per method (mean, error bars
    = std over seeds), the best known coverage as a dashed reference. summary: {(method,
    n_obstacles): {K: (mean %, std %)}}; optimum: {(n_obstacles, K): best known coverage %} or
    None. Returns the figure."""
    counts = sorted({n for _, n in summary} | {n for n, _ in (optimum or {})})
    fig, axes = plt.subplots(1, max(len(counts), 1), figsize=(3.6 * max(len(counts), 1), 3.8), sharey=True, squeeze=False)
    for ax, n_obs in zip(axes[0], counts):
        for (method, n), by_k in sorted(summary.items()):
            if n != n_obs:
                continue
            ks = sorted(by_k)
            ax.errorbar(ks, [by_k[k][0] for k in ks], yerr=[by_k[k][1] for k in ks], capsize=3, marker="o", ms=4,
                        color=METHOD_COLORS.get(method), label=METHOD_LABELS.get(method, method))
        ref = sorted((k, v) for (n, k), v in (optimum or {}).items() if n == n_obs)
        if ref:
            ax.plot(*zip(*ref), ls="--", color="black", lw=1, label="best known (optimum)")
        ax.set_title(f"{n_obs} obstacle{'s' if n_obs > 1 else ''}")
        ax.set_xlabel("number of LiDARs K")
        ax.set_xticks(sorted({k for v in summary.values() for k in v}))
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("coverage (%)")
    axes[0, 0].set_ylim(0, 105)
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle(title)
    return fig


def learning_curves(curves, title="Learning curves"):
    """curves: {K: {label: (env steps per point, float[runs, points])}}: a panel per K, a line per
    method (mean training coverage, shaded +- std over runs), each on its own x axis (methods with
    different budgets share a panel). Returns the figure."""
    ks = sorted(curves)
    fig, axes = plt.subplots(1, max(len(ks), 1), figsize=(3.2 * max(len(ks), 1), 3.6), sharey=True, squeeze=False)
    for ax, k in zip(axes[0], ks):
        for label, (steps_per_point, c) in curves[k].items():
            c = 100 * np.asarray(c)
            x = (np.arange(c.shape[1]) + 1) * steps_per_point
            m, sd = c.mean(0), c.std(0)
            ax.plot(x, m, label=label)
            ax.fill_between(x, m - sd, m + sd, alpha=0.2)
        ax.set_title(f"K = {k}")
        ax.set_xlabel("env steps per run")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("mean coverage while training (%)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


def aggregate_metrics(intervals, title="Score = coverage / optimum of the same (map, K)"):
    """intervals: {method label: {aggregate name: Interval}} (:func:`jaxlidar.statistics.aggregate_intervals`):
    a panel per aggregate, a bar per method from its interval's low to high, a tick at the estimate."""
    labels = list(intervals)
    aggs = list(next(iter(intervals.values()))) if labels else []
    fig, axes = plt.subplots(1, max(len(aggs), 1), figsize=(3.4 * max(len(aggs), 1), 0.45 * len(labels) + 1.4),
                             sharey=True, squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, agg in zip(axes[0], aggs):
        for i, label in enumerate(labels):
            iv = intervals[label][agg]
            ax.barh(i, iv.high - iv.low, left=iv.low, height=0.6, color=colors[i % len(colors)], alpha=0.75)
            ax.vlines(iv.estimate, i - 0.3, i + 0.3, color="black", lw=1.5)
        ax.set_title(agg)
        ax.grid(axis="x", alpha=0.3)
    axes[0, 0].set_yticks(range(len(labels)), labels)
    axes[0, 0].invert_yaxis()
    fig.suptitle(title + " (95% stratified-bootstrap CIs)", fontsize=9)
    fig.tight_layout()
    return fig


def performance_profiles(taus, profiles, title="Performance profiles"):
    """profiles: {method label: (fraction of runs scoring > tau, low, high)} over ``taus``
    (:func:`jaxlidar.statistics.performance_profiles`); shaded 95% pointwise intervals."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for label, (p, lo, hi) in profiles.items():
        ax.plot(taus, p, label=label)
        ax.fill_between(taus, lo, hi, alpha=0.2)
    ax.set_xlabel("score tau (coverage / optimum of the same (map, K))")
    ax.set_ylabel("fraction of runs with score > tau")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title)
    fig.tight_layout()
    return fig


SITE_COLORS = {"free": (1.0, 1.0, 1.0), "ignored": (0.93, 0.93, 0.90), "covered": (0.70, 0.85, 1.00),
               "overlap": (0.30, 0.55, 0.95), "occupied": (0.15, 0.15, 0.15), "unknown": (0.55, 0.55, 0.55)}


def site_plan(site, target, masks, sensors, models, title=None, ax=None):
    """A placement on a real site, in metres (map frame, +y up): obstacles, unknown cells, target
    cells covered once (light) or more (dark), free cells outside the target (pale), each sensor's
    field-of-view wedge (to its range, or the map's diagonal) and marker, and a legend.

    site: :class:`~jaxlidar.sites.Site`; target bool[H, W]; masks bool[n, H, W] the sensors'
    visible sets; sensors: :class:`~jaxlidar.placement.PlacedSensor` s; models {name: SensorModel}.
    Each sensor's fan (a short wedge) shows its heading and field of view.
    The map's origin yaw is not drawn: axes are the map's own x and y (shifted by the origin), so
    with a yaw the positions differ from plan.yaml's map-frame x, y by that rotation."""
    cells = site.cells
    h, w = cells.shape
    res = site.frame.resolution
    x0, y0, _ = site.frame.origin
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 8 * h / max(w, 1) + 0.5))
    count = np.asarray(masks, bool).sum(axis=0) * np.asarray(target, bool)
    img = np.ones((h, w, 3))
    img[~np.asarray(target, bool)] = SITE_COLORS["ignored"]
    img[count == 1] = SITE_COLORS["covered"]
    img[count >= 2] = SITE_COLORS["overlap"]
    img[cells == UNKNOWN] = SITE_COLORS["unknown"]
    img[cells == OCCUPIED] = SITE_COLORS["occupied"]
    ax.imshow(img, origin="lower", extent=(x0, x0 + w * res, y0, y0 + h * res), interpolation="nearest")
    palette = plt.get_cmap("tab10")
    names = list(dict.fromkeys(s.model for s in sensors))
    diagonal = math.hypot(h, w) * res
    fan = 0.06 * diagonal  # a short fan shows heading and field of view; the colours show what is seen
    for i, s in enumerate(sensors):
        model = models[s.model]
        color = palette(names.index(s.model) % 10)
        yaw = s.yaw_deg - math.degrees(site.frame.origin[2])  # drawn in the map's own axes
        x, y = x0 + (s.c + 0.5) * res, y0 + (s.r + 0.5) * res  # the cell centre in those axes (s.x, s.y turn with yaw)
        ax.add_patch(Wedge((x, y), fan, yaw - model.fov_deg / 2, yaw + model.fov_deg / 2, alpha=0.55, color=color, lw=0))
        ax.plot(x, y, marker="s" if s.fixed else "o", ms=7, mec="k", mfc=color)
        ax.annotate(str(i + 1), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=8)
    ax.set_xlim(x0, x0 + w * res)
    ax.set_ylim(y0, y0 + h * res)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    handles = [Patch(color=SITE_COLORS[k], label=lbl) for k, lbl in (("covered", "covered"), ("overlap", "seen by 2+"),
                                                                       ("ignored", "not a target"), ("occupied", "obstacle"),
                                                                       ("unknown", "unknown"))]
    handles += [Line2D([], [], marker="o", ls="", mec="k", mfc=palette(j % 10), label=models[n].label) for j, n in enumerate(names)]
    if any(s.fixed for s in sensors):
        handles.append(Line2D([], [], marker="s", ls="", mec="k", mfc="w", label="pre-placed"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    if title:
        ax.set_title(title)
    return ax
