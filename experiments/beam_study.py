"""How much do the paper's maps move under the beam model? Exact line of sight (Eq. 1) against
beams cast every few degrees (the paper's Sec. III-C does not give its ray count).

    python -m experiments.beam_study                      # steps 5, 1, 0.5, 0.25 degrees
    python -m experiments.beam_study --steps 1 --ks 1 2

For each visibility model and K it prints, averaged over the three paper maps, the proven optimum
(K = 1: the best pose, exhaustively; K = 2: the best pair, exhaustively over the reduced instance)
and static greedy (Eq. 7) for every K, beside the paper's Table II (IQL and Greedy). The beam
model is one candidate explanation for why the paper's K = 1 numbers exceed our proven optima:
this measures it rather than assuming it.
"""

from __future__ import annotations

import time

import numpy as np

from experiments.common import print_header
from jaxlidar import cli
from jaxlidar.maps import PAPER_OBSTACLE_COUNTS, paper_map
from jaxlidar.optimum.certified import best_pairs
from jaxlidar.optimum.heuristics import lazy_greedy
from jaxlidar.optimum.instance import reduce_instance
from jaxlidar.paper import reported
from jaxlidar.visibility import SensorConfig, visibility_table
from jaxlidar.visibility.bits import np_popcount


def measure(cfg: SensorConfig, ks) -> dict:
    """{K: (mean proven optimum % or None, mean static greedy %)} over the paper maps, and build seconds."""
    out, build = {k: ([], []) for k in ks}, 0.0
    for n in PAPER_OBSTACLE_COUNTS:
        grid = paper_map(n)
        t0 = time.perf_counter()
        table = np.asarray(visibility_table(grid, cfg))
        build += time.perf_counter() - t0
        n_free = int((~grid).sum())
        pairs = best_pairs(table, grid, reduce_instance(table, grid)) if 2 in ks else None
        for k in ks:
            best = {1: int(np_popcount(table).max()), 2: int(pairs.cells.max()) if pairs is not None else None}.get(k)
            out[k][0].append(None if best is None else 100.0 * best / n_free)
            out[k][1].append(100.0 * lazy_greedy(table, k)[1] / n_free)
    rows = {k: (None if None in opt else float(np.mean(opt)), float(np.mean(gr))) for k, (opt, gr) in out.items()}
    return dict(rows=rows, build_s=build)


def main(argv=None) -> None:
    ap = cli.Parser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--steps",
        type=cli.finite_float,
        nargs="+",
        default=[5.0, 1.0, 0.5, 0.25],
        help="beam steps in degrees (each must divide 15)",
    )
    ap.add_argument("--ks", type=int, nargs="+", default=[1, 2, 3, 4, 5], choices=[1, 2, 3, 4, 5])
    args = ap.parse_args(argv)
    cli.check_unique(args.ks, "--ks")
    cli.check_unique(args.steps, "--steps")
    models = [("exact (Eq. 1)", SensorConfig())]
    for step in args.steps:
        try:
            models.append((f"beams every {step:g} deg", SensorConfig(beam_step_deg=step)))
        except ValueError as exc:
            raise ValueError(f"--steps {step:g}: {exc}") from None
    print_header("paper maps under the beam model (60x60, 24 headings, fov 70.4, unlimited range)")
    header = "| model | build s | " + " | ".join(f"K={k} optimum | K={k} greedy" for k in args.ks) + " |"
    print(header)
    print("|" + "---|" * (2 + 2 * len(args.ks)))
    for name, cfg in models:
        res = measure(cfg, args.ks)
        cells = []
        for k in args.ks:
            opt, gr = res["rows"][k]
            cells += ["-" if opt is None else f"{opt:.1f}", f"{gr:.1f}"]
        print(f"| {name} | {res['build_s']:.1f} | " + " | ".join(cells) + " |")
    cells = []
    for k in args.ks:
        cells += [f"IQL {reported.TABLE_II['iql'][k][0]:.1f}", f"{reported.TABLE_II['greedy'][k][0]:.1f}"]
    print("| paper, Table II (IQL; Greedy) | | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    cli.run(main, "experiments.beam_study")
