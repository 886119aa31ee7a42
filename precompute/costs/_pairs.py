"""Distances of chosen pairs of images, without the all-pairs matrix.

Symmetric video-texture playback needs only ``D[i-r, i+r]`` for a few ``r``, and
every clip the original steps ``D[i, i+1]``: ``O(K P)`` work for ``K`` pairs
instead of the ``O(N^2 P)`` of :func:`vsprite.precompute.costs.distance_matrix`. The
distance is the one the features define (:class:`TileFeatures`), for frames and
sprites alike:

    D[a, b]^2 = sum_c w_c / (P 255^2) sum_px (x_a - x_b)^2 + |e_a - e_b|^2

(``w_c`` the channel weights, ``P`` the pixels per image, ``e`` the extra
columns), with the pixel differences summed exactly in integers per channel
rather than through the mean-centred float32 rows, so the result is exact to
float64 rounding.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._features import TileFeatures, frame_features


def _as_features(images) -> TileFeatures:
    if isinstance(images, TileFeatures):
        return images
    frames = np.asarray(images)
    if frames.dtype != np.uint8 or frames.ndim != 4:
        raise ValueError("frames must be (N, H, W, C) uint8")
    return frame_features(np.ascontiguousarray(frames))


def pair_distances(images, first, second) -> np.ndarray:
    """``D[first[k], second[k]]`` for every ``k`` (float64).

    Parameters
    ----------
    images : TileFeatures or ndarray
        Features (:func:`sprite_features`, :func:`frame_features`), or uint8 frames
        ``(N, H, W, C)``, which mean :func:`frame_features` of them (the RMS
        per-pixel difference in [0, 1] units).
    first, second : array_like of int, shape (K,)
        Image indices, in range.

    Returns
    -------
    ndarray, float64, shape (K,)
        Equal to the corresponding entries of :func:`distance_matrix` of the same
        features, up to that function's float32 rounding; exactly 0 for ``a == b``.
    """
    features = _as_features(images)
    n = features.n
    a = np.ascontiguousarray(first, dtype=np.int64).reshape(-1)
    b = np.ascontiguousarray(second, dtype=np.int64).reshape(-1)
    if a.shape != b.shape or (a.size and (min(a.min(), b.min()) < 0
                                          or max(a.max(), b.max()) >= n)):
        raise ValueError("pair indices out of range")
    flat = np.ascontiguousarray(features._flat)
    channels = features.channel_weights.shape[0]
    extras = features._extras.astype(np.float64)
    out = np.empty(a.shape[0], dtype=np.float64)
    _pair_sq(flat, channels, features.channel_weights, float(features.pixels),
             extras, a, b, out)
    return np.sqrt(out) / 255.0


def successor_distances(images) -> np.ndarray:
    """``D[i, i+1]`` for ``i = 0 .. N-2`` (float64), ``images`` as in :func:`pair_distances`."""
    n = _as_features(images).n
    i = np.arange(max(n - 1, 0))
    return pair_distances(images, i, i + 1)


#: Pixel values summed per int32 partial sum: 32768 * 255^2 < 2^31.
_INT32_RUN = 32768


@njit(cache=True)
def _sq_u8(x, y):
    """Sum of squared differences of two uint8 vectors of at most ``_INT32_RUN``.

    In int32 on purpose: numba widens integer products to int64 unless told,
    and the int32 loop vectorises (about 4x faster).
    """
    acc = np.int32(0)
    for p in range(x.shape[0]):
        d = np.int32(np.int16(x[p]) - np.int16(y[p]))
        acc = np.int32(acc + np.int32(d * d))
    return acc


@njit(cache=True)
def sq_distance(flat, channels, weights, pixels, extras, a, b):
    """``255^2 D[a, b]^2``, from exact integer sums of squared differences.

    One contiguous pass sums all channels (weighted by ``weights[0]``); only a
    channel with another weight (e.g. alpha) gets a second, strided sum for the
    difference. Equal weights (frames, default sprites) need the one pass.
    """
    x = flat[a]
    y = flat[b]
    width = x.shape[0]
    w0 = weights[0]
    total_int = 0
    for p0 in range(0, width, _INT32_RUN):
        total_int += np.int64(_sq_u8(x[p0:p0 + _INT32_RUN], y[p0:p0 + _INT32_RUN]))
    total = w0 * float(total_int)
    for c in range(1, channels):
        if weights[c] != w0:
            acc_c = 0
            for p in range(c, width, channels):
                d = np.int64(x[p]) - np.int64(y[p])
                acc_c += d * d
            total += (weights[c] - w0) * float(acc_c)
    total = max(total, 0.0) / pixels
    n_extra = extras.shape[1]
    if n_extra:
        e2 = 0.0
        for e in range(n_extra):
            d = extras[a, e] - extras[b, e]
            e2 += d * d
        total += e2 * (255.0 * 255.0)
    return total


@njit(cache=True, parallel=True)
def _pair_sq(flat, channels, weights, pixels, extras, a, b, out):
    """``out[k] = 255^2 D[a_k, b_k]^2`` (:func:`sq_distance`) for every pair ``k``."""
    for k in prange(a.shape[0]):
        out[k] = sq_distance(flat, channels, weights, pixels, extras, a[k], b[k])


