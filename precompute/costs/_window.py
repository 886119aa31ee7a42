"""The dynamics window: compare short runs of frames, never across a run break.

For a half-width ``m`` the binomial weights ``w_k``, ``k = -m .. m-1``, are the
row ``2m - 1`` of Pascal's triangle over ``2^(2m-1)``; ``m = 1`` gives the two-tap
``(1/2, 1/2)``. The transition cost is

    C[i -> j] = sum_k w_k D[i+1+k, j+k]

(``m = 1``: ``C[i -> j] = 1/2 D[i, j-1] + 1/2 D[i+1, j]``): the frames around the
cut must match the frames around the destination. A tap is *valid* when ``i+1+k``
lies in the run of ``i`` and ``j+k`` in the run of ``j``; invalid taps (the window
would cross a run break or leave the footage) are dropped and the remaining
weights renormalised to sum to one. So a sprite at the end of its run (no
``i+1``) still gets costs from the taps behind it, ``D[i, j-1]`` for ``m = 1``, and
can jump elsewhere instead of being a dead end. Where no tap is valid (``m = 1``:
``i`` ends its run and ``j`` starts one) the cost is infinite: nothing is known
about how that cut would look. The original transition ``i -> i+1`` compares every
frame with itself and costs exactly 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)


def binomial_weights(half_width: int) -> np.ndarray:
    """Binomial window weights ``w_k`` for ``k = -m .. m-1`` (length ``2m``, sum 1)."""
    m = int(half_width)
    if m < 1:
        raise ValueError(f"window half-width must be >= 1, got {half_width}")
    n = 2 * m - 1
    w = np.array([math.comb(n, k) for k in range(n + 1)], dtype=np.float64)
    return w / w.sum()


def run_bounds(next_in_run: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) of the run of every sprite.

    Parameters
    ----------
    next_in_run : ndarray of bool, shape (N,)
        ``next_in_run[i]``: sprite ``i+1`` originally followed sprite ``i``.

    Returns
    -------
    start, end : ndarray of int64, shape (N,)
        Sprite ``i``'s run is ``start[i]:end[i]``.
    """
    follows = np.asarray(next_in_run, dtype=bool).copy()
    n = follows.shape[0]
    if n:
        follows[-1] = False
    run_id = np.zeros(n, dtype=np.int64)
    if n > 1:
        run_id[1:] = np.cumsum(~follows[:-1])
    first = np.flatnonzero(np.r_[True, ~follows[:-1]]) if n else np.zeros(0, np.int64)
    last = np.flatnonzero(~follows) + 1 if n else np.zeros(0, np.int64)
    return first[run_id].astype(np.int64), last[run_id].astype(np.int64)


def window_filter(distance: np.ndarray, half_width: int, next_in_run: np.ndarray) -> np.ndarray:
    """Filter a full distance matrix with the binomial window (whole-frame textures).

    ``D'[i, j] = sum_k w_k D[i+k, j+k]`` for ``k = -m .. m-1``, over the taps where
    ``i+k`` stays in ``i``'s run and ``j+k`` in ``j``'s, renormalised; ``inf`` where
    none is valid.

    Parameters
    ----------
    distance : ndarray, float32, shape (N, N)
    half_width : int
        ``m``; 1 gives ``D'[i, j] = (D[i-1, j-1] + D[i, j]) / 2``.
    next_in_run : ndarray of bool, shape (N,)

    Returns
    -------
    ndarray, float32, shape (N, N)
    """
    d = np.ascontiguousarray(distance, dtype=np.float32)
    start, end = run_bounds(next_in_run)
    out = np.empty_like(d)
    _window_dense(d, start, end, binomial_weights(half_width), half_width, 0, out)
    return out


def transition_cost_matrix(distance: np.ndarray, half_width: int,
                           next_in_run: np.ndarray) -> np.ndarray:
    """Dense transition costs ``C[i -> j] = sum_k w_k D[i+1+k, j+k]`` (see module notes).

    Parameters
    ----------
    distance : ndarray, float32, shape (N, N)
        All-pairs distances, e.g. from :func:`distance_matrix`.
    half_width : int
        Window half-width ``m`` (1: the standard two-tap window).
    next_in_run : ndarray of bool, shape (N,)

    Returns
    -------
    ndarray, float32, shape (N, N)
        ``inf`` where no tap is valid. The diagonal (``i -> i``) is left as computed;
        :func:`topk_from_matrix` excludes it.
    """
    d = np.ascontiguousarray(distance, dtype=np.float32)
    start, end = run_bounds(next_in_run)
    out = np.empty_like(d)
    _window_dense(d, start, end, binomial_weights(half_width), half_width, 1, out)
    return out


@njit(cache=True, parallel=True)
def _window_dense(d, start, end, w, m, shift, out):
    n = d.shape[0]
    for i in prange(n):
        for j in range(n):
            acc = 0.0
            wsum = 0.0
            for t in range(2 * m):
                k = t - m
                s = i + shift + k
                q = j + k
                if s < start[i] or s >= end[i] or q < start[j] or q >= end[j]:
                    continue
                acc += w[t] * d[s, q]
                wsum += w[t]
            out[i, j] = acc / wsum if wsum > 0 else np.inf
