"""All-pairs distances as blocked float32 matrix products, and a streaming top-k.

``|a - b|^2 = |a|^2 + |b|^2 - 2 a.b``: a block of rows times a block of columns is
one SGEMM. The distance is symmetric, so only blocks ``I <= J`` are multiplied;
each yields the costs ``I -> J`` and (transposed) ``J -> I``. Blocks carry a halo
of ``m + L`` rows and columns (window half-width ``m``, local-minimum window
``L``) so that the windowed costs and the local-minimum test of every candidate
in the block can be evaluated from that block alone. Each row keeps its best
``k`` candidates in a sorted list as the blocks stream past; the ``N x N``
matrix is never held.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._features import TileFeatures
from ._window import binomial_weights, run_bounds

#: Default memory for converted feature blocks (two blocks live at a time).
DEFAULT_BLOCK_BUDGET = 512 << 20
_MAX_BLOCK_ROWS = 2048


@dataclass
class Candidates:
    """The best ``k`` successors of every node, as found by the cost stage.

    Attributes
    ----------
    target : ndarray, int32, shape (N, k)
        Successor indices, best first; ``-1`` pads rows with fewer than ``k``.
    cost : ndarray, float32, shape (N, k)
        Their transition costs ``C[i -> j]``, ascending (ties by target index);
        ``inf`` pads.
    """

    target: np.ndarray
    cost: np.ndarray

    @property
    def n(self) -> int:
        return int(self.target.shape[0])

    @property
    def k(self) -> int:
        return int(self.target.shape[1])

    def mean_nonzero_cost(self) -> float:
        """Mean of the finite, non-zero candidate costs (the scale for sigma)."""
        c = self.cost[np.isfinite(self.cost) & (self.cost > 0)]
        return float(c.mean(dtype=np.float64)) if c.size else 0.0


def block_rows_for(dim: int, budget: int = DEFAULT_BLOCK_BUDGET) -> int:
    """Rows per block so that two float32 feature blocks fit in ``budget`` bytes."""
    rows = budget // (2 * 4 * max(int(dim), 1))
    return int(np.clip(rows, 32, _MAX_BLOCK_ROWS))


class _BlockCache:
    """Hands out feature blocks: everything converted once when it fits the budget,
    else each block converted into one of two reusable slots (``0`` for the row
    block, ``1`` for the column block).

    Reusing the slots matters: a block is ~100 MB, above glibc's mmap threshold,
    so a fresh array per block pair is a fresh mapping whose page faults cost
    more than the conversion itself.
    """

    def __init__(self, features: TileFeatures, budget: int, max_rows: int):
        self.features = features
        self.all = None
        self.slots = None
        if features.n * features.nbytes_per_row <= budget:
            self.all = features.block(0, features.n)
        else:
            rows = min(max_rows, features.n)
            self.slots = [(np.empty((rows, features.dim), dtype=np.float32),
                           np.empty(rows, dtype=np.float32)) for _ in range(2)]

    def get(self, start, stop, slot):
        if self.all is not None:
            return self.all[0][start:stop], self.all[1][start:stop]
        return self.features.block(start, stop, *self.slots[slot])


def _block_pairs(n: int, rows: int):
    starts = list(range(0, n, rows))
    for bi, i0 in enumerate(starts):
        for j0 in starts[bi:]:
            yield i0, min(i0 + rows, n), j0, min(j0 + rows, n)


def transition_topk(features: TileFeatures, next_in_run: np.ndarray, k: int = 20,
                    half_width: int = 1, local_window: int = 5,
                    block_rows: int | None = None,
                    budget: int = DEFAULT_BLOCK_BUDGET, progress: bool | None = None
                    ) -> Candidates:
    """Best ``k`` successors of every sprite by windowed transition cost, streamed.

    Computes ``C[i -> j] = sum_k w_k D[i+1+k, j+k]`` (see :mod:`._window` for the
    run-break rule) for all pairs without holding the matrix, and keeps in each
    row the ``k`` cheapest ``j`` that are

    - not ``i`` itself,
    - finite (some window tap is valid), and
    - a local minimum of row ``i`` among ``j' = j - L .. j + L`` in ``j``'s run
      (ties go to the smaller index), so that one good match does not fill the
      list with its neighbours. The original successor ``i+1`` costs 0, so it
      always survives and suppresses the small skips and back-steps around it;
    - for a sprite with no original successor (the last of its run), not one of
      the ``L`` sprites before it in its run (``i - L < j < i``): the rule the
      zero-cost successor imposes on every other sprite, which would otherwise
      make such a sprite's best jumps a stutter back by two or three frames.
      They still count in the local-minimum test of the other candidates.

    Parameters
    ----------
    features : TileFeatures
        From :func:`sprite_features` (or :func:`frame_features`).
    next_in_run : ndarray of bool, shape (N,)
        ``next_in_run[i]``: sprite ``i+1`` followed ``i`` in the footage.
    k : int
        Candidates kept per row.
    half_width : int
        Window half-width ``m`` (1 = two-tap window).
    local_window : int
        ``L`` of the local-minimum test (0 disables it).
    block_rows : int, optional
        Rows per block; default from ``budget``.
    budget : int
        Bytes for the two float32 feature blocks alive at a time.
    progress : bool or None
        Show a progress bar (None: only on a terminal).

    Returns
    -------
    Candidates
    """
    n = features.n
    next_in_run = np.asarray(next_in_run, dtype=bool)
    if next_in_run.shape != (n,):
        raise ValueError("next_in_run must have one entry per sprite")
    if k < 1:
        raise ValueError("k must be >= 1")
    start, end = run_bounds(next_in_run)
    weights = binomial_weights(half_width)
    local_window = max(int(local_window), 0)
    halo = half_width + local_window
    rows = int(block_rows) if block_rows else block_rows_for(features.dim, budget)
    best_t = np.full((n, k), -1, dtype=np.int32)
    best_c = np.full((n, k), np.inf, dtype=np.float32)
    cache = _BlockCache(features, budget, rows + 2 * halo)
    pairs = list(_block_pairs(n, rows))

    from vsprite.io import progress as tqdm

    row_block = (None, None, None, None)
    for i0, i1, j0, j1 in tqdm(pairs, desc="transition costs", unit="block",
                               disable=None if progress is None else not progress,
                               leave=False):
        r0, r1 = max(0, i0 - halo), min(n, i1 + halo)
        c0, c1 = max(0, j0 - halo), min(n, j1 + halo)
        # Pairs come row block by row block. Key on both ends: with blocks no
        # taller than the halo, several leading blocks clamp to r0 = 0 and differ
        # only in r1 (a block too short for them would be read out of bounds).
        if row_block[:2] != (r0, r1):
            row_block = (r0, r1, *cache.get(r0, r1, 0))
        _, _, xi, ni = row_block
        xj, nj = (xi, ni) if (r0, r1) == (c0, c1) else cache.get(c0, c1, 1)
        dist = np.matmul(xi, xj.T)
        _gram_to_distance(dist, ni, nj, r0, c0)
        _merge_block(dist, r0, c0, i0, i1, j0, j1, start, end, weights, half_width,
                     local_window, best_t, best_c)
        if i0 != j0:
            dist_t = np.ascontiguousarray(dist.T)
            _merge_block(dist_t, c0, r0, j0, j1, i0, i1, start, end, weights, half_width,
                         local_window, best_t, best_c)
    return Candidates(best_t, best_c)


def topk_from_matrix(cost: np.ndarray, next_in_run: np.ndarray, k: int = 20,
                     local_window: int = 5) -> Candidates:
    """The same candidate selection as :func:`transition_topk`, from a dense ``C``.

    For whole-frame video textures, where ``C`` is small enough to hold (e.g.
    :func:`transition_cost_matrix` of :func:`distance_matrix`).

    Parameters
    ----------
    cost : ndarray, shape (N, N)
        ``C[i, j]`` = cost of ``i -> j``; ``inf`` = impossible. The diagonal is
        ignored.
    next_in_run : ndarray of bool, shape (N,)
        Run structure, for the local-minimum windows and the run ends' rule.
    k, local_window : int
        As in :func:`transition_topk`.
    """
    c = np.ascontiguousarray(cost, dtype=np.float32)
    n = c.shape[0]
    if c.shape != (n, n):
        raise ValueError("cost must be a square matrix")
    start, end = run_bounds(np.asarray(next_in_run, dtype=bool))
    best_t = np.full((n, k), -1, dtype=np.int32)
    best_c = np.full((n, k), np.inf, dtype=np.float32)
    _select_dense(c, start, end, max(int(local_window), 0), best_t, best_c)
    return Candidates(best_t, best_c)


def distance_matrix(features: TileFeatures, block_rows: int | None = None,
                    budget: int = DEFAULT_BLOCK_BUDGET, progress: bool | None = None
                    ) -> np.ndarray:
    """The full ``N x N`` float32 distance matrix ``D[i, j] = |f_i - f_j|``.

    For a few thousand whole frames (``frame_features``); memory is ``4 N^2``
    bytes plus two feature blocks. Symmetric with an exact zero diagonal.
    """
    n = features.n
    rows = int(block_rows) if block_rows else block_rows_for(features.dim, budget)
    out = np.empty((n, n), dtype=np.float32)
    cache = _BlockCache(features, budget, rows)

    from vsprite.io import progress as tqdm

    row_start, xi, ni = None, None, None
    for i0, i1, j0, j1 in tqdm(list(_block_pairs(n, rows)), desc="distances", unit="block",
                               disable=None if progress is None else not progress,
                               leave=False):
        if row_start != i0:  # pairs come row block by row block
            row_start, (xi, ni) = i0, cache.get(i0, i1, 0)
        xj, nj = (xi, ni) if i0 == j0 else cache.get(j0, j1, 1)
        block = np.matmul(xi, xj.T)
        _gram_to_distance(block, ni, nj, i0, j0)
        out[i0:i1, j0:j1] = block
        if i0 != j0:
            out[j0:j1, i0:i1] = block.T
    return out


# The kernels called between SGEMMs run serially on purpose: numba's OpenMP
# threads, spinning after a parallel region, stall the BLAS threads (and the
# reverse), which cost ~10 ms per switch on a 2-core machine.
@njit(cache=True, nogil=True)
def _gram_to_distance(gram, norm_r, norm_c, r0, c0):
    """In place: ``gram[a, b] <- sqrt(max(|x_a|^2 + |y_b|^2 - 2 x_a.y_b, 0))``."""
    nr, nc = gram.shape
    for a in range(nr):
        for b in range(nc):
            if r0 + a == c0 + b:
                gram[a, b] = 0.0
            else:
                d2 = norm_r[a] + norm_c[b] - 2.0 * gram[a, b]
                gram[a, b] = np.sqrt(d2) if d2 > 0.0 else 0.0


@njit(cache=True, nogil=True, inline="always")
def ranks_in(best_c, best_t, row, k, c, j):
    """Whether target ``j`` at cost ``c`` would enter row ``row``'s ``k`` best (the
    order of :func:`insert_ranked`: cost, then the lower target)."""
    worst_c = best_c[row, k - 1]
    worst_t = best_t[row, k - 1]
    return not (c > worst_c or (c == worst_c and worst_t >= 0 and j >= worst_t))


@njit(cache=True, nogil=True, inline="always")
def insert_ranked(best_c, best_t, row, k, c, j):
    """Put target ``j`` at cost ``c`` into row ``row`` of the ``k`` best, which stay
    sorted by cost, then by target (a tie goes to the lower index; -1 is empty)."""
    p = k - 1
    while p > 0:
        pc = best_c[row, p - 1]
        pt = best_t[row, p - 1]
        if pc < c or (pc == c and 0 <= pt < j):
            break
        best_c[row, p] = pc
        best_t[row, p] = pt
        p -= 1
    best_c[row, p] = c
    best_t[row, p] = j


@njit(cache=True, nogil=True)
def _offer_row(i, buf, a, tgt_lo, tgt_hi, start, end, local, best_t, best_c, row0=0):
    """Offer candidates ``j in tgt_lo:tgt_hi`` of row ``i`` (costs ``buf[j - a]``).

    Row ``i``'s list is ``best_t[i - row0]`` (``row0 > 0``: lists of a row range).
    """
    k = best_t.shape[1]
    i_row = i - row0
    # A run end has no zero-cost successor to rule out the jumps just behind it:
    # exclude them directly (``back_lo:i``; empty for every other node).
    back_lo = max(i + 1 - local, start[i]) if end[i] == i + 1 else i
    for j in range(tgt_lo, tgt_hi):
        c = buf[j - a]
        if j == i or not np.isfinite(c) or back_lo <= j < i:
            continue
        if not ranks_in(best_c, best_t, i_row, k, c, j):
            continue
        lo = max(j - local, start[j])
        hi = min(j + local + 1, end[j])
        keep = True
        for q in range(lo, hi):
            if q == j or q == i:
                continue
            cq = buf[q - a]
            if cq < c or (cq == c and q < j):
                keep = False
                break
        if not keep:
            continue
        insert_ranked(best_c, best_t, i_row, k, c, j)


@njit(cache=True, nogil=True)
def _merge_block(dist, r0, c0, src_lo, src_hi, tgt_lo, tgt_hi, start, end, w, m, local,
                 best_t, best_c, row0=0):
    """Windowed costs of sources ``src_lo:src_hi`` to targets ``tgt_lo:tgt_hi``.

    ``dist[s - r0, q - c0] = D[s, q]``; the block covers the halo the windows and
    local-minimum tests need.
    """
    n = start.shape[0]
    a = max(tgt_lo - local, 0)
    b = min(tgt_hi + local, n)
    buf = np.empty(b - a, dtype=np.float32)
    for i in range(src_lo, src_hi):
        si0 = start[i]
        si1 = end[i]
        for j in range(a, b):
            acc = 0.0
            wsum = 0.0
            sj0 = start[j]
            sj1 = end[j]
            for t in range(2 * m):
                kk = t - m
                s = i + 1 + kk
                q = j + kk
                if s < si0 or s >= si1 or q < sj0 or q >= sj1:
                    continue
                acc += w[t] * dist[s - r0, q - c0]
                wsum += w[t]
            buf[j - a] = acc / wsum if wsum > 0.0 else np.inf
        _offer_row(i, buf, a, tgt_lo, tgt_hi, start, end, local, best_t, best_c, row0)


@njit(cache=True, parallel=True)
def _select_dense(cost, start, end, local, best_t, best_c):
    n = cost.shape[0]
    for i in prange(n):
        _offer_row(i, cost[i], 0, 0, n, start, end, local, best_t, best_c)
