"""Method "learned": the gain network trained on random maps (:mod:`jaxlidar.gain`, the packaged one
unless ``network`` says), placing sensors one after another under the rules with ``verify``
positions a step checked by exact line of sight: no training and no table for the placement
(milliseconds). One sensor model, of the network's headings and field of view (ranges may
differ: the check is exact)."""

from __future__ import annotations

import math
import time

import numpy as np

from jaxlidar.sites.problem import SiteProblem
from jaxlidar.sites.sensors import PRESETS
from jaxlidar.sites.visible_sets import fixed_rows, residual_cover
from jaxlidar.validation import check_int, check_type
from jaxlidar.visibility import pose_index, visibility_rows
from jaxlidar.visibility.bits import n_words

VERIFY = 32  # method "learned": positions a step whose exact line of sight decides (gain.place)


def check_network(problem: SiteProblem, network) -> None:
    """ValueError unless the trained gain network ``network`` (a
    :class:`~jaxlidar.gain.construct.TrainedNetwork`) can place ``problem``'s sensors: one
    sensor model, with the network's headings and field of view."""
    sensor = network.sensor
    if network.config.n_dirs != sensor.n_dirs:
        raise ValueError(
            f"the network scores {network.config.n_dirs} headings but was trained for a sensor of {sensor.n_dirs}"
        )
    if len(problem.sensors) != 1:
        raise ValueError(
            f"--method learned places one sensor model (the network scores one kind of sensor), got "
            f"{len(problem.sensors)}: {', '.join(m.name for m in problem.models)}"
        )
    if problem.n_dirs != sensor.n_dirs:
        raise ValueError(
            f"--method learned: the network scores {sensor.n_dirs} headings; give --n-dirs {sensor.n_dirs} "
            f"(got {problem.n_dirs})"
        )
    cfg = problem.models[0].config(problem.site.frame.resolution, problem.n_dirs)
    if not math.isclose(cfg.fov_deg, sensor.fov_deg, rel_tol=0, abs_tol=1e-9):
        fits = [m.name for m in PRESETS.values() if math.isclose(m.fov_deg, sensor.fov_deg, rel_tol=0, abs_tol=1e-9)]
        raise ValueError(
            f"--method learned: the network was trained for a {sensor.fov_deg:g} degree field of view"
            f"{' (' + ', '.join(fits) + ')' if fits else ''}; {problem.models[0].name} has {cfg.fov_deg:g} degrees"
        )
    if cfg.beam_step_deg != sensor.beam_step_deg:

        def cast(step):
            return f"{step:g} degree beams" if step else "exact line of sight"

        raise ValueError(
            f"--method learned: the network was trained for {cast(sensor.beam_step_deg)}; "
            f"{problem.models[0].name} is cast with {cast(cfg.beam_step_deg)}"
        )


def place_by_network(problem: SiteProblem, network=None, verify: int = VERIFY):
    """The gain network's placement of ``problem`` under its rules (method "learned" of
    :func:`solve`, which adds the bound): a :class:`~jaxlidar.gain.construct.LearnedPlacement`
    whose ``covered`` counts the target cells the pre-placed sensors leave that it covers, and
    whose ``seconds`` exclude compiling the network for the map's shape (done first)."""
    check_type(problem, SiteProblem, "problem")
    network, verify = network_inputs(problem, network, verify)
    return _place_by_network(problem, network, verify, residual_cover(problem, fixed_rows(problem))[1])


def network_inputs(problem, network, verify):
    """(the network, packaged unless given, checked against ``problem``; ``verify`` checked)."""
    from jaxlidar import gain

    network = gain.load_network() if network is None else check_type(network, gain.TrainedNetwork, "network")
    check_network(problem, network)
    return network, check_int(verify, "verify", 0, int(problem.mount.sum()))


def _place_by_network(problem, network, verify, targets):
    """:func:`place_by_network` on checked inputs, ``targets`` bool[H W] the target cells the
    pre-placed sensors leave."""
    from jaxlidar import gain

    h, w = problem.grid.shape
    rules = gain.SiteRules(
        mount=problem.mount,
        target=targets.reshape(h, w),
        fixed_cover=np.zeros(n_words(h * w), np.uint32),
        fixed_rc=np.array([f.pose[:2] for f in problem.fixed], np.int64).reshape(-1, 2),
        min_spacing=float(problem.min_spacing),
    )
    cfg = problem.models[0].config(problem.site.frame.resolution, problem.n_dirs)
    gain.score_map(network.net_params, network.config, problem.grid, problem.grid)  # compiled for the shape
    visibility_rows(problem.grid, cfg, np.argwhere(problem.mount)[:1])  # and the line-of-sight kernel
    return gain.place(network.net_params, network.config, problem.grid, problem.k, cfg, verify=verify, site=rules)


def learned_rows(problem, network, verify, targets, search) -> tuple[np.ndarray, str]:
    """(rows, how they were placed) of :func:`place_by_network`, inside :func:`solve`."""
    t0 = time.perf_counter()
    placed = _place_by_network(problem, network, verify, targets)
    compile_s = time.perf_counter() - t0 - placed.seconds
    h, w = problem.grid.shape
    rows = pose_index(placed.poses, w, problem.n_dirs, height=h)
    if not search.feasible(rows):  # the constructor keeps the rules: a placement that does not is a bug
        raise RuntimeError(f"the gain network's placement {placed.poses.tolist()} breaks the site's rules")
    how = (
        f"gain network ({'alone' if verify == 0 else f'its {verify} best positions checked a step'}), "
        f"placed in {1000 * placed.seconds:.0f} ms after {compile_s:.1f} s compiling for the map's shape"
    )
    return rows, how
