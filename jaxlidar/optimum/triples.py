"""Exact max coverage (Eq. 2) for K = 3: a pair-table branch and bound over the kept poses.

Poses are sorted by size |S| (cells seen), largest first, and a triple is enumerated once as
i < j < k, so |S_k| <= |S_j| <= |S_i|. All pairwise intersections I[a, b] = |S_a & S_b| are
computed once (an int8 matmul of the 0/1 rows, int32 accumulation: exact integers), which gives the union U2(a, b) = |S_a| + |S_b| - I and
the residual gain D(a, k) = |S_k minus S_a| = |S_k| - I[a, k]. Two certified cuts follow:

* pair cut: the triple (i, j, k) covers U2(i, j) + |S_k minus (S_i | S_j)|, and the last term is at
  most min(max_{k>j} D(i, k), max_{k>j} D(j, k), |S_j|); pairs whose U2 plus that cannot beat the
  incumbent are dropped without looking at any k.
* triple cut: for the pairs left, each k is scored by the bound min(D(i, k), D(j, k),
  D(i, k) + D(j, k) - |S_k| + I[i, j]) (the last by inclusion-exclusion: the three-way
  intersection is at most I[i, j]); only triples whose bound beats the incumbent are counted
  exactly, by popcount of S_i | S_j | S_k.

Roots i are searched in order and the incumbent rises as better triples appear, so the cuts tighten
as the search goes. It is anytime: when ``time_limit`` runs out before a root, the largest pair
bound among the roots not yet searched is returned as a proven upper bound instead of a proof.

Memory: P x P int16 tables, 6 P^2 bytes in all (on the 4-obstacle map, 19,603 kept poses: 2.3 GB;
3.7 GB peak RSS). Time there: see experiments/optimum.py and the README.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.bits import np_popcount, np_unpack_bits
from jaxlidar.validation import check_int, check_real

_TILE = 1024  # rows and columns of one pair-table tile


@dataclasses.dataclass(frozen=True)
class TripleResult:
    """rows int64[3] indices (into the given bit rows) of the best triple found (None if none beat
    the ``known`` coverage); cells its coverage (or ``known``);
    bound a proven upper bound in cells over all triples; complete True if the search finished
    (then bound == cells); pairs_scored, triples_counted how much work the cuts left; seconds."""

    rows: np.ndarray
    cells: int
    bound: int
    complete: bool
    pairs_scored: int
    triples_counted: int
    seconds: float


@jax.jit
def _tile_intersections(a: jax.Array, b: jax.Array) -> jax.Array:
    """int16[m, n]: |a_r & b_c| for 0/1 int8 rows a[m, N], b[n, N]: an int8 matmul with int32
    accumulation (exact integers, and the fastest way a CPU counts common bits: VNNI dot products)."""
    dot = jax.lax.dot_general(a, b, (((1,), (1,)), ((), ())), preferred_element_type=jnp.int32)
    return dot.astype(jnp.int16)


def pair_intersections(bits: np.ndarray, tile: int = _TILE) -> np.ndarray:
    """int16[P, P] symmetric table of |S_a & S_b| (diagonal: |S_a|) for uint32[P, W] bit rows
    with at most 32,767 bits set each. Computed in ``tile`` x ``tile`` blocks (one compilation)
    over the upper triangle and mirrored."""
    bits = np.asarray(bits, np.uint32)
    check_int(tile, "tile", 1)
    p = len(bits)
    ones = np_unpack_bits(bits, bits.shape[1] * 32).astype(np.int8)
    padded = jnp.asarray(np.pad(ones, [(0, (-p) % tile), (0, 0)]))
    out = np.zeros((p, p), np.int16)
    for r0 in range(0, p, tile):
        r1 = min(p, r0 + tile)
        for c0 in range(r0, p, tile):
            c1 = min(p, c0 + tile)
            block = np.asarray(_tile_intersections(padded[r0:r0 + tile], padded[c0:c0 + tile]))
            out[r0:r1, c0:c1] = block[: r1 - r0, : c1 - c0]
    for r0 in range(tile, p, tile):  # the lower triangle, mirrored from the upper one
        out[r0:r0 + tile, :r0] = out[:r0, r0:r0 + tile].T
    return out


@jax.jit
def _suffix_max(gain_rows: jax.Array) -> jax.Array:
    """int16[m, P]: out[r, j] = max over k > j of gain_rows[r, k] (0 past the end)."""
    run = jax.lax.cummax(gain_rows, axis=1, reverse=True)
    return jnp.concatenate([run[:, 1:], jnp.zeros_like(run[:, :1])], axis=1)


@jax.jit
def _candidate_mask(inter, size, i, js, ks, best):
    """bool[C, L]: k_l > j_c and the triple cut of (i, j_c, k_l) beats ``best``. ``js`` int32[C],
    ``ks`` int32[L] rows, both padded with P (which masks the entry out)."""
    p = size.shape[0]
    jc, kc = jnp.minimum(js, p - 1), jnp.minimum(ks, p - 1)
    s = size.astype(jnp.int32)
    s_k = s[kc]
    d_i = s_k - inter[i, kc].astype(jnp.int32)  # [L]
    d_j = s_k[None, :] - inter[jc[:, None], kc[None, :]].astype(jnp.int32)  # [C, L]
    i_ij = inter[i, jc].astype(jnp.int32)  # [C]
    u2 = s[i] + s[jc] - i_ij
    cut = jnp.minimum(jnp.minimum(d_i[None, :], d_j), d_i[None, :] + d_j - s_k[None, :] + i_ij[:, None])
    ok = (js < p)[:, None] & (ks < p)[None, :] & (ks[None, :] > js[:, None])
    return ok & (u2[:, None] + cut > best)


def _bucket(n: int) -> int:
    """Padded length for ``n`` entries: a power of two (at least 256), so few shapes compile."""
    return max(256, 1 << (max(n, 1) - 1).bit_length())


@jax.jit
def _triple_cells(bits, triples):
    """int32[T]: |S_a | S_b | S_c| for triples int32[T, 3] of rows of uint32 ``bits``."""
    u = bits[triples[:, 0]] | bits[triples[:, 1]] | bits[triples[:, 2]]
    return jnp.sum(jax.lax.population_count(u).astype(jnp.int32), axis=-1)


def _pad_to(x: np.ndarray, n: int, fill) -> np.ndarray:
    return np.concatenate([x, np.full((n - len(x),) + x.shape[1:], fill, x.dtype)]) if len(x) < n else x


def best_triple(bits, known: int = -1, time_limit: float = 300.0, chunk: int = 256, batch: int = 1 << 16) -> TripleResult:
    """The best 3 rows of ``bits`` (uint32[P, W] bit rows, e.g. a map's kept poses) by coverage,
    with a proof (see the module docstring). ``known``: cells some triple is known to cover (from a
    heuristic; it seeds the cuts, and only triples that beat it are looked for); ``time_limit``:
    seconds before the search stops with a bound; ``chunk`` pairs scored and ``batch`` triples
    counted per call (speed only). ``rows`` is None when no triple beats ``known``."""
    check_real(time_limit, "time_limit", 0.0, float("inf"), low_open=True, high_open=True)
    check_int(chunk, "chunk", 1)
    check_int(batch, "batch", 1)
    t0 = time.perf_counter()
    bits = np.asarray(bits, np.uint32)
    if bits.ndim != 2 or len(bits) < 3:
        raise ValueError(f"bits must be 2-D with at least 3 rows, got shape {bits.shape}")
    size0 = np_popcount(bits)
    if size0.max(initial=0) > np.iinfo(np.int16).max:
        raise ValueError(f"each row may have at most {np.iinfo(np.int16).max} bits set, got {size0.max()}")
    check_int(known, "known", -1, int(size0.sum()))

    order = np.argsort(-size0, kind="stable")
    sbits, size = bits[order], size0[order].astype(np.int16)
    p = len(size)
    best_rows, best = None, known

    inter = pair_intersections(sbits)
    suffix = np.empty((p, p), np.int16)  # suffix[a, j] = max over k > j of D(a, k)
    for r0 in range(0, p, _TILE):
        gain = size[None, :] - inter[r0:r0 + _TILE]
        suffix[r0:r0 + _TILE] = np.asarray(_suffix_max(jnp.asarray(_pad_to(gain, _TILE, 0))))[: len(gain)]
    own = suffix[np.arange(p), np.arange(p)].astype(np.int32)  # max over k > j of D(j, k)

    s32 = size.astype(np.int32)

    def root_row(i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """int32[P] each: D(i, k), U2(i, j), and the pair cut of (i, j) (meaningful for j > i)."""
        d_i = s32 - inter[i].astype(np.int32)
        u2 = s32[i] + d_i
        return d_i, u2, u2 + np.minimum(np.minimum(suffix[i].astype(np.int32), own), s32)

    inter_dev, size_dev, bits_dev = jnp.asarray(inter), jnp.asarray(size), jnp.asarray(sbits)
    pairs_scored = triples_counted = 0
    complete, open_bound = True, best
    for i in range(p - 2):
        if 3 * int(size[i]) <= best:
            break  # no later root (all no larger) can beat the incumbent
        if time.perf_counter() - t0 > time_limit:
            complete = False
            open_bound = max((int(root_row(r)[2][r + 1:].max()) for r in range(i, p - 2) if 3 * int(size[r]) > best),
                             default=best)
            break
        d_i, u2, bounds = root_row(i)
        js = np.flatnonzero(bounds > best)
        js = js[js > i].astype(np.int32)
        if not len(js):
            continue
        # a k can only help if D(i, k) beats best - U2(i, j) for the best pair partner j
        ks = np.flatnonzero(d_i > best - int(u2[js].max()))
        ks = ks[ks > js[0]].astype(np.int32)
        if not len(ks):
            continue
        ks_dev = jnp.asarray(_pad_to(ks, _bucket(len(ks)), p))
        for c0 in range(0, len(js), chunk):
            part = _pad_to(js[c0:c0 + chunk], chunk, p)
            mask = np.asarray(_candidate_mask(inter_dev, size_dev, i, jnp.asarray(part), ks_dev, best))
            pairs_scored += int((part < p).sum())
            hit = np.flatnonzero(mask.any(axis=1))  # rows with a candidate: most rows have none
            if not len(hit):
                continue
            jj, kk = np.nonzero(mask[hit])
            jj = hit[jj]
            triples = np.stack([np.full(len(jj), i), part[jj], ks[kk]], axis=1).astype(np.int32)
            triples_counted += len(triples)
            for t0b in range(0, len(triples), batch):
                part_t = triples[t0b:t0b + batch]
                cells = np.asarray(_triple_cells(bits_dev, jnp.asarray(_pad_to(part_t, min(batch, _bucket(len(part_t))), 0))))
                cells = cells[: len(part_t)]
                top = int(np.argmax(cells))
                if cells[top] > best:
                    best, best_rows = int(cells[top]), [int(x) for x in triples[t0b + top]]
    bound = best if complete else max(best, open_bound)
    rows = None if best_rows is None else np.sort(order[best_rows])
    return TripleResult(rows=rows, cells=best, bound=bound, complete=complete,
                        pairs_scored=pairs_scored, triples_counted=triples_counted, seconds=time.perf_counter() - t0)
