"""The ``jaxlidar`` command: ``jaxlidar place`` plans sensors on a site map, ``jaxlidar sensors``
lists the LiDAR presets.

    jaxlidar place --map site.yaml --sensor livox-mid70:2 --sensor vlp16:1 --cell 0.10 \\
        --mount near-walls:0.3 --min-spacing 1.5 --out plans/site

Every input is checked before any compute; a bad one is one line on stderr and exit status 2
(:mod:`jaxlidar.cli`).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from jaxlidar.cli import contract
from jaxlidar.io import check_output_dir

DEFAULT_MEMORY_BUDGET_MB = 4096  # jaxlidar place's, where neither --memory-budget-mb nor JAXLIDAR_MEMORY_BUDGET_MB says

PLACE_HELP = """\
Place LiDARs on a site map with a proven bound on what any placement could cover.

The map is a ROS map_server YAML (with its PGM/PNG image), or a plain floor-plan image with
--resolution. Cells are resampled to --cell metres (coarser only: a cell is a wall if any wall
pixel falls in it). Unknown cells are walls by default (--unknown free to treat them as floor).
Coverage counts the --target cells (default every free cell; "mask:IMAGE" for the cells an image
marks). Sensors stand on --mount cells: "all" free cells, "near-walls:D", the cells whose centre is
within D metres of a wall cell's centre, or "mask:IMAGE". A mask image has the map image's size;
its dark pixels mark cells (a cell is marked if any of its pixels is).

The default method "optimum" is the certified optimiser (one sensor model, no spacing: the best
placement with a proven bound, often proven optimal); with mixed models or --min-spacing it is
greedy + 1-swap under the rules with a submodular bound. "greedy" is the greedy placement alone.
"learned" is the gain network trained on random maps, placing one sensor after another under the
rules (one sensor model with the network's 24 headings and 70.4 degree field of view: livox-mid70
or livox-avia), with the submodular bound. "iql" and "dqn" train the paper's learner (its budget
and hyperparameters, one run from --seed) on the site itself and place where it found the most
coverage; sensors that share a cell or break --min-spacing are placed again by greedy (the plan's
status says how many). Greedy and the learners report the submodular bound.
--objective worst-failure then swaps sensors for the best coverage left when any one fails, with a
proven bound on that too (one sensor fewer cannot do better than the best placement of K - 1).

