"""The protocol's methods, a row each: the one place a method is registered.

A :class:`Method` says how the protocol runs it (``run(tables, settings, **common)``, common being
``ks``, ``n_seeds``, ``episode_len`` and ``on_k``), which budgets of the settings it reads (the
records' settings id is made of them), which record field its tables report, how the tables and
figures label it, and whether the paper has it. ``experiments.reproduce``, ``experiments.bench_algorithms``,
:mod:`jaxlidar.paper.report` and :mod:`jaxlidar.paper.figures` read this table, so adding a learner
is its file in :mod:`jaxlidar.learners` plus one :func:`register` call (the README's "Extending").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable


@dataclasses.dataclass(frozen=True)
class Method:
    """id: the records' ``method`` field; label: its name in the tables, plot_label in the figures,
    color a matplotlib colour; headline: the record field the tables report; frozen_policy: the
    field of its trained policy's greedy rollout, reported beside (None: none); run(tables,
    settings, *, ks, n_seeds, episode_len, on_k) -> records; budget: the keys of the settings it
    reads; curve_steps(settings): env steps per point of its learning curve (None: no curve);
    in_paper: whether the paper's Tables I-III have it (False: its own table, beyond the paper)."""

    id: str
    label: str
    plot_label: str
    color: str
    headline: str
    run: Callable
    budget: tuple[str, ...] = ()
    frozen_policy: str | None = None
    curve_steps: Callable | None = None
    in_paper: bool = False


METHODS: dict[str, Method] = {}


def register(method: Method) -> Method:
    """Add ``method`` to :data:`METHODS` (ValueError if its id is taken); it is returned."""
    if not isinstance(method, Method):
        raise ValueError(f"method must be a Method, got {type(method).__name__}")
    if method.id in METHODS:
        raise ValueError(f"a method {method.id!r} is registered already")
    METHODS[method.id] = method
    return method


def learners(in_paper: bool = True) -> tuple[str, ...]:
    """The ids of the learners (every method but the certified reference "optimum") the paper
    has (``in_paper``), or those beyond it, in registration order."""
    return tuple(m.id for m in METHODS.values() if m.id != "optimum" and m.in_paper == in_paper)


def _protocol():
    # imported when a method runs: the table itself (labels, fields) is what report and figures read
    from jaxlidar.paper import protocol

    return protocol


def _run_optimum(tables, st, *, ks, on_k=None, **_):
    from jaxlidar.optimum.records import run_optimum

    return run_optimum(tables, ks=ks, on_k=on_k, **st["optimum"])


def _dqn_point(st) -> int:
    return st["dqn"].total_steps // st["dqn"].curve_points


register(
    Method(
        "greedy",
        "Greedy",
        "Greedy",
        "tab:orange",
        "coverage",
        budget=("greedy",),
        in_paper=True,
        run=lambda tables, st, **common: _protocol().run_greedy(tables, config=st["greedy"], **common),
    )
)
register(
    Method(
        "iql",
        "IQL",
        "IQL",
        "tab:blue",
        "train_best_coverage",
        budget=("iql",),
        frozen_policy="final_coverage",
        curve_steps=lambda st: st["episode_len"],
        in_paper=True,
        run=lambda tables, st, **common: _protocol().run_iql(tables, config=st["iql"], **common),
    )
)
register(
    Method(
        "dqn_map",
        "DQN(map-specific)",
        "DQN (map-specific)",
        "tab:green",
        "train_best_coverage",
        budget=("dqn",),
        frozen_policy="final_coverage",
        curve_steps=_dqn_point,
        in_paper=True,
        run=lambda tables, st, **common: _protocol().run_dqn_map_specific(tables, config=st["dqn"], **common),
    )
)
register(
    Method(
        "dqn_zero_shot",
        "DQN(zero-shot)",
        "DQN (zero-shot)",
        "tab:red",
        "best_coverage",
        budget=("dqn", "n_train_maps", "n_test_maps"),
        in_paper=True,
        run=lambda tables, st, **common: _protocol().run_dqn_zero_shot(
            tables, config=st["dqn"], n_train_maps=st["n_train_maps"], n_test_maps=st["n_test_maps"], **common
        ),
    )
)
register(
    Method(
        "vdn",
        "VDN(map-specific)",
        "VDN (map-specific)",
        "tab:purple",
        "train_best_coverage",
        budget=("dqn",),
        frozen_policy="final_coverage",
        curve_steps=_dqn_point,
        run=lambda tables, st, **common: _protocol().run_vdn(tables, config=st["dqn"], **common),
    )
)
register(
    Method(
        "optimum",
        "Best known",
        "Best known placement",
        "black",
        "coverage",
        budget=("optimum",),
        run=_run_optimum,
    )
)
