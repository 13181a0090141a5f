"""The paper's claims, each checked on our protocol's records with an interval or a probability
of improvement (:mod:`jaxlidar.statistics`), and a verdict at 95% confidence.

A claim *holds* when its interval lies entirely on the claimed side (a probability of improvement
above 0.5, a difference above 0), *does not hold* when it lies entirely on the other side, and is
*not resolved* when the interval straddles the line: more seeds would be needed to tell.
"""

from __future__ import annotations

import dataclasses

from jaxlidar import statistics as st
from jaxlidar.scores import MEASURES, Measure, score_matrix

HOLDS, FAILS, OPEN = "holds", "does not hold", "not resolved"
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


def check(records, best, reps: int = st.DEFAULT_REPS, seed: int = 0) -> list[Claim]:
    """Each claim whose methods are in ``records`` (normalised by ``best``: {task: Optimum})."""
    def scores(measure, tasks=None, normalise=True):
        m = score_matrix(records, measure, best, tasks=tasks, normalise=normalise)
        return None if m is None else m.scores

    def poi(x, y, name):
        return st.improvement_interval(scores(x), scores(y), reps, seed, name)

    def mean_of(measure):
        return st.interval(scores(measure), st.mean, reps, seed, f"mean/{measure.label}")

    present = {m.method for m in MEASURES if scores(m) is not None}
    claims = []
    for measure_iql, others, what in ((IQL, (GREEDY, DQN), "best placement visited"),
                                      (IQL_POLICY, (GREEDY, DQN_POLICY), "trained policy")):
        others = [o for o in others if o.method in present]
        if "iql" not in present or not others:
            continue
        pois = {o.label: poi(measure_iql, o, f"{measure_iql.label}>{o.label}") for o in others}
        text = "; ".join([f"mean score {measure_iql.label} {_pct(mean_of(measure_iql))}"]
                         + [f"{o.label} {_pct(mean_of(o))}" for o in others]
                         + [f"P(IQL > {name}) = {iv}" for name, iv in pois.items()])
        claims.append(Claim(f"IQL achieves the highest average coverage ({what})", text,
                            _all(_side(iv, 0.5) for iv in pois.values())))
    if "iql" in present:
        others = [o for o in (GREEDY, DQN) if o.method in present]
        if others:
            diffs = {o.label: st.difference_interval(scores(IQL), scores(o), st.seed_spread, reps, seed, f"spread/{o.label}")
                     for o in others}
            spreads = {m.label: st.interval(scores(m), st.seed_spread, reps, seed, f"spread/{m.label}") for m in [IQL] + others}
            text = ("seed-to-seed std of the score (per task, averaged): "
                    + ", ".join(f"{name} {_pct(iv)}" for name, iv in spreads.items()) + "; "
                    + "; ".join(f"{name} minus IQL {_pct(iv)}" for name, iv in diffs.items()))
            claims.append(Claim("IQL has low variance across seeds (lower than Greedy and DQN)", text,
                                _all(_side(iv, 0.0) for iv in diffs.values())))
    if "dqn_map" in present:
        by_k = {}
        for task in score_matrix(records, DQN, best).tasks:
            by_k.setdefault(task[1], []).append(task)
        ks = sorted(by_k)
        steps = {(a, b): st.difference_interval(scores(DQN, by_k[a], False), scores(DQN, by_k[b], False), st.mean, reps,
                                                seed, f"dqn/K{a}->K{b}") for a, b in zip(ks, ks[1:])}
        if steps:
            verdicts = [_side(iv, 0.0) for iv in steps.values()]  # HOLDS here: coverage grows with K
            verdict = HOLDS if FAILS in verdicts else FAILS if all(v == HOLDS for v in verdicts) else OPEN
            text = ("change of DQN map-specific mean coverage (best visited) when a LiDAR is added: "
                    + "; ".join(f"K {a}->{b}: {100 * iv.estimate:+.1f} pts [{100 * iv.low:+.1f}, {100 * iv.high:+.1f}]"
                                for (a, b), iv in steps.items())
                    + " (irregular = coverage falls at some step)")
            claims.append(Claim("DQN exhibits irregular scaling with the number of LiDARs", text, verdict))
    if {"dqn_map", "dqn_zero_shot"} <= present:
        iv = poi(DQN_ROLLOUT, ZERO_SHOT, "transfer")
        text = (f"mean score: zero-shot {_pct(mean_of(ZERO_SHOT))}, map-specific (same measure) {_pct(mean_of(DQN_ROLLOUT))}; "
                f"P(map-specific > zero-shot) = {iv}")
        claims.append(Claim("Zero-shot transfer of DQN is weak (generalisation remains challenging)", text, _side(iv, 0.5)))
    if {"iql", "greedy"} <= present:
        pois = {what: poi(m, GREEDY, f"{m.label}>Greedy") for m, what in ((IQL, "best visited"), (IQL_POLICY, "policy"))}
        text = "; ".join(f"P(IQL, {what} > Greedy) = {iv}" for what, iv in pois.items())
        claims.append(Claim("IQL outperforms the Greedy baseline", text,
                            _by_measure({what: _side(iv, 0.5) for what, iv in pois.items()})))
    return claims


def to_markdown(claims) -> str:
    lines = ["| The paper's claim | Our measurement (95% CI) | Verdict |", "|---|---|---|"]
    lines += [f"| {c.claim} | {c.measurement} | **{c.verdict}** |" for c in claims]
    return "\n".join(lines) + "\n"
