"""Binary morphology by a square, for the extraction kernels (numba).

Separable running counts: a ``(2r+1)^2`` square costs two passes of O(1) per
pixel whatever ``r``. Pixels beyond the edge count as background.
"""

from __future__ import annotations

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)


@njit(cache=True, nogil=True)
def _window_rows(a, r, erode):
    h, w = a.shape
    full = 2 * r + 1
    out = np.empty((h, w), np.uint8)
    for y in range(h):
        acc = 0
        for x in range(min(r, w)):
            acc += a[y, x]
        for x in range(w):
            if x + r < w:
                acc += a[y, x + r]
            if x - r - 1 >= 0:
                acc -= a[y, x - r - 1]
            out[y, x] = (acc == full) if erode else (acc > 0)
    return out


@njit(cache=True, nogil=True)
def _window_cols(a, r, erode):
    h, w = a.shape
    full = 2 * r + 1
    out = np.empty((h, w), np.uint8)
    acc = np.zeros(w, np.int32)
    for y in range(min(r, h)):
        for x in range(w):
            acc[x] += a[y, x]
    for y in range(h):
        if y + r < h:
            for x in range(w):
                acc[x] += a[y + r, x]
        if y - r - 1 >= 0:
            for x in range(w):
                acc[x] -= a[y - r - 1, x]
        if erode:
            for x in range(w):
                out[y, x] = acc[x] == full
        else:
            for x in range(w):
                out[y, x] = acc[x] > 0
    return out


@njit(cache=True, nogil=True)
def square(a, r, erode):
    """Erosion or dilation of a 0/1 uint8 array by a ``(2r+1)^2`` square,
    pixels beyond the edge counting as background."""
    return _window_cols(_window_rows(a, r, erode), r, erode)
