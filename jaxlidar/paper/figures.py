"""The paper's figures and the statistics' plots: coverage by K (Fig. 3, a panel per obstacle
count), learning curves (a panel per K), aggregate metrics and performance profiles.

Matplotlib only, no global state: every function draws into an ``Axes`` it is given or creates."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from jaxlidar.paper.methods import METHODS


def coverage_by_k(summary, optimum=None, title="Coverage by number of LiDARs"):
    """Fig. 3 as small multiples: a panel per obstacle count, a line per method (mean, error bars
    = std over seeds), the best known coverage as a dashed reference. summary: {(method,
    n_obstacles): {K: (mean %, std %)}}; optimum: {(n_obstacles, K): best known coverage %} or
    None. Returns the figure."""
    counts = sorted({n for _, n in summary} | {n for n, _ in (optimum or {})})
    fig, axes = plt.subplots(
        1, max(len(counts), 1), figsize=(3.6 * max(len(counts), 1), 3.8), sharey=True, squeeze=False
    )
    for ax, n_obs in zip(axes[0], counts):
        for (method, n), by_k in sorted(summary.items()):
            if n != n_obs:
                continue
            ks = sorted(by_k)
            ax.errorbar(
                ks,
                [by_k[k][0] for k in ks],
                yerr=[by_k[k][1] for k in ks],
                capsize=3,
                marker="o",
                ms=4,
                color=METHODS[method].color if method in METHODS else None,
                label=METHODS[method].plot_label if method in METHODS else method,
            )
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
    """intervals: {method label: {aggregate name: Interval}} (:func:`jaxlidar.paper.statistics.aggregate_intervals`):
    a panel per aggregate, a bar per method from its interval's low to high, a tick at the estimate."""
    labels = list(intervals)
    aggs = list(next(iter(intervals.values()))) if labels else []
    fig, axes = plt.subplots(
        1, max(len(aggs), 1), figsize=(3.4 * max(len(aggs), 1), 0.45 * len(labels) + 1.4), sharey=True, squeeze=False
    )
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
    (:func:`jaxlidar.paper.statistics.performance_profiles`); shaded 95% pointwise intervals."""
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