Writes plan.yaml (each sensor's model, x, y in metres and yaw in degrees in the map frame, and its
cell pose), plan.json (the same with coverage, overlap, the bound and gap, the coverage left when
one sensor fails, the solver's status and time) and plan.png into --out.
"""


# jaxlidar.sites.site_problem's parameters by the flags that give them, for its errors
FLAGS = {
    "min_spacing": "--min-spacing",
    "n_dirs": "--n-dirs",
    "sensors": "--sensor",
    "mount": "--mount",
    "target": "--target",
    "map": "--map",
    "resolution": "--resolution",
    "threshold": "--threshold",
    "cell": "--cell",
}


def _fixed(text: str):
    """(model name, x, y, yaw) of a --fixed MODEL@X,Y,YAW."""
    from jaxlidar.sites.sensors import preset

    name, at, rest = text.partition("@")
    parts = rest.split(",")
    if not at or len(parts) != 3:
        raise ValueError(f"--fixed {text!r} must be MODEL@X,Y,YAW (metres, metres, degrees in the map frame)")
    try:
        x, y, yaw = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--fixed {text!r}: X, Y and YAW must be numbers") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise ValueError(f"--fixed {text!r}: X, Y and YAW must be finite")
    return preset(name), x, y, yaw


def _parser() -> contract.Parser:
    ap = contract.Parser(prog="jaxlidar", description="Cooperative multi-LiDAR placement.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=contract.Parser)
    p = sub.add_parser(
        "place",
        help="place sensors on a site map",
        description=PLACE_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--map", required=True, help="ROS map YAML (map_server format), or a PNG/JPG/PGM floor plan with --resolution"
    )
    p.add_argument(
        "--resolution", type=contract.finite_float, help="metres per pixel of a plain image map (not with a YAML)"
    )
    p.add_argument(
        "--threshold",
        type=contract.finite_float,
        help="darkness above which a plain image's pixel is a wall (default 0.5)",
    )
    p.add_argument(
        "--sensor",
        action="append",
        required=True,
        metavar="NAME[:COUNT]",
        help="a preset and how many (repeat for mixed sensors; `jaxlidar sensors` lists them)",
    )
    p.add_argument("--cell", type=contract.finite_float, help="cell size in metres (default: the map's resolution)")
    p.add_argument(
        "--mount",
        default="all",
        help="where sensors may stand: all (default), near-walls:D (metres), or mask:IMAGE "
        "(an image the size of the map's, dark pixels mark mountable places)",
    )
    p.add_argument(
        "--target",
        default="all",
        help="what must be seen: all free cells (default) or mask:IMAGE (dark pixels mark the area that counts)",
    )
    p.add_argument(
        "--min-spacing",
        type=contract.finite_float,
        default=0.0,
        help="least distance between sensors, metres (default 0)",
    )
    p.add_argument(
        "--fixed",
        action="append",
        default=[],
        metavar="NAME@X,Y,YAW",
        help="a pre-placed sensor (metres, degrees); counts toward coverage, never moved",
    )
    p.add_argument(
        "--unknown", choices=("opaque", "free"), default="opaque", help="unknown cells: walls (default) or floor"
    )
    p.add_argument("--n-dirs", type=int, default=24, help="headings per sensor (default 24, 15 degrees apart)")
    p.add_argument(
        "--method",
        choices=("optimum", "greedy", "iql", "dqn", "learned"),
        default="optimum",
        help="default: optimum (certified); iql / dqn: the paper's learners trained on this site; learned: the "
        "gain network trained on random maps (no training here, milliseconds to place)",
    )
    p.add_argument(
        "--network",
        default=None,
        help="--method learned: a network written by python -m experiments.learned "
        "--package (default: the one in the package, jaxlidar/data/gain_net.npz)",
    )
    p.add_argument(
        "--verify",
        type=int,
        default=None,
        help="--method learned: positions a step whose exact line of sight "
        "decides among the network's best (default 32; 0: the network alone)",
    )
    p.add_argument("--seed", type=int, default=0, help="the learners' run (--method iql / dqn; default 0)")
    p.add_argument(
        "--objective",
        choices=("coverage", "worst-failure"),
        default="coverage",
        help="maximise coverage (default), or the coverage left when the worst single sensor fails",
    )
    p.add_argument(
        "--memory-budget-mb",
        type=int,
        default=None,
        help="memory the tables and the solvers may take, in MiB (default: JAXLIDAR_MEMORY_BUDGET_MB if set, "
        "else 4096); a site that would need more is refused before any compute",
    )
    p.add_argument(
        "--time-limit",
        type=contract.finite_float,
        default=60.0,
        help="seconds for the exact search, and again for refining the bound (default 60); on streamed sets "
        "(a site whose table does not fit the memory budget) the whole solve's, the bound's descent taking "
        "what greedy and 1-swap leave",
    )
    p.add_argument("--out", required=True, help="output folder for plan.yaml, plan.json, plan.png")
    sub.add_parser("sensors", help="list the LiDAR presets", description="List the LiDAR presets (FOV, range, source).")
    return ap


def _network(args, problem):
    """The gain network of --method learned, loaded and checked against the problem (None for the
    other methods, which take neither --network nor --verify)."""
    from jaxlidar import sites

    if args.method != "learned":
        for flag, value in (("--network", args.network), ("--verify", args.verify)):
            if value is not None:
                raise ValueError(f"{flag} is for --method learned, not --method {args.method}")
        return None
    from jaxlidar import gain

    if args.objective != "coverage":
        raise ValueError(
            f"--method learned places for coverage; --objective {args.objective} needs --method optimum or greedy"
        )
    if args.verify is not None and not 0 <= args.verify <= int(problem.mount.sum()):
        raise ValueError(
            f"--verify must be in [0, {int(problem.mount.sum())}] (the mountable cells), got {args.verify}"
        )
    network = gain.load_network(args.network)
    sites.check_network(problem, network)
    return network


def place(args) -> None:
    from jaxlidar import sites
    from jaxlidar.visibility import memory_budget, memory_budget_bytes
    from jaxlidar.visibility.memory import CG_RESERVE_BYTES

    site, res, problem = _problem_of(args)  # everything is read and checked before the work starts
    args.network_loaded = _network(args, problem)
    if args.memory_budget_mb is not None:
        budget = args.memory_budget_mb * 2**20
    else:
        budget = (
            memory_budget_bytes() if "JAXLIDAR_MEMORY_BUDGET_MB" in os.environ else DEFAULT_MEMORY_BUDGET_MB * 2**20
        )
    with memory_budget(budget):
        kind, need = sites.visibility_plan(problem, args.method, args.objective)
        if args.method in sites.TABLE_LEARNERS:
            from jaxlidar.sites import learners

            learners.check_memory(problem, args.method)
        out = Path(args.out)
        check_output_dir(out)
        what = (
            "the table and the solvers' copies"
            if kind == "table"
            else "the streamed visible sets (the dense table would not fit: one line-of-sight set per mountable cell)"
        )
        lp = (
            f"; the bound's LP may then take the rest of the budget, less {CG_RESERVE_BYTES / 2**30:.0f} GiB kept "
            f"for the process"
            if kind == "streamed" and args.method == "optimum"
            else ""
        )
        print(
            f"memory plan: {what}, about {need / 2**30:.2f} GiB of a {budget / 2**30:.2f} GiB budget "
            f"(--memory-budget-mb){lp}"
        )
        _solve_and_write(args, site, res, problem, out, kind)


def place_problem(argv: list[str]):
    """The :class:`~jaxlidar.sites.SiteProblem` that ``jaxlidar place ARGV`` would solve (the
    map read and every flag checked, nothing computed): what a benchmark or a test compares with
    the problem it builds itself."""
    return _problem_of(_parser().parse_args(["place", *argv]))[2]


def _problem_of(args):
    """(site, metres per cell, :class:`~jaxlidar.sites.SiteProblem`) of ``jaxlidar place``'s
    parsed arguments: the map read and every flag checked, nothing computed yet."""
    from jaxlidar import sites
    from jaxlidar.sites import assemble

    if args.min_spacing < 0:
        raise ValueError(f"--min-spacing must be >= 0 metres, got {args.min_spacing}")
    if not args.out.strip():
        raise ValueError("--out must be a folder path, got an empty one")
    if not 1 <= args.n_dirs <= sites.MAX_N_DIRS:
        raise ValueError(f"--n-dirs must be in [1, {sites.MAX_N_DIRS}], got {args.n_dirs}")
    if args.time_limit <= 0:
        raise ValueError(f"--time-limit must be > 0 seconds, got {args.time_limit}")
    if not 0 <= args.seed <= 2**31 - 1:
        raise ValueError(f"--seed must be in [0, {2**31 - 1}], got {args.seed}")
    if args.memory_budget_mb is not None and args.memory_budget_mb < 1:
        raise ValueError(f"--memory-budget-mb must be >= 1 MiB, got {args.memory_budget_mb}")
    sensors = [assemble.sensor_count(s, "--sensor") for s in args.sensor]
    contract.check_unique([m.name for m, _ in sensors], "--sensor")
    fixed = [_fixed(f) for f in args.fixed]
    problem = assemble.site_problem(
        args.map,
        sensors,
        resolution=args.resolution,
        threshold=args.threshold,
        cell=args.cell,
        mount=args.mount,
        target=args.target,
        fixed=fixed,
        min_spacing=args.min_spacing,
        n_dirs=args.n_dirs,
        unknown=args.unknown,
        names=FLAGS | {"fixed": [f"--fixed {text}" for text in args.fixed]},
    )
    return problem.site, problem.site.frame.resolution, problem


def _solve_and_write(args, site, res, problem, out, kind) -> None:
    from tqdm import tqdm

    from jaxlidar import sites
    from jaxlidar.sites import plan_files

    with tqdm(total=3, desc="jaxlidar place", unit="step", leave=False, file=sys.stderr) as bar:
        n_mount = int(problem.mount.sum())
        bar.set_postfix_str(f"visibility of {n_mount:,} mountable cells")

        def swept(done):  # the streamed sets: a chunk of positions at a time
            bar.set_postfix_str(f"visibility: {done:,} of {n_mount:,} mountable cells swept")

        built = (
            dict(table=sites.build_table(problem)) if kind == "table" else dict(sets=sites.build_sets(problem, swept))
        )
        bar.update(1)
        bar.set_postfix_str(f"solving ({args.method})")
        learned = (
            {}
            if args.method != "learned"
            else dict(network=args.network_loaded, verify=sites.VERIFY if args.verify is None else args.verify)
        )
        plan = sites.solve(
            problem,
            args.method,
            time_limit=args.time_limit,
            objective=args.objective,
            seed=args.seed,
            **built,
            **learned,
        )
        bar.update(1)
        bar.set_postfix_str("writing the plan")
        paths = plan_files.write_plan(out, problem, plan)
        bar.update(1)
    print(
        f"placed {problem.k} sensor(s) on {site.shape[0]} x {site.shape[1]} cells of {res:g} m: coverage "
        f"{100 * plan.coverage:.2f}% (proven bound {100 * plan.upper_bound:.2f}%, gap {100 * plan.gap:.2f}%"
        f"{', optimal' if plan.proven_optimal else ''}), overlap {100 * plan.overlap:.2f}%, "
        f"one sensor failed: >= {100 * plan.robustness_min:.2f}%"
        + (f" (proven bound {100 * plan.robust_upper_bound:.2f}%)" if plan.robust_upper_bound is not None else "")
        + f"; {plan.status}"
    )
    print("wrote " + ", ".join(str(p) for p in paths))


def main(argv=None) -> None:
    args = _parser().parse_args(argv)
    if args.command == "sensors":
        from jaxlidar.sites.sensors import PRESETS, describe_presets

        print(describe_presets())
        print("\nsources:")
        for m in PRESETS.values():
            print(f"  {m.name}: {m.source}")
        return
    contract.run(lambda: place(args), "jaxlidar place")


if __name__ == "__main__":
    main()
