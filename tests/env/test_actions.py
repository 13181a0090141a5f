"""How joint actions move sensors: every pose and action on a small floor against the rule in plain Python."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.env.actions import MOVES, N_ACTIONS, ROTATE_NEG, ROTATE_POS, apply_actions
from tests.helpers import random_grid


def expected(blocked, pose, action, n_dirs):
    """(pose, moved, rotated, invalid) of one sensor, from the module docstring's rule."""
    h, w = blocked.shape
    r, c, d = pose
    if not 0 <= action < N_ACTIONS:
        return (r, c, d), False, False, True
    if action < 8:
        rr, cc = r + MOVES[action][0], c + MOVES[action][1]
        if 0 <= rr < h and 0 <= cc < w and not blocked[rr, cc]:
            return (rr, cc, d), True, False, False
        return (r, c, d), False, False, True
    turn = {ROTATE_POS: 1, ROTATE_NEG: -1}.get(action, 0)
    return (r, c, (d + turn) % n_dirs), False, action in (ROTATE_POS, ROTATE_NEG), False


def test_every_pose_and_action_on_a_small_floor_follows_the_rule(rng):
    n_dirs = 5
    blocked = random_grid(rng, (4, 6), 0.3)  # moves off every edge, onto blocked cells and free ones
    poses, actions = [], []
    for r in range(4):
        for c in range(6):
            for a in [*range(N_ACTIONS), -1, 11, 99]:  # the last three are unknown actions
                poses.append((r, c, int(rng.integers(n_dirs))))
                actions.append(a)
    # K = 3 sensors per joint action: the rows in threes
    pose = jnp.asarray(np.array(poses, np.int32).reshape(-1, 3, 3))
    action = jnp.asarray(np.array(actions, np.int32).reshape(-1, 3))
    mv = jax.jit(jax.vmap(lambda p, a: apply_actions(p, a, jnp.asarray(blocked), n_dirs)))(pose, action)
    got = zip(
        np.asarray(mv.pose).reshape(-1, 3).tolist(),
        np.asarray(mv.moved).reshape(-1).tolist(),
        np.asarray(mv.rotated).reshape(-1).tolist(),
        np.asarray(mv.invalid).reshape(-1).tolist(),
    )
    for (p, moved, rotated, invalid), start, a in zip(got, poses, actions):
        want_pose, want_moved, want_rotated, want_invalid = expected(blocked, start, a, n_dirs)
        assert (tuple(p), moved, rotated, invalid) == (want_pose, want_moved, want_rotated, want_invalid), (start, a)
