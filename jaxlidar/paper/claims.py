"""The paper's claims, each checked on our protocol's records with an interval or a probability
of improvement (:mod:`jaxlidar.paper.statistics`), and a verdict at 95% confidence.

A claim *holds* when its interval lies entirely on the claimed side (a difference above 0),
*does not hold* when it lies entirely on the other side, and is *not resolved* when the interval
straddles the line (more seeds would be needed to tell) or a method has fewer than ``MIN_SEEDS``
seeds per task (a bootstrap over 1-4 runs has intervals too narrow to trust). Every comparison
is made on the same (map, K) tasks: those every method present ran.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxlidar.paper import statistics as st
from jaxlidar.paper.scores import MEASURES, Measure, common_tasks, score_matrix

HOLDS, FAILS, OPEN = "holds", "does not hold", "not resolved"
MIN_SEEDS = 5  # fewer seeds per task: no verdict
_BY_LABEL = {m.label: m for m in MEASURES}
GREEDY, IQL, IQL_POLICY = _BY_LABEL["Greedy"], _BY_LABEL["IQL, best visited"], _BY_LABEL["IQL, policy"]
DQN, DQN_POLICY = _BY_LABEL["DQN map-specific, best visited"], _BY_LABEL["DQN map-specific, policy"]
ZERO_SHOT = _BY_LABEL["DQN zero-shot, frozen policy"]
# the same measure as the zero-shot one (the best state of a frozen greedy rollout from the run's
# start poses), for the map-specific networks
DQN_ROLLOUT = Measure("DQN map-specific, frozen policy", "dqn_map", "best_coverage")


@dataclasses.dataclass(frozen=True)
class Claim:
    claim: str  # the paper's words
    measurement: str  # ours, with intervals
    verdict: str  # HOLDS, FAILS or OPEN


def _side(iv: st.Interval, line: float) -> str:
    return HOLDS if iv.above(line) else FAILS if iv.below(line) else OPEN


def _all(verdicts) -> str:
    verdicts = list(verdicts)
    return FAILS if FAILS in verdicts else HOLDS if all(v == HOLDS for v in verdicts) else OPEN


def _by_measure(verdicts: dict) -> str:
    """One verdict if every measure agrees, else each with its measure: "holds (a); does not hold (b)"."""
    if len(set(verdicts.values())) == 1:
        return next(iter(verdicts.values()))
    return "; ".join(f"{v} ({what})" for what, v in verdicts.items())


def _pct(iv: st.Interval) -> str:
    return f"{100 * iv.estimate:.1f}% [{100 * iv.low:.1f}, {100 * iv.high:.1f}]"


def check(records, best, reps: int = st.DEFAULT_REPS, seed: int = 0, tasks=None) -> list[Claim]:
    """Each claim whose methods are in ``records`` (normalised by ``best``: {task: Optimum}), on
    ``tasks`` (default: the tasks every method present ran)."""
    tasks = common_tasks(records, MEASURES, best) if tasks is None else tuple(tasks)

    def scores(measure, only=None, normalise=True):
        m = score_matrix(records, measure, best, tasks=tasks if only is None else only, normalise=normalise)
        return None if m is None else m.scores

    def enough(*arrays):
        return all(a.shape[0] >= MIN_SEEDS for a in arrays)

    def side(iv, line, *arrays):
        return _side(iv, line) if enough(*arrays) else OPEN

    def poi(x, y, name):
        return st.improvement_interval(scores(x), scores(y), reps, seed, name)

    def mean_of(measure):  # the same interval as the report's table
        return st.interval(scores(measure), st.mean, reps, seed, f"{measure.label}/Mean")

    present = {m.method for m in MEASURES if scores(m) is not None}
    claims = []
    for measure_iql, others, what in (
        (IQL, (GREEDY, DQN), "best placement visited"),
        (IQL_POLICY, (GREEDY, DQN_POLICY), "trained policy"),
    ):
        others = [o for o in others if o.method in present]
        if "iql" not in present or not others:
            continue
        # "highest average": the difference of mean scores decides; P(IQL > X) is shown beside it
        diffs = {
            o.label: st.difference_interval(
                scores(o), scores(measure_iql), st.mean, reps, seed, f"mean/{measure_iql.label}-{o.label}"
            )
            for o in others
        }
        pois = {o.label: poi(measure_iql, o, f"{measure_iql.label}>{o.label}") for o in others}
        text = "; ".join(
            [f"mean score {measure_iql.label} {_pct(mean_of(measure_iql))}"]
            + [f"{o.label} {_pct(mean_of(o))}" for o in others]
            + [
                f"IQL minus {name}: {100 * iv.estimate:+.1f} pts [{100 * iv.low:+.1f}, {100 * iv.high:+.1f}], "
                f"P(IQL > {name}) = {pois[name]}"
                for name, iv in diffs.items()
            ]
        )
        claims.append(
            Claim(
                f"IQL achieves the highest average coverage ({what})",
                text,
                _all(side(iv, 0.0, scores(measure_iql), scores(o)) for o, iv in zip(others, diffs.values())),
            )
        )
    if "iql" in present:
        others = [o for o in (GREEDY, DQN) if o.method in present]
        if others:
            diffs = {
                o.label: st.difference_interval(
                    scores(IQL),
                    scores(o),
                    st.seed_spread,
                    reps,
                    seed,
                    f"spread/{o.label}",
                    on_resamples=st.resampled_seed_spread,
                )
                for o in others
            }
            spreads = {
                m.label: st.interval(
                    scores(m), st.seed_spread, reps, seed, f"spread/{m.label}", on_resamples=st.resampled_seed_spread
                )
                for m in [IQL] + others
            }
            text = (
                "seed-to-seed std of the score (per task, averaged): "
                + ", ".join(f"{name} {_pct(iv)}" for name, iv in spreads.items())
                + "; "
                + "; ".join(f"{name} minus IQL {_pct(iv)}" for name, iv in diffs.items())
            )
            claims.append(
                Claim(
                    "IQL has low variance across seeds (lower than Greedy and DQN)",
                    text,
                    _all(side(iv, 0.0, scores(IQL), scores(o)) for o, iv in zip(others, diffs.values())),
                )
            )
    if "dqn_map" in present:
        # per map and added LiDAR, Bonferroni-corrected: a drop on one map is not averaged away
        ks_of = {m: sorted(k for mm, k in tasks if mm == m) for m in sorted({m for m, _ in tasks})}
        pairs = [((m, a), (m, b)) for m, ks in ks_of.items() for a, b in zip(ks, ks[1:])]
        confidence = 1 - (1 - st.CONFIDENCE) / max(len(pairs), 1)
        steps = {
            (t0, t1): st.difference_interval(
                scores(DQN, (t0,), False),
                scores(DQN, (t1,), False),
                st.mean,
                reps,
                seed,
                f"dqn/{t0}->{t1}",
                confidence=confidence,
            )
            for t0, t1 in pairs
        }
        if steps:
            # HOLDS here: coverage grows with K, or has nothing left to gain (every run at the optimum)
            at_optimum = {pair: bool(np.all(scores(DQN, (pair[0],)) >= 1.0 - 1e-9)) for pair in steps}
            verdicts = [
                HOLDS if at_optimum[pair] and not iv.below(0.0) else side(iv, 0.0, scores(DQN))
                for pair, iv in steps.items()
            ]
            verdict = HOLDS if FAILS in verdicts else FAILS if all(v == HOLDS for v in verdicts) else OPEN
            falls = [f"{t0[0]} K {t0[1]}->{t1[1]}" for (t0, t1), iv in steps.items() if iv.below(0.0)]
            ceiling = [f"{t0[0]} K {t0[1]}->{t1[1]}" for (t0, t1) in steps if at_optimum[(t0, t1)]]
            smallest = min(steps.items(), key=lambda kv: kv[1].estimate)
            (t0, t1), iv = smallest
            text = (
                f"DQN map-specific mean coverage (best visited), per map, when a LiDAR is added: {len(steps)} steps, "
                f"each at {100 * confidence:.1f}% (Bonferroni); significant rises at "
                f"{sum(iv.above(0.0) for iv in steps.values())}, falls at {', '.join(falls) or 'none'}, already at the "
                f"optimum in every run at {', '.join(ceiling) or 'none'}; the smallest change "
                f"{100 * iv.estimate:+.1f} pts [{100 * iv.low:+.1f}, {100 * iv.high:+.1f}] ({t0[0]} K "
                f"{t0[1]}->{t1[1]}) "
                "(irregular = coverage falls at some step)"
            )
            claims.append(Claim("DQN exhibits irregular scaling with the number of LiDARs", text, verdict))
    if {"dqn_map", "dqn_zero_shot"} <= present:
        iv = poi(DQN_ROLLOUT, ZERO_SHOT, "transfer")
        text = (
            f"mean score: zero-shot {_pct(mean_of(ZERO_SHOT))}, map-specific (same measure) "
            f"{_pct(mean_of(DQN_ROLLOUT))}; "
            f"P(map-specific > zero-shot) = {iv}"
        )
        claims.append(
            Claim(
                "Zero-shot transfer of DQN is weak (generalisation remains challenging)",
                text,
                side(iv, 0.5, scores(DQN_ROLLOUT), scores(ZERO_SHOT)),
            )
        )
    if {"iql", "greedy"} <= present:
        pois = {
            what: poi(m, GREEDY, f"{m.label}>Greedy") for m, what in ((IQL, "best visited"), (IQL_POLICY, "policy"))
        }
        text = "; ".join(f"P(IQL, {what} > Greedy) = {iv}" for what, iv in pois.items())
        claims.append(
            Claim(
                "IQL outperforms the Greedy baseline",
                text,
                _by_measure(
                    {
                        what: side(iv, 0.5, scores(m), scores(GREEDY))
                        for (m, what), iv in zip(((IQL, "best visited"), (IQL_POLICY, "policy")), pois.values())
                    }
                ),
            )
        )
    return claims


def to_markdown(claims) -> str:
    lines = ["| The paper's claim | Our measurement (95% CI) | Verdict |", "|---|---|---|"]
    lines += [f"| {c.claim} | {c.measurement} | **{c.verdict}** |" for c in claims]
    return "\n".join(lines) + "\n"
