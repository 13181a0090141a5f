"""A well-vectorised NumPy twin of the table-backed env step (bit-packed masks, np.bitwise_count).

It exists as the honest speed baseline for ``experiments/bench_env.py`` (and is tested against the
JAX env, so the baseline computes the same thing).
"""

from __future__ import annotations

import numpy as np

MOVES = np.array([(0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 0), (0, 0), (0, 0)])
TURN = np.array([0] * 8 + [1, -1, 0])


def _band(r, w):
    lo, hi = w["band_low"], w["band_high"]
    under = -w["band_under"] * (lo - r) / max(lo, 1e-6)
    inside = w["band_in"] * (1 - 2 * np.abs(r - (lo + hi) / 2) / max(hi - lo, 1e-6))
    over = -w["band_over"] * (r - hi) / max(1 - hi, 1e-6)
    return np.where(r < lo, under, np.where(r > hi, over, inside))


class NumpyVectorEnv:
    """B copies of one map. grid bool[H, W]; table uint32[H*W*n_dirs, words]; weights dict."""

    def __init__(self, grid, table, n_dirs: int, weights: dict):
        self.grid = np.asarray(grid, bool)
        self.table = np.asarray(table, np.uint32)
        self.n_dirs = n_dirs
        self.w = weights
        self.n_free = int((~self.grid).sum())

    def measure(self, poses):
        """(C, O) float64[B] for poses int[B, K, 3]."""
        h, w = self.grid.shape
        masks = self.table[(poses[..., 0] * w + poses[..., 1]) * self.n_dirs + poses[..., 2]]  # (B, K, words)
        once = masks[:, 0].copy()
        twice = np.zeros_like(once)
        for k in range(1, masks.shape[1]):
            twice |= once & masks[:, k]
            once |= masks[:, k]
        covered = np.bitwise_count(once).sum(-1)
        multi = np.bitwise_count(twice).sum(-1)
        return covered / self.n_free, np.where(covered > 0, multi / np.maximum(covered, 1), 0.0)

    def step(self, poses, coverage, actions):
        """poses int[B, K, 3], coverage float[B], actions int[B, K] -> (poses, coverage, overlap, reward)."""
        h, w = self.grid.shape
        k = poses.shape[1]
        is_move = actions < 8
        target = poses[..., :2] + MOVES[actions]
        inside = (target[..., 0] >= 0) & (target[..., 0] < h) & (target[..., 1] >= 0) & (target[..., 1] < w)
        blocked = self.grid[np.clip(target[..., 0], 0, h - 1), np.clip(target[..., 1], 0, w - 1)]
        valid = is_move & inside & ~blocked
        invalid = is_move & ~valid
        rotated = (actions == 8) | (actions == 9)
        rc = np.where(valid[..., None], target, poses[..., :2])
        d = (poses[..., 2] + TURN[actions]) % self.n_dirs
        new = np.concatenate([rc, d[..., None]], axis=-1)
        cov, ov = self.measure(new)
        same = np.all(rc[:, :, None] == rc[:, None, :], axis=-1) & ~np.eye(k, dtype=bool)
        collided = same.any(-1)
        pen = (
            self.w["w_move"] * valid
            + self.w["w_rot"] * rotated
            + self.w["w_invalid"] * invalid
            + self.w["w_collide"] * collided
        ).mean(-1)
        reward = cov - coverage - pen
        if k >= 2:
            diff = (rc[:, :, None] - rc[:, None, :]).astype(np.float64)
            dist = np.sqrt((diff**2).sum(-1))
            iu, ju = np.triu_indices(k, 1)
            prox = np.maximum(0.0, self.w["d_min"] - dist[:, iu, ju]).mean(-1)
            reward = reward + _band(ov, self.w) - self.w["w_prox"] * prox
        return new, cov, ov, reward
