"""Candidates faster than the all-pairs product: a low-dimensional lower bound, then exact costs.

:func:`transition_topk` multiplies every pair of sprites at full dimension
(``N^2 P`` for ``P = 64*64*4``). Almost all of that work is spent on pairs that
are nowhere near anyone's top ``k``. This module finds the same candidates in
two passes:

1. **Lower-bound pass.** An orthonormal basis ``B`` (``d = 128`` columns, the
   principal directions of an evenly spaced sample of the features) splits
   every feature row into its projection ``y = B^T x`` and a residual of norm
   ``r``. For any two rows, by Pythagoras and the triangle inequality on the
   residuals,

       D_lb(a, b) = sqrt(|y_a - y_b|^2 + (r_a - r_b)^2) <= D(a, b),

   the plain Euclidean distance of the rows ``z = [y, r]``. The first pass uses
   the leading 64 directions with the rest folded into the residual (a looser
   bound of the same kind, half the width) and keeps, per sprite, the
   ``oversample * k`` best by the windowed ``C_lb <= C`` (non-negative window
   weights), with the same local-minimum and run-end rules as
   :func:`transition_topk`: ``N^2 65`` multiply-adds in one fused, cache-sized
   kernel instead of ``N^2 P`` in SGEMMs.
2. **Exact pass.** For every sprite ``i``, each first-pass candidate ``c`` and
   the ``L`` sprites either side of it in its run form a pool, scored in
   ascending order of the full 128-direction bound; the scan stops as soon as
   the next bound exceeds the ``k``-th exact cost found (nothing after it can
   enter the list). Exact costs sum pixel differences in integers, as
   :func:`pair_distances` does. A candidate's local-minimum test compares it
   with its neighbours' exact costs, skipping those whose bound shows they
   cannot be cheaper; one that loses to a neighbour outside the pool hands the
   neighbour on to be tested (a descent to the true local minimum).
   Consecutive sprites read mostly the same distances (``i -> j`` and
   ``i+1 -> j+1`` share a tap), so each thread keeps the rows its windows read
   in a small table: about 65 distances per sprite at 30,000 fish sprites.

Every candidate kept is exactly scored and truly a local minimum; what the
passes can miss is a true top-``k`` local minimum whose basin no first-pass
candidate reaches. That is the approximation, and its recall is measured
(tests, ``bench/bench_candidates.py``): >= 0.99 on the synthetic fish and on
vtest.avi. Costs are float64 sums of integer pixel differences, so they can
differ from the float32 Gram-matrix costs of the exact path in the last bits
(near-ties may swap places). Sprites are independent: a chunk of rows needs
only the shared :class:`CandidateProblem`, and its result does not depend on
the chunking or the thread count, which is what lets a Dask cluster build the
same bundle (:mod:`vsprite.precompute.graph._distributed`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)
import numpy as np
from numba import njit, prange

from ._features import TileFeatures
from ._pairs import sq_distance
from ._topk import Candidates, _offer_row, insert_ranked, ranks_in
from ._window import binomial_weights, run_bounds

#: Columns of the projection (``d``). On 64 px fish tiles 32 keep ~93 % of the
#: variance; 128 give a bound tight enough that the exact pass scores about
#: half as many pairs as with 32.
DEFAULT_DIMS = 128
#: Directions of the first pass (the rest folded into its residual): 64 keep
#: recall >= 0.99 on vtest.avi, where 32 give 0.991 and the fish 0.998.
DEFAULT_FIRST_PASS_DIMS = 64
#: Lower-bound candidates per sprite, in multiples of ``k``.
DEFAULT_OVERSAMPLE = 2
#: Rows of the sample the principal directions come from.
_SAMPLE_ROWS = 1024
#: Sprites per chunk of both passes (the unit of distributed work). Chunks are
#: independent, so their size changes the work's grain, never the result.
CHUNK_ROWS = 2048


def projection_basis(features: TileFeatures, dims: int = DEFAULT_DIMS,
                     sample_rows: int = _SAMPLE_ROWS) -> np.ndarray:
    """An orthonormal ``(dim, d)`` float32 basis: principal directions of a sample.

    The sample is evenly spaced (deterministic). Any orthonormal basis gives a
    valid lower bound; the principal directions make it tight. Computed from the
    sample's Gram matrix (``s x s``), not from the ``P x P`` covariance.
    """
    n = features.n
    idx = np.unique(np.linspace(0, n - 1, min(n, sample_rows)).round().astype(np.int64))
    sample = np.empty((idx.shape[0], features.dim), dtype=np.float32)
    for r, i in enumerate(idx):
        sample[r], _ = features.block(int(i), int(i) + 1)
    from scipy.linalg import cholesky, eigh, solve_triangular

    gram = (sample @ sample.T).astype(np.float64)
    s = gram.shape[0]
    want = max(1, min(dims, s))
    # Only the top eigenpairs (LAPACK's evr): ~5x faster than the full eigh.
    eigval, eigvec = eigh(gram, subset_by_index=[s - want, s - 1], driver="evr")
    # Largest first: the first pass uses the leading columns alone.
    eigval, eigvec = eigval[::-1], eigvec[:, ::-1]
    keep = eigval > 1e-9 * max(float(eigval.max()), 1e-300)
    if not keep.any():  # every sampled row equal: any direction will do
        basis = np.zeros((features.dim, 1))
        basis[0, 0] = 1.0
        return basis.astype(np.float32)
    directions = sample.T.astype(np.float64) @ eigvec[:, keep]
    # Orthonormalise in float64 (the lower bound needs B^T B = I): the columns
    # are orthogonal already up to rounding, so one Cholesky of their small Gram
    # matrix does it, much cheaper than a QR of the tall matrix.
    chol = cholesky(directions.T @ directions, lower=False)
    q = solve_triangular(chol, directions.T, trans="T", lower=False).T
    return np.ascontiguousarray(q, dtype=np.float32)


def lower_bound_rows(features: TileFeatures, basis: np.ndarray,
                     block_rows: int = 2048) -> np.ndarray:
    """Rows ``z = [B^T x, |x - B B^T x|]`` (float32, ``N x (d+1)``), block by block."""
    n = features.n
    d = basis.shape[1]
    out = np.empty((n, d + 1), dtype=np.float32)
    rows = min(block_rows, max(n, 1))
    buf = np.empty((rows, features.dim), dtype=np.float32)
    nbuf = np.empty(rows, dtype=np.float32)
    for a in range(0, n, rows):
        b = min(a + rows, n)
        x, _ = features.block(a, b, buf, nbuf)
        y = x @ basis
        out[a:b, :d] = y
        # |x|^2 - |y|^2 in float64 (the residual is ~7 % of |x|^2 on fish tiles, so
        # float32 rounding of y costs ~1e-5 of r; the re-rank shaves a margin).
        sq_x = np.einsum("ij,ij->i", x, x, dtype=np.float64)
        sq_y = np.einsum("ij,ij->i", y, y, dtype=np.float64)
        out[a:b, d] = np.sqrt(np.maximum(sq_x - sq_y, 0.0))
    return out


@dataclass
class CandidateProblem:
    """Everything a chunk of rows needs: the unit shipped to a worker (picklable)."""

    features: TileFeatures
    next_in_run: np.ndarray
    z: np.ndarray             # lower-bound rows, float32 (N, d+1)
    z_first: np.ndarray       # the first pass's rows, float32 (N, d'+1)
    k: int
    half_width: int
    local_window: int
    oversample: int

    def chunks(self, rows: int = CHUNK_ROWS) -> list:
        return [(a, min(a + rows, self.features.n)) for a in range(0, self.features.n, rows)]


def prepare_candidates(features: TileFeatures, next_in_run, k: int = 20, half_width: int = 1,
                       local_window: int = 5, dims: int = DEFAULT_DIMS,
                       oversample: int = DEFAULT_OVERSAMPLE,
                       first_pass_dims: int = DEFAULT_FIRST_PASS_DIMS) -> CandidateProblem:
    """The projection and the lower-bound rows (``O(N P d)``): what every chunk shares."""
    n = features.n
    next_in_run = np.asarray(next_in_run, dtype=bool)
    if next_in_run.shape != (n,):
        raise ValueError("next_in_run must have one entry per sprite")
    if k < 1:
        raise ValueError("k must be >= 1")
    z = lower_bound_rows(features, projection_basis(features, dims))
    return CandidateProblem(features, next_in_run, z, first_pass_rows(z, first_pass_dims),
                            int(k), int(half_width), max(int(local_window), 0),
                            max(int(oversample), 1))


def candidate_chunk(problem: CandidateProblem, rows: tuple[int, int]) -> Candidates:
    """Both passes for sprites ``rows[0]:rows[1]`` against all sprites.

    Independent of every other chunk and of how the rows are chunked, so a
    build computed chunk by chunk anywhere (threads, a Dask cluster) is
    identical to one computed in one go.
    """
    lb_target = lower_bound_rows_topk(problem, rows)
    return exact_rerank(problem.features, problem.next_in_run, problem.z, lb_target,
                        problem.k, problem.half_width, problem.local_window, rows)


def lower_bound_rows_topk(problem: CandidateProblem, rows: tuple[int, int],
                          column_block: int = 4096) -> np.ndarray:
    """Pass 1 for sprites ``rows``: their ``oversample * k`` best candidates by ``C_lb``.

    The same windowed costs, local-minimum rule and run-end rule as
    :func:`transition_topk`, on the first-pass rows of ``z``, in one fused
    kernel (see ``_lb_topk_rows``).
    """
    z = problem.z_first
    a, b = int(rows[0]), int(rows[1])
    start, end = run_bounds(problem.next_in_run)
    m_lb = problem.oversample * problem.k
    best_t = np.full((b - a, m_lb), -1, dtype=np.int32)
    best_c = np.full((b - a, m_lb), np.inf, dtype=np.float32)
    norms = np.einsum("ij,ij->i", z, z, dtype=np.float64).astype(np.float32)
    _lb_topk_rows(z, np.ascontiguousarray(z.T), norms, a, b, start, end,
                  binomial_weights(problem.half_width).astype(np.float32),
                  problem.half_width, problem.local_window, column_block, best_t, best_c,
                  max(1, min(b - a, 4 * numba.get_num_threads())))
    return best_t


def first_pass_rows(z: np.ndarray, dims: int) -> np.ndarray:
    """The lower-bound rows cut to their first ``dims`` directions (plus the residual).

    ``[y_1..y_d', sqrt(r^2 + y_{d'+1}^2 + ...)]``: a looser bound from the same
    basis, for the first pass, where the product's width is the cost; the
    re-ranking uses all the directions.
    """
    d = z.shape[1] - 1
    if dims >= d:
        return z
    rest = np.einsum("ij,ij->i", z[:, dims:], z[:, dims:], dtype=np.float64)
    out = np.empty((z.shape[0], dims + 1), dtype=np.float32)
    out[:, :dims] = z[:, :dims]
    out[:, dims] = np.sqrt(rest)
    return out


def exact_rerank(features: TileFeatures, next_in_run, z: np.ndarray, lb_target: np.ndarray,
                 k: int, half_width: int, local_window: int, rows: tuple[int, int]
                 ) -> Candidates:
    """Pass 2 for sprites ``rows[0]:rows[1]``: the exact top-k from their candidates.

    ``lb_target`` holds those rows' lower-bound candidates (``rows[1] - rows[0]``
    rows); the result has the same rows.
    """
    r0, r1 = int(rows[0]), int(rows[1])
    start, end = run_bounds(np.asarray(next_in_run, dtype=bool))
    weights = binomial_weights(half_width)
    best_t = np.full((r1 - r0, k), -1, dtype=np.int32)
    best_c = np.full((r1 - r0, k), np.inf, dtype=np.float32)
    flat = np.ascontiguousarray(features._flat)
    evaluations = np.zeros(r1 - r0, dtype=np.int64)
    pieces = max(1, min(r1 - r0, 4 * numba.get_num_threads()))
    _rerank_rows(flat, features.channel_weights.shape[0], features.channel_weights,
                 float(features.pixels), features._extras.astype(np.float64), z,
                 np.ascontiguousarray(lb_target, dtype=np.int32), r0, start, end,
                 weights, int(half_width), max(int(local_window), 0), best_t, best_c,
                 evaluations, pieces)
    exact_rerank.last_evaluations = evaluations  # exact distances computed per row (bench)
    return Candidates(best_t, best_c)


def fast_transition_topk(features: TileFeatures, next_in_run: np.ndarray, k: int = 20,
                         half_width: int = 1, local_window: int = 5,
                         dims: int = DEFAULT_DIMS, oversample: int = DEFAULT_OVERSAMPLE,
                         progress: bool | None = None, map_chunks=None) -> Candidates:
    """The candidates of :func:`transition_topk`, without the all-pairs product.

    Same parameters and result as :func:`transition_topk` (see the module notes
    for what "same" means), plus ``dims`` (projection columns) and
    ``oversample`` (lower-bound candidates per sprite, in multiples of ``k``).
    ``map_chunks(problem)``, when given, returns ``[candidate_chunk(problem,
    rows) for rows in problem.chunks(size)]`` for a chunk size of its choice,
    computed elsewhere (:func:`vsprite.precompute.graph.dask_chunk_mapper` on a Dask
    cluster); chunks are independent, so the result is the same.
    """
    problem = prepare_candidates(features, next_in_run, k, half_width, local_window, dims,
                                 oversample)
    if map_chunks is not None:
        parts = map_chunks(problem)
    else:
        from vsprite.io import progress as progress_bar

        parts = [candidate_chunk(problem, rows) for rows in progress_bar(
            problem.chunks(), desc="transition costs", unit="chunk",
            disable=None if progress is None else not progress, leave=False)]
    if not parts:
        return Candidates(np.full((0, k), -1, np.int32), np.full((0, k), np.inf, np.float32))
    return Candidates(np.concatenate([p.target for p in parts]),
                      np.concatenate([p.cost for p in parts]))


# ---------------------------------------------------------------------------
# Kernels

@njit(cache=True)
def _lb_distance(z, a, b):
    acc = 0.0
    for c in range(z.shape[1]):
        d = np.float64(z[a, c]) - np.float64(z[b, c])
        acc += d * d
    return np.sqrt(acc)


@njit(cache=True)
def _lb_windowed(i, j, start, end, w, m, z):
    """``C_lb[i -> j]``: the taps and renormalisation of ``_window`` on ``D_lb``."""
    acc = 0.0
    wsum = 0.0
    for t in range(2 * m):
        kk = t - m
        s = i + 1 + kk
        q = j + kk
        if s < start[i] or s >= end[i] or q < start[j] or q >= end[j]:
            continue
        acc += w[t] * (0.0 if s == q else _lb_distance(z, s, q))
        wsum += w[t]
    return acc / wsum if wsum > 0.0 else np.inf


@njit(cache=True)
def _cached_distance(s, q, keys, vals, slot_row, counter, flat, channels, weights, pixels,
                     extras):
    """``D[s, q]``, from a per-thread table of the rows the window is reading.

    Sprite ``i``'s taps read rows ``i+1-m .. i+m`` and sprite ``i+1``'s all but
    the first of them, at columns shifted by one, which is where its candidates
    are (a good jump from ``i`` to ``j`` is one from ``i+1`` to ``j+1``): most
    distances come out of the table. Row ``s`` lives in slot ``s % 2m``, an
    open-addressing table of columns; a crowded table just computes.
    """
    if s == q:
        return 0.0
    taps, size = keys.shape
    slot = s % taps
    if slot_row[slot] != s:
        keys[slot, :] = -1
        slot_row[slot] = s
    h = (q * 2654435761) & (size - 1)
    for _ in range(64):
        key = keys[slot, h]
        if key == q:
            return vals[slot, h]
        if key < 0:
            break
        h = (h + 1) & (size - 1)
    counter[0] += 1
    value = np.sqrt(sq_distance(flat, channels, weights, pixels, extras, s, q)) / 255.0
    if keys[slot, h] < 0:
        keys[slot, h] = q
        vals[slot, h] = value
    return value


@njit(cache=True)
def _exact_windowed(i, j, start, end, w, m, keys, vals, slot_row, counter, flat, channels,
                    weights, pixels, extras):
    """Exact ``C[i -> j]`` (the taps and renormalisation of ``_window``), cached distances."""
    acc = 0.0
    wsum = 0.0
    for t in range(2 * m):
        kk = t - m
        s = i + 1 + kk
        q = j + kk
        if s < start[i] or s >= end[i] or q < start[j] or q >= end[j]:
            continue
        acc += w[t] * _cached_distance(s, q, keys, vals, slot_row, counter, flat, channels,
                                       weights, pixels, extras)
        wsum += w[t]
    return acc / wsum if wsum > 0.0 else np.inf


@njit(cache=True, parallel=True)
def _rerank_rows(flat, channels, weights, pixels, extras, z, lb_target, r0, start, end, w, m,
                 local, best_t, best_c, evaluations, pieces):
    rows, k = best_t.shape
    m_lb = lb_target.shape[1]
    # Lower bounds are computed in float32 features; shave a relative margin so
    # rounding can never let a bound exceed the exact cost it bounds.
    shave = 1.0 - 1e-4
    span = (rows + pieces - 1) // pieces
    table = 4096
    while table < 4 * m_lb * (2 * local + 1):
        table *= 2
    for piece in prange(pieces):
        keys = np.full((2 * m, table), -1, dtype=np.int64)
        vals = np.empty((2 * m, table), dtype=np.float64)
        slot_row = np.full(2 * m, -1, dtype=np.int64)
        counter = np.zeros(1, dtype=np.int64)
        for r in range(piece * span, min(piece * span + span, rows)):
            i = r0 + r
            counter[0] = 0
            # The test set: every lower-bound candidate and its +-L run neighbours.
            pool = np.empty(m_lb * (2 * local + 1) + 1, dtype=np.int64)
            size = 0
            for c in range(m_lb):
                j = lb_target[r, c]
                if j < 0:
                    continue
                lo = max(j - local, start[j])
                hi = min(j + local + 1, end[j])
                for q in range(lo, hi):
                    pool[size] = q
                    size += 1
            if end[i] > i + 1:  # the original successor, always tested
                pool[size] = i + 1
                size += 1
            pool = np.unique(pool[:size])
            size = pool.shape[0]
            lbc = np.empty(size, dtype=np.float64)
            for p in range(size):
                lbc[p] = _lb_windowed(i, pool[p], start, end, w, m, z) * shave
            exact = np.full(size, np.nan)
            order = np.argsort(lbc, kind="mergesort")
            back_lo = max(i + 1 - local, start[i]) if end[i] == i + 1 else i
            # Pool entries in lower-bound order, then the descent targets: a tested
            # candidate that loses to a neighbour outside the pool hands that
            # neighbour on, so a true local minimum next to the pool is found.
            extra = np.empty(256, dtype=np.int64)
            n_extra = 0
            e = 0
            o = 0
            while True:
                worst_c = best_c[r, k - 1]
                if o < size:
                    p = order[o]
                    o += 1
                    j = pool[p]
                    if lbc[p] > worst_c:
                        o = size  # sorted by lower bound: no later entry can enter
                        continue
                    if j == i or back_lo <= j < i or not np.isfinite(lbc[p]):
                        continue
                    if np.isnan(exact[p]):
                        exact[p] = _exact_windowed(i, j, start, end, w, m, keys, vals,
                                                   slot_row, counter, flat, channels,
                                                   weights, pixels, extras)
                    c = np.float32(exact[p])
                elif e < n_extra:
                    j = extra[e]
                    e += 1
                    if j == i or back_lo <= j < i:
                        continue
                    c = np.float32(_exact_windowed(i, j, start, end, w, m, keys, vals,
                                                   slot_row, counter, flat, channels,
                                                   weights, pixels, extras))
                else:
                    break
                if not np.isfinite(c):
                    continue
                if not ranks_in(best_c, best_t, r, k, c, j):
                    continue
                lo = max(j - local, start[j])
                hi = min(j + local + 1, end[j])
                keep = True
                for q in range(lo, hi):
                    if q == j or q == i:
                        continue
                    # Where q sits in the pool (sorted), if it is there.
                    pq = np.searchsorted(pool, q)
                    in_pool = pq < size and pool[pq] == q
                    if in_pool:
                        lb_q = lbc[pq]
                    else:
                        lb_q = _lb_windowed(i, q, start, end, w, m, z) * shave
                    if lb_q > c:
                        continue  # cannot be cheaper than c
                    if in_pool:
                        if np.isnan(exact[pq]):
                            exact[pq] = _exact_windowed(i, q, start, end, w, m, keys, vals,
                                                        slot_row, counter, flat, channels,
                                                        weights, pixels, extras)
                        cq = np.float32(exact[pq])
                    else:
                        cq = np.float32(_exact_windowed(i, q, start, end, w, m, keys, vals,
                                                        slot_row, counter, flat, channels,
                                                        weights, pixels, extras))
                    if cq < c or (cq == c and q < j):
                        keep = False
                        if not in_pool and n_extra < extra.shape[0]:
                            seen = False
                            for x in range(n_extra):
                                if extra[x] == q:
                                    seen = True
                                    break
                            if not seen:
                                extra[n_extra] = q
                                n_extra += 1
                        break
                if not keep:
                    continue
                insert_ranked(best_c, best_t, r, k, c, j)
            evaluations[r] = counter[0]


@njit(cache=True, parallel=True)
def _merge_rows(gram, norm_r, norm_c, r0, c0, src_lo, src_hi, tgt_lo, tgt_hi, start, end, w,
                m, local, best_t, best_c):
    """Windowed lower-bound costs of sources ``src_lo:src_hi`` to targets ``tgt_lo:tgt_hi``.

    ``gram[s - r0, q - c0] = z_s . z_q``. Rows are independent (each writes only
    its own list), so they run in parallel, unlike the full-dimension path's
    serial kernels: here the product is thin and the scalar work dominates.
    The window is written as whole-row sums with per-column tap weights (zero
    where a tap would cross ``j``'s run break), which vectorise; the division
    and the run rule are those of ``_window``.
    """
    n = start.shape[0]
    nr, nc = gram.shape
    # Distances in place first (each is read by two taps).
    for ra in prange(nr):
        for cb in range(nc):
            d2 = norm_r[ra] + norm_c[cb] - 2.0 * gram[ra, cb]
            gram[ra, cb] = np.sqrt(d2) if d2 > 0.0 else 0.0
        cb = r0 + ra - c0
        if 0 <= cb < nc:
            gram[ra, cb] = 0.0
    a = max(tgt_lo - local, 0)
    b = min(tgt_hi + local, n)
    taps = 2 * m
    tap_w = np.zeros((taps, b - a), dtype=np.float32)
    for t in range(taps):
        kk = t - m
        for j in range(a, b):
            q = j + kk
            if start[j] <= q < end[j]:
                tap_w[t, j - a] = w[t]
    for i in prange(src_lo, src_hi):
        num = np.zeros(b - a, dtype=np.float32)
        den = np.zeros(b - a, dtype=np.float32)
        for t in range(taps):
            kk = t - m
            s = i + 1 + kk
            if s < start[i] or s >= end[i]:
                continue
            row = gram[s - r0]
            off = a + kk - c0
            for jj in range(b - a):
                wt = tap_w[t, jj]
                num[jj] += wt * row[jj + off] if wt != 0.0 else 0.0
                den[jj] += wt
        for jj in range(b - a):
            num[jj] = num[jj] / den[jj] if den[jj] > 0.0 else np.inf
        _offer_row(i, num, a, tgt_lo, tgt_hi, start, end, local, best_t, best_c, src_lo)


@njit(cache=True, parallel=True)
def _lb_topk_rows(z, zt, norms, a, b, start, end, w, m, local, column_block, best_t, best_c,
                  pieces):
    """Pass 1 for sources ``a:b``: windowed ``C_lb`` to every target, streaming top-k.

    Fused and cache-sized instead of one product per block pair: with a thin
    ``z`` (``d + 1`` columns) a block product is bound by writing and re-reading
    its ``N x N`` output, not by arithmetic. Each thread takes a contiguous run
    of sources and, per column tile, keeps the ``2m`` distance rows its windows
    read in a ring (row ``s`` in slot ``s % 2m``), each computed once per tile
    as ``d`` vectorised multiply-adds per entry. Sources are independent, so
    threads never share a list.
    """
    n = zt.shape[1]
    dim = zt.shape[0]
    taps = 2 * m
    halo = m + local
    span = (b - a + pieces - 1) // pieces
    for piece in prange(pieces):
        lo = a + piece * span
        hi = min(lo + span, b)
        if lo >= hi:
            continue
        width = column_block + 2 * halo
        ring = np.empty((taps, width), dtype=np.float32)
        ring_row = np.full(taps, -1, dtype=np.int64)
        num = np.empty(width, dtype=np.float32)
        den = np.empty(width, dtype=np.float32)
        acc = np.empty(width, dtype=np.float32)
        for j0 in range(0, n, column_block):
            j1 = min(j0 + column_block, n)
            # Targets j0:j1 with their local-minimum halo; sources read at j +- m.
            ta = max(j0 - local, 0)
            tb = min(j1 + local, n)
            c0 = max(j0 - halo, 0)
            c1 = min(j1 + halo, n)
            cw = c1 - c0
            ring_row[:] = -1
            for i in range(lo, hi):
                for t in range(taps):
                    s = i + 1 + t - m
                    if s < start[i] or s >= end[i]:
                        continue
                    slot = s % taps
                    if ring_row[slot] == s:
                        continue
                    # Distance row s over columns c0:c1.
                    acc[:cw] = 0.0
                    for d in range(dim):
                        zs = z[s, d]
                        for c in range(cw):
                            acc[c] += zs * zt[d, c0 + c]
                    ns = norms[s]
                    for c in range(cw):
                        d2 = ns + norms[c0 + c] - 2.0 * acc[c]
                        ring[slot, c] = np.sqrt(d2) if d2 > 0.0 else 0.0
                    if c0 <= s < c1:
                        ring[slot, s - c0] = 0.0
                    ring_row[slot] = s
                tw = tb - ta
                num[:tw] = 0.0
                den[:tw] = 0.0
                for t in range(taps):
                    kk = t - m
                    s = i + 1 + kk
                    if s < start[i] or s >= end[i]:
                        continue
                    slot = s % taps
                    wt = w[t]
                    for jj in range(tw):
                        j = ta + jj
                        q = j + kk
                        if q >= start[j] and q < end[j]:
                            num[jj] += wt * ring[slot, q - c0]
                            den[jj] += wt
                for jj in range(tw):
                    num[jj] = num[jj] / den[jj] if den[jj] > 0.0 else np.inf
                _offer_row(i, num, ta, j0, j1, start, end, local, best_t, best_c, a)
