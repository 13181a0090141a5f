"""``experiments.sweep --method gain_net``: the gain network (beyond the paper) as a seed sweep.

Run (map, K, seed) is network ``seed`` (trained on random maps only, :func:`jaxlidar.paper.gain_runs.
train_gain_nets`, so the same network serves every map and K) placing K sensors on the map,
frozen: alone (``coverage``) and with its ``--verify`` best positions a step checked exactly
(``checked_coverage``), both over the map's free cells; ``wall_s`` is the two placements' time.
The networks are kept beside the records, ``<out>.nets/seed-S.npz`` in the packaged format
(``jaxlidar place --method learned --network`` loads them), each written atomically when its
chunk of seeds (``--chunk``, one vmapped training program) is trained, and reused by a rerun with
the same settings, so an interrupted sweep never trains a finished network again. A network's
random draws do not depend on the chunk; its weights may in the last bits (see
:func:`jaxlidar.paper.gain_runs.train_gain_nets`), and so, rarely, a placement that ties. Training is
host-driven, in this process: one process only (not under ``experiments.launch``).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import jax
from tqdm import tqdm

from jaxlidar import gain
from jaxlidar.paper import gain_runs
from jaxlidar.validation import check_int
from jaxlidar.visibility import SensorConfig


def net_config(args) -> gain.GainNetConfig:
    """The network and training of ``--train-steps`` (:func:`jaxlidar.gain.network.trained_for`)."""
    return gain.trained_for(check_int(args.train_steps, "--train-steps", 1))


def learner_settings(args) -> dict:
    """What determines a network and its placements besides the seed, as the records store it."""
    check_int(args.train_maps, "--train-maps", 1)
    check_int(args.verify, "--verify", 1)
    return dict(net=dataclasses.asdict(net_config(args)), train_maps=args.train_maps, data_seed=0, verify=args.verify)


def nets_folder(out: Path) -> Path:
    """Where a sweep's networks are kept: ``<out>.nets`` (the whole file name: two sweeps whose files
    differ by suffix keep theirs apart)."""
    return out.with_name(f"{out.name}.nets")


def networks(args, out: Path, learner: dict, seeds, writer: bool) -> dict:
    """{seed: net_params} for ``seeds``: loaded where :func:`nets_folder` holds the seed's network
    trained with these settings, the others trained (chunks of ``--chunk`` seeds) and saved."""
    folder, config, found = nets_folder(out), net_config(args), {}
    for s in seeds:
        path = folder / f"seed-{s}.npz"
        try:
            net = gain.load_network(path) if path.is_file() else None
        except ValueError as exc:  # cut off or foreign: trained again and rewritten
            tqdm.write(f"{path}: {' '.join(str(exc).split())[:200]}; training it again")
            net = None
        if (
            net is not None
            and net.meta.get("settings") == learner
            and net.meta.get("seed") == s
            and net.meta.get("base_seed") == args.base_seed
        ):
            found[s] = net.net_params
    missing = [s for s in seeds if s not in found]
    if missing and writer:
        folder.mkdir(parents=True, exist_ok=True)
    for i in range(0, len(missing), args.chunk):
        chunk = missing[i : i + args.chunk]
        tqdm.write(f"training gain networks for seeds {chunk[0]}..{chunk[-1]} ({len(chunk)}) on {args.train_maps} maps")
        nets, loss, info = gain_runs.train_gain_nets(
            chunk, config, args.train_maps, data_seed=0, base_seed=args.base_seed
        )
        for j, s in enumerate(chunk):
            found[s] = jax.tree.map(lambda x, j=j: x[j], nets)
            if writer:
                gain.save_network(
                    folder / f"seed-{s}.npz",
                    found[s],
                    config,
                    SensorConfig(),
                    dict(
                        settings=learner,
                        seed=s,
                        base_seed=args.base_seed,
                        trained_by="python -m experiments.sweep --method gain_net",
                        final_loss=float(loss[j, -1]),
                        train_s=info["train_s"] / len(chunk),
                        data_s=info["data_s"],
                    ),
                )
    return found


def sweep(args, grids, settings, done, out: Path, writer: bool, append, finish) -> None:
    """Every (map, K, seed) of the arguments not in ``done``, appended to ``out`` (``append(out,
    rows)``, the sweep's) map by map and K by K; then ``finish()`` (the sweep's summary)."""

    if jax.process_count() > 1:
        raise ValueError("--method gain_net trains its networks in one process; run it without experiments.launch")
    todo = {(spec, k): [s for s in range(args.seeds) if (spec, k, s) not in done] for spec in grids for k in args.ks}
    seeds = sorted({s for need in todo.values() for s in need})
    learner = next(iter(settings.values()))["learner"]
    nets = networks(args, out, learner, seeds, writer) if seeds else {}
    config = net_config(args)
    bar = tqdm(total=sum(map(len, todo.values())), desc="gain_net", unit="run", disable=not writer)
    for (spec, k), need in todo.items():
        rows = []
        for s in need:
            t0 = time.perf_counter()
            fields = gain_runs.gain_net_record(nets[s], config, grids[spec], k, args.verify)
            rows.append(
                dict(
                    method="gain_net",
                    map=spec,
                    K=k,
                    seed=s,
                    wall_s=time.perf_counter() - t0,
                    settings=settings[spec],
                    **{f: fields[f] for f in ("coverage", "checked_coverage", "pose", "checked_pose")},
                )
            )
            bar.update(1)
        if writer and rows:
            append(out, rows)
    bar.close()
    if writer:
        finish()
