"""Beyond the paper: a learned constructive placement that transfers to maps it never saw.

* :mod:`~jaxlidar.gain.network`: a fully convolutional network scoring every pose of a map by its
  share of the uncovered cells, trained on random maps (``make_train(config) -> train(key, data)``).
* :mod:`~jaxlidar.gain.data`: its training data: states along greedy placements, every pose's exact gain.
* :mod:`~jaxlidar.gain.construct`: placement by a trained network under a site's rules, alone or
  with its best positions checked by exact line of sight; the packaged network's format.
"""

from jaxlidar.gain.construct import (
    KIND,
    PACKAGED,
    LearnedPlacement,
    SiteRules,
    TrainedNetwork,
    check_net_params,
    digest,
    load_network,
    place,
    place_random,
    save_network,
    score_map,
)
from jaxlidar.gain.data import ROOMS_SEED, TRAIN_OBSTACLES, GainData, build, map_states, training_maps
from jaxlidar.gain.network import (
    GainNet,
    GainNetConfig,
    GainTrainResult,
    GainTrainState,
    features,
    init_net,
    loss_fn,
    make_train,
    patches,
    scores,
    symmetry,
    trained_for,
)

__all__ = [
    "GainData",
    "GainNet",
    "GainNetConfig",
    "GainTrainResult",
    "GainTrainState",
    "KIND",
    "LearnedPlacement",
    "PACKAGED",
    "ROOMS_SEED",
    "SiteRules",
    "TRAIN_OBSTACLES",
    "TrainedNetwork",
    "build",
    "check_net_params",
    "digest",
    "features",
    "init_net",
    "load_network",
    "loss_fn",
    "make_train",
    "map_states",
    "patches",
    "place",
    "place_random",
    "save_network",
    "score_map",
    "scores",
    "symmetry",
    "trained_for",
    "training_maps",
]
