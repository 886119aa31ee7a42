"""Distances of chosen pairs of frames, without the all-pairs matrix.

Symmetric playback needs only ``D[i-r, i+r]`` for a few ``r`` and the original
successor distances ``D[i, i+1]``: ``O(N n P)`` work instead of the ``O(N^2 P)``
of :func:`precompute.costs.distance_matrix`. The distance is the same: the RMS
over pixels of the RGB difference in [0, 1] units, ``sqrt(mean_px sum_c
(a - b)^2) / 255`` (``precompute.costs.frame_features``), here summed exactly in
integers.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


def pair_distances(frames: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """``D[first[k], second[k]]`` for every ``k`` (float64).

    Parameters
    ----------
    frames : ndarray, uint8, shape (N, H, W, C)
    first, second : ndarray of int, shape (K,)
        Frame indices, in range.
    """
    frames = np.ascontiguousarray(frames)
    if frames.dtype != np.uint8 or frames.ndim != 4:
        raise ValueError("frames must be (N, H, W, C) uint8")
    n = frames.shape[0]
    flat = frames.reshape(n, -1)
    a = np.ascontiguousarray(first, dtype=np.int64)
    b = np.ascontiguousarray(second, dtype=np.int64)
    if a.shape != b.shape or (a.size and (min(a.min(), b.min()) < 0 or max(a.max(), b.max()) >= n)):
        raise ValueError("pair indices out of range")
    out = np.empty(a.shape[0], dtype=np.float64)
    pixels = frames.shape[1] * frames.shape[2]
    _pair_sq(flat, a, b, out)
    return np.sqrt(out / pixels) / 255.0


def successor_distances(frames: np.ndarray) -> np.ndarray:
    """``D[i, i+1]`` for ``i = 0 .. N-2``."""
    n = frames.shape[0]
    i = np.arange(n - 1)
    return pair_distances(frames, i, i + 1)


def mirrored_distances(frames: np.ndarray, radius: int, distance: np.ndarray | None = None,
                       half: bool = False) -> np.ndarray:
    """Distances of the frames mirrored around each frame (or each gap between two).

    ``half=False``: ``M[r-1, i] = D[i-r, i+r]``, the pairs around frame ``i``.
    ``half=True``: ``M[r-1, i] = D[i+1-r, i+r]``, the pairs around the point
    ``i + 1/2`` between frames ``i`` and ``i+1``. ``r = 1 .. radius``; NaN where a
    frame is missing. Uses the full matrix ``distance`` when given, else computes
    only these pairs.
    """
    n = frames.shape[0] if distance is None else distance.shape[0]
    out = np.full((radius, n), np.nan)
    shift = 1 if half else 0
    for r in range(1, radius + 1):
        i = np.arange(r - shift, n - r)
        if i.size == 0:
            continue
        a, b = i + shift - r, i + r
        if distance is not None:
            out[r - 1, i] = distance[a, b]
        else:
            out[r - 1, i] = pair_distances(frames, a, b)
    return out


@njit(cache=True, parallel=True)
def _pair_sq(flat, a, b, out):
    width = flat.shape[1]
    for k in prange(a.shape[0]):
        x = flat[a[k]]
        y = flat[b[k]]
        acc = 0
        for c in range(width):
            d = np.int64(x[c]) - np.int64(y[c])
            acc += d * d
        out[k] = float(acc)
