"""Adapters of the JAX env to other multi-agent APIs (optional extras): a PettingZoo
``ParallelEnv`` (:mod:`~jaxlidar.wrappers.pettingzoo_env`) and a JaxMARL ``MultiAgentEnv``
(:mod:`~jaxlidar.wrappers.jaxmarl_env`).
"""
