"""The paper's analysis (installed with the ``paper`` extra).

* :mod:`~jaxlidar.paper.protocol`: the protocol run over every learner, map, K and seed, as flat
  records, sharded over devices by :mod:`~jaxlidar.paper.sharding`; the gain network's runs in
  :mod:`~jaxlidar.paper.gain_runs`.
* :mod:`~jaxlidar.paper.methods`: the methods, one row each: the one place a method is registered.
* :mod:`~jaxlidar.paper.reported`: the paper's reported numbers; :mod:`~jaxlidar.paper.report` our
  tables beside them.
* :mod:`~jaxlidar.paper.scores`: scores against the certified optimum;
  :mod:`~jaxlidar.paper.statistics` intervals and profiles; :mod:`~jaxlidar.paper.claims` the
  paper's claims checked.
* :mod:`~jaxlidar.paper.figures`: its figures and the statistics' plots.
"""
