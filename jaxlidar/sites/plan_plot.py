"""A site plan drawn in metres (plan.png): obstacles, unknown cells, the target cells covered
once or more, each sensor's field of view and marker, and a legend."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Wedge

from jaxlidar.sites.site_map import OCCUPIED, UNKNOWN

SITE_COLORS = {
    "free": (1.0, 1.0, 1.0),
    "ignored": (0.93, 0.93, 0.90),
    "covered": (0.70, 0.85, 1.00),
    "overlap": (0.30, 0.55, 0.95),
    "occupied": (0.15, 0.15, 0.15),
    "unknown": (0.55, 0.55, 0.55),
}


def site_plan(site, target, masks, sensors, models, title=None, ax=None):
    """A placement on a real site, in metres (map frame, +y up): obstacles, unknown cells, target
    cells covered once (light) or more (dark), free cells outside the target (pale), each sensor's
    field-of-view wedge (to its range, or the map's diagonal) and marker, and a legend.

    site: :class:`~jaxlidar.sites.Site`; target bool[H, W]; masks bool[n, H, W] the sensors'
    visible sets; sensors: :class:`~jaxlidar.sites.plan.PlacedSensor` s; models {name: SensorModel}.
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
        ax.add_patch(
            Wedge((x, y), fan, yaw - model.fov_deg / 2, yaw + model.fov_deg / 2, alpha=0.55, color=color, lw=0)
        )
        ax.plot(x, y, marker="s" if s.fixed else "o", ms=7, mec="k", mfc=color)
        ax.annotate(str(i + 1), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=8)
    ax.set_xlim(x0, x0 + w * res)
    ax.set_ylim(y0, y0 + h * res)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    handles = [
        Patch(color=SITE_COLORS[k], label=lbl)
        for k, lbl in (
            ("covered", "covered"),
            ("overlap", "seen by 2+"),
            ("ignored", "not a target"),
            ("occupied", "obstacle"),
            ("unknown", "unknown"),
        )
    ]
    handles += [
        Line2D([], [], marker="o", ls="", mec="k", mfc=palette(j % 10), label=models[n].label)
        for j, n in enumerate(names)
    ]
    if any(s.fixed for s in sensors):
        handles.append(Line2D([], [], marker="s", ls="", mec="k", mfc="w", label="pre-placed"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    if title:
        ax.set_title(title)
    return ax
