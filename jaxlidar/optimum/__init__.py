"""How good is good: the best K-pose coverage of a map (Eq. 2) with a proven upper bound.

Host-side optimisers over a map's visibility table (NumPy, SciPy, a few jitted kernels), with
wall-clock limits and certificates; nothing here is differentiable or vmapped over seeds.

* :mod:`~jaxlidar.optimum.table`: checks of a table against its grid, and exact coverage counts.
* :mod:`~jaxlidar.optimum.instance`: max coverage as a set-cover instance, reduced exactly.
* :mod:`~jaxlidar.optimum.heuristics`: lazy static greedy, greedy completion, 1-swap local search.
* :mod:`~jaxlidar.optimum.certified`: :func:`max_coverage`, the certified solver (exact for K <= 3).
* :mod:`~jaxlidar.optimum.triples`: the exact K = 3 branch and bound.
* :mod:`~jaxlidar.optimum.band`: the same with the overlap ratio inside the band of Eq. 10.
* :mod:`~jaxlidar.optimum.lagrangian`: the Lagrangian (LP-dual) bound with a budget per part, by
  subgradient steps.
* :mod:`~jaxlidar.optimum.column_generation`: the same bound, its multipliers from the LP over a
  working set of poses.
* :mod:`~jaxlidar.optimum.support_swap`: a placement from the LP's support: 1-swap, pair swap and
  kicks over the poses it uses.
* :mod:`~jaxlidar.optimum.streamed`: gains and greedy over streamed line-of-sight sets, where the
  dense table does not fit.
* :mod:`~jaxlidar.optimum.rows`: the rows sources a search reads (dense table rows or streamed sets).
* :mod:`~jaxlidar.optimum.search`: greedy and 1-swap under rules (counts per model, spacing) over a rows source.
* :mod:`~jaxlidar.optimum.records`: every (map, K) of a set of maps as flat records (the tables' columns).

The learners, which these certify against, live in :mod:`jaxlidar.learners`.
"""
