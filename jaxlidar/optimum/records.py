"""Every (map, K) of a set of maps, certified: the flat records behind the tables' "Best known",
"Proven upper bound" and "Greedy + 1-swap" columns (``make reproduce``, ``experiments.optimum``).

Per map: the exact reduction (:mod:`~jaxlidar.optimum.instance`) and the exhaustive pair scan
(K-independent, done once). Per (map, K): lazy static greedy and 1-swap (done once and handed to
the solver), :func:`~jaxlidar.optimum.certified.max_coverage`, and optionally the band variant.
"""

from __future__ import annotations

import time

import jax
import numpy as np

from jaxlidar.optimum.band import band_max_coverage
from jaxlidar.optimum.certified import best_pairs, max_coverage
from jaxlidar.optimum.heuristics import greedy_then_swap
from jaxlidar.optimum.instance import reduce_instance


def run_optimum(
    tables, ks=(1, 2, 3, 4, 5), extend_top=32, time_limit=300.0, radius=4, band=None, skip=(), on_record=None, on_k=None
):
    """Best known placement, proven upper bound and gap per (map, K) (see
    :mod:`jaxlidar.optimum.certified`), with lazy static greedy and greedy + 1-swap beside them.
    ``tables``: {n_obstacles: (grid, table)}. One record per (map, K) (``seed`` 0: nothing here is
    random); ``skip`` holds (n_obstacles, K) pairs already done; ``on_record(rec)`` is called as
    each record is finished (so a caller can save it at once); ``on_k(k)`` after each K. ``band``:
    (low, high) to add, for K >= 2, the best placement whose overlap lies in the band
    (:mod:`jaxlidar.optimum.band`) as ``band_*`` fields."""
    obstacles = sorted(tables)
    host = {n: (np.asarray(tables[n][0]), np.asarray(tables[n][1])) for n in obstacles}  # one host copy per map
    instances, reduce_s = {}, {}
    for n in obstacles:
        t0 = time.perf_counter()
        instances[n] = reduce_instance(host[n][1], host[n][0], radius=radius)
        reduce_s[n] = time.perf_counter() - t0
    records, pairs, on_device = [], {}, {}
    for k in ks:
        for n in obstacles:
            if (n, k) in skip:
                continue
            grid, table = host[n]
            inst = instances[n]
            if k >= 2 and n not in pairs and extend_top:  # K-independent: once per map
                pairs[n] = best_pairs(table, grid, inst)
            if n not in on_device:
                on_device[n] = jax.device_put(table)  # uploaded once per map, not per search
            heuristic = greedy_then_swap(table, k, on_device[n])
            res = max_coverage(
                table,
                grid,
                k,
                inst,
                extend_top=extend_top,
                time_limit=time_limit,
                pairs=pairs.get(n),
                heuristic=heuristic,
                table_dev=on_device[n],
            )
            rec = dict(
                method="optimum",
                n_obstacles=n,
                K=k,
                seed=0,
                coverage=res.coverage,
                overlap=res.overlap,
                upper_bound=res.upper_bound,
                gap=res.gap,
                proven_optimal=res.proven_optimal,
                greedy=heuristic.greedy_cells / inst.n_free,
                greedy_swap=int(heuristic.swap.covered) / inst.n_free,
                solve_s=res.seconds,
                heuristic_s=heuristic.seconds,
                reduce_s=reduce_s[n],
                status=res.status,
                best_pose=res.pose.tolist(),
                reduction=inst.stats,
            )
            if band is not None and k >= 2:
                b = band_max_coverage(table, grid, k, res, *band, time_limit=time_limit)
                rec.update(
                    band_low=band[0],
                    band_high=band[1],
                    band_coverage=b.coverage,
                    band_overlap=b.overlap,
                    band_upper_bound=b.upper_bound,
                    band_gap=b.gap,
                    band_proven_optimal=b.proven_optimal,
                    band_s=b.seconds,
                    band_status=b.status,
                    band_pose=b.pose.tolist(),
                )
            records.append(rec)
            if on_record is not None:
                on_record(rec)
        if on_k is not None:
            on_k(k)
    return records
