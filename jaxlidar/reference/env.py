"""Reference environment: one copy, agent by agent, plain Python; the spec the JAX env must match."""

from __future__ import annotations

import numpy as np

from jaxlidar.reference import reward as ref_reward

MOVES = [(0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1)]
ROTATE_POS, ROTATE_NEG, STAY = 8, 9, 10


class ReferenceEnv:
    """grid bool[H, W]; visible(pose) -> bool[H, W], or a list of such functions, one per sensor
    (mixed sensor models); weights: dict of the RewardParams fields. A site's rules: mount
    bool[H, W] the cells a sensor may stand on (default the free cells), target bool[H, W] the
    cells coverage counts (default the free cells)."""

    def __init__(self, grid, visible, n_dirs: int, weights: dict, episode_len: int, mount=None, target=None):
        self.grid = np.asarray(grid, bool)
        self.visible = visible
        self.n_dirs = n_dirs
        self.w = weights
        self.episode_len = episode_len
        self.mount = ~self.grid if mount is None else np.asarray(mount, bool)
        self.uncounted = self.grid if target is None else ~np.asarray(target, bool)

    def measure(self, poses):
        see = self.visible if isinstance(self.visible, (list, tuple)) else [self.visible] * len(poses)
        masks = [f(p) for f, p in zip(see, poses)]
        return ref_reward.coverage_overlap(masks, self.uncounted)

    def reset(self, poses):
        self.poses = [tuple(int(x) for x in p) for p in poses]
        self.t = 0
        self.coverage, self.overlap, _, _ = self.measure(self.poses)
        return list(self.poses)

    def step(self, actions):
        h, w = self.grid.shape
        moved, rotated, invalid, new = [], [], [], []
        for (r, c, d), a in zip(self.poses, actions):
            a = int(a)
            m = rot = bad = False
            if a < 8:
                rr, cc = r + MOVES[a][0], c + MOVES[a][1]
                if 0 <= rr < h and 0 <= cc < w and self.mount[rr, cc]:
                    r, c, m = rr, cc, True
                else:
                    bad = True
            elif a == ROTATE_POS:
                d, rot = (d + 1) % self.n_dirs, True
            elif a == ROTATE_NEG:
                d, rot = (d - 1) % self.n_dirs, True
            moved.append(m)
            rotated.append(rot)
            invalid.append(bad)
            new.append((r, c, d))
        cells = [(r, c) for r, c, _ in new]
        collided = [cells.count(x) > 1 for x in cells]
        pairs = sum(cells[i] == cells[j] for i in range(len(cells)) for j in range(i + 1, len(cells)))
        cov, ov, covered, multi = self.measure(new)
        reward = ref_reward.team_reward(cov - self.coverage, ov, moved, rotated, invalid, collided, cells, self.w)
        self.poses, self.coverage, self.overlap = new, cov, ov
        self.t += 1
        info = dict(
            coverage=cov, overlap=ov, covered=covered, multi=multi, n_invalid=sum(invalid), n_colliding_pairs=pairs
        )
        return list(new), reward, self.t >= self.episode_len, info
