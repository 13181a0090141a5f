"""The paper's analysis: its protocol run over every learner, map, K and seed (:mod:`~jaxlidar.paper.protocol`,
sharded over devices by :mod:`~jaxlidar.paper.sharding`) by the methods of :mod:`~jaxlidar.paper.methods`
(one row each: the one place a method is registered), its reported numbers
(:mod:`~jaxlidar.paper.reported`), our tables beside them (:mod:`~jaxlidar.paper.report`), scores
against the certified optimum (:mod:`~jaxlidar.paper.scores`), intervals and profiles
(:mod:`~jaxlidar.paper.statistics`), its claims checked (:mod:`~jaxlidar.paper.claims`) and its
figures (:mod:`~jaxlidar.paper.figures`). Installed with the ``paper`` extra.
"""
