"""The action set and how a joint action moves the sensors: pure, jittable, no reward.

Actions (int32[K]): 0-7 move to the Moore neighbour at angle 45 * a degrees in the heading
convention (0 = +column, 2 = +row, ...), 8 rotate +1 heading step, 9 rotate -1, 10 stay. A move off
the grid or onto a cell where no sensor may stand (an obstacle, or a site's cell off its mount mask)
leaves the sensor in place and counts as invalid (not as a move); an
action outside 0..10 (possible only for traced actions, under jit or vmap: concrete ones the env
rejects) is treated the same way: the sensor stays and the action counts as invalid.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

N_ACTIONS = 11
MOVES = np.array([(0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1)], np.int32)
ROTATE_POS, ROTATE_NEG, STAY = 8, 9, 10
_DELTA = np.concatenate([MOVES, np.zeros((3, 2), np.int32)])  # per action: cell offset
_TURN = np.array([0] * 8 + [1, -1, 0], np.int32)  # per action: heading change


@struct.dataclass
class Movement:
    """The result of one joint action. pose int32[K, 3] the new poses; moved bool[K] a valid move
    (the sensor changed cell); rotated bool[K] a rotation; invalid bool[K] a move off the grid or
    onto a blocked cell, or an unknown action (the sensor stayed)."""

    pose: jax.Array
    moved: jax.Array
    rotated: jax.Array
    invalid: jax.Array


def apply_actions(pose: jax.Array, actions: jax.Array, blocked: jax.Array, n_dirs: int) -> Movement:
    """Move sensors at ``pose`` int32[K, 3] by ``actions`` int32[K]; ``blocked`` bool[H, W] the
    cells no sensor may move onto (the obstacles; the env passes ``~params.mount``). Poses are on the
    grid (the env's states always are)."""
    w = blocked.shape[1]
    actions = jnp.asarray(actions, jnp.int32)
    known = (actions >= 0) & (actions < N_ACTIONS)
    a = jnp.where(known, actions, STAY)
    target = pose[:, :2] + jnp.asarray(_DELTA)[a]
    # the blocked cells inside a blocked border one cell wide: a step off the grid lands on the
    # border, so one lookup answers both "off the grid" and "blocked" (XLA repeats the bounds tests
    # in every fusion that reads the new pose: a tenth of the env step at K = 4)
    walled = jnp.pad(blocked, 1, constant_values=True).reshape(-1)
    is_move = a < 8
    moved = is_move & ~walled[(target[:, 0] + 1) * (w + 2) + target[:, 1] + 1]
    rc = jnp.where(moved[:, None], target, pose[:, :2])
    d = (pose[:, 2] + jnp.asarray(_TURN)[a]) % n_dirs
    return Movement(
        pose=jnp.concatenate([rc, d[:, None]], axis=-1).astype(jnp.int32),
        moved=moved,
        rotated=(a == ROTATE_POS) | (a == ROTATE_NEG),
        invalid=(is_move & ~moved) | ~known,
    )
