"""Reference greedy algorithms (Eq. 5-7) over bool visible sets, in plain Python/NumPy."""

from __future__ import annotations

import numpy as np

from jaxlidar.reference import reward as ref_reward
from jaxlidar.reference.env import MOVES, ROTATE_NEG, ROTATE_POS, STAY


def static_greedy(table: np.ndarray, n_free: int, k: int):
    """table bool[P, n_cells] -> (chosen pose indices, per-step gains, coverage). First index wins ties."""
    covered = np.zeros(table.shape[1], bool)
    picks, gains = [], []
    for _ in range(k):
        g = (table & ~covered).sum(axis=1)
        best = int(np.argmax(g))
        picks.append(best)
        gains.append(int(g[best]))
        covered |= table[best]
    return picks, gains, covered.sum() / n_free


def one_step_scores(grid, visible, poses, agent: int, n_dirs: int, w: dict) -> list[float]:
    """J_agent(s, a) of Eq. 5 for a = 0..10, the other sensors staying."""
    h, wd = grid.shape
    k = len(poses)
    masks = [visible(p) for p in poses]
    c0, _, _, _ = ref_reward.coverage_overlap(masks, grid)
    scores = []
    for a in range(11):
        r, c, d = poses[agent]
        moved = rotated = invalid = False
        if a < 8:
            rr, cc = r + MOVES[a][0], c + MOVES[a][1]
            if 0 <= rr < h and 0 <= cc < wd and not grid[rr, cc]:
                r, c, moved = rr, cc, True
            else:
                invalid = True
        elif a in (ROTATE_POS, ROTATE_NEG):
            d = (d + (1 if a == ROTATE_POS else -1)) % n_dirs
            rotated = True
        new = list(poses)
        new[agent] = (r, c, d)
        cov, ov, _, _ = ref_reward.coverage_overlap([visible(p) for p in new], grid)
        cells = [(p[0], p[1]) for p in new]
        xi = sum(cells[i] == cells[j] for i in range(k) for j in range(i + 1, k))
        j = (cov - c0) - w["w_move"] * moved - w["w_rot"] * rotated - w["w_invalid"] * invalid - w["w_collide"] * xi
        if k >= 2:
            j += ref_reward.band(ov, w["band_low"], w["band_high"], w["band_under"], w["band_in"], w["band_over"])
        scores.append(j)
    return scores


def local_search(grid, visible, start, n_dirs: int, w: dict, tau: float, max_sweeps: int, tol: float = 1e-7):
    """Eq. 6 sweeps; stay wins ties (within ``tol``, to absorb float32 rounding in the fast path)."""
    poses = [tuple(p) for p in start]
    order = [STAY] + [a for a in range(11) if a != STAY]
    for sweep in range(max_sweeps):
        cov = ref_reward.coverage_overlap([visible(p) for p in poses], grid)[0]
        if cov >= tau:
            return poses, sweep
        before = list(poses)
        for i in range(len(poses)):
            scores = one_step_scores(grid, visible, poses, i, n_dirs, w)
            best = max(scores)
            a = next(a for a in order if scores[a] >= best - tol)
            r, c, d = poses[i]
            if a < 8:
                rr, cc = r + MOVES[a][0], c + MOVES[a][1]
                if 0 <= rr < grid.shape[0] and 0 <= cc < grid.shape[1] and not grid[rr, cc]:
                    r, c = rr, cc
            elif a in (ROTATE_POS, ROTATE_NEG):
                d = (d + (1 if a == ROTATE_POS else -1)) % n_dirs
            poses[i] = (r, c, d)
        if poses == before:
            return poses, sweep + 1
    return poses, max_sweeps


def swap_search(table: np.ndarray, rows: list[int], max_swaps: int = 1_000):
    """1-swap local search over bool visible sets table bool[P, n_cells]: each round tries every
    (slot, pose) pair and applies the one with the most covered cells (lowest slot, then lowest
    pose on ties) if it strictly beats the current cover. Returns (rows, covered cells, swaps)."""
    rows = list(rows)

    def covered(rs):
        return int(np.logical_or.reduce(table[rs], axis=0).sum())

    current, swaps = covered(rows), 0
    while swaps < max_swaps:
        best = (current, None, None)
        for slot in range(len(rows)):
            for pose in range(len(table)):
                trial = rows[:slot] + [pose] + rows[slot + 1 :]
                c = covered(trial)
                if c > best[0]:
                    best = (c, slot, pose)
        if best[1] is None:
            break
        current, rows[best[1]] = best[0], best[2]
        swaps += 1
    return rows, current, swaps
