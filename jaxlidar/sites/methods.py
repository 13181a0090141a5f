"""The methods a site is solved by (:func:`jaxlidar.sites.solver.solve`, ``jaxlidar place --method``)
and the objectives they maximise."""

METHODS = ("optimum", "greedy", "iql", "dqn", "learned")
# the paper's learners, trained on the site's own table (jaxlidar.sites.learners, imported when
# used: Flax and optax are for them only); the gain network of "learned" is trained on random maps
TABLE_LEARNERS = ("iql", "dqn")
OBJECTIVES = ("coverage", "worst-failure")
